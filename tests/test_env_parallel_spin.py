"""PoliteParallelEnv: workers poll their command pipe spinning (with sched_yield) before blocking, and
plain steps move their data with fast copies that give TorchRL's results."""
import functools
import multiprocessing
import os
import time

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Composite, Unbounded
from torchrl.envs import EnvBase

from whipple_rl.envs import parallel as par
from whipple_rl.trainers.standin import StandinEnv


class _ProbeEnv(StandinEnv):
    def worker_pipe(self):
        """(spin_s, steps carried out by _InPlaceStep or None) of this process's worker pipe; None in a
        process that is no PoliteParallelEnv worker."""
        pipe = par._WORKER_PIPE
        if pipe is None:
            return None
        return pipe.spin_s, None if pipe.fast_step is None else pipe.fast_step.count


def _probe_fns(max_steps=1200):
    return [functools.partial(_ProbeEnv, n_obs=4, seed=10 + i, max_steps=max_steps) for i in range(2)]


@pytest.mark.parametrize("spin_s", [par.WORKER_SPIN_S, 0.0])
def test_workers_spin_and_the_parent_does_not(spin_s):
    penv = par.PoliteParallelEnv(2, _probe_fns(), mp_start_method="fork", worker_spin_s=spin_s)
    try:
        roll = penv.rollout(20, break_when_any_done=False)
        assert roll.batch_size == (2, 20)
        before = list(penv.worker_pipe())
        _ride(penv, 20)
        after = list(penv.worker_pipe())
        assert [s for s, _ in after] == [spin_s, spin_s]
        assert [a[1] - b[1] for a, b in zip(after, before)] == [20, 20]   # every step carried out fast
        assert par._WORKER_PIPE is None                                  # the parent's pipes are untouched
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


def test_worker_pipe_carries_out_plain_steps_and_passes_the_rest():
    a, b = multiprocessing.Pipe()
    seen = []

    def fast_step(msg):
        seen.append(msg)
        return msg == ("step_and_maybe_reset", {})

    pipe = par._WorkerPipe(a, 0.0, fast_step)
    try:
        b.send(("step_and_maybe_reset", {}))
        b.send(("step_and_maybe_reset", {"next_td_passthrough_keys": ["x"]}))
        assert pipe.poll(1.0) is True                   # the plain step was taken, the other one waits
        assert seen[0] == ("step_and_maybe_reset", {})
        assert pipe.recv() == ("step_and_maybe_reset", {"next_td_passthrough_keys": ["x"]})
        assert pipe.poll(0.01) is False
        b.send(("seed", (1, False)))
        assert pipe.recv() == ("seed", (1, False))     # recv without poll reads the pipe
        pipe.send("back")                               # everything else is the pipe's own
        assert b.recv() == "back"
    finally:
        a.close()
        b.close()


def _ride(penv, n, mask_at=None):
    """step_and_maybe_reset n times with a fixed action sequence; the outputs (partial step at mask_at)."""
    td = penv.reset()
    out = []
    for t in range(n):
        td.set("action", torch.tensor([[0.02 * ((t % 7) - 3)], [-0.03 * ((t % 5) - 2)]]))
        if t == mask_at:
            td.set("_step", torch.tensor([True, False]))
        step, td = penv.step_and_maybe_reset(td)
        td.pop("_step", None)
        out.append((step.exclude("_step"), td))
    return out


@pytest.mark.parametrize("start", ["fork", "spawn"])
def test_fast_copies_give_torchrl_results(start):
    rides = {}
    for fast in (True, False):
        penv = par.PoliteParallelEnv(2, _probe_fns(max_steps=5), mp_start_method=start, fast_copies=fast)
        try:
            rides[fast] = _ride(penv, 23, mask_at=9)
            counts = [c for _, c in penv.worker_pipe()]
        finally:
            penv.close()
        # 22 full steps, the masked one only on worker 0; TorchRL's loop does them when fast is off
        assert counts == ([23, 22] if fast else [None, None])
    resets = 0
    for (s1, r1), (s0, r0) in zip(rides[True], rides[False]):
        assert set(s1.keys(True, True)) == set(s0.keys(True, True))
        assert set(r1.keys(True, True)) == set(r0.keys(True, True))
        for key in s0.keys(True, True):
            assert torch.equal(s1.get(key), s0.get(key)), key
        for key in r0.keys(True, True):
            assert torch.equal(r1.get(key), r0.get(key)), key
        resets += int(s0.get(("next", "done")).sum())
    assert resets >= 6                                  # max_steps=5: both envs reset several times


def test_outputs_are_clones_and_the_root_shares_next_only_without_a_reset():
    penv = par.PoliteParallelEnv(2, _probe_fns(max_steps=4), mp_start_method="fork")
    try:
        rides = _ride(penv, 12)
        kept = [(s.clone(), r.clone()) for s, r in rides]
    finally:
        penv.close()
    shared = reset = 0
    for (s, r), (s_then, r_then) in zip(rides, kept):
        assert (s == s_then).all() and (r == r_then).all()        # later steps did not overwrite them
        same = r.get("observation").data_ptr() == s.get(("next", "observation")).data_ptr()
        if s.get(("next", "done")).any():
            assert not same                                          # the reset's values are the root's own
            reset += 1
        else:
            assert same                                              # step_mdp's sharing, as in one env
            shared += 1
    assert shared >= 4 and reset >= 2


@pytest.mark.parametrize("compact_obs", [False, True])
def test_a_collector_over_fast_copies_collects_what_torchrl_copies_give(compact_obs):
    from tensordict.nn import TensorDictModule
    from torchrl.collectors import Collector

    batches = {}
    for fast in (True, False):
        penv = par.PoliteParallelEnv(2, _probe_fns(max_steps=6), mp_start_method="fork", fast_copies=fast)
        policy = TensorDictModule(lambda obs: 0.3 * obs[..., :1], in_keys=["observation"], out_keys=["action"])
        collector = Collector(penv, policy, frames_per_batch=40, total_frames=80, compact_obs=compact_obs)
        try:
            batches[fast] = []
            for batch in collector:
                if not batches[fast]:                              # the env still runs after batch 1
                    counts = [c for _, c in penv.worker_pipe()]
                    assert bool(penv._get_collector_next_keys_to_exclude()) == compact_obs
                batches[fast].append(batch.clone())
        finally:
            collector.shutdown()
            penv.close(raise_if_closed=False)
        assert all(c >= 19 for c in counts) if fast else counts == [None, None]
    assert len(batches[True]) == len(batches[False]) == 2
    for b1, b0 in zip(batches[True], batches[False]):
        assert set(b1.keys(True, True)) == set(b0.keys(True, True))
        for key in b0.keys(True, True):
            assert torch.equal(b1.get(key), b0.get(key)), key
        assert b0.get(("next", "done")).any()            # resets inside the batch


def test_an_error_in_a_workers_fast_step_ends_the_step_as_in_torchrl():
    penv = par.make_parallel_env(2, "prop", seed=0)
    try:
        td = penv.reset()
        td.set("action", torch.tensor([[0.0], [float("nan")]]))   # the env raises ValueError in worker 1
        with pytest.raises(RuntimeError, match="worker 1 dead"):
            penv.step_and_maybe_reset(td)
    finally:
        with pytest.raises(RuntimeError, match="worker 1"):
            penv.close(raise_if_closed=False)


def test_clones_of_the_output_buffers_flat_and_nested():
    from tensordict import TensorDict

    flat = TensorDict({"a": torch.ones(2, 1), "b": torch.zeros(2, 3)}, batch_size=[2])
    out = par._clone_flat(flat, exclude=("b",))
    assert set(out.keys()) == {"a"} and torch.equal(out["a"], flat["a"])
    assert out["a"].data_ptr() != flat["a"].data_ptr()                  # a clone
    reused = par._clone_flat(flat, reuse={"b": out["a"]})
    assert reused["b"] is out["a"] and reused["a"].data_ptr() != flat["a"].data_ptr()
    nested = TensorDict({"a": torch.ones(2, 1), "n": {"c": torch.ones(2, 2)}}, batch_size=[2], device="cpu")
    assert par._clone_flat(nested) is None                            # TorchRL's clone then
    for device in (None, torch.device("cpu")):
        out = par._clone_as_torchrl(nested, ("a",), device)
        assert set(out.keys(True, True)) == {("n", "c")} and out.device == device
        assert out["n", "c"].data_ptr() != nested["n", "c"].data_ptr()


def test_worker_cpus_auto_pins_only_where_the_workers_fill_every_cpu(monkeypatch):
    monkeypatch.setattr(par, "_available_cpus", lambda: [0, 1])
    assert par.worker_cpus(2, None) == [0, 1]
    assert par.worker_cpus(3, None) == [0, 1]          # worker i on cpus[i % 2]
    assert par.worker_cpus(1, None) is None             # a free CPU left: the scheduler decides
    assert par.worker_cpus(1, True) == [0, 1]
    assert par.worker_cpus(2, False) is None
    monkeypatch.setattr(par, "_available_cpus", lambda: [])
    assert par.worker_cpus(2, True) is None             # affinity unknown: nothing pinned
    with pytest.raises(ValueError, match="pin_workers"):
        par.PoliteParallelEnv(2, functools.partial(_ProbeEnv, n_obs=4), pin_workers="yes")


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity"), reason="needs Linux CPU affinity")
@pytest.mark.parametrize("pin", [True, False, "default"])
def test_pinned_workers_run_on_one_cpu_each_and_the_parent_stays_free(pin):
    cpus = sorted(os.sched_getaffinity(0))
    kwargs = {} if pin == "default" else {"pin_workers": pin}
    pin = pin is True
    penv = par.PoliteParallelEnv(2, _probe_fns(), mp_start_method="fork", **kwargs)
    try:
        assert penv.worker_cpus is None                 # not started yet
        penv.rollout(5, break_when_any_done=False)
        got = [sorted(os.sched_getaffinity(w.pid)) for w in penv._workers]
        if pin:
            assert penv.worker_cpus == cpus
            assert got == [[cpus[0]], [cpus[1 % len(cpus)]]]
        else:
            assert penv.worker_cpus is None and got == [cpus, cpus]
        assert sorted(os.sched_getaffinity(0)) == cpus
        assert len(_ride(penv, 5)) == 5
    finally:
        penv.close()


class _InputStateEnv(EnvBase):
    """An env whose step reads its state from the input tensordict (x_next = x + action, as TorchRL's
    stateless envs do): a worker that stepped on a stale root would ride on from an old state.
    Episodes of ``length`` steps."""

    def __init__(self, length: int = 5, offset: float = 0.0):
        super().__init__(batch_size=torch.Size([]))
        self.length, self.offset = int(length), float(offset)
        self.observation_spec = Composite(x=Unbounded(shape=(2,), dtype=torch.float32),
                                          t=Unbounded(shape=(1,), dtype=torch.int64))
        self.action_spec = Unbounded(shape=(1,), dtype=torch.float32)
        self.reward_spec = Unbounded(shape=(1,), dtype=torch.float32)

    def _reset(self, tensordict=None, **kwargs):
        return TensorDict(x=torch.tensor([self.offset, 0.0]), t=torch.zeros(1, dtype=torch.int64),
                          done=torch.zeros(1, dtype=torch.bool), terminated=torch.zeros(1, dtype=torch.bool))

    def _step(self, tensordict):
        x = tensordict.get("x") + torch.cat([tensordict.get("action"), -tensordict.get("action")])
        t = tensordict.get("t") + 1
        done = t >= self.length
        return TensorDict(x=x, t=t, reward=x[:1].clone(), done=done, terminated=done.clone())

    def _set_seed(self, seed):
        return seed

    def fast_steps(self):
        return par._WORKER_PIPE.fast_step.count


@pytest.mark.parametrize("compact", [False, True])
def test_fast_copies_give_torchrl_results_for_an_env_that_reads_its_state_from_the_input(compact):
    """Unsynchronised resets (episodes of 5 and 7 steps), a partial step, then TorchRL's own step."""
    fns = [functools.partial(_InputStateEnv, length=5, offset=1.0), functools.partial(_InputStateEnv, length=7)]
    rides, stepped = {}, {}
    for fast in (True, False):
        penv = par.PoliteParallelEnv(2, fns, mp_start_method="fork", fast_copies=fast)
        if compact:   # as a collector with compact_obs: "next" without the observations
            penv._get_collector_next_keys_to_exclude = lambda: ("x", "t")
        try:
            rides[fast] = _ride(penv, 32, mask_at=11)
            counts = penv.fast_steps() if fast else None
            # then TorchRL's own step (worker loop, "step" message) from the last root: the workers
            # must have written their kept root outputs first
            last_root = rides[fast][-1][1].clone()
            last_root.set("action", torch.tensor([[0.5], [-0.25]]))
            stepped[fast] = penv.step(last_root).get(("next", "x"))
        finally:
            penv.close()
        if fast:
            assert counts == [32, 31]                  # every step but the masked one took the fast path
    for (s1, r1), (s0, r0) in zip(rides[True], rides[False]):
        assert set(s1.keys(True, True)) == set(s0.keys(True, True))
        for key in s0.keys(True, True):
            assert torch.equal(s1.get(key), s0.get(key)), key
        for key in r0.keys(True, True):
            assert torch.equal(r1.get(key), r0.get(key)), key
    # the state went on from the input: x = offset + sum of the actions since the last reset
    assert torch.equal(stepped[True], stepped[False])
    xs = torch.stack([root.get("x") for _, root in rides[True]])
    assert len({tuple(x) for x in xs[:, 1].tolist()}) > 5         # worker 1's state moved on


@pytest.mark.timeout(120)   # stale pipes after a restart would leave the workers waiting for commands
def test_the_command_frame_is_what_connection_send_writes_and_survives_a_restart():
    a, b = multiprocessing.Pipe()
    try:
        par._write_frame(b.fileno(), par._PLAIN_STEP_FRAME)
        assert a.recv() == ("step_and_maybe_reset", {})
        b.send(("step_and_maybe_reset", {}))
        assert a.recv_bytes() == par._PLAIN_STEP
    finally:
        a.close()
        b.close()
    penv = par.PoliteParallelEnv(2, _probe_fns(), mp_start_method="fork")
    try:
        first = _ride(penv, 4)
        fds = list(penv._command_fds)
        penv.close()
        second = _ride(penv, 4)                  # the workers start again, with new pipes
        assert penv._command_fds is not None and len(penv._command_fds) == 2
        assert [c for _, c in penv.worker_pipe()] == [4, 4]
        assert fds and len(second) == len(first)
    finally:
        penv.close()
