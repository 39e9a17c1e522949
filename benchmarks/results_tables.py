"""Markdown tables for docs/results.md from the folder that ``benchmarks/results.sh`` wrote.

    python benchmarks/results_tables.py whipple-rl-results
"""
from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path


def _rows(metrics: dict, path: str, policy: str) -> list[dict]:
    return [r for r in metrics["results"] if r["path"] == path and r["policy"] == policy]


def per_speed_table(metrics: dict, path: str, policies: list[str]) -> str:
    """Speed | per policy: mean distance (m), max distance (m), failures (random: over the rides)."""
    by = {p: defaultdict(list) for p in policies}
    for p in policies:
        for r in _rows(metrics, path, p):
            by[p][r["speed"]].append(r)
    speeds = sorted({v for p in policies for v in by[p]})
    head = "| v (m/s) | " + " | ".join(f"{p}: mean | {p}: max | {p}: failed" for p in policies) + " |"
    sep = "|---" * (1 + 3 * len(policies)) + "|"
    lines = [head, sep]
    for v in speeds:
        cells = [f"{v:g}"]
        for p in policies:
            rs = by[p].get(v, [])
            ok = [r for r in rs if not r["failed"]]
            mean = sum(r["mean_distance"] for r in ok) / len(ok) if ok else float("nan")
            mx = max((r["max_distance"] for r in ok), default=float("nan"))
            nf = sum(r["failed"] for r in rs)
            cells += [f"{mean:.3f}", f"{mx:.3f}", f"{nf}/{len(rs)}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary_table(metrics: dict) -> str:
    lines = ["| policy | path | rides | failed | max over speeds of the mean distance (m) | max distance (m) |",
             "|---|---|---|---|---|---|"]
    for s in metrics["summary"]:
        lines.append(f"| {s['policy']} | {s['path']} | {s['rides']} | {s['failed_rides']} | "
                     f"{s['max_mean_distance']:.3f} (at {s['speed_of_max_mean_distance']:g} m/s) | "
                     f"{s['max_max_distance']:.3f} (at {s['speed_of_max_max_distance']:g} m/s) |")
    return "\n".join(lines)


def shap_table(out: Path, top: int = 8, name: str = "explain") -> str:
    rec = json.loads((out / name / "shap_ranking.json").read_text())
    lines = ["| rank | feature | mean abs SHAP (rad) |", "|---|---|---|"]
    for i, r in enumerate(rec["ranking"][:top], 1):
        lines.append(f"| {i} | {r['feature']} | {r['mean_abs_shap']:.4f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    out = Path((argv or sys.argv[1:] or ["whipple-rl-results"])[0])
    sweep = json.loads((out / "sweep" / "metrics.json").read_text())
    labels = [p["label"] for p in sweep["policies"]]
    print("## Summary\n")
    print(summary_table(sweep))
    for path in sweep["paths"]:
        print(f"\n## {path}\n")
        print(per_speed_table(sweep, path, labels))
    targets = out / "targets" / "metrics.json"
    if targets.exists():
        t = json.loads(targets.read_text())
        print("\n## targets (benchmark)\n")
        print(per_speed_table(t, "benchmark", [p["label"] for p in t["policies"]]))
    for name in ("explain", "explain-prop"):
        if (out / name / "shap_ranking.json").exists():
            print(f"\n## SHAP ({name})\n")
            print(shap_table(out, name=name))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
