# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     name: python3
#     display_name: Python 3
# ---

# %% [markdown]
# Judge a policy like a controller (paper 5.3): ride it at many speeds on the benchmark path and
# on random paths, aggregate the mean distance T(v), draw the paper's figures; then ask which
# inputs it looks at, with SHAP (paper 5.5).
#
# We compare two policies with the same interface: the LQR baseline and a hand-written
# steer-into-the-lean rule (replace them by your run folders or `policy.pt` files). With
# `WHIPPLE_RL_TUTORIAL_SHORT=1` the sweep uses six speeds and short random rides only, and SHAP
# explains few observations; the full form (the paper's 21 speeds, three random paths per speed)
# takes several minutes. Outputs go to `tutorial-output/04/`.

# %%
import json
import os
from pathlib import Path as FilePath

SHORT = os.environ.get("WHIPPLE_RL_TUTORIAL_SHORT") == "1"
OUT = FilePath("tutorial-output/04")
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## Policies
#
# Anything `load_policy` accepts (`"lqr"`, `"pretrained"`, a run folder, a policy file) or any
# object with `__call__(obs)`, `.settings` and `.feature_names`:

# %%
from whipple_rl.evaluation.simple_policy import SteerIntoLeanPolicy
from whipple_rl.explain import load_policy

lqr = load_policy("lqr")
lean = SteerIntoLeanPolicy()
policies, labels = [lqr, lean], ["lqr", "steer-into-lean"]

# %% [markdown]
# ## A speed sweep
#
# `sweep` rides every policy at every speed on each path kind: `"benchmark"` (once around the
# closed benchmark path) and `"random"` (random paths of the last curriculum part, the same ones
# for every policy, seeded by `seed`). It returns one row per ride. The paper's speeds are
# 2 to 7 m/s in steps of 0.25 (`whipple_rl.evaluation.DEFAULT_SPEEDS`).

# %%
from whipple_rl.evaluation import DEFAULT_SPEEDS, aggregate_T, policy_summary, sweep

if SHORT:
    speeds, paths, kw = [2.0, 3.0, 4.0, 5.0, 6.0, 7.0], ["random"], dict(random_duration=4.0, n_random=1, workers=1)
else:
    speeds, paths, kw = list(DEFAULT_SPEEDS), ["benchmark", "random"], dict(random_duration=30.0, n_random=3)
rows = sweep(policies, speeds=speeds, paths=paths, labels=labels, seed=0, **kw)
for r in rows[:4]:
    print({k: r[k] for k in ("policy", "path", "speed", "mean_distance", "max_distance", "failed", "failure_reason")})

# %% [markdown]
# T(v) is the mean distance at speed v, averaged over the rides of an agent and then over agents;
# a speed is failed when any ride there failed. `policy_summary` condenses the rows per policy:

# %%
for a in aggregate_T(rows, policies=["lqr"]):
    print(f"{a.path:9s} v = {a.speed:4.2f} m/s: T = {a.T:.3f} m, failed: {a.failed}")
for s in policy_summary(rows):
    print(s)
(OUT / "rows.json").write_text(json.dumps(rows, indent=1, default=float))

# %% [markdown]
# ## Figures
#
# The paper's fig. 9: T(v) per policy (failed speeds hollow, joined by dotted lines), and the mean
# and maximal distance over speed of one agent.

# %%
from whipple_rl.evaluation.figures import plot_distances_over_speed, plot_T_over_speed

for kind in paths:
    plot_T_over_speed(rows, OUT / f"T_over_speed_{kind}.png", path_kind=kind)
    plot_distances_over_speed(rows, OUT / f"distances_lqr_{kind}.png", policy="lqr", path_kind=kind)
print(sorted(p.name for p in OUT.glob("*.png")))
# -> tutorial-output/04/T_over_speed_random.png, tutorial-output/04/distances_lqr_random.png (and _benchmark)

# %% [markdown]
# The command line does all of this in one go and writes `metrics.json` and the figures:
#
# ```
# whipple-rl evaluate --policy lqr,runs/prop-0 --paths benchmark,random --speeds 2:7:0.25 --out eval/
# ```

# %% [markdown]
# ## SHAP: what does the policy look at?
#
# `explain_policy` rides the benchmark path at 4 m/s through the slalom and explains the steering
# set angle on the observations made there, with shap's permutation explainer. The ranking orders
# the inputs by mean |SHAP value| (rad).

# %%
from whipple_rl.explain import explain_policy

shap_kw = dict(max_evals=40, n_background=20) if SHORT else dict()
explanation = explain_policy(lqr, speed=4.0, out=OUT / "shap", **shap_kw)   # tutorial-output/04/shap/shap_beeswarm.png
for item in explanation.ranking[:6]:
    print(f"{item['feature']:>12s}: mean |SHAP| = {item['mean_abs_shap']:.4f} rad")

# %% [markdown]
# `shap_beeswarm.png` in the output folder is the paper's fig. 12 for this policy. Any set of
# observations can be explained the same way with
# `whipple_rl.explain.shap_explain.shap_explanation(policy, observations)`, for example those of
# a ride on your own path (`ride(...).observation`). Keep in mind that an input that hardly varies
# during the explained ride (the wheel rate at constant speed) gets small SHAP values whatever its
# role in the policy.
