# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     name: python3
#     display_name: Python 3
# ---

# %% [markdown]
# The paper's options (yaw unit vector, preview, reward variants) are TorchRL transforms on top of
# the base env `WhippleBicycleEnv`. Here we add two of our own: a *curvature preview* in the
# observation and a reward that also penalises fast steering, check the env, and train an agent
# briefly on it.
#
# With `WHIPPLE_RL_TUTORIAL_SHORT=1` training is a few hundred steps (a smoke run: the agent
# learns nothing yet). Outputs go to `tutorial-output/02/`.

# %%
import math
import os
from pathlib import Path as FilePath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Unbounded
from torchrl.envs.transforms import Transform
from torchrl.envs.utils import check_env_specs

SHORT = os.environ.get("WHIPPLE_RL_TUTORIAL_SHORT") == "1"
OUT = FilePath("tutorial-output/02")
OUT.mkdir(parents=True, exist_ok=True)
torch.set_num_threads(1)

# %% [markdown]
# ## What the base env gives
#
# `make_env("prop")` is the base env plus the transforms of the proposed settings. Every step's
# tensordict carries the keys the base env computes (minimal coordinates `q`, contact points, the
# arc length `path_s` of the nearest path point, distances `t0_rear`/`t0_front`, counters) and the
# ones the transforms add (`q_prime`, `t_P`, `reward`, `observation`):

# %%
from whipple_rl.envs import make_env

env = make_env("prop", seed=0)
td = env.reset()
print(sorted(k for k in td.keys() if isinstance(k, str)))
print(env.transform)

# %% [markdown]
# ## A curvature preview
#
# A transform reads keys and writes new ones. The path is a python object on the base env, so a
# transform that needs its geometry gets it through `find_base_env(self).path`. Three methods:
# `_call` (each step), `_reset` (observations must exist after a reset too) and
# `transform_observation_spec` (declare the new key, its shape and dtype).

# %%
from whipple_rl.transforms import ObservationVector, find_base_env


class CurvaturePreview(Transform):
    """Writes ``kappa_P`` (n+1,): the path curvature (1/m) at arc lengths path_s + i * spacing (m)."""

    def __init__(self, n: int = 4, spacing: float = 2.0):
        super().__init__(in_keys=["path_s"], out_keys=["kappa_P"])
        self.n, self.spacing = n, spacing

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        path = find_base_env(self).path   # read at every call: random paths grow during a ride
        s = next_tensordict.get("path_s").item() + self.spacing * np.arange(self.n + 1)
        if path.closed:
            s = np.mod(s, path.length)
        kappa = np.asarray(path.curvature(s), dtype=np.float32)
        next_tensordict.set("kappa_P", torch.from_numpy(kappa))
        return next_tensordict

    def _reset(self, tensordict, tensordict_reset):
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec):
        observation_spec["kappa_P"] = Unbounded(shape=(self.n + 1,), dtype=torch.float32)
        return observation_spec


# %% [markdown]
# ## A different reward
#
# A reward transform only needs tensors. This one keeps the paper's linear path reward
# rho_y = (eta_y - t0) / eta_y and subtracts a small penalty on the steering rate (rad/s), so the
# agent is pushed towards smooth steering. It overwrites the `reward` that `PathFollowingReward`
# wrote before it.

# %%
class SmoothSteeringReward(Transform):
    """reward = clip((eta_y - t0) / eta_y, 0, 1) - weight * |steer_rate| (t0 in m, steer_rate in rad/s)."""

    def __init__(self, eta_y: float = 3.5, weight: float = 0.02):
        super().__init__(in_keys=["t0", "q"], out_keys=["reward"])
        self.eta_y, self.weight = eta_y, weight

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        rho_y = ((self.eta_y - next_tensordict.get("t0")) / self.eta_y).clamp(0.0, 1.0)
        steer_rate = next_tensordict.get("q")[..., 8:9]
        next_tensordict.set("reward", rho_y - self.weight * steer_rate.abs())
        return next_tensordict


# %% [markdown]
# ## Composing them
#
# An env factory with the signature the trainer expects, `(settings, seed=None, **kwargs)`: the
# settings' env, then the curvature preview, the observation extended by it (the trainer learns
# from the key `"observation"`, whatever its length), and the new reward.

# %%
def make_curvature_env(settings="prop", seed=None, **kwargs):
    env = make_env(settings, seed=seed, **kwargs)
    env.append_transform(CurvaturePreview(n=4, spacing=2.0))
    env.append_transform(ObservationVector(["observation", "kappa_P"], "observation"))
    env.append_transform(SmoothSteeringReward())
    return env


env = make_curvature_env("prop", seed=0)
check_env_specs(env)                       # the specs agree with what the env produces
td = env.reset()
print("observation", tuple(td["observation"].shape), "kappa_P", td["kappa_P"].numpy())
roll = env.rollout(20)                     # random steering set angles
print("rewards of a random rollout:", np.round(roll["next", "reward"].squeeze(-1).numpy()[:8], 3))

# %% [markdown]
# ## Train briefly with it
#
# `TrainConfig(env_factory=...)` trains on any env that has an `"observation"`, the action of the
# Whipple env, `"terminated"` and the distance `"t0"` (for the curriculum's validation rides).
# The `"paper"` preset collects and learns in turns; with one worker (`workers=1`) its env runs in
# this process, so the factory defined in this script needs no pickling. We shrink the preset to a
# smoke run (small networks, a quarter update per step); see tutorial 3 for a real run.

# %%
from whipple_rl.trainers.presets import get_preset
from whipple_rl.trainers.trainer import TrainConfig, train

preset = get_preset("paper").with_(hidden=(64, 64), batch_size=64, utd=0.25, workers=1, frames_per_batch=100,
                                   torch_threads=1, init_random_frames=200 if SHORT else 5000)
cfg = TrainConfig(settings="prop", seed=0, total_steps=500 if SHORT else 50_000, out_dir=str(OUT / "run"),
                  preset=preset, env_factory=make_curvature_env, progress=not SHORT, export=False,
                  checkpoint_every=10_000, log_every=500)
result = train(cfg)
print(result.status, {k: result.summary[k] for k in ("steps", "updates", "episodes", "curriculum_part")})

# %% [markdown]
# ## Ride the trained actor on the custom env
#
# The deployed actor is a plain `torch.nn.Module`: observation (21 values here) in, steering set
# angle (rad) out. `whipple_rl.evaluation.ride` rides policies of the paper's observation layouts;
# for a custom observation we step the custom env ourselves, from the reference state on a path
# of our own:

# %%
from whipple_rl.paths import Arc, Line, Path
from whipple_rl.trainers.checkpoint import load_deterministic_actor

actor, meta = load_deterministic_actor(OUT / "run")
print("deployed:", meta["deployed_kind"], "after", meta["steps"], "steps, n_obs", meta["n_obs"])
path = Path.from_elements([Line(10.0), Arc(radius=15.0, angle=math.pi / 2), Line(20.0)])
ride_env = make_curvature_env("prop", seed=1, path=path, speed=4.0, initial_state="reference",
                              max_episode_steps=100 if SHORT else 400)
td = ride_env.reset()
t0, P, kappa = [], [td["rear_contact"].numpy()], []
with torch.no_grad():
    for _ in range(100 if SHORT else 400):
        td["action"] = actor(td["observation"])
        td = ride_env.step(td)
        t0.append(td["next", "t0"].item())
        P.append(td["next", "rear_contact"].numpy())
        kappa.append(td["next", "kappa_P"].numpy())
        if td["next", "done"].item():
            break
        td = td["next"]
print(f"{len(t0)} steps, mean distance {np.mean(t0):.2f} m, max {np.max(t0):.2f} m")

# %% [markdown]
# What the agent saw of the curve ahead (the five curvatures over time) and where it went:

# %%
from whipple_rl.paths import plot_path

P, kappa = np.array(P), np.array(kappa)
fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4))
plot_path(path, ax=ax0)
ax0.plot(P[:, 0], P[:, 1], "C3", label="P")
ax0.legend(fontsize=8)
for i in range(kappa.shape[1]):
    ax1.plot(0.05 * np.arange(1, len(kappa) + 1), kappa[:, i], label=f"kappa_P{i}")
ax1.set_xlabel("t (s)")
ax1.set_ylabel("curvature (1/m)")
ax1.legend(fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "curvature_ride.png", dpi=100)
plt.close(fig)
