"""Benchmark section of ``whipple-rl bench``: throughput of the transformed env in one process.

``env_steps_per_s``: ``make_env("prop")`` (every key) stepped with ``step_and_maybe_reset`` as a
collector does, at 5 m/s on random paths of curriculum part 1, steered by a simple lean controller
(long rides, as with a trained agent; resets counted, the policy's time not).
``env_model_steps_per_s``: the ``BicycleSimulation.step`` calls inside those same steps, per second
of their own time; ``env_overhead_ratio`` = env / model (target >= 0.7; 1: no overhead).
``env_control_steps_per_s``: the bicycle section's ``control_steps_per_s`` loop, in chunks
alternating with the env's, so both rates are of the same moments (a shared VM's speed changes by up
to half within minutes). ``env_training_keys_steps_per_s``: the env with ``keys=TRAINING_KEYS``, as
the trainer steps it. Every rate is its fastest chunk's.
"""
from __future__ import annotations

import time
from typing import Optional

import torch

from ..bicycle.bench import EPISODE_STEPS, episode_state

BENCH_SPEED = 5.0  # m/s, self-stable: the uncontrolled bicycle stays up, so rides are long


def _policy(obs: torch.Tensor) -> torch.Tensor:
    """Steering set angle (rad) from prop observations [x, y, cos, sin, roll, steer, thR, thF,
    roll_rate, ..., t_P0..4]: lean towards the preview point t_P2 (m, positive left), steer into the lean."""
    roll_ref = torch.clamp(-0.1 * obs[..., 13:14], -0.3, 0.3)
    return torch.clamp(-3.0 * (obs[..., 4:5] - roll_ref) - 0.5 * obs[..., 8:9], -1.2, 1.2)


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
    """The bicycle section's ``control_steps_per_s`` loop: ``BicycleSimulation.step(0.0)`` in episodes
    of ``EPISODE_STEPS`` control steps from ``bicycle.bench.episode_state()`` (5 m/s, near upright)."""

    def __init__(self):
        from ..bicycle import BicycleSimulation

        self.sim, self.q0, self.steps = BicycleSimulation(), episode_state(), 0

    def run(self, n: int) -> float:
        total = 0.0
        for _ in range(n):
            if self.steps % EPISODE_STEPS == 0:
                self.sim.reset(self.q0)
            t0 = time.perf_counter()
            self.sim.step(0.0)
            total += time.perf_counter() - t0
            self.steps += 1
        return total


def measure_env_and_sim(n_steps: int = 1000, chunks: int = 10, settings: str = "prop", seed: int = 0,
                        keys=None, control: bool = True) -> tuple[float, float, "float | None"]:
    """(env steps/s, the model's steps/s on those steps, the bicycle section's control steps/s or
    None when ``control`` is False), from env and control loop in alternating chunks of n_steps /
    chunks steps: the env's two rates from its fastest chunk, the control rate from its own."""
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
    """The envs section (keys in the module docstring; ``context`` is not read)."""
    torch.set_num_threads(1)
    n = 150 if quick else 1500
    single, model, control = measure_env_and_sim(n, chunks=3 if quick else 15)
    from .factory import TRAINING_KEYS

    training, _, _ = measure_env_and_sim(n, chunks=3 if quick else 15, keys=TRAINING_KEYS, control=False)
    return {"env_steps_per_s": single, "env_model_steps_per_s": model, "env_overhead_ratio": single / model,
            "env_control_steps_per_s": control, "env_training_keys_steps_per_s": training}
