"""Sweeps: seed parsing, the steps-to-curriculum-end table and plot, tiny local (and Ray) grids."""
import json

import pytest

from whipple_rl.trainers.sweep import RunSpec, parse_seeds, run_local, tabulate, write_report


def test_parse_seeds():
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("0,2,5") == [0, 2, 5]
    assert parse_seeds("1-2,7") == [1, 2, 7]
    with pytest.raises(ValueError):
        parse_seeds("3-1")
    with pytest.raises(ValueError):
        parse_seeds(",")


def _fake_run(root, settings, seed, end):
    d = root / settings / f"seed{seed}"
    d.mkdir(parents=True)
    (d / "summary.json").write_text(json.dumps({
        "steps": 10, "curriculum_part": 4 if end else 2, "curriculum_complete": end is not None,
        "steps_to_curriculum_end": end}))


def test_table_and_plot(tmp_path):
    _fake_run(tmp_path, "prop", 0, 1000)
    _fake_run(tmp_path, "prop", 1, 3000)
    _fake_run(tmp_path, "alt2", 0, None)
    _fake_run(tmp_path, "alt2", 1, 5000)
    rows = tabulate(tmp_path, ["prop", "alt2", "alt5"], [0, 1])
    prop, alt2, alt5 = rows
    assert prop["runs"] == 2 and prop["completed"] == 2
    assert prop["mean_steps"] == pytest.approx(2000) and prop["std_steps"] == pytest.approx(1000)
    assert alt2["completed"] == 1 and alt2["mean_steps"] == pytest.approx(5000) and alt2["max_part"] == 4
    assert alt5["runs"] == 0 and alt5["mean_steps"] is None
    write_report(tmp_path, rows)
    assert (tmp_path / "sweep.png").stat().st_size > 1000
    assert "| prop | 2 | 2 | 2000 | 1000 | 4 |" in (tmp_path / "sweep.md").read_text()
    assert (tmp_path / "sweep.csv").read_text().splitlines()[1].startswith("prop,2,2,2000.0,1000.0")


TINY = ("--standin-env", "--workers", "1")


def test_local_sweep_two_tiny_runs(tmp_path):
    specs = [RunSpec("prop", k, str(tmp_path / "prop" / f"seed{k}"), 200, "fast", TINY) for k in (0, 1)]
    results = run_local(specs, jobs=2)
    assert [r["returncode"] for r in results] == [0, 0], (tmp_path / "prop" / "seed0" / "train.log").read_text()
    for k in (0, 1):
        s = json.loads((tmp_path / "prop" / f"seed{k}" / "summary.json").read_text())
        assert s["seed"] == k and s["steps"] >= 200
    rows = tabulate(tmp_path, ["prop"], [0, 1])
    assert rows[0]["runs"] == 2 and rows[0]["completed"] == 0


def test_sweep_cli_local(tmp_path, capsys):
    from whipple_rl.cli import main

    rc = main(["sweep", "--settings", "prop,alt1", "--seeds", "0", "--total-steps", "200", "--out", str(tmp_path),
               "--jobs", "2", "--standin-env"])
    assert rc == 0
    assert (tmp_path / "sweep.png").exists() and (tmp_path / "alt1" / "seed0" / "summary.json").exists()
    assert "| alt1 | 1 | 0 |" in capsys.readouterr().out
    assert main(["sweep", "--settings", "nope", "--out", str(tmp_path)]) == 2


def test_ray_sweep_two_tiny_runs(tmp_path):
    """Two tiny runs on a local Ray (Ray is the optional extra [distributed]; skipped without it)."""
    pytest.importorskip("ray")
    from whipple_rl.trainers.sweep import run_ray

    specs = [RunSpec("prop", k, str(tmp_path / "prop" / f"seed{k}"), 200, "fast", TINY) for k in (0, 1)]
    results = run_ray(specs, address=None, cpus_per_run=1)
    assert sorted(r["seed"] for r in results) == [0, 1]
    assert all(r["returncode"] == 0 for r in results)
    assert tabulate(tmp_path, ["prop"], [0, 1])[0]["runs"] == 2


def test_sweep_runs_train_the_paper_recipe_unless_told():
    """The grid reproduces the paper's figure 8: each run is 'whipple-rl train --recipe paper' with its
    settings, unless the sweep's --recipe names another."""
    import argparse

    from whipple_rl.trainers.sweep import add_arguments

    cmd = RunSpec("alt2", 3, "out", 100, "fast").command()
    assert cmd[cmd.index("--recipe") + 1] == "paper" and cmd[cmd.index("--settings") + 1] == "alt2"
    assert RunSpec("rel", 0, "out", 100, "fast", recipe="residual").command()[4:6] == ["--recipe", "residual"]
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert parser.parse_args(["--out", "x"]).recipe == "paper"
