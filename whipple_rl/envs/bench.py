"""Benchmark section of ``whipple-rl bench``: throughput of the transformed env in one process.

``env_steps_per_s``: ``make_env("prop")`` (every key) stepped with ``step_and_maybe_reset`` (what a
collector does), speed 5 m/s, random paths of curriculum part 1, steered by a simple lean controller
that follows them (so rides are long, as with a trained agent; the policy's time is not counted,
resets are). ``env_model_steps_per_s``: the model's speed on those same steps, i.e. the
``BicycleSimulation.step`` calls inside them per second of their own time; ``env_overhead_ratio`` =
env_steps_per_s / env_model_steps_per_s (target >= 0.7), the share of the model's speed that the env
keeps (1: no overhead). ``env_control_steps_per_s``: the bicycle section's ``control_steps_per_s``
loop (steer 0 from a near-upright state at 5 m/s, 2 s episodes), run in chunks alternating with the
env's: the cheapest steps the model takes (a ride that steers needs more Newton iterations per
step), and a rate measured at the same moments as the env's (a shared VM's speed changes by up to
half within minutes, so the bicycle section's own figure, minutes earlier, is not comparable).
``env_training_keys_steps_per_s``: the same env with ``keys=TRAINING_KEYS``, the env the trainer's
workers and validation step. Every rate is its fastest chunk's (the bicycle section does the same).
"""
from __future__ import annotations

import time
from typing import Optional

import torch

BENCH_SPEED = 5.0  # m/s, self-stable: the uncontrolled bicycle stays up, so rides are long


def lean_steer(roll, roll_rate, lateral):
    """Steering set angle (rad) of a simple path follower: lean towards the preview point ``lateral``
    (t_P2, m, positive left) and steer into the lean. Works on floats and tensors."""
    clamp = torch.clamp if torch.is_tensor(roll) else (lambda x, a, b: min(b, max(a, x)))
    roll_ref = clamp(-0.1 * lateral, -0.3, 0.3)
    return clamp(-3.0 * (roll - roll_ref) - 0.5 * roll_rate, -1.2, 1.2)


def _policy(obs: torch.Tensor) -> torch.Tensor:
    """lean_steer on prop observations [x, y, cos, sin, roll, steer, thR, thF, roll_rate, ..., t_P0..4]."""
    return lean_steer(obs[..., 4:5], obs[..., 8:9], obs[..., 13:14])


class _Stepper:
    """Steps an env collector-style with the lean controller, continuing across calls; run() returns
    the seconds spent in ``step_and_maybe_reset`` only."""

    def __init__(self, env):
        self.env = env
        self.td = env.reset()
        self.run(1)

    def run(self, n: int) -> float:
        env, td = self.env, self.td
        total = 0.0
        for _ in range(n):
            td.set("action", _policy(td.get("observation")))
            t0 = time.perf_counter()
            _, td = env.step_and_maybe_reset(td)
            total += time.perf_counter() - t0
        self.td = td
        return total


class _ControlStepper:
    """The bicycle section's ``control_steps_per_s`` loop: ``BicycleSimulation.step(0.0)`` in
    episodes of 40 control steps from ``bicycle.bench.episode_state()`` (5 m/s, near upright)."""

    EPISODE = 40

    def __init__(self):
        from ..bicycle import BicycleSimulation
        from ..bicycle.bench import episode_state

        self.sim = BicycleSimulation()
        self.q0 = episode_state()
        self.sim.reset(self.q0)
        self.left = self.EPISODE

    def run(self, n: int) -> float:
        sim = self.sim
        total = 0.0
        for _ in range(n):
            if self.left == 0:
                sim.reset(self.q0)
                self.left = self.EPISODE
            t0 = time.perf_counter()
            sim.step(0.0)
            total += time.perf_counter() - t0
            self.left -= 1
        return total


def measure_env_and_sim(n_steps: int = 1000, chunks: int = 10, settings: str = "prop", seed: int = 0,
                        keys=None, control: bool = True) -> tuple[float, float, "float | None"]:
    """(env steps/s, the model's steps/s on those steps, the bicycle section's control steps/s or
    None when ``control`` is False).

    Env and control loop run in alternating chunks of n_steps / chunks steps; the env's two rates
    come from its fastest chunk, the control rate from its own fastest chunk (the machine may be
    shared)."""
    from .factory import make_env

    env = make_env(settings, seed=seed, speed=BENCH_SPEED, keys=keys)
    sim = env.base_env.sim
    inner = sim.step
    spent = [0.0]

    def timed_step(steer_set):
        t0 = time.perf_counter()
        try:
            return inner(steer_set)
        finally:
            spent[0] += time.perf_counter() - t0

    sim.step = timed_step
    try:
        e, c = _Stepper(env), (_ControlStepper() if control else None)
        per = max(1, n_steps // chunks)
        best_env = best_control = float("inf")
        model = 0.0
        for _ in range(chunks):
            if c is not None:
                best_control = min(best_control, c.run(per))
            spent[0] = 0.0
            t_env = e.run(per)
            if t_env < best_env:
                best_env, model = t_env, spent[0]
    finally:
        del sim.step
        env.close()
    return per / best_env, per / model, (per / best_control if c is not None else None)


def run(quick: bool = False, context: Optional[dict] = None) -> dict:
    """The envs section (keys in the module docstring; ``context`` is not read: every rate here is
    measured in this section)."""
    torch.set_num_threads(1)
    n = 150 if quick else 1500
    single, model, control = measure_env_and_sim(n, chunks=3 if quick else 15)
    from .factory import TRAINING_KEYS

    training, _, _ = measure_env_and_sim(n, chunks=3 if quick else 15, keys=TRAINING_KEYS, control=False)
    return {"env_steps_per_s": single, "env_model_steps_per_s": model, "env_overhead_ratio": single / model,
            "env_control_steps_per_s": control, "env_training_keys_steps_per_s": training}
