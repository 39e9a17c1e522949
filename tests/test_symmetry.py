"""Mirror symmetry: the map itself, the bicycle's rides under it, symmetrised policies, augmentation."""
import pickle

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from whipple_rl.cli import main
from whipple_rl.explain import load_policy, read_policy_metadata
from whipple_rl.policy_file import TorchPolicy
from whipple_rl.evaluation.symmetry import MirrorSymmetricPolicy, SymmetrizedActor
from whipple_rl.settings import feature_names, mirror_signs, mirror_signs_for
from whipple_rl.trainers import checkpoint as ckpt
from whipple_rl.trainers.agent import deterministic_actor
from whipple_rl.trainers.augment import mirror_transitions


def test_mirror_signs_of_the_settings():
    s = dict(zip(feature_names("prop"), mirror_signs("prop")))
    assert len(s) == 16
    assert [k for k, v in s.items() if v > 0] == ["x_P", "yaw_x", "theta_R", "theta_F", "theta_F_rate"]
    alt1 = dict(zip(feature_names("alt1"), mirror_signs("alt1")))
    assert len(alt1) == 15 and alt1["yaw"] == -1.0 and alt1["t_P4"] == -1.0
    with pytest.raises(ValueError, match="kappa"):
        mirror_signs_for(["x_P", "kappa"])


def _ride(actions, path, speed=4.0, steps=60):
    """Observations and rewards of a ride with the given actions (or a policy's, then also its actions)."""
    from whipple_rl.envs import make_env

    env = make_env("prop", seed=0)
    env.set_reset_options(path=path, speed=speed, initial_state="reference")
    td = env.reset()
    obs, rewards, taken = [td["observation"].numpy().copy()], [], []
    for k in range(steps):
        a = float(np.asarray(actions(obs[-1])).reshape(-1)[0]) if callable(actions) else actions[k]
        taken.append(a)
        td["action"] = torch.tensor([a], dtype=torch.float32)
        nxt = env.step(td)["next"]
        assert not bool(nxt["done"])
        obs.append(nxt["observation"].numpy().copy())
        rewards.append(float(nxt["reward"]))
        td = nxt
    env.close()
    if callable(actions):
        return np.array(obs), np.array(rewards), np.array(taken)
    return np.array(obs), np.array(rewards)


@pytest.mark.parametrize("curved", [False, True])
def test_the_mirrored_ride_is_a_ride(curved):
    """Negated steering on the mirrored path gives the mirrored observations and the same rewards."""
    from whipple_rl.paths import Arc, Line, Path

    def path(sign):
        return Path([Line(6.0), Arc(sign * 15.0, 1.5), Line(50.0)]) if curved else Path([Line(80.0)])

    lqr, k = load_policy("lqr"), []

    def disturbed_lqr(obs):          # a stable ride with some weaving, then its actions replayed
        k.append(0)
        return lqr(obs) + 0.08 * np.sin(0.25 * len(k))

    o1, r1, actions = _ride(disturbed_lqr, path(1.0))
    o2, r2 = _ride(-actions, path(-1.0))
    signs = np.array(mirror_signs("prop"))
    assert np.abs(o1[:, -5:]).max() > 0.1 and np.abs(o1[:, 4]).max() > 0.01   # preview and roll move
    scale = np.maximum(1.0, np.abs(o1).max(axis=0))
    np.testing.assert_array_less(np.abs(o2 - o1 * signs).max(axis=0) / scale, 5e-3)
    np.testing.assert_allclose(r2, r1, atol=1e-3)
    # without the negation it is not (the check can fail)
    o3, _ = _ride(actions, path(-1.0))
    assert (np.abs(o3 - o1 * signs).max(axis=0) / scale).max() > 0.05


def _actor(seed=3):
    torch.manual_seed(seed)
    module = deterministic_actor(16, (32, 32))
    with torch.no_grad():
        for v in module.parameters():
            v.add_(0.3 * torch.randn_like(v))
    return module


def _policy(module):
    def run(x):
        with torch.no_grad():
            return module(x).reshape(x.shape[0], 1)
    return TorchPolicy(module=run, settings="prop", feature_names=feature_names("prop"), metadata={"steps": 7})


def test_symmetric_policy_is_odd_and_zero_when_the_mirror_changes_nothing():
    raw = _policy(_actor())
    sym = MirrorSymmetricPolicy(raw)
    signs = np.array(mirror_signs("prop"), dtype=np.float32)
    obs = np.random.default_rng(0).normal(size=(50, 16)).astype(np.float32)
    assert np.abs(raw(obs) + raw(obs * signs)).max() > 1e-2        # the raw actor is not symmetric
    np.testing.assert_allclose(sym(obs * signs), -sym(obs), atol=1e-6)
    np.testing.assert_allclose(sym(obs), 0.5 * (raw(obs) - raw(obs * signs)), atol=1e-6)
    even = obs * (signs > 0)           # on the path, upright, no rates: mirror-invariant
    assert np.abs(raw(even)).max() > 1e-2 and np.abs(sym(even)).max() < 1e-6
    assert sym.settings == "prop" and sym.metadata["mirror_symmetrized"] and sym.metadata["steps"] == 7
    assert MirrorSymmetricPolicy(sym).policy is raw                 # no double wrapping
    with pytest.raises(ValueError, match="16"):
        sym(np.zeros(15, dtype=np.float32))
    with pytest.raises(TypeError):
        MirrorSymmetricPolicy(lambda o: 0.0)


def test_symmetrized_actor_exports_and_pickles(tmp_path):
    module = _actor()
    rec = ckpt.deployed_record({k: v.detach().clone() for k, v in module.net.state_dict().items()}, n_obs=16,
                               hidden=(32, 32), limit=float(np.radians(70)), settings="prop", preset="tiny",
                               steps=11, seed=1, deployed_kind="last_unvalidated", curriculum_complete=False,
                               validation_error=None)
    ckpt.atomic_torch_save(rec, tmp_path / ckpt.DEPLOYED_NAME)
    out = tmp_path / "sym.pt"
    assert main(["export", str(tmp_path), "--out", str(out), "--symmetrize"]) == 0
    assert read_policy_metadata(out)["mirror_symmetrized"] is True
    shipped = load_policy(out)
    expected = MirrorSymmetricPolicy(load_policy(tmp_path / ckpt.DEPLOYED_NAME))
    obs = np.random.default_rng(2).normal(scale=2.0, size=(64, 16)).astype(np.float32)
    assert np.abs(expected(obs)).max() > 0.05
    np.testing.assert_allclose(shipped(obs), expected(obs), atol=1e-6)
    np.testing.assert_allclose(pickle.loads(pickle.dumps(MirrorSymmetricPolicy(shipped)))(obs), shipped(obs),
                               atol=1e-6)
    # a live policy from a trainer file pickles too (sweep and select send policies to workers)
    np.testing.assert_allclose(pickle.loads(pickle.dumps(expected))(obs), expected(obs), atol=1e-6)
    sym = SymmetrizedActor(module, mirror_signs("prop"))
    with torch.no_grad():
        np.testing.assert_allclose(sym(torch.from_numpy(obs)).numpy()[:, 0], expected(obs), atol=1e-6)


def _transitions(n=6):
    g = torch.Generator().manual_seed(0)
    return TensorDict({"observation": torch.randn(n, 16, generator=g), "action": torch.randn(n, 1, generator=g),
                       "next": TensorDict({"observation": torch.randn(n, 16, generator=g),
                                           "reward": torch.randn(n, 1, generator=g),
                                           "done": torch.zeros(n, 1, dtype=torch.bool),
                                           "terminated": torch.zeros(n, 1, dtype=torch.bool)}, [n])}, [n])


def test_mirror_transitions():
    b = _transitions()
    m = mirror_transitions(b, mirror_signs("prop"))
    signs = torch.tensor(mirror_signs("prop"))
    torch.testing.assert_close(m["observation"], b["observation"] * signs)
    torch.testing.assert_close(m["next", "observation"], b["next", "observation"] * signs)
    torch.testing.assert_close(m["action"], -b["action"])
    torch.testing.assert_close(m["next", "reward"], b["next", "reward"])
    torch.testing.assert_close(mirror_transitions(m, signs)["observation"], b["observation"])
    with pytest.raises(ValueError, match="16"):
        mirror_transitions(b, [1.0] * 15)


def test_trainer_stores_transitions_with_their_mirror_images(tmp_path):
    from whipple_rl.trainers.standin import standin_config
    from whipple_rl.trainers.trainer import Trainer, train

    tr = Trainer(standin_config(tmp_path, total_steps=0, mirror_augment=True))
    tr._t_start = 0.0
    tr._setup()
    b = _transitions(5)
    b["collector", "traj_ids"] = torch.zeros(5, dtype=torch.int64)
    tr._store(b)
    assert len(tr.rb) == 10
    stored = tr.rb.storage[:10]
    torch.testing.assert_close(stored["observation"][:5], b["observation"])
    torch.testing.assert_close(stored["action"][5:], -b["action"])
    tr.val_env.close()
    res = train(standin_config(tmp_path / "run", total_steps=400, mirror_augment=True, export=False))
    assert res.status == "done" and res.summary["mirror_augment"] is True
    with pytest.raises(ValueError, match="observation entries"):
        Trainer(standin_config(tmp_path / "bad", total_steps=0, mirror_augment=True,
                               env_kwargs={"n_obs": 15}))._setup()
