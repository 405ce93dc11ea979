"""Franka Research 3 in PyBullet: 500 Hz torque-controlled joint impedance and tau_ext estimate.

One `FR3` object owns the robot body in one PyBullet client. Per 2 ms control tick the caller does

    tau_cmd = robot.apply_impedance(q_desired, K, D)   # reads (q, qdot), sets joint torques
    p.stepSimulation()
    robot.after_step()                                 # updates robot.external_torque

Joint impedance law (Sec. "Adaptive stiffness", paper; torques in N m)
    tau_cmd = clip(K (q_d - q) - D qdot + g(q) + c(q, qdot), -tau_max, +tau_max)
with K, D the diagonals of the stiffness / damping matrices (settable every tick). `tau_cmd` is the
*total* motor torque: PyBullet has no built-in gravity compensation, so g + c is part of it (on the
real robot libfranka adds gravity itself and the user's command excludes it).

External torque, sign convention (the policy's force input; the counterpart of libfranka's
`tau_ext_hat_filtered`: what the joints feel beyond the robot's own rigid-body model, so gravity,
inertia and the pad's mass are removed):
    M(q) qddot + c(q, qdot) + g(q) = tau_cmd + tau_ext
so `tau_ext` is the generalised force that the *environment applies to the robot*; a positive
tau_ext_j pushes joint j toward positive angles. Statically, a wrench F = (f, m) that the
environment applies to the pad at the pad-face point gives
    tau_ext = J(q)^T F,  J = `jacobian(q)` (world axes, linear rows first).
Example (tested): at q = (0, -0.3, 0, -2.2, 0, 2.0, 0.785) a 10 N upward (+z) force on the pad gives
tau_ext = (0, -4.77, 0, 4.96, 0, 1.05, 0) N m. (Reports on the real robot's sign disagree --
libfranka issue 26 vs franka_ros issue 254 -- so nothing here depends on matching it; the data
and the policy only need this one convention.)

Estimator. PyBullet integrates semi-implicitly: qdot_{k+1} = qdot_k + dt M(q_k)^-1 (tau_cmd +
tau_ext - c(q_k, qdot_k) - g(q_k)), with contact and joint-limit impulses inside tau_ext. Inverting
that one step is exact, so the raw residual is
    r_k = ID(q_k, qdot_k, (qdot_{k+1} - qdot_k) / dt) - tau_cmd_k      (one inverse-dynamics call)
plus, when configured (`tau_ext_noise_std`, `tau_ext_model_error_std`, `tau_ext_bias_std`; zero
by default), a real FR3's errors: white sensor noise, a pose-dependent model error and a slowly
drifting bias, zeroed at every reset, seeded by the trial seed (`reset(q, seed=...)`;
sim/sensing.py); `contact_torque` is the exact residual (a wrist F/T sensor). Both are low-passed
with a first-order filter of cut-off f_c (`estimator_cutoff_hz`):
    tau_ext_k = tau_ext_{k-1} + alpha (r_k - tau_ext_{k-1}),  alpha = 1 - exp(-2 pi f_c dt).
This is the discrete form of a momentum observer with gain K_O = 2 pi f_c (whose output obeys
d tau_ext / dt = K_O (tau_ext_true - tau_ext)); in the simulator it needs no noisy acceleration
because the velocity difference is exactly what the integrator produced. The estimate is exact
only with `numSubSteps` 0 (one integrator step per tick); with sub-steps it is an average.

Joint friction is not modelled (zero in the URDF and here): the real FR3's estimator removes its
friction model, so friction would not appear in tau_ext anyway (that model's error is part of
the drifting bias above).

Reflex: `reflex_tripped()` is true when any |tau_ext_j| exceeds its threshold (the joint reflex;
default libfranka's example collision thresholds 20, 20, 18, 18, 16, 14, 12 N m) or, with
`cartesian_reflex_thresholds` set (off by default; v2: franka_ros2's 40 N x3, 35 N m x3), any
|component| of the pad-face wrench w = (J^T)^+ tau_ext (`external_wrench`: the Cartesian reflex).
`reflex_cause()` says which; both stop the robot.

Kinematics (pad pose, Jacobian, IK) is NumPy in sim/kinematics.py: `FR3` is an `ArmKinematics`
built from the URDF's joint origins, so it never touches the simulation state. The pad pose is that
of link `pad_face`: the centre of the pad's outer face, z = outward normal.

Rotor inertia: the URDF adds the FR3's reflected motor inertia (armature) as rotor discs on every
link; without it the paper's damping gains are unstable at 500 Hz (see the URDF header).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pybullet as p

from sim.config import FR3_TORQUE_LIMITS, RobotConfig, from_mapping  # noqa: F401 (re-export)
from sim.kinematics import (
    NUM_JOINTS,
    ArmKinematics,
    homogeneous,
    parse_chain,
    quaternion_from_rotation,  # noqa: F401 (importable from here: sim/expert.py)
    rotation_from_quaternion,
)
from sim.sensing import TorqueSensorErrors, external_wrench

ASSET_DIR = Path(__file__).resolve().parent / "assets"
DEFAULT_URDF_PATH = str(ASSET_DIR / "fr3.urdf")

ARM_JOINT_NAMES = tuple(f"fr3_joint{i}" for i in range(1, 8))
FLANGE_LINK_NAME = "fr3_link8"
PAD_LINK_NAME = "pad"
PAD_FACE_LINK_NAME = "pad_face"


# ----------------------------------------------------------------------------------------------
# Small maths helpers (one equation each)
# ----------------------------------------------------------------------------------------------


def joint_impedance_torque(
    q_desired: np.ndarray,
    q: np.ndarray,
    qdot: np.ndarray,
    stiffness: np.ndarray,
    damping: np.ndarray,
    gravity_coriolis: np.ndarray,
) -> np.ndarray:
    """Joint impedance law; all (7,). tau = K (q_d - q) - D qdot + g(q) + c(q, qdot)."""
    return stiffness * (q_desired - q) - damping * qdot + gravity_coriolis


def low_pass_coefficient(cutoff_hz: float, dt: float) -> float:
    """First-order low-pass gain per sample: alpha = 1 - exp(-2 pi f_c dt)."""
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)


def _float_list(values) -> list[float]:
    """PyBullet's dynamics calls want plain lists of Python floats."""
    return np.asarray(values, dtype=float).tolist()


def _check_setup(cfg: RobotConfig, control_dt: float, urdf_path: str, base_position,
                 base_orientation) -> None:
    """FR3's arguments beside its config, with the culprit named."""
    if not control_dt > 0:
        raise ValueError(f"FR3 control_dt must be > 0 s, got {control_dt!r}")
    nyquist_hz = 0.5 / control_dt
    if not 0 < cfg.estimator_cutoff_hz < nyquist_hz:
        raise ValueError(
            f"sim.robot.estimator_cutoff_hz must be in (0, {nyquist_hz:g}) Hz at control_dt "
            f"{control_dt:g} s, got {cfg.estimator_cutoff_hz!r}"
        )
    if len(base_position) != 3 or len(base_orientation) != 4:
        raise ValueError(f"FR3 base pose: need xyz, xyzw; got {base_position}, {base_orientation}")
    if not Path(urdf_path).is_file():
        raise FileNotFoundError(f"FR3 urdf_path: no such file {urdf_path!r}")


# ----------------------------------------------------------------------------------------------
# The robot
# ----------------------------------------------------------------------------------------------


class FR3(ArmKinematics):
    """Torque-controlled FR3 in one PyBullet client (see the module docstring for conventions).

    Attributes (all (7,) float arrays unless noted):
        joint_lower, joint_upper: position limits from the URDF, rad
        velocity_limits: from the URDF, rad/s
        urdf_effort_limits: from the URDF, N m
        torque_limits: the clip applied to tau_cmd (config; not above the URDF's effort limits)
        reflex_thresholds: |tau_ext| thresholds, N m
        cartesian_reflex_thresholds: |wrench| thresholds (6,) N, N m at the pad face, or None
        sensor_errors: the tau_ext noise and drift (sim.sensing.TorqueSensorErrors)
        external_torque: filtered tau_ext estimate, N m (environment on robot)
        raw_external_torque: the unfiltered residual of the last tick, N m
        contact_torque: the same filter on the exact residual (no sensor errors): J^T of the
            contact wrench a wrist F/T sensor reads (`ExpertConfig.force_sensor`), N m
        peak_external_torque: max |external_torque| per joint since the last reset, N m
        body_id, joint_indices (list[int]), pad_link, pad_face_link, flange_link (int)
    """

    def __init__(
        self,
        client: int,
        config: RobotConfig | Mapping | None = None,
        *,
        control_dt: float = 0.002,
        urdf_path: str = DEFAULT_URDF_PATH,
        base_position: tuple = (0.0, 0.0, 0.0),
        base_orientation: tuple = (0.0, 0.0, 0.0, 1.0),
    ) -> None:
        """config: the `sim.robot` section (RobotConfig or a mapping; None: the defaults);
        control_dt: s per control tick (500 Hz); base_orientation: quaternion xyzw."""
        self.client = client
        self.config = from_mapping(RobotConfig, {} if config is None else config, "sim.robot")
        cfg = self.config
        self.dt = float(control_dt)
        self.urdf_path = str(urdf_path)
        _check_setup(cfg, self.dt, self.urdf_path, base_position, base_orientation)
        # without URDF_USE_INERTIA_FROM_FILE PyBullet replaces the URDF inertias by the shapes'
        self.body_id = p.loadURDF(self.urdf_path, basePosition=list(base_position),
                                  baseOrientation=list(base_orientation), useFixedBase=True,
                                  flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)

        joint_index_by_name: dict[str, int] = {}
        link_index_by_name: dict[str, int] = {}
        lower, upper, velocity, effort = [], [], [], []
        for j in range(p.getNumJoints(self.body_id, physicsClientId=client)):
            info = p.getJointInfo(self.body_id, j, physicsClientId=client)
            joint_index_by_name[info[1].decode()] = j
            link_index_by_name[info[12].decode()] = j
        missing = [n for n in ARM_JOINT_NAMES if n not in joint_index_by_name]
        links = (PAD_LINK_NAME, PAD_FACE_LINK_NAME, FLANGE_LINK_NAME)
        missing += [n for n in links if n not in link_index_by_name]
        if missing:
            raise ValueError(f"{self.urdf_path}: missing joints/links {missing}")
        self.joint_indices = [joint_index_by_name[n] for n in ARM_JOINT_NAMES]
        for j in self.joint_indices:
            info = p.getJointInfo(self.body_id, j, physicsClientId=client)
            if info[2] != p.JOINT_REVOLUTE:
                raise ValueError(f"{self.urdf_path}: joint {info[1].decode()!r} is not revolute")
            lower.append(info[8])
            upper.append(info[9])
            effort.append(info[10])
            velocity.append(info[11])
        self.joint_lower = np.array(lower)
        self.joint_upper = np.array(upper)
        self.velocity_limits = np.array(velocity)
        self.urdf_effort_limits = np.array(effort)
        self.torque_limits = np.asarray(cfg.torque_limits, dtype=float)
        if np.any(self.torque_limits > self.urdf_effort_limits + 1e-9):
            raise ValueError(
                f"sim.robot.torque_limits {tuple(self.torque_limits)} exceed the URDF effort "
                f"limits {tuple(self.urdf_effort_limits)} of {self.urdf_path}"
            )
        self.reflex_thresholds = np.asarray(cfg.reflex_thresholds, dtype=float)
        cartesian = cfg.cartesian_reflex_thresholds
        self.cartesian_reflex_thresholds = None if cartesian is None else np.asarray(cartesian)
        self.pad_link = link_index_by_name[PAD_LINK_NAME]
        self.pad_face_link = link_index_by_name[PAD_FACE_LINK_NAME]
        self.flange_link = link_index_by_name[FLANGE_LINK_NAME]

        # PyBullet's defaults that would distort the torque law: velocity motors holding every
        # joint (max force 0 switches them off), and link / joint damping.
        p.setJointMotorControlArray(self.body_id, self.joint_indices, p.VELOCITY_CONTROL,
                                    forces=[0.0] * NUM_JOINTS, physicsClientId=client)
        for link in range(-1, p.getNumJoints(self.body_id, physicsClientId=client)):
            p.changeDynamics(self.body_id, link, linearDamping=0.0, angularDamping=0.0,
                             jointDamping=0.0, physicsClientId=client)

        # NumPy kinematics: joint origins from the URDF, base pose from PyBullet. PyBullet reports
        # the base's centre-of-mass frame, so undo the base link's local inertial offset.
        joint_origins, tail = parse_chain(self.urdf_path, PAD_FACE_LINK_NAME)
        com_pos, com_orn = p.getBasePositionAndOrientation(self.body_id, physicsClientId=client)
        dynamics = p.getDynamicsInfo(self.body_id, -1, physicsClientId=client)
        inv_pos, inv_orn = p.invertTransform(dynamics[3], dynamics[4])
        base_pos, base_orn = p.multiplyTransforms(com_pos, com_orn, inv_pos, inv_orn)
        base = homogeneous(rotation_from_quaternion(base_orn), np.array(base_pos))
        # pad_transform, jacobian, pose_error, inverse_kinematics: sim.kinematics.ArmKinematics
        ArmKinematics.__init__(self, joint_origins, tail, base, self.joint_lower, self.joint_upper)

        self._alpha = low_pass_coefficient(cfg.estimator_cutoff_hz, self.dt)
        self.sensor_errors = TorqueSensorErrors(
            cfg.tau_ext_noise_std, cfg.tau_ext_bias_std, cfg.tau_ext_bias_time_constant_s,
            self.dt, cfg.tau_ext_model_error_std, cfg.tau_ext_model_error_length_rad)
        self._zero7 = [0.0] * NUM_JOINTS
        self._pending: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.external_torque = np.zeros(NUM_JOINTS)
        self.raw_external_torque = np.zeros(NUM_JOINTS)
        self.contact_torque = np.zeros(NUM_JOINTS)
        self.peak_external_torque = np.zeros(NUM_JOINTS)
        self.last_commanded_torque = np.zeros(NUM_JOINTS)

    # ------------------------------------------------------------------ state

    def reset(self, q: np.ndarray, qdot: np.ndarray | None = None, seed: int = 0) -> None:
        """Teleport to joint positions q (7,), velocities qdot (7,) (default rest).

        Clears the estimator filter, the peaks and any pending command; zeroes the tau_ext bias
        and restarts its noise stream from the trial `seed` (sim.sensing.TORQUE_STREAM).
        """
        q = np.asarray(q, dtype=float)
        qdot = np.zeros(NUM_JOINTS) if qdot is None else np.asarray(qdot, dtype=float)
        if qdot.shape != (NUM_JOINTS,):
            raise ValueError(f"FR3.reset: qdot must have shape (7,), got {qdot.shape}")
        if q.shape != (NUM_JOINTS,):
            raise ValueError(f"FR3.reset: q must have shape (7,), got {q.shape}")
        outside = np.flatnonzero((q < self.joint_lower) | (q > self.joint_upper))
        if outside.size:
            j = int(outside[0])
            raise ValueError(
                f"FR3.reset: q[{j}] = {q[j]:.4f} rad is outside the limits "
                f"[{self.joint_lower[j]:.4f}, {self.joint_upper[j]:.4f}] of {ARM_JOINT_NAMES[j]}"
            )
        p.resetJointStatesMultiDof(self.body_id, self.joint_indices, [[v] for v in q],
                                   [[v] for v in qdot], physicsClientId=self.client)
        self._pending = None
        self.sensor_errors.reset(seed, q)
        self.external_torque = np.zeros(NUM_JOINTS)
        self.raw_external_torque = np.zeros(NUM_JOINTS)
        self.contact_torque = np.zeros(NUM_JOINTS)
        self.peak_external_torque = np.zeros(NUM_JOINTS)
        self.last_commanded_torque = np.zeros(NUM_JOINTS)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured joint positions q (7,) rad and velocities qdot (7,) rad/s."""
        states = p.getJointStates(self.body_id, self.joint_indices, physicsClientId=self.client)
        q = np.array([s[0] for s in states])
        qdot = np.array([s[1] for s in states])
        return q, qdot

    # ------------------------------------------------------------------ dynamics

    def gravity_coriolis(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """g(q) + c(q, qdot) (7,) N m, from PyBullet's inverse dynamics at zero acceleration."""
        return self.inverse_dynamics(q, qdot, self._zero7)

    def inverse_dynamics(self, q: np.ndarray, qdot: np.ndarray, qddot) -> np.ndarray:
        """M(q) qddot + c(q, qdot) + g(q) (7,) N m."""
        return np.array(p.calculateInverseDynamics(
            self.body_id, _float_list(q), _float_list(qdot), _float_list(qddot),
            physicsClientId=self.client))

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) (7, 7), kg m^2."""
        return np.array(p.calculateMassMatrix(self.body_id, _float_list(q),
                                              physicsClientId=self.client))

    # ------------------------------------------------------------------ control tick

    def apply_impedance(self, q_desired: np.ndarray, K: np.ndarray, D: np.ndarray) -> np.ndarray:
        """Command the joint impedance torque for this tick; call once right before stepSimulation.

        q_desired (7,) rad, K (7,) N m/rad, D (7,) N m s/rad. Returns tau_cmd (7,) N m, clipped
        to `torque_limits` (gravity/Coriolis compensation included).
        """
        q_desired = np.asarray(q_desired, dtype=float)
        stiffness = np.asarray(K, dtype=float)
        damping = np.asarray(D, dtype=float)
        if any(x.shape != (NUM_JOINTS,) for x in (q_desired, stiffness, damping)):
            raise ValueError(
                "FR3.apply_impedance: q_desired, K, D must each have shape (7,), got "
                f"{q_desired.shape}, {stiffness.shape}, {damping.shape}"
            )
        q, qdot = self.state()
        tau = joint_impedance_torque(
            q_desired, q, qdot, stiffness, damping, self.gravity_coriolis(q, qdot)
        )
        tau = np.clip(tau, -self.torque_limits, self.torque_limits)
        self.apply_torque(tau, q=q, qdot=qdot)
        return tau

    def apply_torque(
        self, tau: np.ndarray, q: np.ndarray | None = None, qdot: np.ndarray | None = None
    ) -> None:
        """Set raw joint torques tau (7,) N m for the next step (clipped to `torque_limits`).

        q, qdot: the state tau was computed from, if the caller has it (saves one state read).
        """
        tau = np.clip(np.asarray(tau, dtype=float), -self.torque_limits, self.torque_limits)
        if q is None or qdot is None:
            q, qdot = self.state()
        p.setJointMotorControlArray(self.body_id, self.joint_indices, p.TORQUE_CONTROL,
                                    forces=tau.tolist(), physicsClientId=self.client)
        self._pending = (q, qdot, tau)
        self.last_commanded_torque = tau

    def after_step(self) -> None:
        """Update the tau_ext estimate from the state that stepSimulation produced."""
        if self._pending is None:
            raise RuntimeError(
                "FR3.after_step: no torque command this tick; call apply_impedance (or "
                "apply_torque) before p.stepSimulation() and after_step right after it"
            )
        q_prev, qdot_prev, tau_prev = self._pending
        self._pending = None
        _, qdot = self.state()
        qddot = (qdot - qdot_prev) / self.dt
        self.raw_external_torque = self.inverse_dynamics(q_prev, qdot_prev, qddot) - tau_prev
        self.contact_torque += self._alpha * (self.raw_external_torque - self.contact_torque)
        if self.sensor_errors.active:  # a real FR3's sensor noise and model-error drift
            self.raw_external_torque = self.raw_external_torque + self.sensor_errors.sample(q_prev)
        self.external_torque = self.external_torque + self._alpha * (
            self.raw_external_torque - self.external_torque
        )
        np.maximum(
            self.peak_external_torque, np.abs(self.external_torque), out=self.peak_external_torque
        )

    def external_wrench(self) -> np.ndarray:
        """The wrench (6,) (f N, m N m, world axes) at the pad face estimated from tau_ext, with
        PyBullet's Jacobian at the current q (equal to `jacobian`, 7x faster: it runs per tick)."""
        linear, angular = p.calculateJacobian(
            self.body_id, self.pad_face_link, [0.0, 0.0, 0.0], _float_list(self.state()[0]),
            self._zero7, self._zero7, physicsClientId=self.client)
        return external_wrench(np.vstack([linear, angular]), self.external_torque)

    def reflex_cause(self) -> str | None:
        """Which reflex trips now: 'joint' (any |external_torque_j| above reflex_thresholds_j),
        else 'cartesian' (any |external_wrench_i| above cartesian_reflex_thresholds_i, if set),
        else None."""
        if np.any(np.abs(self.external_torque) > self.reflex_thresholds):
            return "joint"
        limits = self.cartesian_reflex_thresholds
        if limits is not None and np.any(np.abs(self.external_wrench()) > limits):
            return "cartesian"
        return None

    def reflex_tripped(self) -> bool:
        """True when the FR3's joint or Cartesian reflex trips (see `reflex_cause`)."""
        return self.reflex_cause() is not None

    # ------------------------------------------------------------------ kinematics

    def pad_pose(self, q: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Pad-face centre position (3,) m and orientation quaternion xyzw (4,); z = face normal.

        q None: the current simulated state (from PyBullet's link state); else FK at q.
        """
        if q is None:
            link = p.getLinkState(self.body_id, self.pad_face_link, computeForwardKinematics=True,
                                  physicsClientId=self.client)
            return np.array(link[4]), np.array(link[5])
        return super().pad_pose(q)
