"""whipple-rl: path following with the Whipple bicycle by reinforcement learning."""

__version__ = "0.1.0"
