"""Validation of the deterministic actor (paper 4.3), and the choice of the fallback agent.

A validation rides up to ``rides`` rides of ``ride_steps`` control steps (30 s at 0.05 s) from
fresh random resets of the curriculum's current ranges and scores each ride by its error e_i
(``curriculum.ride_error``, from the per-step distance in m); it succeeds when every e_i <= eta_e.
``ride_ranges`` can instead give each ride its own speed, spread evenly over the speed interval
(the paper draws it at random), so that every validation tests both ends of the speed range.

``ValidationHelper`` rides part of each validation in a second process with its own env, while the
main process rides the rest: the collector's workers wait while the main process validates, so on
two cores a validation then takes about half the time (see its docstring for what it buys).
"""
from __future__ import annotations

import multiprocessing as mp
from dataclasses import replace

import numpy as np
import torch
from tensordict.nn import TensorDictModule

from .agent import STEER_LIMIT, deterministic_actor
from .collection import workers_ignore_stop_signals
from .curriculum import ride_error, validation_success


VALIDATION_SPEEDS = ("random", "spread")


def ride_ranges(ranges, rides: int, speeds: str = "random") -> list:
    """The reset ranges of each of ``rides`` validation rides.

    ``speeds="random"``: every ride draws from ``ranges`` (the paper's validation). ``"spread"``: ride
    speeds evenly spaced over ``ranges.speed`` = (a, b) m/s, both ends included, each ride's speed
    interval (v, v), every other range unchanged; ordered from the ends inwards (a, b, then the next
    pair in), so that an early-stopped validation has tried the hardest speeds first. ``ranges`` is
    any frozen dataclass with a ``speed`` interval (``envs.ranges.ResetRanges``)."""
    if speeds not in VALIDATION_SPEEDS:
        raise ValueError(f"validation speeds must be one of {VALIDATION_SPEEDS}, got {speeds!r}")
    rides = int(rides)
    a, b = (float(v) for v in ranges.speed)
    if speeds == "random" or a == b or rides < 2:
        return [ranges] * rides
    grid = np.linspace(a, b, rides)
    order = [i // 2 if i % 2 == 0 else rides - 1 - i // 2 for i in range(rides)]   # 0, n-1, 1, n-2, ...
    return [replace(ranges, speed=(float(grid[i]), float(grid[i]))) for i in order]


def validation_errors(env, actor, rides: int, ride_steps: int, distance_key: str, eta_y: float,
                      eta_e: float, early_stop: bool = True, stop=None, ranges=None) -> list[float]:
    """The errors e_i of up to ``rides`` rides of ``env`` with ``actor`` (float32 obs -> steering set
    angle, rad).

    ``distance_key``: the per-step distance (m) under ``("next", distance_key)``; a ride that ends
    terminated (a fall) scores 1. With ``early_stop`` the validation ends at the first ride with
    e_i > eta_e: the validation has failed then whatever the other rides give, so the decision is the
    paper's and an agent that is not there yet costs one or a few rides instead of ten.
    ``stop``: an optional event (``multiprocessing.Event``) shared with another process riding the
    same validation: no new ride starts once it is set, and with ``early_stop`` a failed ride sets it.
    ``ranges``: optional per-ride reset ranges (``ride_ranges``), set on ``env`` before each ride;
    without them the rides draw from the ranges ``env`` has."""
    if ranges is not None and len(ranges) < rides:
        raise ValueError(f"ranges: {len(ranges)} reset ranges for {rides} rides")
    policy = TensorDictModule(actor, in_keys=["observation"], out_keys=["action"])
    errors = []
    with torch.no_grad():
        for i in range(rides):
            if stop is not None and stop.is_set():
                break
            if ranges is not None:
                env.set_reset_ranges(ranges[i])
            roll = env.rollout(ride_steps, policy=policy, break_when_any_done=True)
            failed = bool(roll["next", "terminated"].any())
            dist = roll["next", distance_key].reshape(-1).numpy()
            errors.append(ride_error(dist, failed, eta_y))
            if early_stop and not validation_success(errors[-1:], eta_e):
                if stop is not None:
                    stop.set()
                break
    return errors


def _helper_loop(conn, stop, factory, settings, seed, env_kwargs, n_obs, hidden, obs_scale, limit) -> None:
    """The helper process: build the env and an actor, then ride each job sent on ``conn`` (a tuple
    (actor state, per-ride reset ranges, rides, ride_steps, distance_key, eta_y, eta_e, early_stop)) and send
    back its errors, until ``None`` arrives. An exception is sent back as its text."""
    torch.set_num_threads(1)
    try:
        env = factory(settings, seed=seed, **env_kwargs)
        actor = deterministic_actor(n_obs, hidden, limit=limit, obs_scale=obs_scale)
    except Exception as exc:  # reported at the first job
        env, failure = None, f"{type(exc).__name__}: {exc}"
    while True:
        job = conn.recv()
        if job is None:
            break
        if env is None:
            conn.send(failure)
            continue
        state, ranges, rides, ride_steps, distance_key, eta_y, eta_e, early_stop = job
        try:
            actor.net.load_state_dict(state)
            conn.send(validation_errors(env, actor, rides, ride_steps, distance_key, eta_y, eta_e,
                                        early_stop, stop, ranges=ranges))
        except Exception as exc:
            conn.send(f"{type(exc).__name__}: {exc}")
    if env is not None:
        env.close()


class ValidationHelper:
    """A second process that rides part of every validation on an env of its own.

    ``factory(settings, seed=seed, **env_kwargs)`` builds its env (it must be picklable, as for the
    collector's workers); ``n_obs``, ``hidden``, ``obs_scale`` and ``limit`` (rad, the actor's action
    bound) describe the actor network whose state each job sends. The process starts at once (spawn; it imports torch and Exudyn and builds
    its env in the background) and ignores Ctrl-C; ``close`` stops it.

    Use: ``validate(env, actor, ranges, rides, ...)`` rides one validation, half here and half there;
    underneath, ``start(...)`` sends the helper a job of ``rides`` rides, the caller rides its own share
    with ``validation_errors(..., stop=helper.stop_event)``, then ``result()`` waits for the helper's errors.
    With early stop, a failed ride on either side sets the shared event and no new ride starts on
    either, so the decision (every ride passes) is that of one process riding all of them; how many
    rides a failed validation counts depends on timing.

    What it buys: during a validation the collector's workers finish their batch and wait, so one of
    the two cores idles; validation was 22-34 % of a ``fast`` run's wall time with one process.
    """

    def __init__(self, factory, settings: str, seed: int, env_kwargs: dict, n_obs: int,
                 hidden: tuple[int, ...], obs_scale=None, limit: float = STEER_LIMIT) -> None:
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self.stop_event = ctx.Event()
        self._proc = ctx.Process(target=_helper_loop, name="validation-helper", daemon=True,
                                 args=(child, self.stop_event, factory, settings, seed, dict(env_kwargs),
                                       n_obs, tuple(hidden), obs_scale, float(limit)))
        with workers_ignore_stop_signals():
            self._proc.start()
        child.close()
        self._busy = False

    def start(self, actor_state: dict, ranges, rides: int, ride_steps: int, distance_key: str,
              eta_y: float, eta_e: float, early_stop: bool) -> None:
        """Send a job: ``rides`` rides of the actor with ``actor_state`` from resets in ``ranges`` (one
        reset ranges object for all rides, or a list with one per ride)."""
        if self._busy:
            raise RuntimeError("ValidationHelper.start: the previous job's result() was not taken")
        self.stop_event.clear()
        # copies: sending a tensor through the pipe moves its storage to shared memory
        state = {k: v.detach().cpu().clone() for k, v in actor_state.items()}
        per_ride = list(ranges) if isinstance(ranges, (list, tuple)) else [ranges] * int(rides)
        self._conn.send((state, per_ride, int(rides), int(ride_steps), distance_key, float(eta_y),
                         float(eta_e), bool(early_stop)))
        self._busy = True

    def result(self, poll_s: float = 1.0) -> list[float]:
        """The errors of the job sent by ``start`` (waits; RuntimeError if the helper failed or died)."""
        while not self._conn.poll(poll_s):
            if not self._proc.is_alive():
                self._busy = False
                raise RuntimeError(f"the validation helper process died (exit code {self._proc.exitcode})")
        out = self._conn.recv()
        self._busy = False
        if isinstance(out, str):
            raise RuntimeError(f"the validation helper failed: {out}")
        return out

    def validate(self, env, actor, ranges, rides: int, ride_steps: int, distance_key: str, eta_y: float,
                 eta_e: float, early_stop: bool = True) -> list[float]:
        """One validation shared with the helper: ``env`` rides ceil(rides / 2) rides with ``actor`` in
        this process while the helper rides the rest at the same time; the errors e_i of this process's
        rides, then the helper's. ``ranges``: one reset ranges object for every ride, or a list with
        one per ride (``ride_ranges``); this process rides the even-numbered ones, the helper the others."""
        per_ride = list(ranges) if isinstance(ranges, (list, tuple)) else [ranges] * int(rides)
        if len(per_ride) < rides:
            raise ValueError(f"ranges: {len(per_ride)} reset ranges for {rides} rides")
        mine, theirs = per_ride[:rides][0::2], per_ride[:rides][1::2]
        self.start(actor.net.state_dict(), theirs, len(theirs), ride_steps, distance_key, eta_y, eta_e, early_stop)
        errors = validation_errors(env, actor, len(mine), ride_steps, distance_key, eta_y, eta_e, early_stop,
                                   stop=self.stop_event, ranges=mine)
        return errors + self.result()

    def is_alive(self) -> bool:
        """Is the helper process running?"""
        return self._proc.is_alive()

    def close(self, timeout_s: float = 10.0) -> None:
        """Stop the process (idempotent)."""
        if self._proc.is_alive():
            try:
                self._conn.send(None)
            except (BrokenPipeError, OSError):
                pass
            self._proc.join(timeout_s)
        if self._proc.is_alive():
            self._proc.kill()   # it ignores SIGTERM (workers_ignore_stop_signals)
            self._proc.join(timeout_s)
        self._conn.close()


def better_fallback(part: int, mean_error: float, best: dict | None) -> bool:
    """Is a validation in ``part`` with ``mean_error`` (m) a better fallback agent than ``best`` (a
    deployed record with ``validation_part`` and ``validation_error``)? A later curriculum part
    (harder ranges) wins; within a part the lower mean error."""
    if best is None:
        return True
    best_part = int(best.get("validation_part", 1))
    if part != best_part:
        return part > best_part
    return mean_error <= float(best["validation_error"])
