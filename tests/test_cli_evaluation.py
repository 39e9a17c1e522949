"""The evaluate, ride, explain and demo commands end to end on tiny policies and short rides."""
import json
import sys

import numpy as np
import pytest
import torch

from whipple_rl.cli import main
from whipple_rl.explain import export_policy


class TinyActor(torch.nn.Module):
    def __init__(self):
        super().__init__()
        torch.manual_seed(0)
        self.net = torch.nn.Sequential(torch.nn.Linear(16, 8), torch.nn.Tanh(), torch.nn.Linear(8, 1))

    def forward(self, obs):
        return 0.2 * torch.tanh(self.net(obs))


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory):
    path = tmp_path_factory.mktemp("policy") / "tiny.pt"
    export_policy(TinyActor().eval(), "prop", path, {"training_steps": 0})
    return path


def _png(path):
    assert path.is_file(), path
    assert path.read_bytes()[:4] == b"\x89PNG", path


def test_evaluate_json_and_figures(tiny_policy, tmp_path, capsys):
    out = tmp_path / "eval"
    rc = main(["evaluate", "--policy", f"{tiny_policy},lqr", "--paths", "random", "--speeds", "4,6",
               "--random-duration", "2", "--out", str(out), "--json", "--workers", "1", "--no-progress"])
    assert rc == 0
    printed = json.loads(capsys.readouterr().out)
    written = json.loads((out / "metrics.json").read_text())
    assert printed == written
    rows = written["results"]
    assert len(rows) == 4
    assert {(r["policy"], r["speed"]) for r in rows} == {("tiny", 4.0), ("tiny", 6.0), ("lqr", 4.0), ("lqr", 6.0)}
    for r in rows:
        assert set(r) >= {"path", "speed", "policy", "mean_distance", "max_distance", "failed"}
        assert r["path"] == "random" and 0 <= r["mean_distance"] <= r["max_distance"]
    for r in rows:   # 2 s = 40 control steps unless the ride failed earlier
        assert (r["steps"] == 40 and not r["failed"]) or (r["steps"] <= 40 and r["failed"] and r["failure_reason"])
    # T(v) is over the agents: the baseline given beside them is left out
    T = {(t["path"], t["speed"]): t for t in written["T"]}
    assert written["T_policies"] == ["tiny"]
    for v in (4.0, 6.0):
        means = [r["mean_distance"] for r in rows if r["speed"] == v and r["policy"] == "tiny"]
        assert T[("random", v)]["T"] == pytest.approx(np.mean(means), abs=1e-5)
        assert T[("random", v)]["n_agents"] == 1
    by_settings = {(t["settings"], t["speed"]): t for t in written["T_by_settings"]}
    # the baseline is its own group, not averaged with the prop agent
    tiny4, lqr4 = ([r["mean_distance"] for r in rows if r["speed"] == 4.0 and r["policy"] == p] for p in ("tiny", "lqr"))
    assert by_settings[("prop", 4.0)]["T"] == pytest.approx(tiny4[0], abs=1e-5)
    assert by_settings[("lqr (baseline)", 4.0)]["T"] == pytest.approx(lqr4[0], abs=1e-5)
    assert not (out / "T_over_speed_random_all_agents.png").exists()   # one agent (and a baseline)
    for name in ("T_over_speed_random.png", "distances_tiny_random.png",
                 "distances_lqr_random.png"):
        _png(out / name)
    assert not (out / "T_over_speed_random_by_settings.png").exists()   # no two agents share settings


def test_evaluate_in_a_process_pool_on_the_benchmark(tiny_policy, tmp_path, capsys):
    """The untrained tiny policy falls early on the benchmark path: a short ride, marked failed."""
    out = tmp_path / "eval"
    rc = main(["evaluate", "--policy", str(tiny_policy), "--paths", "benchmark", "--speeds", "3,5",
               "--out", str(out), "--workers", "2"])     # with the progress bar fed by the workers
    assert rc == 0
    rows = json.loads((out / "metrics.json").read_text())["results"]
    assert [r["speed"] for r in rows] == [3.0, 5.0]
    assert all(r["failed"] and r["failure_reason"] in ("roll", "distance") for r in rows)
    _png(out / "T_over_speed_benchmark.png")
    _png(out / "segments_tiny_benchmark.png")
    for r in rows:   # it fell on the first straight or the lane change: later segments are never reached
        seg = r["segments"]
        assert list(seg)[-1] == "other" and seg["full_circle"]["mean_distance"] is None
        assert sum(x["time_share"] for x in seg.values()) == pytest.approx(1.0)
    captured = capsys.readouterr()
    assert "tiny" in captured.out and "2 rides" in captured.err


@pytest.mark.parametrize("args, message", [
    (["--speeds", "0,2"], "speed"),
    (["--speeds", "2,12"], "speed"),
    (["--speeds", "2:7"], "speed"),
    (["--speeds", "2,,3"], "speed"),
    (["--paths", "moon"], "paths"),
    (["--policy", "nonsense"], "unknown policy"),
    (["--policy", "lqr,,lqr"], "policy"),
])
def test_evaluate_bad_input(args, message, tmp_path, capsys):
    base = ["evaluate", "--policy", "lqr", "--paths", "random", "--speeds", "4", "--out", str(tmp_path)]
    argv = base.copy()
    for k in range(0, len(args), 2):
        argv[argv.index(args[k]) + 1] = args[k + 1]
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_evaluate_pretrained_missing_is_clear(tmp_path, capsys, monkeypatch):
    import whipple_rl.evaluation.policies as policies

    monkeypatch.setattr(policies, "PRETRAINED_PATH", tmp_path / "no-agent.pt")
    assert main(["evaluate", "--policy", "pretrained", "--speeds", "4", "--out", str(tmp_path)]) == 2
    assert "no trained agent is shipped" in capsys.readouterr().err


def test_ride_with_animation_and_exudyn_solution(tmp_path, capsys):
    from PIL import Image
    from exudyn.utilities import LoadSolutionFile

    out = tmp_path / "ride"
    rc = main(["ride", "--policy", "lqr", "--path", "random", "--seed", "3", "--speed", "5", "--duration", "3",
               "--out", str(out), "--animate", "--exudyn-solution", "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["steps"] == 60 and not summary["failed"] and summary["path"] == "random"
    assert {r["segment"] for r in summary["segments"]} <= {"line", "arc", "lane_change"}
    assert sum(r["samples"] for r in summary["segments"]) == 61
    _png(out / "ride_over_arclength.png")
    _png(out / "trajectory.png")
    _png(out / "distance_by_segment.png")
    with Image.open(out / "ride.gif") as gif:
        assert gif.n_frames > 10
    sol = LoadSolutionFile(str(out / "exudyn_solution.txt"), verbose=False)
    assert sol["nRows"] == 61 and sol["columnsExported"][0] == sol["nColumns"] > 20
    data = np.load(out / "ride.npz")
    assert data["q"].shape == (61, 10) and data["observation"].shape == (61, 16)
    assert main(["ride", "--policy", "lqr", "--speed", "11", "--out", str(out)]) == 2
    assert "speed" in capsys.readouterr().err


def test_explain_lqr_on_the_slalom(tmp_path, capsys):
    out = tmp_path / "shap"
    rc = main(["explain", "--policy", "lqr", "--out", str(out), "--json", "--max-evals", "40",
               "--n-background", "10"])
    assert rc == 0
    record = json.loads(capsys.readouterr().out)
    assert record == json.loads((out / "shap_ranking.json").read_text())
    ranking = record["ranking"]
    from whipple_rl.settings import feature_names

    assert sorted(r["feature"] for r in ranking) == sorted(feature_names("prop"))
    values = [r["mean_abs_shap"] for r in ranking]
    assert values == sorted(values, reverse=True) and values[0] > 0
    assert record["n_observations"] > 100          # the slalom at 4 m/s: about 42 m / (4 m/s * 0.05 s)
    _png(out / "shap_beeswarm.png")


def test_demo_falls_back_to_lqr(tmp_path, capsys, monkeypatch):
    import whipple_rl.evaluation.policies as policies

    monkeypatch.setattr(policies, "PRETRAINED_PATH", tmp_path / "no-agent.pt")
    out = tmp_path / "demo"
    assert main(["demo", "--speeds", "6", "--duration", "15", "--out", str(out), "--workers", "1"]) == 0
    text = capsys.readouterr().out
    assert "no trained agent is shipped yet" in text and "lqr" in text
    assert "6.00" in text and "mean dist" in text
    record = json.loads((out / "demo.json").read_text())
    assert record["policy"] == "lqr" and len(record["results"]) == 1
    assert record["results"][0]["steps"] == 300 or record["results"][0]["failed"]
    for name in ("distances_over_speed.png", "ride_over_arclength_6.png", "trajectory_6.png",
                 "distance_by_segment_6.png"):
        _png(out / name)
    assert record["results"][0]["segments"]["lane_change"]["mean_distance"] >= 0   # 15 s at 6 m/s: past it


def test_demo_without_lqr_uses_a_hand_written_policy(monkeypatch):
    import whipple_rl.evaluation.policies as policies
    from whipple_rl.evaluation.demo import choose_policy
    from whipple_rl.evaluation.simple_policy import SteerIntoLeanPolicy

    def broken(name, settings=None):
        raise NotImplementedError("no baseline here")

    monkeypatch.setattr(policies, "load_baseline", broken)
    spec, label, notices = choose_policy("pretrained" if not policies.PRETRAINED_PATH.is_file() else "nonsense")
    assert isinstance(spec, SteerIntoLeanPolicy) and label == "steer-into-lean"
    assert len(notices) == 2 and "LQR baseline is not available" in notices[1]


def test_evaluate_a_run_folder_draws_its_training_curve(tmp_path):
    ckpt = pytest.importorskip("whipple_rl.trainers.checkpoint")
    agent = pytest.importorskip("whipple_rl.trainers.agent")
    run = tmp_path / "prop-0"
    module = agent.deterministic_actor(16, (8,))
    rec = ckpt.deployed_record(module.net.state_dict(), n_obs=16, hidden=(8,), limit=float(np.radians(70)),
                               settings="prop", preset="tiny", steps=100, seed=0, deployed_kind="last_unvalidated",
                               curriculum_complete=False, validation_error=None)
    ckpt.atomic_torch_save(rec, run / ckpt.DEPLOYED_NAME)
    vals = [{"step": 4000 * (i + 1), "part": 1 + i // 2, "mean_error": 0.4 - 0.05 * i} for i in range(6)]
    (run / "summary.json").write_text(json.dumps({"validations": vals}))
    out = tmp_path / "eval"
    assert main(["evaluate", "--policy", str(run), "--paths", "random", "--speeds", "4", "--random-duration", "1",
                 "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    _png(out / "training_prop-0.png")
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["policies"][0]["label"] == "prop-0" and metrics["policies"][0]["settings"] == "prop"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_stops_a_sweep_without_riding_the_rest(tmp_path, session_processes):
    import os
    import signal
    import subprocess
    import time

    # 21 benchmark rides of the LQR in two workers: about a minute on two cores
    cmd = [sys.executable, "-m", "whipple_rl.cli", "evaluate", "--policy", "lqr", "--paths", "benchmark",
           "--workers", "2", "--no-figures", "--no-progress", "--out", str(tmp_path / "ev")]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1"})
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(session_processes(proc.pid)) < 4:   # main, tracker, 2 workers
        time.sleep(0.1)
    time.sleep(2.0)
    stopped = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    waited = time.monotonic() - stopped
    assert proc.returncode == 130 and "whipple-rl evaluate: stopped" in err and "Traceback" not in err, err
    assert waited < 30.0     # the rides under way finish (the slowest, 2 m/s, take seconds); the rest never start
    time.sleep(0.5)
    assert session_processes(proc.pid) == []
    assert not (tmp_path / "ev" / "metrics.json").exists()
