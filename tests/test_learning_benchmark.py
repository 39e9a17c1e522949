"""The learning benchmark: budgets, the "meets the paper" decision, learning.json, resume.

The reusable logic is in ``whipple_rl.evaluation.learning``; the CLI and the training loop around
it are ``benchmarks/learning.py``, imported here by path (benchmarks/ is not a package).
"""
from __future__ import annotations

import importlib.util
import json
import math
import sys
import time
from pathlib import Path

import pytest

from whipple_rl.evaluation import learning as lb
from whipple_rl.evaluation.learning import (PAPER_MAX_DISTANCE, PAPER_MEAN_DISTANCE, EvaluationPlan, check_budget,
                                            minimum_budget, paper_verdict)

ROOT = Path(__file__).resolve().parent.parent


def _load_cli():
    spec = importlib.util.spec_from_file_location("learning_benchmark_cli", ROOT / "benchmarks" / "learning.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


cli = _load_cli()


def _rows(speeds, mean=0.05, maxd=0.3, failed=(), random_failed=0, n_random=2, overrides=None):
    """Synthetic sweep rows of one agent: benchmark at ``speeds``, ``n_random`` random rides per speed."""
    overrides = overrides or {}
    rows = []
    for v in speeds:
        m, x = overrides.get(v, (mean, maxd))
        rows.append({"path": "benchmark", "speed": v, "policy": "a", "mean_distance": m, "max_distance": x,
                     "failed": v in failed, "failure_reason": "roll" if v in failed else ""})
    k = 0
    for v in speeds:
        for _ in range(n_random):
            rows.append({"path": "random", "speed": v, "policy": "a", "mean_distance": 0.02, "max_distance": 0.2,
                         "failed": k < random_failed})
            k += 1
    return rows


# -- the decision ------------------------------------------------------------------------------
def test_paper_thresholds_are_the_papers():
    assert PAPER_MEAN_DISTANCE == 0.09 and PAPER_MAX_DISTANCE == 0.69
    assert len(lb.PAPER_SPEEDS) == 21 and lb.PAPER_SPEEDS[0] == 2.0 and lb.PAPER_SPEEDS[-1] == 7.0


def test_an_agent_within_every_threshold_meets_the_paper():
    v = paper_verdict(_rows(lb.PAPER_SPEEDS, overrides={7.0: (0.09, 0.69)}))   # on the limits counts as met
    assert v.meets and v.misses == () and v.worst_mean_distance == 0.09 and v.worst_max_distance == 0.69


@pytest.mark.parametrize("rows, miss", [
    (_rows(lb.PAPER_SPEEDS, overrides={7.0: (0.0901, 0.5)}), "7 m/s: mean distance 0.0901"),
    (_rows(lb.PAPER_SPEEDS, overrides={2.25: (0.02, 0.691)}), "2.25 m/s: max distance 0.6910"),
    (_rows(lb.PAPER_SPEEDS, failed=(2.0,)), "2 m/s: failed (roll)"),
    (_rows(lb.PAPER_SPEEDS[:-1]), "7 m/s: no benchmark ride"),
    (_rows(lb.PAPER_SPEEDS, random_failed=1), "random paths: 1 of 42 rides failed"),
    (_rows(lb.PAPER_SPEEDS, n_random=0), "no random-path rides"),
])
def test_one_miss_anywhere_fails_the_paper(rows, miss):
    v = paper_verdict(rows)
    assert not v.meets
    assert any(m.startswith(miss) for m in v.misses), v.misses


def test_a_failed_ride_is_not_judged_on_its_distances_and_random_rows_can_be_left_out():
    v = paper_verdict(_rows([7.0], mean=5.0, maxd=9.0, failed=(7.0,), n_random=0), speeds=[7.0], need_random=False)
    assert v.misses == ("7 m/s: failed (roll)",) and v.benchmark_failures == 1
    assert paper_verdict(_rows([7.0], n_random=0), speeds=[7.0], need_random=False).meets


# -- budgets ------------------------------------------------------------------------------------
def test_minimum_budget_and_refusals():
    steps, seconds = minimum_budget(5000, 4000, 0.25, 10, 600)
    assert steps == 9000 and seconds > 0
    check_budget(None, 9000, 5000, 4000, 0.25, 10, 600)
    check_budget(seconds / 60.0, None, 5000, 4000, 0.25, 10, 600)
    with pytest.raises(ValueError, match="9000 learning steps"):
        check_budget(None, 8999, 5000, 4000, 0.25, 10, 600)
    with pytest.raises(ValueError, match="cannot be met"):
        check_budget(0.99 * seconds / 60.0, None, 5000, 4000, 0.25, 10, 600)
    with pytest.raises(ValueError, match="exactly one budget"):
        check_budget(1.0, 9000, 5000, 4000, 0.25, 10, 600)
    # more validation rides need more time
    assert minimum_budget(5000, 4000, 0.25, 20, 600)[1] > seconds


@pytest.mark.parametrize("argv, message", [
    (["--steps", "6000"], "--steps 6000 cannot be met"),
    (["--minutes", "0.05"], "--minutes 0.05 cannot be met"),
    (["--steps", "6000", "--preset-arg", "init_random_frames=1000"], None),   # 1000 + 4000 <= 6000: accepted
    (["--steps", "20000", "--settings", "nope"], "valid settings: prop"),
    (["--steps", "20000", "--preset", "nope"], "choose one of: paper, fast"),
    (["--steps", "20000", "--train-arg", "bogus=1"], "valid fields: checkpoint_every"),
    (["--steps", "20000", "--train-arg", "seed=3"], "use --seeds"),
    (["--steps", "20000", "--seeds", "0,0"], "distinct"),
    (["--steps", "20000", "--baseline", "nosuch"], "unknown policy 'nosuch'"),
    (["--steps", "20000", "--randomize", "nosuch"], "--randomize must be none, default"),
    (["--steps", "20000", "--train-arg", "randomization=1"], "use --randomize"),
])
def test_bad_input_is_refused_before_training(tmp_path, monkeypatch, capsys, argv, message):
    def no_training(*a, **k):
        raise AssertionError("training started")

    monkeypatch.setattr(cli, "train_seed", no_training)
    out = tmp_path / "lb"
    argv = argv + ["--out", str(out)]
    if message is None:   # accepted: reaches training (stopped here by the fake)
        with pytest.raises(AssertionError, match="training started"):
            cli.main(argv)
        return
    assert cli.main(argv) == cli.EXIT_BAD_INPUT
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_overrides_parse_json_values():
    from whipple_rl.trainers.presets import Preset

    got = cli.parse_overrides(["utd=0.5", "hidden=[64,64]", "collector=thread"], Preset, "--preset-arg")
    assert got == {"utd": 0.5, "hidden": (64, 64), "collector": "thread"}
    with pytest.raises(ValueError, match="KEY=VALUE"):
        cli.parse_overrides(["utd"], Preset, "--preset-arg")
    assert cli.parse_seeds("0:3") == [0, 1, 2] and cli.parse_seeds("4,1") == [4, 1]


# -- resume --------------------------------------------------------------------------------------
def _fake_run(folder: Path, steps=20_000, wall=600.0, status="done", checkpoint=True, validations=None, end=None):
    folder.mkdir(parents=True, exist_ok=True)
    if checkpoint:
        (folder / "checkpoint.pt").write_bytes(b"not read by these tests")
    summary = {"status": status, "settings": "prop", "preset": "fast", "seed": 0, "steps": steps,
               "updates": steps // 4, "wall_seconds": wall, "curriculum_complete": end is not None,
               "curriculum_part": 4 if end is not None else 2, "steps_to_curriculum_end": end,
               "env_steps_per_s": 40.0, "updates_per_s": 10.0,
               "profile_seconds": {"updates": 1.0, "validation": 2.0, "waiting_for_env": 0.5},
               "deployed": {"deployed_kind": "curriculum_complete", "steps": steps, "validation_error": 0.02,
                            "curriculum_complete": True},
               "validations": validations or []}
    (folder / "summary.json").write_text(json.dumps(summary))
    return summary


def test_run_state_new_resume_finished(tmp_path):
    assert cli.run_state(tmp_path / "none", {"steps": 10}) == "new"
    _fake_run(tmp_path / "a", steps=20_000, wall=600.0)
    assert cli.run_state(tmp_path / "a", {"steps": 20_000}) == "finished"
    assert cli.run_state(tmp_path / "a", {"steps": 30_000}) == "resume"        # a larger budget goes on
    assert cli.run_state(tmp_path / "a", {"minutes": 10}) == "finished"
    assert cli.run_state(tmp_path / "a", {"minutes": 10.5}) == "resume"
    assert cli.run_state(tmp_path / "a", {"minutes": 10.5, "max_steps": 20_000}) == "finished"   # step cap
    _fake_run(tmp_path / "b", steps=100, status="nan_loss", checkpoint=False)
    assert cli.run_state(tmp_path / "b", {"steps": 20_000}) == "finished"
    _fake_run(tmp_path / "c", steps=100, status="running", checkpoint=False)   # killed before a checkpoint
    assert cli.run_state(tmp_path / "c", {"steps": 20_000}) == "new"


class _Args:
    settings, standin_env, max_steps, no_save_buffer, keep_validated, no_progress, command = (
        "prop", False, 10**8, False, False, True, "test")


def test_finished_seeds_are_skipped_and_an_unfinished_one_resumes(tmp_path, monkeypatch):
    from whipple_rl.trainers import trainer as trainer_module
    from whipple_rl.trainers.presets import PRESETS

    calls = []

    def fake_train(cfg, callbacks=None):
        calls.append(cfg)
        s = _fake_run(Path(cfg.out_dir), steps=cfg.total_steps)
        return trainer_module.TrainResult("done", 0, s)

    monkeypatch.setattr(trainer_module, "train", fake_train)
    _fake_run(tmp_path / "done", steps=20_000)
    assert cli.train_seed(_Args(), 0, PRESETS["fast"], {}, {"steps": 20_000}, tmp_path / "done") == "finished"
    assert calls == []
    _fake_run(tmp_path / "half", steps=10_000, status="running")
    cli.train_seed(_Args(), 1, PRESETS["fast"], {}, {"steps": 20_000}, tmp_path / "half")
    assert len(calls) == 1 and calls[0].resume and calls[0].seed == 1 and calls[0].total_steps == 20_000
    assert calls[0].save_buffer
    cli.train_seed(_Args(), 2, PRESETS["fast"], {"min_gap": 3000}, {"steps": 20_000}, tmp_path / "fresh")
    assert not calls[1].resume and calls[1].min_gap == 3000
    # the same folder with other trainer options is refused
    _fake_run(tmp_path / "fresh", steps=10_000, status="running")
    with pytest.raises(ValueError, match="train_args"):
        cli.train_seed(_Args(), 2, PRESETS["fast"], {"min_gap": 2000}, {"steps": 20_000}, tmp_path / "fresh")


def test_each_compiled_seed_starts_with_an_empty_compile_cache(tmp_path, monkeypatch):
    """Seeds train in one process and PyTorch compiles at most 8 graphs of the loss per process, so
    each seed that compiles its update clears the earlier seeds' graphs first (a ninth seed would
    otherwise update eagerly); a seed that does not compile leaves the cache alone."""
    import torch

    from whipple_rl.trainers import trainer as trainer_module
    from whipple_rl.trainers.presets import PRESETS

    events = []
    monkeypatch.setattr(torch.compiler, "reset", lambda: events.append("reset"))

    def fake_train(cfg, callbacks=None):
        events.append(f"train {cfg.seed}")
        return trainer_module.TrainResult("done", 0, _fake_run(Path(cfg.out_dir), steps=cfg.total_steps))

    monkeypatch.setattr(trainer_module, "train", fake_train)
    for seed in (0, 1):
        cli.train_seed(_Args(), seed, PRESETS["fast"], {"compile_update": True}, {"steps": 20_000},
                       tmp_path / f"c{seed}")
    cli.train_seed(_Args(), 2, PRESETS["fast"], {}, {"steps": 20_000}, tmp_path / "eager")
    assert events == ["reset", "train 0", "reset", "train 1", "train 2"]


def test_a_run_stopped_before_its_budget_stops_the_benchmark(tmp_path, monkeypatch):
    from whipple_rl.trainers import trainer as trainer_module
    from whipple_rl.trainers.presets import PRESETS

    def interrupted(cfg, callbacks=None):
        return trainer_module.TrainResult("interrupted", 0, _fake_run(Path(cfg.out_dir), steps=500, wall=30.0,
                                                                      status="interrupted"))

    monkeypatch.setattr(trainer_module, "train", interrupted)
    with pytest.raises(cli.BenchmarkInterrupted, match="run the same command again"):
        cli.train_seed(_Args(), 0, PRESETS["fast"], {}, {"minutes": 5, "max_steps": 10**6}, tmp_path / "r")


def test_seeds_train_whipple_rl_trains_default_recipe_unless_told(tmp_path, monkeypatch):
    """Without --recipe the seeds train the residual recipe (relcurv, 20 deg, LayerNorm critics, the
    helper); --recipe paper trains prop alone; --settings and --train-arg override the recipe."""
    from whipple_rl.trainers import trainer as trainer_module

    seen = []

    def fake_train(cfg, callbacks=None):
        seen.append(cfg)
        return trainer_module.TrainResult("done", 0, _fake_run(Path(cfg.out_dir), steps=cfg.total_steps))

    monkeypatch.setattr(trainer_module, "train", fake_train)
    assert cli.main(["--seeds", "0", "--steps", "20000", "--no-eval", "--out", str(tmp_path / "a")]) == 0
    cfg = seen[-1]
    assert (cfg.settings, cfg.residual_lqr_deg, cfg.preset.critic_layer_norm, cfg.val_helper) == \
        ("relcurv", 20.0, True, True)
    assert (tmp_path / "a" / "relcurv-fast-s0").is_dir()
    assert cli.main(["--recipe", "paper", "--seeds", "0", "--steps", "20000", "--no-eval",
                     "--out", str(tmp_path / "b")]) == 0
    cfg = seen[-1]
    assert (cfg.settings, cfg.residual_lqr_deg, cfg.preset.critic_layer_norm, cfg.val_helper) == \
        ("prop", None, False, False)
    assert cli.main(["--settings", "rel", "--train-arg", "residual_lqr_deg=10", "--seeds", "0", "--steps",
                     "20000", "--no-eval", "--out", str(tmp_path / "c")]) == 0
    assert (seen[-1].settings, seen[-1].residual_lqr_deg) == ("rel", 10)
    assert cli.main(["--recipe", "nope", "--seeds", "0", "--steps", "20000", "--out", str(tmp_path / "d")]) == 2


def test_randomize_reaches_the_trainer_and_the_run_record(tmp_path, monkeypatch):
    """--randomize default trains on the named ranges (recorded as plain fields in the run's
    benchmark.json and learning.json's config); without it the rides stay nominal."""
    from whipple_rl.trainers import trainer as trainer_module
    from whipple_rl.trainers.randomization import PRESETS as RANGES

    seen = []

    def fake_train(cfg, callbacks=None):
        seen.append(cfg)
        return trainer_module.TrainResult("done", 0, _fake_run(Path(cfg.out_dir), steps=cfg.total_steps))

    monkeypatch.setattr(trainer_module, "train", fake_train)
    base = ["--seeds", "0", "--steps", "20000", "--no-eval"]
    assert cli.main(base + ["--randomize", "default", "--out", str(tmp_path / "a")]) == 0
    assert seen[-1].randomization == RANGES["default"]
    record = json.loads((tmp_path / "a" / "relcurv-fast-s0" / cli.RUN_RECORD).read_text())
    assert record["train_args"]["randomization"]["mass_factor"] == list(RANGES["default"].mass_factor)
    # the saved record matches the one a resume builds (the same --randomize continues the run)
    resumed = {**record, "train_args": {**record["train_args"],
                                        **cli.plain_train_args({"randomization": RANGES["default"]})}}
    cli.check_run_record(tmp_path / "a" / "relcurv-fast-s0", resumed)
    with pytest.raises(ValueError, match="train_args"):   # other ranges do not
        cli.check_run_record(tmp_path / "a" / "relcurv-fast-s0",
                             {**record, "train_args": cli.plain_train_args({"randomization": RANGES["bicycle-drive"]})})
    assert cli.main(base + ["--out", str(tmp_path / "b")]) == 0
    assert seen[-1].randomization is None
    assert "randomization" not in json.loads((tmp_path / "b" / "relcurv-fast-s0" / cli.RUN_RECORD).read_text())[
        "train_args"]


def test_minutes_budget_callback():
    class T:
        stop_requested = False
        t = 0.0
        steps = 123

        def wall_seconds(self):
            return self.t

    cb, tr = cli.stop_after(60.0), T()
    tr.t = 59.9
    cb(tr)
    assert not tr.stop_requested
    tr.t = 60.0
    cb(tr)
    assert tr.stop_requested


# -- learning.json from a fake run folder ------------------------------------------------------------
def _tiny_policy(path: Path, steps: int) -> None:
    from whipple_rl.explain import export_policy
    from whipple_rl.trainers.agent import deterministic_actor

    export_policy(deterministic_actor(16, (8, 8)), "prop", path, {"steps": steps, "seed": 0})


def test_learning_json_from_a_fake_run_folder(tmp_path, monkeypatch):
    plan = EvaluationPlan(name="t", speeds=(2.0, 7.0), random_rides=2)
    run = tmp_path / "prop-fast-s0"
    vals = [{"step": 6000, "part": 1, "mean_error": 0.2, "success": False},
            {"step": 12_000, "part": 4, "mean_error": 0.01, "success": True},
            {"step": 18_000, "part": 4, "mean_error": 0.005, "success": True, "wall_seconds": 570.0}]
    _fake_run(run, steps=20_000, wall=600.0, validations=vals, end=12_000)
    _tiny_policy(run / "policy.pt", 18_000)
    (run / "validated").mkdir()
    for step in (12_000, 18_000):
        (run / "validated" / f"step-{step:09d}.pt").write_bytes(b"x")
    ridden = []

    def fake_evaluate(policy, label, plan_, paths=("benchmark", "random"), speeds=None, settings=None,
                      workers=None, progress=False):
        ridden.append((Path(policy).name, tuple(speeds or plan_.speeds), tuple(paths)))
        name = Path(policy).name
        good = name in ("policy.pt", "step-000018000.pt")
        return _rows(list(speeds or plan_.speeds), mean=0.05 if good else 0.2, n_random=plan_.random_rides)

    def fake_sweep(policies, speeds, paths, labels=None, workers=None, **kw):   # the screening rides
        rows = []
        for p, label in zip(policies, labels):
            rows += [dict(r, policy=label) for r in fake_evaluate(p, label, plan, paths, speeds)]
        return rows

    monkeypatch.setattr(lb, "evaluate_policy", fake_evaluate)
    monkeypatch.setattr("whipple_rl.evaluation.sweeps.sweep", fake_sweep)
    evaluation = cli.evaluate_seed(run, 0, plan, keep_validated=True, workers=1)
    # the snapshot at step 12 000 fails the screen at 2 and 7 m/s; the one at 18 000 passes it and the whole plan
    assert evaluation["first_meeting"] == {"source": "validated", "step": 18_000,
                                           "file": str(run / "validated" / "step-000018000.pt")}
    assert ("step-000012000.pt", (2.0, 7.0), ("benchmark",)) in ridden
    assert ("step-000018000.pt", (2.0, 7.0), ("benchmark", "random")) in ridden
    rec = lb.run_record(run, evaluation, plan, {"steps": 20_000})
    assert rec["curriculum_end"] == {"steps": 12_000, "minutes": pytest.approx(12_000 * 600.0 / 20_000 / 60),
                                     "minutes_approximate": True}
    assert rec["first_meeting_paper"]["minutes"] == pytest.approx(9.5)   # the validation's own wall time
    assert rec["first_meeting_paper"]["minutes_approximate"] is False
    dep = rec["deployed"]
    assert dep["steps"] == 18_000 and dep["meets_paper"] is True and dep["random_failures"] == 0
    assert [p["speed"] for p in dep["T_benchmark"]] == [2.0, 7.0] and dep["random_rides"] == 4
    assert rec["updates_per_s"] == 10.0 and rec["env_steps_per_s_run"] == pytest.approx(20_000 / 600.0, abs=1e-3)
    assert rec["validation_curve"]["minutes"][0] == pytest.approx(6000 * 600.0 / 20_000 / 60)
    baseline = {"label": "lqr", "T_benchmark": dep["T_benchmark"], "T_random": dep["T_random"]}
    cli.write_results(tmp_path, [rec], plan, {"seeds": [0]}, baseline)
    data = json.loads((tmp_path / "learning.json").read_text())
    assert data["summary"] == {"seeds": 1, "seeds_meeting_paper": 1, "seeds_curriculum_complete": 1}
    assert data["thresholds"]["benchmark_mean_distance_m"] == 0.09 and data["seeds"][0]["seed"] == 0
    table = (tmp_path / "learning.md").read_text().splitlines()
    assert len(table) == 3 and table[2].startswith("| 0 | 20,000 steps, 10.0 min | 12,000 (~6.0 min) | "
                                                   "18,000 (9.5 min) (validated) | 0.050 / 0.300 | 0/2, 0/4 |")
    for png in ("T_benchmark.png", "T_random.png", "validation_minutes.png"):
        assert (tmp_path / png).stat().st_size > 1000
    # a second evaluation rides nothing: the cache in the run folder answers
    ridden.clear()
    again = cli.evaluate_seed(run, 0, plan, keep_validated=True, workers=1)
    assert ridden == [] and again["first_meeting"] == evaluation["first_meeting"]


def test_without_snapshots_a_deployed_agent_at_the_papers_level_is_an_upper_bound(tmp_path, monkeypatch):
    plan = EvaluationPlan(name="t", speeds=(7.0,), random_rides=1)
    run = tmp_path / "r"
    _fake_run(run, steps=5000, end=4000)
    _tiny_policy(run / "policy.pt", 4000)
    monkeypatch.setattr(lb, "evaluate_policy", lambda *a, **k: _rows([7.0], n_random=1))
    ev = cli.evaluate_seed(run, 0, plan, keep_validated=False, workers=1)
    assert ev["first_meeting"]["source"] == "deployed" and ev["first_meeting"]["step"] == 4000


def test_symmetrize_rides_the_mirror_symmetrised_agent_and_the_baseline_as_it_is(tmp_path, monkeypatch):
    from whipple_rl.evaluation.symmetry import MirrorSymmetricPolicy

    _tiny_policy(tmp_path / "p.pt", 10)
    seen = []

    def fake_sweep(policies, speeds, paths, **kw):
        seen.append(policies)
        return []

    monkeypatch.setattr("whipple_rl.evaluation.sweeps.sweep", fake_sweep)
    plan = EvaluationPlan.quick(symmetrize=True)
    lb.evaluate_policy(str(tmp_path / "p.pt"), "a", plan)
    lb.evaluate_policy("lqr", "lqr", plan, symmetrize=False)
    assert isinstance(seen[0][0], MirrorSymmetricPolicy) and seen[1] == ["lqr"]
    assert plan.as_dict()["symmetrize"] is True and EvaluationPlan.quick().as_dict() != plan.as_dict()


# -- end to end ---------------------------------------------------------------------------------------
TINY = ["--preset-arg", "hidden=[16,16]", "--preset-arg", "batch_size=32", "--preset-arg", "init_random_frames=200",
        "--preset-arg", "workers=1", "--preset-arg", 'collector="parallel"', "--preset-arg", "frames_per_batch=50",
        "--preset-arg", "buffer_size=5000", "--train-arg", "n_max=200", "--train-arg", "min_gap=200",
        "--train-arg", "val_rides=2", "--train-arg", "val_ride_steps=40", "--train-arg", "n_dec=300",
        "--train-arg", 'env_kwargs={"max_steps": 200}', "--train-arg", "checkpoint_every=200",
        "--train-arg", "log_every=200"]


@pytest.mark.slow
def test_end_to_end_tiny_run_and_resume(tmp_path, capsys):
    """Stand-in env training (the trainer's test seam), then real rides of its agent (quick plan)."""
    out = tmp_path / "lb"
    base = ["--standin-env", "--seeds", "0", "--quick", "--out", str(out), "--baseline", "none",
            "--eval-workers", "1", "--no-progress"] + TINY
    t0 = time.perf_counter()
    assert cli.main(base + ["--steps", "400"]) == 0
    first = json.loads((out / "learning.json").read_text())["seeds"][0]
    assert first["steps"] == 400 and first["budget"] == {"steps": 400}
    assert len(first["deployed"]["T_benchmark"]) == 3 and first["deployed"]["random_rides"] == 3
    assert all(math.isfinite(p["mean_distance"]) for p in first["deployed"]["T_benchmark"])
    assert cli.main(base + ["--steps", "400"]) == 0          # finished: skipped
    assert "budget spent, not training" in capsys.readouterr().out
    assert cli.main(base + ["--steps", "600"]) == 0          # a larger budget resumes the run
    assert json.loads((out / "learning.json").read_text())["seeds"][0]["steps"] == 600
    assert time.perf_counter() - t0 < 300


@pytest.mark.slow
def test_end_to_end_minutes_budget_stops_the_run_and_counts_it_finished(tmp_path, capsys):
    out = tmp_path / "lb"
    argv = ["--standin-env", "--seeds", "0", "--minutes", "0.1", "--out", str(out), "--no-eval", "--no-progress",
            "--no-save-buffer"] + TINY
    assert cli.main(argv) == 0
    s = json.loads((out / "prop-fast-s0" / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["wall_seconds"] >= 6.0 and 0 < s["steps"] < cli.DEFAULT_MAX_STEPS
    assert "run time budget (0.1 min) spent" in capsys.readouterr().out
    assert cli.main(argv) == 0
    assert "budget spent, not training" in capsys.readouterr().out


def test_sigterm_while_agents_are_ridden_stops_the_benchmark_like_ctrl_c(tmp_path, monkeypatch, capsys):
    """Outside training (where the trainer handles SIGTERM itself) a SIGTERM raises KeyboardInterrupt
    in the benchmark's loop: it stops with exit code 130 and the resume hint instead of dying, and the
    process's own SIGTERM handler is back afterwards."""
    import os
    import signal

    ridden = []

    def fake_evaluate(run_dir, seed, plan, keep_validated, workers):
        ridden.append(seed)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(3.0)   # the signal arrives during this wait
        raise AssertionError("SIGTERM did not stop the evaluation")

    monkeypatch.setattr(cli, "train_seed", lambda *a, **k: "finished")
    monkeypatch.setattr(cli, "evaluate_seed", fake_evaluate)
    caught = []

    def ours(*args):   # without the benchmark's own handling the signal would end up here
        caught.append(args)

    before = signal.signal(signal.SIGTERM, ours)
    try:
        rc = cli.main(["--seeds", "0,1", "--steps", "20000", "--out", str(tmp_path / "lb"), "--baseline", "none"])
        after = signal.getsignal(signal.SIGTERM)
    finally:
        signal.signal(signal.SIGTERM, before)
    assert rc == cli.EXIT_INTERRUPTED and ridden == [0] and caught == []
    assert "run the same command again to resume" in capsys.readouterr().out
    assert after is ours
