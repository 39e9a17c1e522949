# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     name: python3
#     display_name: Python 3
# ---

# %% [markdown]
# The physics under the environment: the Whipple benchmark bicycle as an Exudyn multibody system
# (`whipple_rl.bicycle`, no torch, no paths). We map minimal coordinates to the bodies, compare the
# linearised eigenvalues of the Exudyn model with the published benchmark, and look at the step
# response of the PD steering drive that the agent commands.
#
# With `WHIPPLE_RL_TUTORIAL_SHORT=1` fewer speeds are analysed. Figures go to `tutorial-output/06/`.

# %%
import math
import os
from pathlib import Path as FilePath

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

SHORT = os.environ.get("WHIPPLE_RL_TUTORIAL_SHORT") == "1"
OUT = FilePath("tutorial-output/06")
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## Parameters and minimal coordinates
#
# `BicycleParameters()` holds the benchmark values as published (benchmark frame: x forward, z
# down); the simulation converts them to the global frame G (z up, y to the left). The state of
# the bicycle is the minimal coordinate vector q (10,) of the paper's eq. 1.

# %%
from whipple_rl.bicycle import MINIMAL_COORDINATES, STEER_SET_LIMIT, BicycleParameters, minimal_state

params = BicycleParameters()
print(f"wheelbase {params.wheelbase} m, trail {params.trail} m, "
      f"steer axis tilt {math.degrees(params.steer_axis_tilt):.0f} deg, r_R {params.r_R} m, r_F {params.r_F} m")
print("q =", list(MINIMAL_COORDINATES))
q = minimal_state(speed=4.0, roll=math.radians(5), steer=math.radians(-3), yaw=0.3, x_P=1.0, y_P=2.0)
print("q at 4 m/s, 5 deg roll:", np.round(q, 4))
print("theta_F_rate = speed / r_F =", q[9], "rad/s; steering set limit", math.degrees(STEER_SET_LIMIT), "deg")

# %% [markdown]
# ## From minimal to body coordinates
#
# `whipple_rl.bicycle.kinematics` maps (yaw, roll, steer) to the pose of every body: the pitch of
# the rear frame follows from the condition that both wheels touch the ground. A leaning,
# steered bicycle has a shorter wheelbase and its front contact Q leaves the x axis of the yaw frame:

# %%
from whipple_rl.bicycle.kinematics import contact_points, pose, wheelbase

for roll_deg, steer_deg in [(0, 0), (10, 0), (0, 20), (10, 20)]:
    r, d = math.radians(roll_deg), math.radians(steer_deg)
    P, Q = contact_points(r, d)
    p = pose(0.0, r, d)
    print(f"roll {roll_deg:3d} deg, steer {steer_deg:3d} deg: Q = {np.round(Q[:2], 4)} m, "
          f"wheelbase {wheelbase(r, d):.4f} m, rear frame pitch {math.degrees(p.theta_B):+.3f} deg")

# %% [markdown]
# The Exudyn model has four rigid bodies with redundant (Euler parameter) coordinates. The
# simulation maps q to them at reset and back after every step; the round trip is exact:

# %%
from whipple_rl.bicycle import BicycleSimulation, SimulationConfig, SteeringDrive

sim = BicycleSimulation(params)           # builds the Exudyn system once
sim.reset(q)
print("q after reset == q:", np.allclose(sim.q, q, atol=1e-9))
print("P =", np.round(sim.rear_contact, 4), "Q =", np.round(sim.front_contact, 4), "speed", round(sim.speed, 4))
res = sim.step(0.0)                        # one control step (0.05 s) with steering set angle 0
print("after one step: ok", res.ok, "t =", round(res.time, 3), "s, roll", round(math.degrees(res.q[3]), 3), "deg")

# %% [markdown]
# ## Eigenvalues against the benchmark
#
# The benchmark publishes the linearised equations M q'' + v C1 q' + (g K0 + v² K2) q = 0 for
# q = [roll, steer]. We compute their eigenvalues and compare them with
# `linearized_eigenvalues(v)`, which linearises the *Exudyn* model numerically (finite differences
# of its flow map over 0.05 s around the upright straight ride, steering drive off).

# %%
from whipple_rl.bicycle import linearized_eigenvalues

M = np.array([[80.81722, 2.31941332208709], [2.31941332208709, 0.29784188199686]])
C1 = np.array([[0.0, 33.86641391492494], [-0.85035641456978, 1.68540397397560]])
K0 = np.array([[-80.95, -2.59951685249872], [-2.59951685249872, -0.80329488458618]])
K2 = np.array([[0.0, 76.59734589573222], [0.0, 2.65431523794604]])


def benchmark_eigenvalues(v, g=9.81):
    A = np.zeros((4, 4))
    A[:2, 2:] = np.eye(2)
    A[2:, :2] = -np.linalg.solve(M, g * K0 + v * v * K2)
    A[2:, 2:] = -np.linalg.solve(M, v * C1)
    return np.linalg.eigvals(A)


speeds = [1.0, 4.0, 6.0] if SHORT else list(np.arange(0.5, 8.01, 0.5))
vv = np.linspace(0.0, 8.0, 161)
ref = np.array([benchmark_eigenvalues(v) for v in vv])
vv4 = np.repeat(vv, 4)
fig, ax = plt.subplots(figsize=(7, 4.5))
ax.plot(vv4, ref.real.ravel(), "k.", ms=1.5)
ax.plot(vv4, np.abs(ref.imag).ravel(), ".", color="0.6", ms=1.5)
for v in speeds:
    lam = linearized_eigenvalues(v)
    err = max(np.min(np.abs(lam - r)) / abs(r) for r in benchmark_eigenvalues(v))
    print(f"v = {v:.1f} m/s: Exudyn {np.round(lam, 3)}  (largest relative deviation {err:.1e})")
    ax.plot([v] * 4, lam.real, "C0o", ms=4)
    ax.plot([v] * 4, np.abs(lam.imag), "C1s", ms=3, mfc="none")
ax.axhline(0, color="0.6", lw=0.5)
ax.axvspan(4.292, 6.024, color="C2", alpha=0.12, label="self-stable (benchmark)")
ax.set_ylim(-10, 10)
ax.set_xlabel("v (m/s)")
ax.set_ylabel("eigenvalue (1/s)")
ax.set_title("benchmark: real part black, |imag| grey; Exudyn: markers")
ax.legend(loc="lower left", fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "eigenvalues.png", dpi=100)
plt.close(fig)

# %% [markdown]
# The weave and capsize speeds bound the self-stable range (benchmark: 4.292 and 6.024 m/s). In
# the full form we find them on the Exudyn model by bisection:

# %%
if not SHORT:
    from whipple_rl.bicycle.linear import capsize_speed, weave_speed

    print(f"weave speed {weave_speed(tol=2e-3):.3f} m/s, capsize speed {capsize_speed(tol=2e-3):.3f} m/s")

# %% [markdown]
# ## The steering drive
#
# The agent does not apply a torque: it sets the angle `delta_set` of a PD drive between the rear
# frame and the handlebar, tau = P (delta - delta_set) + D d(delta)/dt, with P = 9 Nm/rad and
# D = 1.6 Nms/rad. Its step response on a stationary bicycle with gravity off (paper appendix B),
# sampled every 5 ms (one integration step per "control step"):

# %%
fig, ax = plt.subplots(figsize=(7, 3.8))
target = math.radians(70.0)
for D in (1.6, 0.6):
    cfg = SimulationConfig(step_size=0.005, steps_per_control=1, gravity=0.0, drive=SteeringDrive(P=9.0, D=D))
    s = BicycleSimulation(params, cfg)
    s.reset(minimal_state(speed=0.0))
    t, steer = [0.0], [0.0]
    for _ in range(400 if not SHORT else 200):
        r = s.step(target)
        t.append(r.time)
        steer.append(r.q[4])
    steer = np.degrees(steer)
    print(f"D = {D}: overshoot {steer.max() / 70.0 - 1.0:+.1%}, steer after {t[-1]:.1f} s: {steer[-1]:.2f} deg")
    ax.plot(t, steer, label=f"P = 9, D = {D}")
ax.axhline(70.0, color="0.5", ls=":")
ax.set_xlabel("t (s)")
ax.set_ylabel("steer (deg)")
ax.legend()
fig.tight_layout()
fig.savefig(OUT / "steering_step.png", dpi=100)
plt.close(fig)

# %% [markdown]
# ## Uncontrolled rides
#
# With the drive off (`SteeringDrive(P=0, D=0)`), the bicycle rides by itself inside the
# self-stable speed range and falls below it:

# %%
free = BicycleSimulation(params, SimulationConfig(drive=SteeringDrive(P=0.0, D=0.0)))
fig, ax = plt.subplots(figsize=(7, 3.5))
for v in (3.0, 5.0):
    free.reset(minimal_state(speed=v, roll_rate=0.5))
    t, roll = [0.0], [0.0]
    for _ in range(100 if SHORT else 200):
        r = free.step(0.0)
        if not r.ok or abs(r.q[3]) > math.radians(60):
            break
        t.append(r.time)
        roll.append(math.degrees(r.q[3]))
    ax.plot(t, roll, label=f"{v} m/s")
ax.set_xlabel("t (s)")
ax.set_ylabel("roll (deg)")
ax.legend()
fig.tight_layout()
fig.savefig(OUT / "uncontrolled.png", dpi=100)
plt.close(fig)
print("figures in", OUT)
