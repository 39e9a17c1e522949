"""The short per-step path of WhippleTransformedEnv gives exactly what TorchRL's generic path gives."""
import math

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import TransformedEnv
from torchrl.envs.transforms import Transform
from torchrl.envs.utils import step_mdp

from whipple_rl.envs import WhippleBicycleEnv, make_env
from whipple_rl.envs.factory import make_transforms
from whipple_rl.paths import Arc, Line, Path


def _pair(settings="prop", **kw):
    kw.setdefault("max_episode_steps", 25)
    fast = make_env(settings, seed=3, speed=4.0, **kw)
    stock = TransformedEnv(WhippleBicycleEnv(seed=3, speed=4.0, **kw), make_transforms(settings))
    return fast, stock


def _assert_same(a, b, where):
    ka, kb = set(a.keys(True, True)), set(b.keys(True, True))
    assert ka == kb, (where, ka ^ kb)
    for k in ka:
        x, y = a.get(k), b.get(k)
        assert x.dtype == y.dtype and x.shape == y.shape, (where, k)
        assert torch.equal(x, y), (where, k, x, y)


def _actions(n, seed=0):
    g = torch.Generator().manual_seed(seed)
    return [(torch.rand(1, generator=g) - 0.5) * 2.4 for _ in range(n)]  # +-1.2 rad: rides fail often


@pytest.mark.parametrize("settings", ["prop", "alt1", "alt3"])
def test_step_and_maybe_reset_matches_torchrl(settings):
    fast, stock = _pair(settings)
    assert type(stock) is TransformedEnv and fast._plain_parts() is not None
    tf, ts = fast.reset(), stock.reset()
    _assert_same(tf, ts, "reset")
    resets = 0
    for i, a in enumerate(_actions(120)):
        tf.set("action", a.clone())
        ts.set("action", a.clone())
        tf.set("loc", a.clone())   # a policy output that step_mdp keeps
        ts.set("loc", a.clone())
        sf, tf = fast.step_and_maybe_reset(tf)
        ss, ts = stock.step_and_maybe_reset(ts)
        _assert_same(sf, ss, f"step {i}")
        _assert_same(tf, ts, f"next root {i}")
        resets += bool(sf["next", "done"])
    assert resets >= 3  # the comparison covered resets (truncation and failures)


def test_step_and_rollout_match_torchrl():
    fast, stock = _pair()
    torch.manual_seed(0)
    rf = fast.rollout(60, break_when_any_done=False)
    torch.manual_seed(0)
    rs = stock.rollout(60, break_when_any_done=False)
    _assert_same(rf, rs, "rollout")
    tf, ts = fast.reset(), stock.reset()
    for a in _actions(5, seed=1):
        tf.set("action", a.clone())
        ts.set("action", a.clone())
        _assert_same(fast.step(tf), stock.step(ts), "step")
        _assert_same(step_mdp(tf), step_mdp(ts), "step_mdp function")
        _assert_same(fast._step_mdp(tf), stock._step_mdp(ts), "env step_mdp")
        tf, ts = fast._step_mdp(tf), stock._step_mdp(ts)


def test_step_mdp_falls_back_for_nested_root_entries():
    fast, stock = _pair()
    tf, ts = fast.reset(), stock.reset()
    for td in (tf, ts):
        td.set("action", torch.tensor([0.1]))
        td.set(("collector", "traj_ids"), torch.tensor(7))
    fast.step(tf)
    stock.step(ts)
    nf, ns = fast._step_mdp(tf), stock._step_mdp(ts)
    _assert_same(nf, ns, "nested")
    assert nf.get("collector") is not tf.get("collector")  # copied as TorchRL does


class _DoubleAction(Transform):
    """An action transform (inverse pass): the short path must not be taken."""

    def __init__(self):
        super().__init__(in_keys_inv=["action"], out_keys_inv=["action"])

    def _inv_apply_transform(self, action):
        return 2.0 * action


def test_appended_inverse_transform_uses_torchrl_path():
    fast, stock = _pair()
    fast.append_transform(_DoubleAction())
    stock.append_transform(_DoubleAction())
    assert fast._plain_parts() is None
    tf, ts = fast.reset(), stock.reset()
    for i, a in enumerate(_actions(30, seed=2)):
        tf.set("action", a.clone())
        ts.set("action", a.clone())
        sf, tf = fast.step_and_maybe_reset(tf)
        ss, ts = stock.step_and_maybe_reset(ts)
        _assert_same(sf, ss, f"step {i}")
    # the doubled action reached the bicycle
    assert math.isclose(float(fast.base_env.sim.steer_set), 2.0 * float(a), rel_tol=1e-6)


def test_path_nearest_equals_project_and_distance():
    path = Path.from_elements([Line(10.0), Arc(8.0, math.pi), Line(5.0)])
    rng = np.random.default_rng(0)
    s = 0.0
    for _ in range(200):
        s_true = min(path.length, s + rng.uniform(0.0, 0.4))
        p = path.position(s_true) + rng.normal(0.0, 0.5, 2)
        s_n, d_n = path.nearest(p, s_hint=s)
        s_p = path.project(p, s_hint=s)
        assert s_n == s_p
        assert d_n == pytest.approx(float(np.hypot(*(p - path.position(s_p)))), abs=1e-9)
        s = s_n
    s_g, d_g = path.nearest(np.array([3.0, 4.0]))
    assert s_g == path.project(np.array([3.0, 4.0])) and d_g == pytest.approx(4.0, abs=1e-9)
    with pytest.raises(ValueError):
        path.nearest([np.nan, 0.0])
