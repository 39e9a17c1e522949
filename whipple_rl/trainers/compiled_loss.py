"""TorchRL's ``SACLoss`` forward pass compiled with ``torch.compile``.

The SAC update of this library is bound by per-operation overhead, not arithmetic: for the 2 x 128
networks and a batch of 256, the eager ``SACLoss`` forward runs several hundred small tensor and
tensordict operations. ``CompiledSACLoss`` runs the *same* loss module (the same parameters, the same
targets, the same random draws) as one compiled graph whose backward is compiled too, so that an
update calls a few fused kernels and the matrix products instead.

Two compile options buy most of the speed (measured with the 2 x 128 networks, batch 256, one
thread, on a 2-core AMD EPYC VM):

- ``custom_partitioner_fn``: the backward graph gets the forward values it needs as they are
  (``functorch.compile.default_partition``) instead of PyTorch's default choice, which saves each
  ReLU's 0/1 mask as a bool tensor. Inductor's CPU code stores and loads bool tensors element by
  element (about 1 ms for one 2 x 256 x 128 mask against 30 us for the float ReLU in this build), so
  the default choice cost about 3 of 10 ms per update. With this partition the option
  ``inplace_buffers=False`` is needed too: Inductor otherwise wrote a ReLU in place over an
  activation the backward still reads, and the last Q layer's weight gradient came out wrong
  (``tests/test_compiled_loss.py`` compares every gradient with the eager one).
- ``guard_filter_fn=keep_parameter_shape_guards``: of the checks that the compiled graph still fits
  the loss module and the code it traced (about two thousand per call, 0.5-0.9 ms), those of the
  arguments, of PyTorch's global state and of the parameters' shapes and dtypes stay. Safe because
  nothing changes a loss module's structure or Python attributes after it is built (the parameters
  change in place and are read at each call), nor TorchRL's or tensordict's globals, and because each
  ``CompiledSACLoss`` passes its own number into the graph and compares it with its own
  (``instance``), a check that stays, so that a second loss module in the same process compiles a
  graph of its own instead of running the first one's with the first one's constants.
  Without those checks a graph also repeats, at every call, what its first call changed in the
  module: ``SACLoss`` registers its ``target_entropy`` buffer on first use, and a graph traced
  then deleted it again at each call (a run's next checkpoint failed). ``CompiledSACLoss``
  therefore reads ``loss.target_entropy`` before compiling, and a test checks that compiled calls
  leave the loss module's attributes, buffers and state dict as eager calls do.

With both, an update runs in 0.3 to 0.4 of the eager time (``sac_update_speedup`` 2.4 to 3.0);
docs/training.md gives the current figures. The first call compiles (tens of seconds on 2 cores, paid
once per process; the run's ``profile_seconds["compile"]`` shows it). A whole training run of the
default recipe on two cores is not faster with it: in three paired 60 000-step runs the compiled
updates took about 26 % less time, but the learner then waited for the env workers, and the compiled
runs took 5-14 % longer in all (docs/training.md).

It draws the actor's reparameterised noise with PyTorch's own generator (``fallback_random``), so a
compiled update computes the eager update's losses and parameter changes to float tolerance from the
same state and seed, and draws exactly as many random numbers (the partitioner removes an unused
draw from the backward, ``drop_unused_random_draws``), so that the replay buffer's samples that
follow are the eager run's too (``tests/test_compiled_loss.py``).
"""
from __future__ import annotations

import itertools

import torch
from tensordict import TensorDict, TensorDictBase
from torch._inductor.custom_graph_pass import CustomPartitionerFn
from torchrl.objectives import SACLoss

from .nstep import STEPS_KEY

#: the entries of a replay-buffer sample that ``SACLoss`` reads (observation, action and the next step)
SAMPLE_KEYS = ("observation", "action", ("next", "observation"), ("next", "reward"), ("next", "done"),
               ("next", "terminated"))
#: the entries of ``SACLoss``'s output that the compiled loss returns
LOSS_KEYS = ("loss_actor", "loss_qvalue", "loss_alpha", "alpha", "entropy")


class SaveForwardValues(CustomPartitionerFn):
    """Inductor partitioner (the ``custom_partitioner_fn`` compile option, PyTorch's extension point
    for it): splits the joint forward-backward graph with ``functorch.compile.default_partition``,
    which hands the backward the forward values it reads and recomputes nothing. See the module
    docstring for why (bool masks are slow on CPU)."""

    def __call__(self, gm, joint_inputs, **kwargs):
        from functorch.compile import default_partition   # here: its import takes about 0.4 s

        kwargs.pop("compiler", None)   # default_partition takes no compiler argument
        forward, backward = default_partition(gm, joint_inputs, **kwargs)
        drop_unused_random_draws(backward)
        return forward, backward

    def uuid(self):
        return "whipple_rl.SaveForwardValues.2"


def drop_unused_random_draws(graph_module) -> None:
    """Remove the random draws whose result nothing reads from an FX graph module (in place).

    ``default_partition`` leaves a copy of the forward's first noise draw in the backward graph,
    unused; dead-code elimination keeps it because a random op has a side effect (it advances the
    generator). Run, it made each compiled update draw 256 normal numbers more than the eager one, so
    the global generator, and with it the replay buffer's next sample, drifted away from an eager run
    of the same seed. Ops tagged ``torch.Tag.nondeterministic_seeded`` with no users go, then the
    pure nodes that only fed them."""
    graph = graph_module.graph
    for node in reversed(list(graph.nodes)):
        if (node.op == "call_function" and not node.users
                and torch.Tag.nondeterministic_seeded in getattr(node.target, "tags", ())):
            graph.erase_node(node)
    graph.eliminate_dead_code()
    graph_module.recompile()


def keep_parameter_shape_guards(guard_entries) -> list[bool]:
    """``guard_filter_fn`` for ``torch.compile``: keeps the guards on the call's arguments and on
    PyTorch's global state (grad mode, ...) and the parameters' shape and dtype checks; drops those
    on nn modules' Python attributes and on the globals of the code traced (TorchRL's and
    tensordict's functions and flags, which nothing changes during a run)."""
    return [not entry.is_global
            and (entry.guard_type == "TENSOR_MATCH" or not entry.orig_guard.source.is_unspecialized_nn_module())
            for entry in guard_entries]


#: ``torch.compile`` options of ``CompiledSACLoss`` (see the module docstring)
COMPILE_OPTIONS = {"fallback_random": True, "custom_partitioner_fn": SaveForwardValues(), "inplace_buffers": False,
                   "guard_filter_fn": keep_parameter_shape_guards}


class CompiledSACLoss:
    """``loss(sample) -> TensorDict`` with the entries ``LOSS_KEYS``, like ``SACLoss.forward``.

    loss: the ``SACLoss`` to run; its parameters, targets and entropy coefficient stay its own (the
        optimisers and the soft update keep working on ``loss`` as before; only the forward is compiled).
        Its structure and Python attributes must not change after the first call (the compiled
        graph does not check them; parameters changed in place are fine).
    compile: False runs the eager ``loss`` (same interface; for machines where compiling fails).

    Each instance compiles a graph of its own; PyTorch compiles at most 8 graphs of one function per
    process, so a ninth instance runs eagerly (with a warning) unless ``torch.compiler.reset()``
    cleared the earlier ones.

    Only the entries ``SAMPLE_KEYS`` of a sample are read, and ``"steps_to_next_obs"`` when it has one. The batch size must stay the same between
    calls (a new batch size compiles again). The first call and the first backward pass through its
    result compile (the trainer reports the first update's time as ``profile_seconds["compile"]``).
    """

    _instances = itertools.count()

    def __init__(self, loss: SACLoss, compile: bool = True) -> None:
        self.loss = loss
        self.compiled = bool(compile)
        self.instance = next(self._instances)   # a constant of this instance's graph (module docstring)
        loss.target_entropy   # TorchRL registers this buffer on first use: here, not in the graph
        self._forward = (torch.compile(self._losses, dynamic=False, options=COMPILE_OPTIONS)
                         if self.compiled else self._losses)

    def _losses(self, instance, observation, action, next_observation, reward, done, terminated, steps=None):
        if instance != self.instance:   # never true: makes the graph check which instance it belongs to
            raise RuntimeError("a compiled SAC loss graph was called for another CompiledSACLoss")
        sample = TensorDict({"observation": observation, "action": action,
                             "next": {"observation": next_observation, "reward": reward, "done": done,
                                      "terminated": terminated}},
                            batch_size=observation.shape[:1])
        if steps is not None:   # n-step transitions (trainers.nstep): the target's discount is gamma^steps
            sample.set(STEPS_KEY, steps)
        out = self.loss(sample)
        return tuple(out[k] for k in LOSS_KEYS)

    def __call__(self, sample: TensorDictBase) -> TensorDict:
        values = self._forward(self.instance, *(sample.get(k) for k in SAMPLE_KEYS), sample.get(STEPS_KEY, None))
        return TensorDict(dict(zip(LOSS_KEYS, values)), batch_size=[])
