"""Draws docs/img/readme_benchmark_ride.png: one ride around the benchmark path at 4 m/s.

Run from the repository root: ``python docs/tutorials/_readme_figure.py``. It uses the shipped agent
("pretrained") when there is one, else the LQR baseline, and the evaluation package's own figure
(the same as ``whipple-rl ride --policy lqr --path benchmark --speed 4``).
"""
from __future__ import annotations

from pathlib import Path as FilePath

from whipple_rl.evaluation import ride
from whipple_rl.evaluation.figures import plot_trajectory
from whipple_rl.explain import PretrainedNotAvailableError, load_policy
from whipple_rl.paths import benchmark_path

OUT = FilePath(__file__).resolve().parents[1] / "img" / "readme_benchmark_ride.png"


def main(out: FilePath = OUT) -> FilePath:
    try:
        policy, name = load_policy("pretrained"), "shipped agent"
    except PretrainedNotAvailableError:
        policy, name = load_policy("lqr"), "LQR baseline"
    r = ride(policy, benchmark_path(), speed=4.0)
    title = (f"{name} once around the benchmark path, 4 m/s: "
             f"mean {100 * r.mean_distance:.1f} cm, max {100 * r.max_distance:.1f} cm")
    return plot_trajectory(r, out, title=title)


if __name__ == "__main__":
    print(main())
