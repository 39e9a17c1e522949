"""Benchmark section of ``whipple-rl bench``: throughput of the transformed env in one process.

``env_steps_per_s``: ``make_env("prop")`` (every key) stepped with ``step_and_maybe_reset`` (what a
collector does), speed 5 m/s, random paths of curriculum part 1, steered by a simple lean controller
that follows them (so rides are long, as with a trained agent; the policy's time is not counted,
resets are). ``env_sim_share``: the part of that time spent in ``BicycleSimulation.step``.
``env_sim_steps_per_s``: the bare simulation, balanced by the same controller, measured in chunks
alternating with the env's; ``env_vs_sim_ratio`` = env / bare simulation of the same run.
``env_overhead_ratio`` = env_steps_per_s / ``control_steps_per_s`` of the bicycle section (when that
section ran before this one; target >= 0.7). ``env_training_keys_steps_per_s``: the same with
``keys=TRAINING_KEYS``, the env the trainer's workers and validation step. Every rate is its fastest chunk's (the machine may be
shared; the bicycle section does the same).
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


class _SimStepper:
    """The bare simulation at the bench speed, balanced by lean_steer (reset when it fails)."""

    def __init__(self):
        from ..bicycle import BicycleSimulation, minimal_state

        self.sim = BicycleSimulation()
        self.q0 = minimal_state(speed=BENCH_SPEED, roll=0.01, roll_rate=0.05)
        self.sim.reset(self.q0)

    def run(self, n: int) -> float:
        sim = self.sim
        total = 0.0
        q = sim.q
        for _ in range(n):
            a = lean_steer(float(q[3]), float(q[7]), 0.0)
            t0 = time.perf_counter()
            res = sim.step(a)
            total += time.perf_counter() - t0
            q = res.q
            if not res.ok or abs(q[3]) > 0.7:
                sim.reset(self.q0)
                q = sim.q
        return total


def measure_env_and_sim(n_steps: int = 1000, chunks: int = 10, settings: str = "prop", seed: int = 0,
                        keys=None) -> tuple[float, float, float]:
    """(env steps/s, share of the env's time spent in the simulation, bare simulation steps/s).

    Env and bare simulation run in alternating chunks of n_steps / chunks steps; each rate is taken
    from its fastest chunk (as the bicycle section does: the machine may be shared)."""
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
        e, s = _Stepper(env), _SimStepper()
        per = max(1, n_steps // chunks)
        best_env = best_sim = float("inf")
        share = 0.0
        for _ in range(chunks):
            best_sim = min(best_sim, s.run(per))
            spent[0] = 0.0
            t_env = e.run(per)
            if t_env < best_env:
                best_env, share = t_env, spent[0] / t_env
    finally:
        del sim.step
        env.close()
    return per / best_env, share, per / best_sim


def run(quick: bool = False, context: Optional[dict] = None) -> dict:
    """The envs section: env_steps_per_s, the simulation's share and the ratios to the simulation."""
    torch.set_num_threads(1)
    n = 150 if quick else 1500
    single, share, sim = measure_env_and_sim(n, chunks=3 if quick else 15)
    from .factory import TRAINING_KEYS

    training, _, _ = measure_env_and_sim(n, chunks=3 if quick else 15, keys=TRAINING_KEYS)
    out = {"env_steps_per_s": single, "env_sim_share": share, "env_sim_steps_per_s": sim,
           "env_vs_sim_ratio": single / sim, "env_training_keys_steps_per_s": training}
    control = (context or {}).get("control_steps_per_s")
    if control:
        out["env_overhead_ratio"] = single / float(control)
    return out
