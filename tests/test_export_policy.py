"""Export of a deterministic actor to one policy file and loading it back."""
import json
import subprocess
import sys
import zipfile

import numpy as np
import pytest
import torch

from whipple_rl.explain import (PolicyFormatError, PretrainedNotAvailableError, export_policy, load_policy,
                                read_policy_metadata)
from whipple_rl.evaluation.policies import PRETRAINED_PATH, split_policy_list
from whipple_rl.settings import feature_names


class TinyActor(torch.nn.Module):
    """STEER_LIMIT * tanh(MLP(obs)): the shape of the trainer's deterministic actor."""

    def __init__(self, n_obs=16, seed=0):
        super().__init__()
        torch.manual_seed(seed)
        self.net = torch.nn.Sequential(torch.nn.Linear(n_obs, 32), torch.nn.ReLU(), torch.nn.Linear(32, 1))

    def forward(self, obs):
        return np.radians(70.0) * torch.tanh(self.net(obs))


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    actor = TinyActor().eval()
    path = tmp_path_factory.mktemp("export") / "policy.pt"
    export_policy(actor, "prop", path, {"training_steps": 1234, "seed": 7, "command": "test"})
    return actor, path


def test_export_then_load_same_actions(exported):
    actor, path = exported
    policy = load_policy(path)
    obs = np.random.default_rng(0).normal(size=(50, 16)).astype(np.float32)
    with torch.no_grad():
        live = actor(torch.from_numpy(obs)).numpy()[:, 0]
    got = policy(obs)
    assert got.shape == (50,)
    np.testing.assert_allclose(got, live, atol=1e-6, rtol=0)
    # a single observation and leading batch dims
    assert policy(obs[0]).shape == ()
    np.testing.assert_allclose(policy(obs[0]), live[0], atol=1e-6)
    assert policy(obs.reshape(5, 10, 16)).shape == (5, 10)


def test_metadata(exported):
    _, path = exported
    meta = read_policy_metadata(path)
    assert meta["settings"] == "prop"
    assert meta["feature_names"] == feature_names("prop")
    assert meta["n_obs"] == 16
    assert meta["training_steps"] == 1234 and meta["seed"] == 7
    assert meta["action_low"] == pytest.approx(-np.radians(70)) and meta["action_high"] == pytest.approx(np.radians(70))
    assert "library_version" in meta
    policy = load_policy(path)
    assert policy.settings == "prop" and policy.feature_names == feature_names("prop")


def test_loading_needs_no_trainer_code(exported):
    """A fresh interpreter loads the file with no access to the actor's class or the trainers package."""
    _, path = exported
    code = (
        "import sys; sys.modules['whipple_rl.trainers'] = None\n"
        "import numpy as np\n"
        "from whipple_rl.explain import load_policy\n"
        f"p = load_policy({str(path)!r})\n"
        "print(float(p(np.zeros(16, np.float32))))\n"
        "assert 'whipple_rl.trainers.checkpoint' not in sys.modules\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    expected = float(np.radians(70) * np.tanh(TinyActor().net(torch.zeros(16)).item()))
    assert float(out.stdout.strip()) == pytest.approx(expected, abs=1e-6)


def test_policy_pickles_by_file(exported):
    import pickle

    _, path = exported
    policy = load_policy(path)
    clone = pickle.loads(pickle.dumps(policy))
    obs = np.ones((3, 16), np.float32)
    np.testing.assert_allclose(clone(obs), policy(obs), atol=0)


def test_run_folder_with_policy_pt(exported, tmp_path):
    _, path = exported
    (tmp_path / "policy.pt").write_bytes(path.read_bytes())
    policy = load_policy(tmp_path)
    assert policy.settings == "prop"


def test_wrong_observation_width_raises(exported):
    _, path = exported
    policy = load_policy(path)
    with pytest.raises(ValueError, match=r"\[\.\.\., 16\]"):
        policy(np.zeros((2, 15), np.float32))


def test_layout_mismatch_raises(exported):
    _, path = exported
    with pytest.raises(ValueError, match="alt1"):
        load_policy(path, settings="alt1")   # q (yaw angle) layout, 15 entries
    load_policy(path, settings="alt2")       # same layout as prop: accepted


def test_export_checks_shapes(tmp_path):
    with pytest.raises(ValueError, match="actions"):
        export_policy(torch.nn.Linear(16, 3), "prop", tmp_path / "x.pt")
    with pytest.raises(ValueError, match="settings"):
        export_policy(TinyActor(), "nope", tmp_path / "x.pt")


def test_unknown_name_and_foreign_files(tmp_path):
    with pytest.raises(ValueError, match="unknown policy 'nonsense'.*pretrained"):
        load_policy("nonsense")
    text = tmp_path / "notes.pt"
    text.write_text("hello")
    with pytest.raises(PolicyFormatError, match="not a zip"):
        load_policy(text)
    other = tmp_path / "state_dict.pt"
    torch.save({"w": torch.zeros(3)}, other)      # a torch file of another kind
    with pytest.raises(PolicyFormatError, match="no policy metadata"):
        load_policy(other)
    fake = tmp_path / "fake.pt"
    with zipfile.ZipFile(fake, "w") as z:
        z.writestr("fake/extra/whipple_rl_policy.json", json.dumps({"format": "something-else"}))
    with pytest.raises(PolicyFormatError, match="format"):
        load_policy(fake)
    with pytest.raises(TypeError):
        load_policy(3.5)


def test_pretrained_missing_is_clear(tmp_path, monkeypatch):
    import whipple_rl.evaluation.policies as policies

    monkeypatch.setattr(policies, "PRETRAINED_PATH", tmp_path / "no-agent.pt")
    with pytest.raises(PretrainedNotAvailableError, match="no trained agent is shipped"):
        load_policy("pretrained")


def test_split_policy_list():
    assert split_policy_list("a.pt, lqr") == ["a.pt", "lqr"]
    with pytest.raises(ValueError):
        split_policy_list("a.pt,,lqr")


def test_metadata_with_numpy_values_and_bad_values(tmp_path):
    path = export_policy(TinyActor(), "prop", tmp_path / "p.pt",
                         {"steps": np.int64(12), "error": np.float32(0.25), "where": tmp_path})
    meta = read_policy_metadata(path)
    assert meta["training_steps"] == 12 and meta["error"] == pytest.approx(0.25) and meta["where"] == str(tmp_path)
    with pytest.raises(ValueError, match="JSON"):
        export_policy(TinyActor(), "prop", tmp_path / "q.pt", {"module": TinyActor()})


def test_baseline_name():
    from whipple_rl.evaluation.policies import baseline_name

    assert baseline_name(" LQR ") == "lqr" and baseline_name("lqr") == "lqr"
    assert baseline_name("pretrained") is None and baseline_name("runs/prop-0") is None
    assert baseline_name(load_policy("lqr")) is None      # a policy object is not a spec


def test_policy_kinds_are_one_explicit_list():
    from whipple_rl.evaluation.policies import POLICY_KINDS, policy_kind, policy_kinds_text

    names = [k.name for k in POLICY_KINDS]
    assert names[:3] == ["pretrained", "pretrained-prop", "lqr"]
    assert [k.name for k in POLICY_KINDS if k.baseline] == ["lqr"]
    assert policy_kind(" LQR ").name == "lqr" and policy_kind("pretrained-prop").name == "pretrained-prop"
    assert policy_kind(__file__).name == "FILE" and policy_kind(".").name == "RUN_DIR"
    with pytest.raises(ValueError) as err:
        policy_kind("pretrained-alt9")
    for name in names:      # the message lists every valid kind
        assert name in str(err.value)
    assert all(name in policy_kinds_text() for name in names)


def test_pretrained_prop_is_the_shipped_prop_agent(tmp_path, monkeypatch):
    import whipple_rl.evaluation.policies as policies

    prop = load_policy("pretrained-prop")
    assert prop.settings == "prop" and prop.feature_names == feature_names("prop")
    assert prop.source == str(policies.PRETRAINED_PROP_PATH.resolve())
    monkeypatch.setattr(policies, "PRETRAINED_PROP_PATH", tmp_path / "no-agent.pt")
    with pytest.raises(PretrainedNotAvailableError, match="pretrained-prop"):
        load_policy("pretrained-prop")
    assert load_policy("pretrained").settings == "relcurv"   # the other name keeps its own file


def test_init_actor_accepts_every_shipped_agent_name():
    from whipple_rl.assets import SHIPPED_AGENTS
    from whipple_rl.trainers.checkpoint import CheckpointError, initial_actor_state

    for name in SHIPPED_AGENTS:
        state, info = initial_actor_state(name)
        assert info["source"] == str(SHIPPED_AGENTS[name]) and any(k.endswith(".weight") for k in state)
    with pytest.raises(CheckpointError):
        initial_actor_state("pretrained-alt9")
