"""Figures from synthetic data: files are written and the training log reader reads both formats."""
import json

import numpy as np
import pytest

from whipple_rl.evaluation.figures import (plot_distances_over_speed, plot_segments_over_speed, plot_T_over_speed,
                                           plot_training, read_training_log)


def _rows():
    rows = []
    for policy in ("a", "b"):
        for v in np.arange(2.0, 7.01, 0.5):
            rows.append({"path": "benchmark", "speed": float(v), "policy": policy,
                         "mean_distance": 0.05 + 0.01 * v, "max_distance": 0.3 + 0.05 * v,
                         "failed": policy == "b" and v < 2.6})
    return rows


def test_sweep_figures(tmp_path):
    p1 = plot_T_over_speed(_rows(), tmp_path / "T.png", path_kind="benchmark")
    p2 = plot_T_over_speed(_rows(), tmp_path / "T_all.png", groups={"both": ["a", "b"]})
    p3 = plot_distances_over_speed(_rows(), tmp_path / "d.png", policy="b")
    for p in (p1, p2, p3):
        assert p.is_file() and p.read_bytes()[:4] == b"\x89PNG"


def test_segments_over_speed(tmp_path):
    rows = _rows()
    for r in rows:
        r["segments"] = {"slalom": {"mean_distance": 0.02 * r["speed"]},
                         "other": {"mean_distance": None if r["failed"] else 0.01}}   # None: not reached (JSON)
    p = plot_segments_over_speed(rows, tmp_path / "seg.png", policy="b")
    assert p.is_file() and p.read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match="per-segment"):
        plot_segments_over_speed(_rows(), tmp_path / "none.png")        # rows without segments
    with pytest.raises(ValueError, match="'c'"):
        plot_segments_over_speed(rows, tmp_path / "none.png", policy="c")


def test_training_log_from_summary(tmp_path):
    vals = [{"step": 4000 * (i + 1), "part": 1 + i // 3, "mean_error": 0.5 / (i + 1), "errors": [], "success": False}
            for i in range(9)]
    (tmp_path / "summary.json").write_text(json.dumps({"validations": vals}))
    log = read_training_log(tmp_path)
    np.testing.assert_allclose(log["step"], [v["step"] for v in vals])
    np.testing.assert_allclose(log["validation_error"], [v["mean_error"] for v in vals])
    np.testing.assert_allclose(log["part"], [v["part"] for v in vals])
    assert plot_training(tmp_path, tmp_path / "train.png").is_file()


def test_training_log_from_csv(tmp_path):
    scalars = tmp_path / "logs" / "train" / "scalars"
    (scalars / "validation").mkdir(parents=True)
    (scalars / "curriculum").mkdir(parents=True)
    (scalars / "validation" / "mean_error.csv").write_text("100,0.5\n200,0.3\n300,0.1\n")
    (scalars / "curriculum" / "part.csv").write_text("100,1\n300,2\n")
    log = read_training_log(tmp_path)
    np.testing.assert_allclose(log["validation_error"], [0.5, 0.3, 0.1])
    np.testing.assert_allclose(log["part"], [1, 1, 2])


def test_training_log_missing(tmp_path):
    with pytest.raises(FileNotFoundError, match="validations"):
        read_training_log(tmp_path)
