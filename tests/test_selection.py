"""Ranking candidate agents (whipple_rl.evaluation.selection, whipple-rl select)."""
import json

import pytest

from whipple_rl.cli import main
from whipple_rl.evaluation.selection import CandidateScore, candidate_files, rank_candidates, score_rows


def _row(policy, mean, mx, failed=False):
    return {"policy": policy, "mean_distance": mean, "max_distance": mx, "failed": failed}


def test_score_rows_ranks_failures_then_worst_mean_then_worst_max():
    rows = [_row("a", 0.05, 0.3), _row("a", 0.20, 0.5),            # worst mean 0.20
            _row("b", 0.10, 0.9), _row("b", 0.12, 0.4),            # worst mean 0.12 -> best
            _row("c", 0.01, 0.1), _row("c", 0.02, 3.6, True),      # a failure ranks last
            _row("d", 0.12, 0.8), _row("d", 0.11, 0.2)]            # ties b on the mean, smaller max
    scores = score_rows(rows)
    assert [s.policy for s in scores] == ["d", "b", "a", "c"]
    assert scores[0] == CandidateScore("d", 2, 0, 0.12, 0.8, pytest.approx(0.115))
    assert scores[-1].failures == 1


def test_candidate_files_expands_snapshot_folders(tmp_path):
    (tmp_path / "validated").mkdir()
    for n in (3, 1, 2):
        (tmp_path / "validated" / f"step-{n:09d}.pt").write_bytes(b"")
    files = candidate_files([tmp_path / "validated", "lqr"])
    assert [f.rsplit("/", 1)[-1] for f in files[:3]] == [f"step-{n:09d}.pt" for n in (1, 2, 3)]
    assert files[3] == "lqr"
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no candidate"):
        candidate_files([tmp_path / "empty"])


def test_rank_candidates_rides_each_candidate_on_the_same_paths():
    scores, rows = rank_candidates(["lqr", "pretrained"], speeds="4", random_duration=4.0, workers=1,
                                   progress=False)
    assert {s.policy for s in scores} == {"lqr", "pretrained"}
    assert len(rows) == 2 and rows[0]["path_seed"] == rows[1]["path_seed"] == 1000
    assert all(s.rides == 1 and s.failures == 0 for s in scores)
    with pytest.raises(ValueError):
        rank_candidates(["lqr", "lqr"])


def test_cli_select_writes_ranking(tmp_path, capsys):
    code = main(["select", "lqr", "pretrained", "--speeds", "4", "--random-duration", "3", "--workers", "1",
                 "--out", str(tmp_path), "--no-progress"])
    assert code == 0
    out = json.loads((tmp_path / "selection.json").read_text())
    assert out["best"] in ("lqr", "pretrained") and len(out["ranking"]) == 2
    assert "best: " in capsys.readouterr().out
    assert main(["select", str(tmp_path / "nothing-here.pt"), "--out", str(tmp_path)]) == 2
