"""Exudyn multibody model of the Whipple bicycle with a PD steering drive.

Four rigid bodies (rear wheel R, rear body B, handlebar/fork H, front wheel F) with Euler
parameter nodes, three revolute joints (rear hub, steering head, front hub), two
``ObjectJointRollingDisc`` no-slip contacts on the ground z = 0, gravity along -z, and an
``ObjectConnectorTorsionalSpringDamper`` about the steering axis whose ``offset`` is the steering
set angle. The system is built once; :meth:`BicycleSimulation.reset` writes a new initial state
computed from minimal coordinates and re-initialises the solver's initial conditions; each
:meth:`BicycleSimulation.step` continues the generalised-alpha solver by one control period.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import kinematics as kin
from .kinematics import MINIMAL_COORDINATES, validate_minimal
from .parameters import STEER_SET_LIMIT, BicycleParameters, SimulationConfig

try:
    import exudyn as exu
    from exudyn import itemInterface as ii
except ImportError as exc:  # pragma: no cover
    raise ImportError("whipple_rl.bicycle needs exudyn (pip install exudyn)") from exc

BODIES = ("R", "B", "H", "F")


@dataclass
class StepResult:
    """Result of one control step.

    q: minimal state (10,) after the step; rear_contact / front_contact: P and Q (x, y) in G (m);
    time (s) since the last reset; steer_set (rad) after clipping; clipped: the requested set
    angle was outside +-STEER_SET_LIMIT; ok False when the solver failed or the state became
    non-finite (message says why; the simulation must then be reset).
    """

    ok: bool
    q: np.ndarray
    rear_contact: np.ndarray
    front_contact: np.ndarray
    time: float
    steer_set: float
    clipped: bool
    message: str = ""


# ---------------------------------------------------------------------------- rotations
def rotation_to_euler_parameters(R: np.ndarray) -> np.ndarray:
    """Unit quaternion [e0, e1, e2, e3] (e0 >= 0) of the rotation matrix R (body -> G)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    cands = (tr, R[0, 0], R[1, 1], R[2, 2])
    k = int(np.argmax(cands))
    if k == 0:
        s = 2.0 * math.sqrt(max(tr + 1.0, 0.0))
        e = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif k == 1:
        s = 2.0 * math.sqrt(max(1.0 + R[0, 0] - R[1, 1] - R[2, 2], 0.0))
        e = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif k == 2:
        s = 2.0 * math.sqrt(max(1.0 + R[1, 1] - R[0, 0] - R[2, 2], 0.0))
        e = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(max(1.0 + R[2, 2] - R[0, 0] - R[1, 1], 0.0))
        e = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    e = np.array(e)
    if e[0] < 0.0:
        e = -e
    return e / np.linalg.norm(e)


def rotation_to_rotation_vector(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, |angle| <= pi) of the rotation matrix R."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_rotvec()


def euler_parameters_rate(e: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Time derivative of the Euler parameters e for the angular velocity omega given in G."""
    e0, ev = e[0], e[1:]
    return 0.5 * np.concatenate([[-omega @ ev], e0 * omega + np.cross(omega, ev)])


_TWO_PI = 2.0 * math.pi


def _wrap_near(angle: float, reference: float) -> float:
    """angle + 2 pi k closest to reference."""
    d = reference - angle
    if -math.pi < d < math.pi:
        return angle
    return angle + _TWO_PI * round(d / _TWO_PI)


def _limited_pd_torque(limit: float):
    """Exudyn ``springTorqueUserFunction``: the connector's own PD torque, clipped to +-limit (N m)."""

    def torque(mbs, t, itemNumber, rotation, angularVelocity, stiffness, damping, offset):
        tau = stiffness * (rotation - offset) + damping * angularVelocity
        return limit if tau > limit else (-limit if tau < -limit else tau)

    return torque


# ---------------------------------------------------------------------------- simulation
class BicycleSimulation:
    """Whipple bicycle in Exudyn; built once, reset to any minimal state, stepped per control step.

    Attributes after reset/step: ``q`` (minimal state), ``rear_contact`` / ``front_contact``
    ((2,) P and Q in G, m), ``speed`` (r_F * theta_F_rate, m/s), ``time`` (s since reset),
    ``clip_count`` (number of clipped steering set angles since construction).
    """

    def __init__(self, params: BicycleParameters | None = None, config: SimulationConfig | None = None):
        self.params = BicycleParameters() if params is None else params
        self.config = SimulationConfig() if config is None else config
        if not isinstance(self.params, BicycleParameters):
            raise ValueError(f"params must be a BicycleParameters, got {type(self.params).__name__}")
        if not isinstance(self.config, SimulationConfig):
            raise ValueError(f"config must be a SimulationConfig, got {type(self.config).__name__}")
        self.clip_count = 0
        self.steer_set = 0.0
        self.failed = False
        self.message = "not reset yet"
        self._build()
        self.reset(kin.minimal_state(params=self.params))

    # ------------------------------------------------------------------ model
    def _build(self) -> None:
        p, cfg = self.params, self.config
        g = kin.geometry(p)
        self.geometry = g
        SC = exu.SystemContainer()
        mbs = SC.AddSystem()
        self._SC, self.mbs = SC, mbs
        ref_pos = {"R": g.P1, "B": g.B0, "H": g.H0, "F": g.P3}
        rz = kin.rot_z(math.pi / 2)
        ref_rot = {"R": rz, "B": np.eye(3), "H": np.eye(3), "F": rz}
        self._ref_coords = {}
        self.nodes, self.bodies = {}, {}
        for b in BODIES:
            if cfg.node_type == "EP":
                coords = list(ref_pos[b]) + list(rotation_to_euler_parameters(ref_rot[b]))
                n = mbs.AddNode(ii.NodeRigidBodyEP(referenceCoordinates=coords))
            else:
                coords = list(ref_pos[b]) + list(rotation_to_rotation_vector(ref_rot[b]))
                n = mbs.AddNode(ii.NodeRigidBodyRotVecLG(referenceCoordinates=coords))
            self._ref_coords[b] = np.array(coords)
            I = p.inertia_sim(b)
            inertia6 = [I[0, 0], I[1, 1], I[2, 2], I[1, 2], I[0, 2], I[0, 1]]
            o = mbs.AddObject(ii.ObjectRigidBody(mass=p.mass(b), inertia=inertia6, nodeNumber=n))
            self.nodes[b], self.bodies[b] = n, o
        self._gravity_loads = []
        for b in BODIES:
            m = mbs.AddMarker(ii.MarkerBodyMass(bodyNumber=self.bodies[b]))
            self._gravity_loads.append(
                mbs.AddLoad(ii.LoadMassProportional(markerNumber=m, loadVector=[0.0, 0.0, -cfg.gravity])))

        def marker(body, point_global, rotation=None):
            """Rigid marker on ``body`` at a reference point (G); ``rotation``: joint frame in body frame."""
            local = ref_rot[body].T @ (np.asarray(point_global) - ref_pos[body])
            if rotation is None:
                return mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=self.bodies[body], localPosition=list(local)))
            ht = exu.HT(rotation=np.asarray(rotation), translation=list(local))
            return mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=self.bodies[body], localHT=ht))

        # joint frames (columns = joint axes in the body frame, z = rotation axis)
        axle_in_B = kin.rot_x(-math.pi / 2)                   # z -> +y of B (and of H)
        axle_in_wheel = rz.T @ axle_in_B                      # the same frame seen from a wheel
        steer_frame = kin.rot_y(-p.steer_axis_tilt)          # z -> steering axis
        self.joint_rear = mbs.AddObject(ii.ObjectJointRevoluteZ(markerNumbers=[
            marker("B", g.P1, axle_in_B), marker("R", g.P1, axle_in_wheel)]))
        mB2, mH2 = marker("B", g.P2, steer_frame), marker("H", g.P2, steer_frame)
        self.joint_steer = mbs.AddObject(ii.ObjectJointRevoluteZ(markerNumbers=[mB2, mH2]))
        self.joint_front = mbs.AddObject(ii.ObjectJointRevoluteZ(markerNumbers=[
            marker("H", g.P3, axle_in_B), marker("F", g.P3, axle_in_wheel)]))
        drive = cfg.drive
        P_gain = drive.P if drive.enabled else 0.0
        D_gain = drive.D if drive.enabled else 0.0
        drive_kwargs = {}
        if drive.enabled and drive.torque_limit is not None:
            drive_kwargs["springTorqueUserFunction"] = _limited_pd_torque(float(drive.torque_limit))
        self.drive_object = mbs.AddObject(ii.ObjectConnectorTorsionalSpringDamper(
            markerNumbers=[mB2, mH2], stiffness=P_gain, damping=D_gain, offset=0.0, **drive_kwargs))
        # a horizontal force on the rear body B at its centre of mass (set_lateral_force); zero by default
        self._lateral_force = 0.0
        self.lateral_load = mbs.AddLoad(ii.LoadForceVector(
            markerNumber=mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=self.bodies["B"], localPosition=[0.0, 0.0, 0.0])),
            loadVector=[0.0, 0.0, 0.0]))
        ground = mbs.AddObject(ii.ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
        mG = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=ground, localPosition=[0.0, 0.0, 0.0]))
        # wheel markers at the disc centres, body-aligned: disc axis = body x = axle
        self.contact_rear = mbs.AddObject(ii.ObjectJointRollingDisc(
            markerNumbers=[mG, marker("R", g.P1)], discRadius=p.r_R, discAxis=[1.0, 0.0, 0.0],
            planeNormal=[0.0, 0.0, 1.0]))
        self.contact_front = mbs.AddObject(ii.ObjectJointRollingDisc(
            markerNumbers=[mG, marker("F", g.P3)], discRadius=p.r_F, discAxis=[1.0, 0.0, 0.0],
            planeNormal=[0.0, 0.0, 1.0]))

        OVT = exu.OutputVariableType

        def sensor_obj(obj, ovt):
            return mbs.AddSensor(ii.SensorObject(objectNumber=obj, outputVariableType=ovt,
                                                 storeInternal=False, writeToFile=False))

        def sensor_node(node, ovt):
            return mbs.AddSensor(ii.SensorNode(nodeNumber=node, outputVariableType=ovt,
                                               storeInternal=False, writeToFile=False))

        self.sensors = {
            "P": sensor_obj(self.contact_rear, OVT.Position),
            "Q": sensor_obj(self.contact_front, OVT.Position),
            "R_B": sensor_node(self.nodes["B"], OVT.RotationMatrix),
            "w_B": sensor_node(self.nodes["B"], OVT.AngularVelocity),
            "steer": sensor_obj(self.joint_steer, OVT.Rotation),
            "steer_rate": sensor_obj(self.joint_steer, OVT.AngularVelocityLocal),
            "theta_R": sensor_obj(self.joint_rear, OVT.Rotation),
            "theta_F": sensor_obj(self.joint_front, OVT.Rotation),
            "theta_F_rate": sensor_obj(self.joint_front, OVT.AngularVelocityLocal),
        }
        self._sensor_ids = tuple(self.sensors[k] for k in ("P", "Q", "R_B", "w_B", "steer", "steer_rate",
                                                            "theta_R", "theta_F", "theta_F_rate"))
        mbs.Assemble()
        n_c = 7 if cfg.node_type == "EP" else 6
        self._ode2_index = {b: np.arange(n_c) + mbs.GetNodeODE2Index(self.nodes[b]) for b in BODIES}
        self._n_ode2 = len(mbs.systemData.GetODE2Coordinates())

        s = exu.SimulationSettings()
        ti = s.timeIntegration
        ti.numberOfSteps = cfg.steps_per_control
        ti.startTime = 0.0
        ti.endTime = cfg.control_period
        ti.verboseMode = 0
        ti.verboseModeFile = 0
        ti.adaptiveStep = cfg.adaptive_step
        # bounded step reduction: a control step costs at most 1/min_step_fraction times the usual
        # number of steps (Exudyn's default 1e-8 s could make one control step last for minutes)
        ti.minimumStepSize = cfg.step_size * cfg.min_step_fraction
        ti.adaptiveStepRecoveryIterations = max(ti.adaptiveStepRecoveryIterations, cfg.newton_max_iterations // 2)
        ti.generalizedAlpha.spectralRadius = cfg.spectral_radius
        ti.generalizedAlpha.computeInitialAccelerations = True
        ti.generalizedAlpha.useIndex2Constraints = cfg.index2_constraints
        ti.newton.useModifiedNewton = cfg.modified_newton
        ti.newton.relativeTolerance = cfg.newton_relative_tolerance
        ti.newton.absoluteTolerance = cfg.newton_absolute_tolerance
        ti.newton.maxIterations = cfg.newton_max_iterations
        ti.newton.modifiedNewtonJacUpdatePerStep = cfg.jacobian_update_per_step
        s.solution.file.write = False
        s.solution.file.writeInitialValues = False
        s.solution.file.writePeriod = 1e10
        s.solution.sensors.writePeriod = 1e10
        s.show.computationTime = False
        s.show.statistics = False
        s.show.globalTimers = False
        self.simulation_settings = s
        self.solver = exu.MainSolverImplicitSecondOrder()
        self._solver_initialized = False

    # ------------------------------------------------------------------ mappings
    def redundant_from_minimal(self, q) -> tuple[np.ndarray, np.ndarray]:
        """ODE2 coordinates (displacements w.r.t. the reference) and velocities for state q."""
        q = validate_minimal(q)
        x_P, y_P, yaw, roll, steer, th_R, th_F, roll_rate, steer_rate, th_F_rate = q
        pose = kin.pose(yaw, roll, steer, th_R, th_F, x_P, y_P, params=self.params)
        vel = kin.body_velocities(pose, roll_rate, steer_rate, th_F_rate, params=self.params)
        pos = {"R": pose.P1, "B": pose.r_B, "H": pose.r_H, "F": pose.P3}
        rot = {"R": pose.R_R, "B": pose.R_B, "H": pose.R_H, "F": pose.R_F}
        v = {"R": vel.v_R, "B": vel.v_B, "H": vel.v_H, "F": vel.v_F}
        w = {"R": vel.w_R, "B": vel.w_B, "H": vel.w_H, "F": vel.w_F}
        c = np.zeros(self._n_ode2)
        c_t = np.zeros(self._n_ode2)
        for b in BODIES:
            idx = self._ode2_index[b]
            if self.config.node_type == "EP":
                ep = rotation_to_euler_parameters(rot[b])
                c[idx] = np.concatenate([pos[b], ep]) - self._ref_coords[b]
                c_t[idx] = np.concatenate([v[b], euler_parameters_rate(ep, w[b])])
            else:  # rotation vector (Lie group node): velocity coordinates = local angular velocity
                c[idx] = np.concatenate([pos[b], rotation_to_rotation_vector(rot[b])]) - self._ref_coords[b]
                c_t[idx] = np.concatenate([v[b], rot[b].T @ w[b]])
        return c, c_t

    def _read_minimal(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Minimal state and contact points from Exudyn sensors (appendix A.1).

        yaw and roll from R_GB = Rot_z(yaw) Rot_x(roll) Rot_y(theta_B); roll_rate = x_T1 . w_B;
        steer, theta_R, theta_F and their rates from the revolute joints. Angles that Exudyn
        reports in (-pi, pi] (yaw, wheel angles) are unwrapped against the previous state.
        """
        get = self.mbs.GetSensorValues
        s_P, s_Q, s_R, s_w, s_d, s_dd, s_tR, s_tF, s_tFd = self._sensor_ids
        P = get(s_P)
        Q = get(s_Q)
        R = get(s_R)  # row-major 3x3
        w = get(s_w)
        prev = self._q
        yaw = _wrap_near(math.atan2(-R[1], R[4]), prev[2])
        r21 = R[7]
        roll = math.asin(1.0 if r21 > 1.0 else (-1.0 if r21 < -1.0 else r21))
        roll_rate = math.cos(yaw) * w[0] + math.sin(yaw) * w[1]
        q = np.array((P[0], P[1], yaw, roll, get(s_d)[2], _wrap_near(get(s_tR)[2], prev[5]),
                      _wrap_near(get(s_tF)[2], prev[6]), roll_rate, get(s_dd)[2], get(s_tFd)[2]))
        return q, q[:2].copy(), np.array((Q[0], Q[1]))

    def minimal_from_simulation(self) -> np.ndarray:
        """Minimal state read from the current Exudyn state (copy)."""
        return self._read_minimal()[0]

    # ------------------------------------------------------------------ control
    def set_lateral_force(self, force: float) -> None:
        """Push the rear body B sideways with ``force`` (N, positive to the left of the heading).

        The force is horizontal, perpendicular to the rear frame's heading (yaw), and acts at B's
        centre of mass (frame and rider). It is held until changed; its direction follows the
        heading at the start of each control step. :meth:`reset` sets it back to 0.
        """
        try:
            value = float(force)
        except (TypeError, ValueError):
            raise ValueError(f"force must be a real number (N), got {force!r}") from None
        if not math.isfinite(value):
            raise ValueError(f"force must be finite (N), got {force!r}")
        self._lateral_force = value
        self._apply_lateral_force()

    @property
    def lateral_force(self) -> float:
        """The lateral force (N, positive to the left) set by :meth:`set_lateral_force`."""
        return self._lateral_force

    def _apply_lateral_force(self) -> None:
        yaw = float(self._q[2])
        f = self._lateral_force
        self.mbs.SetLoadParameter(self.lateral_load, "loadVector", [-f * math.sin(yaw), f * math.cos(yaw), 0.0])

    def reset(self, q) -> np.ndarray:
        """Set the bicycle to minimal state q (10,) without rebuilding the system.

        Raises ValueError naming the coordinate when q is invalid. Returns the minimal state
        read back from the simulation.
        """
        q = validate_minimal(q)
        c, c_t = self.redundant_from_minimal(q)
        mbs, s = self.mbs, self.simulation_settings
        Initial = exu.ConfigurationType.Initial
        mbs.systemData.SetODE2Coordinates(c, configuration=Initial)
        mbs.systemData.SetODE2Coordinates_t(c_t, configuration=Initial)
        n_ae = len(mbs.systemData.GetAECoordinates(configuration=Initial))
        mbs.systemData.SetAECoordinates(np.zeros(n_ae), configuration=Initial)
        self.steer_set = 0.0
        mbs.SetObjectParameter(self.drive_object, "offset", 0.0)
        self._lateral_force = 0.0
        mbs.SetLoadParameter(self.lateral_load, "loadVector", [0.0, 0.0, 0.0])
        s.timeIntegration.startTime = 0.0
        s.timeIntegration.endTime = self.config.control_period
        if not self._solver_initialized:
            self.solver.InitializeSolver(mbs, s)
            self._solver_initialized = True
        else:
            self.solver.InitializeSolverInitialConditions(mbs, s)
        self._q = q.copy()
        self._steps = 0
        self.failed = False
        self.message = ""
        qr, P, Q = self._read_minimal()
        self._set_state(qr, P, Q)
        return qr.copy()

    def _set_state(self, q, P, Q) -> None:
        self._q = q
        self._P = P
        self._Q = Q

    def step(self, steer_set: float) -> StepResult:
        """Advance one control step with the steering set angle ``steer_set`` (rad).

        Values outside +-STEER_SET_LIMIT are clipped (``clipped=True``, ``clip_count`` += 1);
        NaN or inf raises ValueError. Solver failures are reported with ``ok=False``.
        """
        if type(steer_set) is float:
            value = steer_set
        else:
            try:
                arr = np.asarray(steer_set, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"steer_set must be a real number, got {steer_set!r}") from None
            if arr.size != 1:
                raise ValueError(f"steer_set must be a single number, got shape {arr.shape}")
            value = float(arr.reshape(-1)[0])
        if not math.isfinite(value):
            raise ValueError(f"steer_set must be finite, got {steer_set!r}")
        clipped = abs(value) > STEER_SET_LIMIT
        if clipped:
            value = max(-STEER_SET_LIMIT, min(STEER_SET_LIMIT, value))
            self.clip_count += 1
        if self.failed:
            return self._result(False, value, clipped, self.message or "simulation failed earlier; call reset()")
        self.steer_set = value
        self.mbs.SetObjectParameter(self.drive_object, "offset", value)
        if self._lateral_force != 0.0:
            self._apply_lateral_force()
        solver = self.solver
        if self._steps > 0:
            # continue the solver: only the time window moves (startTime matters when the
            # adaptive step is off: Exudyn then computes t = startTime + stepIndex * h)
            it = solver.it
            it.startTime = self._steps * self.config.control_period
            it.endTime = (self._steps + 1) * self.config.control_period
        try:
            success = solver.SolveSteps(self.mbs, self.simulation_settings)
        except Exception as exc:  # Exudyn raises on some failures; never propagate
            success = False
            self.message = f"solver exception: {exc}"
        self._steps += 1
        if not success:
            self.failed = True
            if not self.message:
                err = ""
                try:
                    err = solver.GetErrorString()
                except Exception:  # pragma: no cover
                    pass
                self.message = "Newton iteration failed" + (f": {err}" if err else "")
            return self._result(False, value, clipped, self.message)
        try:
            q, P, Q = self._read_minimal()
        except Exception as exc:  # pragma: no cover
            self.failed = True
            self.message = f"reading the state failed: {exc}"
            return self._result(False, value, clipped, self.message)
        if not (np.isfinite(q).all() and math.isfinite(Q[0]) and math.isfinite(Q[1])):
            self.failed = True
            self.message = "state became non-finite"
            return self._result(False, value, clipped, self.message)
        self._set_state(q, P, Q)
        return self._result(True, value, clipped, "")

    def _result(self, ok, steer_set, clipped, message) -> StepResult:
        return StepResult(ok=ok, q=self._q.copy(), rear_contact=self._P.copy(),
                          front_contact=self._Q.copy(), time=self.time, steer_set=steer_set,
                          clipped=clipped, message=message)

    # ------------------------------------------------------------------ state
    @property
    def q(self) -> np.ndarray:
        """Minimal state (10,) after the last reset/step."""
        return self._q.copy()

    @property
    def rear_contact(self) -> np.ndarray:
        return self._P.copy()

    @property
    def front_contact(self) -> np.ndarray:
        return self._Q.copy()

    @property
    def speed(self) -> float:
        """Forward speed r_F * theta_F_rate (m/s)."""
        return float(self.params.r_F * self._q[9])

    @property
    def time(self) -> float:
        """Simulated time since the last reset (s)."""
        return float(self.mbs.systemData.GetTime())

    # ------------------------------------------------------------------ diagnostics
    def constraint_residuals(self) -> dict[str, float]:
        """Max |residual| of the algebraic equations (position level) and of the velocity
        constraints, evaluated for the current state."""
        solver, mbs = self.solver, self.mbs
        n2 = solver.GetODE2size()
        solver.ComputeAlgebraicEquations(mbs, velocityLevel=False)
        res_pos = np.asarray(solver.GetSystemResidual())[n2:]
        solver.ComputeAlgebraicEquations(mbs, velocityLevel=True)
        res_vel = np.asarray(solver.GetSystemResidual())[n2:]
        return {"position": float(np.max(np.abs(res_pos))), "velocity": float(np.max(np.abs(res_vel)))}


def minimal_state(*args, **kwargs) -> np.ndarray:
    """See :func:`whipple_rl.bicycle.kinematics.minimal_state`."""
    return kin.minimal_state(*args, **kwargs)


__all__ = ["BicycleSimulation", "StepResult", "minimal_state", "MINIMAL_COORDINATES"]
