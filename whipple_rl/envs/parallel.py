"""``make_parallel_env``: a TorchRL ParallelEnv of transformed Whipple envs, tuned for few cores.

TorchRL 0.15's ParallelEnv (shared-memory buffers) waits for its workers by spin-polling shared
flags, so the parent process burns a whole core while the workers simulate. On a machine with as
many cores as workers that halves what the workers get. ``PoliteParallelEnv`` changes two waits
and the copies of a step:

* the parent sleeps for most of the time the previous wait took, then polls the flags with
  ``os.sched_yield()`` between polls (so a worker on its core runs first) for up to
  ``PARENT_SPIN_S``, then in short naps;
* each worker, between two commands, polls its pipe with ``os.sched_yield()`` for up to
  ``WORKER_SPIN_S`` before it blocks. A step that follows a blocking wait ran slower on the
  2-core machine this was measured on (its core had gone idle); spinning workers took
  ``parallel_env_steps_per_s`` from 0.6-1.1 x to 1.2-1.3 x one env (docs/environment.md).
  ``worker_spin_s=0`` turns it off.
* a plain ``step_and_maybe_reset`` (``fast_copies=True``, the default) writes the action into the
  shared buffers, and each worker its output, with one ``torch._foreach_copy_`` instead of
  ``TensorDict.update_``; the parent clones the outputs without TorchRL's per-entry checks, and when no
  worker reset, the returned root shares the ``next`` tensors it holds (as ``step_mdp`` does in one
  env) instead of cloning them again. The workers run TorchRL's own worker loop; only the pipe it
  reads is ours (``_WorkerPipe``), which carries out those steps itself (``_InPlaceStep``).
"""
from __future__ import annotations

import functools
import multiprocessing
import multiprocessing.connection
import os
import struct
import threading
import time
from multiprocessing.reduction import ForkingPickler
from typing import Optional

import torch
from tensordict import TensorDict
from torchrl.envs import EnvBase, ParallelEnv
from torchrl.envs import batched_envs

from .factory import make_env

#: seconds between polls of the workers' done flags once the parent has spun PARENT_SPIN_S
POLL_SLEEP_S = 5e-5
#: seconds the parent polls with sched_yield after its first nap, before it naps POLL_SLEEP_S
PARENT_SPIN_S = 0.002
#: seconds a worker polls its command pipe with sched_yield before it blocks (0: block at once)
WORKER_SPIN_S = 0.01
#: the first nap lasts this fraction of the previous wait (capped at MAX_FIRST_NAP_S)
FIRST_NAP_FRACTION = 0.8
MAX_FIRST_NAP_S = 0.02
#: a worker yields its core once right after raising its done flag
WORKER_YIELD_AFTER_STEP = True


_blocking_poll = multiprocessing.connection.Connection.poll


def _spinning_poll(spin_s: float):
    """A ``Connection.poll`` that, for a blocking poll, first polls without blocking for up to
    ``spin_s`` seconds, yielding the core between polls."""

    def poll(self, timeout=0.0):
        if spin_s > 0 and (timeout is None or timeout > 0):
            deadline = time.perf_counter() + spin_s
            while True:
                if _blocking_poll(self, 0):
                    return True
                if time.perf_counter() >= deadline:
                    break
                os.sched_yield()
        return _blocking_poll(self, timeout)

    return poll


class _WorkerPipe:
    """A worker's end of the command pipe, as TorchRL's shared-memory worker loop sees it.

    ``poll`` waits with ``_spinning_poll(spin_s)`` (spin_s = 0: blocks at once). A plain
    ``("step_and_maybe_reset", {})`` command is handed to ``fast_step`` as it arrives and, when that
    carries it out (returns True), never reaches the loop; every other message waits in ``_pending``
    for the loop's ``recv``. The rest (``send``, ``close``, ...) is the pipe's own."""

    def __init__(self, conn, spin_s: float, fast_step=None) -> None:
        self._conn, self.spin_s, self.fast_step = conn, float(spin_s), fast_step
        self._wait = _spinning_poll(self.spin_s)
        self._pending = None

    def poll(self, timeout=0.0):
        while self._pending is None:
            if not self._wait(self._conn, timeout):
                return False
            msg = self._conn.recv()
            if not (self.fast_step is not None and self.fast_step(msg)):
                self._pending = msg
        return True

    def recv(self):
        if self._pending is None:
            return self._conn.recv()
        msg, self._pending = self._pending, None
        return msg

    def __getattr__(self, name):
        return getattr(self._conn, name)


class _InPlaceStep:
    """``step_and_maybe_reset`` carried out in a worker as TorchRL's loop does it (step the env on the
    root buffer, write the output into the shared ``next`` and root buffers, raise
    ``done_flags[index]``), but with one ``torch._foreach_copy_`` per buffer instead of
    ``TensorDict.update_`` (in a step on the 2-core machine: TorchRL's two update_ calls about
    120 us, this with the root check 60-70 us). Declines (returns False, TorchRL's loop then does
    it) before the env exists, for any other message, and for CUDA buffers."""

    def __init__(self, shared_tensordict, index: int, done_flags, root_is_next_flags=None) -> None:
        self.env = None
        self.count = 0                      # steps carried out here
        self.index, self.done_flags, self.root_is_next_flags = index, done_flags, root_is_next_flags
        self.root = shared_tensordict.exclude("next")
        self.next = shared_tensordict.get("next")
        self._plans: dict = {}
        on_cpu = []
        shared_tensordict.apply(lambda t: on_cpu.append(t.device.type == "cpu"), filter_empty=True)
        self.enabled = all(on_cpu)

    def __call__(self, msg) -> bool:
        if (self.env is None or not self.enabled or type(msg) is not tuple or len(msg) != 2
                or msg[0] != "step_and_maybe_reset" or msg[1]):
            return False
        td, root_next = self.env.step_and_maybe_reset(self.root)
        td_next = td.pop("next")
        self._copy(td_next, self.next)
        self._copy(root_next, self.root)
        if self.root_is_next_flags is not None:
            self.root_is_next_flags[self.index] = 1 if _root_is_next(root_next, td_next) else 0
        self.done_flags[self.index] = 1     # TorchRL's done signal for a step
        self.count += 1
        if WORKER_YIELD_AFTER_STEP:
            # a parent waiting on this core runs now, not after this worker's next pipe poll
            # (a parent that shares the core of the last worker saw its flag 46 -> 19 us later)
            os.sched_yield()
        return True

    def _copy(self, source, target) -> None:
        """target.update_(source) for flat tensordicts of tensors, by one _foreach_copy_."""
        values = source._tensordict if type(source) is TensorDict else None
        if values is None:
            target.update_(source)
            return
        keys = tuple(values)
        plan = self._plans.get((id(target), keys))
        if plan is None:
            into = target._tensordict
            ok = all(type(v) is torch.Tensor for v in values.values()) and all(
                type(into.get(k)) is torch.Tensor for k in keys)
            plan = [into[k] for k in keys] if ok else False
            self._plans[(id(target), keys)] = plan
        if plan is False:
            target.update_(source)
        else:
            torch._foreach_copy_(plan, list(values.values()))


def _root_is_next(root, next_td) -> bool:
    """True when every entry of ``root`` (the next step's input) that ``next_td`` also has is the very
    same tensor: the step did not reset, step_mdp carried the outputs over."""
    if type(root) is not TensorDict or type(next_td) is not TensorDict:
        return False
    nd = next_td._tensordict
    return all(nd.get(k, value) is value for k, value in root._tensordict.items())


class _CapturingFactory:
    """Calls ``env_fun`` and hands the env it made to ``step`` (an ``_InPlaceStep``)."""

    def __init__(self, env_fun, step: _InPlaceStep) -> None:
        self.env_fun, self.step = env_fun, step

    def __call__(self, *args, **kwargs):
        env = self.env_fun(*args, **kwargs)
        self.step.env = env
        return env


def _polite_worker(*, spin_s: float, fast_copies: bool = True, root_is_next_flags=None, cpus=None, child_pipe,
                   env_fun, shared_tensordict, worker_idx=None, shm_done_flags=None, mp_event=None, **kwargs):
    """Process target of a ``PoliteParallelEnv`` worker: TorchRL's shared-memory worker loop, run with
    a ``_WorkerPipe`` (spinning waits; with ``fast_copies``, plain steps carried out by
    ``_InPlaceStep``, which also sets ``root_is_next_flags[worker_idx]`` to whether its root output is
    its ``next`` output); ``cpus``: pin worker i to ``cpus[i % len(cpus)]``."""
    global _WORKER_PIPE
    if cpus and worker_idx is not None:
        _pin_to(cpus[worker_idx % len(cpus)])
    step = None
    if (fast_copies and shm_done_flags is not None and worker_idx is not None
            and not kwargs.get("_non_tensor_keys")):
        step = _InPlaceStep(shared_tensordict, worker_idx, shm_done_flags, root_is_next_flags)
        if not isinstance(env_fun, EnvBase):
            env_fun = _CapturingFactory(env_fun, step)
        else:
            step.env = env_fun
    _WORKER_PIPE = _WorkerPipe(child_pipe, spin_s, step)
    return _TORCHRL_WORKER(child_pipe=_WORKER_PIPE, env_fun=env_fun, shared_tensordict=shared_tensordict,
                           worker_idx=worker_idx, shm_done_flags=shm_done_flags, mp_event=mp_event, **kwargs)


def _available_cpus() -> list:
    """The CPUs this process may run on (sorted), or [] where that cannot be asked."""
    try:
        return sorted(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return []


def _pin_to(cpu: int) -> None:
    """Run this process on ``cpu`` only (best effort: ignored where affinity cannot be set)."""
    try:
        os.sched_setaffinity(0, {cpu})
    except (AttributeError, OSError):  # pragma: no cover - not Linux, or the CPU went away
        pass


def worker_cpus(num_workers: int, pin_workers) -> Optional[list]:
    """The CPUs the workers are pinned to (worker i to ``cpus[i % len(cpus)]``), or None.

    ``pin_workers``: True pins them, False does not, None (auto) pins them only where the workers
    fill every CPU this process may use (``num_workers >= len(os.sched_getaffinity(0))``): there
    each worker then keeps one core to itself, and the parent moves between them. On the 2-core
    VM this was measured on, pinned and free workers stepped equally fast (docs/environment.md),
    so ``PoliteParallelEnv`` leaves it off by default.
    """
    if pin_workers is False:
        return None
    cpus = _available_cpus()
    if not cpus or (pin_workers is None and num_workers < len(cpus)):
        return None
    return cpus


#: in a PoliteParallelEnv worker: its _WorkerPipe (None elsewhere)
_WORKER_PIPE: Optional[_WorkerPipe] = None
_TORCHRL_WORKER = batched_envs._run_worker_pipe_shared_mem
_START_LOCK = threading.Lock()
#: the pickled plain step command, as Connection.send would write it (pickling it anew takes ~10 us)
_PLAIN_STEP = bytes(ForkingPickler.dumps(("step_and_maybe_reset", {})))
#: ... with the 4-byte length header of Connection.send_bytes: one os.write (send_bytes: about 5 us more)
_PLAIN_STEP_FRAME = struct.pack("!i", len(_PLAIN_STEP)) + _PLAIN_STEP


def _write_frame(fd: int, frame: bytes) -> None:
    """Write a whole message frame to a pipe (as Connection._send does)."""
    while frame:
        n = os.write(fd, frame)
        frame = frame[n:]


def _clone_flat(td, exclude=(), device=None, reuse=None):
    """A clone of a flat tensordict of tensors (``td.exclude(*exclude).clone()``) without TorchRL's
    per-entry checks, taking the entries ``reuse`` (a dict) has from it instead of cloning them;
    None when an entry is not a plain tensor."""
    values = td._tensordict
    out = {}
    reuse = reuse or {}
    for key, value in values.items():
        if type(value) is not torch.Tensor:
            return None
        if key not in exclude:
            out[key] = reuse[key] if key in reuse else value.clone()
    return TensorDict._new_unsafe(source=out, batch_size=td.batch_size, device=device, nested=False)


def _clone_as_torchrl(td, exclude, device):
    """TorchRL's clone of a step's output buffer (any entries): device None clears the device."""
    out = td.exclude(*exclude).clone()
    return out if device is not None else out.clear_device_()


class PoliteParallelEnv(ParallelEnv):
    """ParallelEnv for few cores (module docstring): the parent naps 80 % of the previous wait, then
    polls with sched_yield for up to PARENT_SPIN_S, then naps POLL_SLEEP_S between polls; workers
    poll their pipe with sched_yield for up to ``worker_spin_s`` (default WORKER_SPIN_S) before
    blocking. ``fast_copies`` (default True): a plain ``step_and_maybe_reset`` moves its data
    between the processes with ``torch._foreach_copy_`` and plain clones instead of TorchRL's
    ``TensorDict.update_`` and ``clone`` (same results; anything else, e.g. partial steps, non-tensor
    data or CUDA buffers, takes TorchRL's path). All other arguments as TorchRL's ``ParallelEnv``."""

    _last_wait_s = 0.0

    def __init__(self, num_workers, create_env_fn, *args, worker_spin_s: float = WORKER_SPIN_S,
                 fast_copies: bool = True, pin_workers: Optional[bool] = False, **kwargs):
        if not float(worker_spin_s) >= 0.0:
            raise ValueError(f"worker_spin_s must be >= 0, got {worker_spin_s!r}")
        if pin_workers not in (None, True, False):
            raise ValueError(f"pin_workers must be None (auto), True or False, got {pin_workers!r}")
        super().__init__(num_workers, create_env_fn, *args, **kwargs)
        self.__dict__["_worker_spin_s"] = float(worker_spin_s)
        self.__dict__["_fast_copies"] = bool(fast_copies)
        self.__dict__["_pin_workers"] = pin_workers
        self.__dict__["worker_cpus"] = None     # the CPUs the workers were pinned to, once started

    def _start_workers(self) -> None:
        # TorchRL's _start_workers looks its worker target up in its module at call time: point it at
        # _polite_worker (a module-level function, so spawned workers can unpickle it) meanwhile.
        flags = multiprocessing.RawArray("b", self.num_workers)
        self.__dict__["_root_is_next_flags"] = flags
        cpus = worker_cpus(self.num_workers, self._pin_workers)
        self.__dict__["worker_cpus"] = cpus
        target = functools.partial(_polite_worker, spin_s=self._worker_spin_s, fast_copies=self._fast_copies,
                                   root_is_next_flags=flags, cpus=cpus)
        with _START_LOCK:
            batched_envs._run_worker_pipe_shared_mem = target
            try:
                super()._start_workers()
            finally:
                batched_envs._run_worker_pipe_shared_mem = _TORCHRL_WORKER
        self.__dict__["_input_plan"] = None     # the input keys' shared buffers, made at the first step
        self.__dict__["_command_fds"] = None    # the command pipes' file descriptors, read at the first step

    @torch.no_grad()
    def step_and_maybe_reset(self, tensordict):
        state = self.__dict__
        entries = tensordict._tensordict if type(tensordict) is TensorDict else None
        if not (state.get("_fast_copies") and entries is not None and "_step" not in entries
                and "next" not in entries and not self.is_closed and self._use_buffers
                and not self._non_tensor_keys and self._fast_device_ok()):
            return super().step_and_maybe_reset(tensordict)
        plan = state.get("_input_plan")
        if plan is None:
            shared = self.shared_tensordict_parent
            keys = list(self._env_input_keys)
            plan = state["_input_plan"] = (keys, [shared.get(k) for k in keys])
        keys, targets = plan
        values = [entries.get(k) if type(k) is str else tensordict.get(k, None) for k in keys]
        if any(type(v) is not torch.Tensor for v in values):
            return super().step_and_maybe_reset(tensordict)
        torch._foreach_copy_(targets, values)
        self._sync_m2w()
        workers_range = range(self.num_workers)
        same = self._root_is_next_flags
        fds = state.get("_command_fds")
        if fds is None:
            fds = state["_command_fds"] = [self.parent_channels[i].fileno() for i in workers_range]
        for i in workers_range:
            same[i] = 0
            _write_frame(fds[i], _PLAIN_STEP_FRAME)     # = parent_channels[i].send(("step_and_maybe_reset", {}))
        self._wait_for_workers(workers_range)
        device = state["_fast_device"]
        exclude = self._get_collector_next_keys_to_exclude()
        shared_next, shared_root = self._shared_tensordict_parent_next, self._shared_tensordict_parent_root
        next_td = _clone_flat(shared_next, exclude, device)
        # no worker reset: the root's observations are the next ones (as step_mdp makes them in one env)
        reuse = next_td._tensordict if next_td is not None and all(same[i] for i in workers_range) else None
        root = _clone_flat(shared_root, (), device, reuse)
        if next_td is None:
            next_td = _clone_as_torchrl(shared_next, exclude, device)
        if root is None:
            root = _clone_as_torchrl(shared_root, (), device)
        tensordict._set_str("next", next_td, validated=True, inplace=False, non_blocking=False)
        return tensordict, root

    def _fast_device_ok(self) -> bool:
        """The buffers are on the env's device (or it has none) and that is the CPU; caches the device
        as ``_fast_device`` (property lookups on a batched env cost microseconds a step)."""
        state = self.__dict__
        cached = state.get("_fast_device_check")
        shared = self.shared_tensordict_parent
        if cached is None or cached[0] is not shared:
            device = self.device
            ok = shared.device in (device, None) and (device is None or device.type == "cpu")
            cached = state["_fast_device_check"] = (shared, ok)
            state["_fast_device"] = device
        return cached[1]

    def _wait_for_workers(self, workers_range):
        if not self._use_buffers:
            return super()._wait_for_workers(workers_range)
        flags = self._shm_done_flags
        idx = self._worker_indices
        workers_range = list(workers_range)
        t_start = time.monotonic()
        timeout = self.BATCHED_PIPE_TIMEOUT
        first_nap = min(FIRST_NAP_FRACTION * self._last_wait_s, MAX_FIRST_NAP_S)
        polls = 0
        spin_until = None
        while True:
            if all(flags[idx[i]] for i in workers_range):
                for i in workers_range:
                    flags[idx[i]] = 0
                self.__dict__["_last_wait_s"] = time.monotonic() - t_start   # (nn.Module.__setattr__: ~5 us)
                return
            polls += 1
            now = time.monotonic()
            if polls == 1 and first_nap > 0.0:
                time.sleep(first_nap)
                continue
            if spin_until is None:
                spin_until = now + PARENT_SPIN_S
            if now < spin_until:
                os.sched_yield()
            else:
                time.sleep(POLL_SLEEP_S)
            if (polls & 0x3FF) == 0:
                if now - t_start > timeout:
                    raise RuntimeError(f"Failed to run all workers within the {timeout} sec time limit "
                                       "(BATCHED_PIPE_TIMEOUT)")
                for i in workers_range:
                    if not flags[idx[i]] and not self._workers[i].is_alive():
                        try:
                            self._shutdown_workers()
                        finally:
                            raise RuntimeError(f"Cannot proceed, worker {i} dead.")


def make_parallel_env(num_workers: int = 2, settings="prop", seed: Optional[int] = None, keys=None,
                      mp_start_method: str = "fork", worker_spin_s: float = WORKER_SPIN_S,
                      fast_copies: bool = True, pin_workers: Optional[bool] = False,
                      **env_kwargs) -> PoliteParallelEnv:
    """``num_workers`` processes, each with ``make_env(settings, keys=keys, **env_kwargs)``; worker i
    is seeded ``seed + i`` when ``seed`` is given. ``set_reset_ranges`` and the other env methods are
    called on every worker (``penv.set_reset_ranges(r)``; start the env first, e.g. with a reset).
    ``pin_workers``: see ``worker_cpus`` (False, the default: the scheduler places the workers)."""
    if not (isinstance(num_workers, int) and num_workers >= 1):
        raise ValueError(f"num_workers must be an int >= 1, got {num_workers!r}")
    fns = [functools.partial(make_env, settings, seed=None if seed is None else seed + i, keys=keys,
                             **env_kwargs) for i in range(num_workers)]
    return PoliteParallelEnv(num_workers, fns, mp_start_method=mp_start_method, worker_spin_s=worker_spin_s,
                             fast_copies=fast_copies, pin_workers=pin_workers)
