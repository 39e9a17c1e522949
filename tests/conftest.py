"""Shared test configuration: headless plotting, one thread per process (2-core CI)."""
import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OMP_NUM_THREADS", "1")

try:  # keep torch from oversubscribing the two cores
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass


def _plausible_observations(settings: str, n: int = 64, seed: int = 0):
    """Plausible observations of ``settings``: small lean and steer, 2..7 m/s, a preview on an arc."""
    import numpy as np

    from whipple_rl.settings import feature_names

    rng = np.random.default_rng(seed)
    names = feature_names(settings)
    obs = np.zeros((n, len(names)))
    speed = rng.uniform(2.0, 7.0, n)
    values = {"roll": rng.normal(0, 0.05, n), "steer": rng.normal(0, 0.05, n),
              "roll_rate": rng.normal(0, 0.3, n), "steer_rate": rng.normal(0, 0.5, n),
              "speed": speed, "theta_F_rate": speed / 0.35, "yaw_x": np.ones(n)}
    offset, heading, kappa = rng.normal(0, 0.1, n), rng.normal(0, 0.05, n), rng.uniform(-0.1, 0.1, n)
    values["heading_error"], values["lateral_offset"] = heading, offset
    for i in range(5):  # lateral position of the path points i * 0.4 s ahead, in the yaw frame
        sigma = i * 0.4 * speed
        values[f"t_P{i}"] = -offset + np.sin(-heading) * sigma + 0.5 * kappa * sigma ** 2
        values[f"kappa_P{i}"] = kappa
    for j, name in enumerate(names):
        obs[:, j] = values.get(name, 0.0)
    return obs


@pytest.fixture
def plausible_observations():
    """``f(settings, n=64, seed=0)``: n plausible observations of ``settings`` (small lean and steer,
    2..7 m/s, the path a line or an arc with an offset and a heading error)."""
    return _plausible_observations


def _processes_in_session(sid: int) -> list:
    """Pids of the live processes of session ``sid`` (Linux /proc: field 6 of /proc/PID/stat)."""
    pids = []
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                with open(f"/proc/{name}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z" and int(fields[3]) == sid:
                pids.append(int(name))
    return pids


@pytest.fixture
def session_processes():
    """``session_processes(sid)``: the live processes of a session (a command started with
    ``start_new_session=True`` has its pid as sid), to check that no worker outlives its command."""
    return _processes_in_session
