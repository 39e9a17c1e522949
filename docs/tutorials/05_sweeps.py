# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     name: python3
#     display_name: Python 3
# ---

# %% [markdown]
# The paper compares six settings (Table 6), five seeds each, by the learning steps they need to
# complete the curriculum (fig. 8) and by how well the agents ride afterwards (fig. 9). That is a
# grid of 30 training runs: this tutorial runs such a grid locally, tabulates it, evaluates the
# agents together, and shows how to spread the same grid over a Ray cluster.
#
# With `WHIPPLE_RL_TUTORIAL_SHORT=1` the grid is two settings x one seed of 300 steps each (the
# agents learn nothing; the mechanics run). The full form is the paper's whole grid, 30 runs of
# 2 million steps: days of CPU time on a laptop, which is what the Ray section is for; shrink
# `settings`, `seeds` and `total_steps` below to try it. Outputs go to `tutorial-output/05/`.

# %%
import os
import subprocess
import sys
from pathlib import Path as FilePath

SHORT = os.environ.get("WHIPPLE_RL_TUTORIAL_SHORT") == "1"
OUT = FilePath("tutorial-output/05")
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The settings
#
# Each alternative differs from the proposed settings `prop` in one parameter:

# %%
from whipple_rl.settings import SETTINGS

for s in SETTINGS.values():
    print(f"{s.name}: q' {s.yaw_unit_vector!s:5s} preview {s.preview_spacing!s:8s} t0 {s.distance:5s} "
          f"reward {s.reward_shape:8s} chi1 {s.chi1}  n_obs {s.n_obs}")

# %% [markdown]
# ## A grid, locally
#
# From the command line the whole grid is one command; every run is a `whipple-rl train` process
# writing `OUT/<settings>/seed<k>/` (and its `train.log`); a run whose folder holds a checkpoint is
# resumed, so an interrupted sweep continues where it stopped:
#
# ```
# whipple-rl sweep --settings prop,alt1,alt2,alt3,alt4,alt5 --seeds 0-4 --total-steps 2000000 \
#     --out sweeps/paper --jobs 1
# ```
#
# `--jobs` runs that many trainings at a time (each uses two env worker processes by default). The
# same from Python, with `RunSpec` (one run) and `run_local` (a thread pool of processes); `extra`
# passes further `whipple-rl train` options, here one env worker per run:

# %%
from whipple_rl.trainers.sweep import RunSpec, run_local, tabulate, write_report

settings = ["prop", "alt1"] if SHORT else list(SETTINGS)
seeds = [0] if SHORT else [0, 1, 2, 3, 4]
total_steps = 300 if SHORT else 2_000_000
grid = OUT / "grid"
specs = [RunSpec(s, k, str(grid / s / f"seed{k}"), total_steps, "fast", extra=("--workers", "1"))
         for s in settings for k in seeds]
print(" ".join(specs[0].command()[2:]))
results = run_local(specs, jobs=1)
for r in results:
    print(r)

# %% [markdown]
# ## Tabulate
#
# Per setting: the runs found, the runs that completed the curriculum and the mean and standard
# deviation of their learning steps to its end. `write_report` writes `sweep.csv`, `sweep.md` and a
# bar chart `sweep.png`; `whipple-rl sweep --report-only` does the same for a finished grid.

# %%
rows = tabulate(grid, settings, seeds)
write_report(grid, rows)
print((grid / "sweep.md").read_text())
subprocess.run([sys.executable, "-m", "whipple_rl.cli", "sweep", "--settings", ",".join(settings), "--seeds",
                ",".join(map(str, seeds)), "--out", str(grid), "--report-only"], check=True,
               stdout=subprocess.DEVNULL)

# %% [markdown]
# ## Evaluate the grid
#
# Every run folder is a policy. The sweep of tutorial 4 with all seeds of one setting as a group
# gives T(v) over all agents of that setting (fig. 9):

# %%
from whipple_rl.evaluation import aggregate_T, sweep
from whipple_rl.evaluation.figures import plot_T_over_speed

run_dirs = [str(grid / s / f"seed{k}") for s in settings for k in seeds]
labels = [f"{s}-{k}" for s in settings for k in seeds]
ride_rows = sweep(run_dirs, speeds=[4.0] if SHORT else [2.0, 3.0, 4.0, 5.0, 6.0, 7.0], paths=["random"],
                  labels=labels, random_duration=2.0 if SHORT else 30.0, workers=1)
groups = {s: [f"{s}-{k}" for k in seeds] for s in settings}
for s, members in groups.items():
    print(s, [(a.speed, round(a.T, 3), a.failed) for a in aggregate_T(ride_rows, policies=members)])
plot_T_over_speed(ride_rows, OUT / "T_over_speed_settings.png", path_kind="random", groups=groups)

# %% [markdown]
# ## On a Ray cluster
#
# With Ray (`pip install "whipple-rl[distributed]"`) the same grid spreads over a cluster: each run
# becomes a Ray task that asks for two CPUs, so a cluster of 16 nodes with 8 cores trains 64 runs
# at a time. Every node needs the library installed and a shared file system for `--out` (or
# copy the run folders back afterwards).
#
# ```
# # on the head node
# ray start --head --port=6379
# # on each worker node
# ray start --address=HEAD_IP:6379
# # anywhere in the cluster
# whipple-rl sweep --settings prop,alt1,alt2,alt3,alt4,alt5 --seeds 0-4 --total-steps 2000000 \
#     --out /shared/sweeps/paper --backend ray --address auto
# ```
#
# Without `--address` it starts a local Ray instance, which is a convenient way to try it on one
# machine. From Python, `whipple_rl.trainers.sweep.run_ray(specs, address="auto")` takes the same
# `RunSpec` list as `run_local`. This tutorial does not start Ray: in the full form it runs the
# grid through Ray only when the environment variable `WHIPPLE_RL_TUTORIAL_RAY=1` is set.

# %%
if not SHORT and os.environ.get("WHIPPLE_RL_TUTORIAL_RAY") == "1":
    from whipple_rl.trainers.sweep import run_ray

    print(run_ray(specs, address=os.environ.get("RAY_ADDRESS")))
