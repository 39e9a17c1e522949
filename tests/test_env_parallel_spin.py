"""PoliteParallelEnv's waits: workers poll their command pipe spinning (with sched_yield) before blocking."""
import functools
import multiprocessing
import multiprocessing.connection as mpc
import time

import pytest

from whipple_rl.envs import parallel as par
from whipple_rl.trainers.standin import StandinEnv


class _ProbeEnv(StandinEnv):
    def pipe_waits_spin(self) -> bool:
        """True in a process whose Connection.poll is the spinning one."""
        return mpc.Connection.poll is not par._blocking_poll


@pytest.mark.parametrize("spin_s, expected", [(par.WORKER_SPIN_S, True), (0.0, False)])
def test_workers_spin_and_the_parent_does_not(spin_s, expected):
    penv = par.PoliteParallelEnv(2, functools.partial(_ProbeEnv, n_obs=4), mp_start_method="fork",
                                 worker_spin_s=spin_s)
    try:
        penv.reset()
        assert list(penv.pipe_waits_spin()) == [expected, expected]
        assert mpc.Connection.poll is par._blocking_poll          # the parent's pipes are untouched
        roll = penv.rollout(20, break_when_any_done=False)
        assert roll.batch_size == (2, 20)
    finally:
        penv.close()
    with pytest.raises(ValueError, match="worker_spin_s"):
        par.PoliteParallelEnv(2, functools.partial(_ProbeEnv, n_obs=4), worker_spin_s=-1.0)


def test_spinning_poll_semantics():
    poll = par._spinning_poll(0.005)
    a, b = multiprocessing.Pipe()
    try:
        t0 = time.perf_counter()                                              # poll(0) never spins:
        assert par._spinning_poll(0.5)(a, 0) is False and time.perf_counter() - t0 < 0.25  # far below 0.5 s
        t0 = time.perf_counter()
        assert poll(a, 0.02) is False                                         # spins, then blocks the rest
        assert time.perf_counter() - t0 >= 0.02
        b.send("x")
        assert poll(a, 1.0) is True and a.recv() == "x"
    finally:
        a.close()
        b.close()
