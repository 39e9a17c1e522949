# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     name: python3
#     display_name: Python 3
# ---

# %% [markdown]
# Load a policy, ride it along paths of your own, and plot what happened.
#
# Run it as a script (`python docs/tutorials/01_ride_and_look.py`) or open it as a notebook with
# jupytext. With `WHIPPLE_RL_TUTORIAL_SHORT=1` it rides shorter (that is how the tests run it).
# Figures go to `tutorial-output/01/`.

# %%
import os
from pathlib import Path as FilePath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

SHORT = os.environ.get("WHIPPLE_RL_TUTORIAL_SHORT") == "1"
OUT = FilePath("tutorial-output/01")
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## A policy
#
# A policy is any object that maps the observation vector to the steering set angle (rad) and
# knows its settings and feature names. `load_policy` accepts a policy file, a run folder,
# `"pretrained"` (the agent shipped with the library) or `"lqr"` (the classical baseline). While no
# trained agent is shipped, `"pretrained"` raises `PretrainedNotAvailableError` and we fall back
# to the LQR baseline, which has the same interface.

# %%
from whipple_rl.explain import PretrainedNotAvailableError, load_policy

try:
    policy = load_policy("pretrained")
    name = "pretrained"
except PretrainedNotAvailableError:
    policy = load_policy("lqr")
    name = "lqr"
print(name, policy.settings, len(policy.feature_names), "inputs:", policy.feature_names)

# %% [markdown]
# The policy is a plain function of the observation (numpy in, numpy out). Upright and straight,
# with the path 5 cm to the left (`t_P = 0.05 m` at every preview point), it steers to the *right*
# (negative): a bicycle countersteers, steering right makes it lean left, and the lean carries it
# into the left turn.

# %%
obs = np.zeros(len(policy.feature_names), dtype=np.float32)
names = policy.feature_names
values = {"yaw_x": 1.0,                  # the paper's q': heading along +x (yaw as [cos, sin])
          "theta_F_rate": 4.0 / 0.35,    # the paper's state: 4 m/s on the front wheel of radius 0.35 m
          "speed": 4.0,                  # the path-relative settings (rel, relcurv) observe the speed
          "lateral_offset": -0.05,       # ... and the offset from the path: 5 cm to its right
          **{f"t_P{i}": 0.05 for i in range(5)}}
for feature, value in values.items():
    if feature in names:
        obs[names.index(feature)] = value
print("steering set angle (deg):", np.degrees(float(policy(obs))))

# %% [markdown]
# ## Paths of your own
#
# A path is a chain of elements (`Line`, `Arc` with a signed radius, `LaneChange`) placed in the
# global frame G. Here a straight, a lane change to the left, a right-hand curve and a straight:

# %%
from whipple_rl.paths import Arc, LaneChange, Line, Path, plot_path, random_path

my_path = Path.from_elements([Line(10.0), LaneChange(length=15.0, width=2.0), Arc(radius=-12.0, angle=np.pi / 2),
                              Line(30.0)], start=(0.0, 0.0), heading=0.0)
print(f"length {my_path.length:.1f} m, closed: {my_path.closed}")

# a random path as the curriculum's last part draws them (seeded)
rand_path = random_path(7, part=4)

# %% [markdown]
# ## Ride
#
# `ride` starts at the path's start in the reference configuration (upright, straight) and rides
# to the end of an open path (or once around a closed one, or for `duration` seconds). It returns
# the time series of the ride (one sample per 0.05 s control step) and its metrics.

# %%
from whipple_rl.evaluation import ride

r1 = ride(policy, my_path, speed=4.0)
r2 = ride(policy, rand_path, speed=5.0, duration=8.0 if SHORT else 30.0)
for r in (r1, r2):
    print(f"{r.speed} m/s: {r.steps} steps, mean distance {r.mean_distance:.3f} m, "
          f"max {r.max_distance:.3f} m, failed: {r.failed} {r.failure_reason}")

# %% [markdown]
# ## Look
#
# The result holds the minimal coordinates `q` (n, 10), the contact points `P` and `Q`, the
# distance `t0`, the preview `t_P` and the actions. Plot the trajectory over the path, and roll and
# steer over time:

# %%
fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 4.2))
plot_path(my_path, ax=ax0)
ax0.plot(r1.P[:, 0], r1.P[:, 1], "C3", lw=1, label="P (rear contact)")
ax0.legend(fontsize=8)
ax0.set_title("own path, 4 m/s")
ax1.plot(r1.t, np.degrees(r1.q[:, 3]), label="roll")
ax1.plot(r1.t, np.degrees(r1.q[:, 4]), label="steer")
ax1.plot(r1.t[:-1], np.degrees(r1.action[:-1]), ":", label="steer set")
ax1.set_xlabel("t (s)")
ax1.set_ylabel("angle (deg)")
ax1.legend()
fig.tight_layout()
fig.savefig(OUT / "own_path.png", dpi=100)
plt.close(fig)

# %% [markdown]
# The evaluation package draws the paper's ride figures (fig. 10 and 11) from any ride:

# %%
from whipple_rl.evaluation.figures import plot_ride_over_arclength, plot_trajectory

plot_trajectory(r2, OUT / "random_trajectory.png")
plot_ride_over_arclength(r2, OUT / "random_over_arclength.png")

# %% [markdown]
# ## Once around the benchmark path
#
# The closed benchmark path (329 m: curves, a slalom, a circle, a hard lane change). In the short
# form only its first 60 m (`until_s`).

# %%
from whipple_rl.paths import benchmark_path

bench = ride(policy, benchmark_path(), speed=4.0, until_s=60.0 if SHORT else None)
print(f"benchmark, 4 m/s: mean distance {bench.mean_distance:.3f} m, max {bench.max_distance:.3f} m")
plot_trajectory(bench, OUT / "benchmark_trajectory.png")

# %% [markdown]
# Where does the distance come from? `segment_metrics` splits the ride by the path's named segments
# (slalom, corners, full circle, ...; the straights are `other`): mean and max distance per segment
# and each segment's share of the ride's time and of its summed distance. On a path of your own the
# rows are the element kinds; pass `segments={"name": (element indices), ...}` for your own grouping.

# %%
from whipple_rl.evaluation.figures import plot_distance_by_segment

for row in bench.segment_metrics():
    if row.samples:
        print(f"{row.segment:18s} {100 * row.time_share:5.1f} % of the time, mean {row.mean_distance:.3f} m, "
              f"max {row.max_distance:.3f} m, {100 * row.distance_share:5.1f} % of the summed distance")
plot_distance_by_segment(bench, OUT / "benchmark_by_segment.png")
print([(row.segment, row.samples) for row in r1.segment_metrics()])   # own path: per element kind
print("figures in", OUT)

# %% [markdown]
# The same from the command line: `whipple-rl ride --policy lqr --path benchmark --speed 4 --out ride/`
# (add `--animate` for a GIF).
