# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     name: python3
#     display_name: Python 3
# ---

# %% [markdown]
# Train a SAC agent with the paper's four-part curriculum, look at its logs in TensorBoard, and
# resume the run.
#
# This tutorial trains the paper's method (`--recipe paper`: the `prop` settings, the agent steering
# alone); a run of it that completes the curriculum takes on the order of a million learning steps
# (hours on a laptop). The default recipe of `whipple-rl train` (a residual agent on top of the LQR,
# docs/training.md) completes it in tens of thousands. With `WHIPPLE_RL_TUTORIAL_SHORT=1` this tutorial trains a few hundred steps with a
# shrunk preset and a shortened validation rule, so that every mechanism (validation, logs,
# checkpoint, resume) runs once. The full form trains 200 000 steps, resumes to 400 000 (about an hour on
# two cores) and is a start, not the end, of a curriculum. Outputs go to `tutorial-output/03/`.
#
# The same from the command line:
#
# ```
# whipple-rl train --recipe paper --seed 0 --total-steps 2000000 --out runs/prop-0
# tensorboard --logdir runs/prop-0/logs
# whipple-rl train --recipe paper --seed 0 --total-steps 3000000 --out runs/prop-0 --resume
# ```

# %%
import json
import os
import shutil
from pathlib import Path as FilePath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

SHORT = os.environ.get("WHIPPLE_RL_TUTORIAL_SHORT") == "1"
OUT = FilePath("tutorial-output/03")
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The curriculum (paper Table 5)
#
# The reset ranges grow in four parts: part 1 rides at 4 m/s on gentle paths, parts 2 to 4 at
# 2 to 7 m/s on ever tighter curves and sharper lane changes. `ResetRanges.for_part(k)` holds them:

# %%
from whipple_rl.envs import ResetRanges

for k in (1, 2, 3, 4):
    r = ResetRanges.for_part(k)
    p = r.path
    print(f"part {k}: speed {r.speed} m/s, |R| {p.arc_radius} m, L_P {p.lane_length} m, |W_P| {p.lane_width} m")

# %% [markdown]
# The `Curriculum` object decides which ranges to use at each learning step. After a fully
# successful validation (every validation ride's error e_i <= 0.2 m / 3.5 m) in part k it widens
# the ranges linearly to part k + 1 over `n_dec` steps; a successful validation in part 4 ends the
# curriculum. Fed with made-up validation results:

# %%
from whipple_rl.trainers.curriculum import Curriculum

cur = Curriculum(n_dec=10_000)
events = {20_000: True, 40_000: False, 60_000: True, 100_000: True, 130_000: True}
steps = np.arange(0, 150_001, 500)
r_min = []
for step in steps:
    if int(step) in events and not cur.widening(int(step)):
        print(f"step {step}: validation {'succeeded' if events[int(step)] else 'failed'} -> "
              f"{cur.on_validation(int(step), events[int(step)])}, part {cur.part}")
    r_min.append(cur.ranges(int(step)).path.arc_radius[0])
fig, ax = plt.subplots(figsize=(7, 3))
ax.plot(steps, r_min)
ax.set_xlabel("learning steps")
ax.set_ylabel("smallest arc radius |R| (m)")
fig.tight_layout()
fig.savefig(OUT / "curriculum_ranges.png", dpi=100)
plt.close(fig)

# %% [markdown]
# ## A run
#
# `TrainConfig` holds everything a run needs; `train(cfg)` runs it and writes the run folder:
# `checkpoint.pt` (resumable), `deployed.pt` (the actor to use), `summary.json`, `logs/` (CSV and
# TensorBoard) and `policy.pt` (the exported policy). The presets are data: `"paper"` is the paper's
# SAC (2 x 256, one update per step), `"fast"` the default measured for a 2-core CPU.

# %%
from whipple_rl.trainers.presets import PRESETS, get_preset
from whipple_rl.trainers.trainer import TrainConfig, train

for name, p in PRESETS.items():
    print(name, p.to_dict())
run_dir = OUT / "prop-0"
shutil.rmtree(run_dir, ignore_errors=True)   # a run folder that holds a run must be resumed, not restarted

if SHORT:
    # the paper's preset, shrunk: tiny networks, one env in this process, collection and updates in turns
    preset = get_preset("paper").with_(hidden=(32, 32), batch_size=64, utd=0.25, workers=1, frames_per_batch=100,
                                       torch_threads=1, init_random_frames=200)
    # shortened validation rule: validate after 20 steps without failure, rides of 2 s
    rule = dict(n_max=20, min_gap=200, val_rides=2, val_ride_steps=40, log_every=100, checkpoint_every=200)
    first, second = 400, 600
else:
    preset = get_preset("fast")
    rule = dict()
    first, second = 200_000, 400_000

cfg = TrainConfig(settings="prop", seed=0, total_steps=first, out_dir=str(run_dir), preset=preset,
                  progress=not SHORT, **rule)
result = train(cfg)
s = result.summary
print(f"{result.status}: {s['steps']} steps, {s['updates']} updates, part {s['curriculum_part']}, "
      f"{len(s['validations'])} validations, {s['env_steps_per_s']:.0f} env steps/s")
print(sorted(p.name for p in run_dir.iterdir()))

# %% [markdown]
# ## Logs
#
# Every `log_every` steps the trainer logs losses, the entropy coefficient, episode rewards and
# lengths, throughput, the curriculum part and each validation, to CSV files
# (`logs/train/scalars/<name>.csv`, lines `step,value`) and to TensorBoard
# (`logs/tensorboard/`). Look at them with
#
# ```
# tensorboard --logdir tutorial-output/03/prop-0/logs
# ```
#
# and open http://localhost:6006. The same scalars, read from Python:

# %%
scalars = run_dir / "logs" / "train" / "scalars"
for f in sorted(scalars.rglob("*.csv")):
    rows = np.loadtxt(f, delimiter=",", ndmin=2)
    print(f"{str(f.relative_to(scalars)):28s} {len(rows):3d} rows, last: step {rows[-1, 0]:.0f} = {rows[-1, 1]:.4g}")

try:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    ea = EventAccumulator(str(run_dir / "logs" / "tensorboard"))
    ea.Reload()
    print("TensorBoard tags:", ea.Tags()["scalars"])
except ImportError:
    print("tensorboard is not installed (pip install tensorboard)")

# %% [markdown]
# The validations are also in `summary.json`, and the evaluation package plots them like the
# paper's fig. 8 (validation error and curriculum part over the learning steps):

# %%
from whipple_rl.evaluation.figures import plot_training

print(json.dumps(s["validations"][:2], indent=1)[:600])
if s["validations"]:
    plot_training(run_dir, OUT / "training.png")

# %% [markdown]
# ## Resume
#
# A run continues from its checkpoint with `resume=True` (CLI: `--resume`) up to the new
# `total_steps`: networks, optimisers, the curriculum state, the validation history and the random
# generators are restored; the replay buffer too when it was saved with `save_buffer=True` (CLI:
# `--save-buffer`), otherwise it refills from the resumed policy's rides. The preset must be the same. Pressing Ctrl-C during a run writes a checkpoint before it exits.

# %%
result2 = train(TrainConfig(settings="prop", seed=0, total_steps=second, out_dir=str(run_dir), preset=preset,
                            progress=not SHORT, resume=True, **rule))
print(f"{result2.status}: now {result2.summary['steps']} steps, {result2.summary['updates']} updates")

# %% [markdown]
# ## Use the agent
#
# The run folder is a policy for the evaluation functions (tutorial 4): `load_policy(run_dir)`
# loads its exported `policy.pt` (or the deployed actor).

# %%
from whipple_rl.evaluation import ride
from whipple_rl.explain import load_policy
from whipple_rl.paths import benchmark_path

agent = load_policy(str(run_dir))
r = ride(agent, benchmark_path(), speed=4.0, duration=3.0 if SHORT else None)
print(f"{agent.settings}: rode {r.steps} steps, mean distance {r.mean_distance:.2f} m, "
      f"failed: {r.failed} {r.failure_reason}")
