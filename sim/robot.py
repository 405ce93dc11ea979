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
that one step is exact (no sensor noise in simulation), so the raw residual is
    r_k = ID(q_k, qdot_k, (qdot_{k+1} - qdot_k) / dt) - tau_cmd_k      (one inverse-dynamics call)
It is then low-passed with a first-order filter of cut-off f_c (`estimator_cutoff_hz`):
    tau_ext_k = tau_ext_{k-1} + alpha (r_k - tau_ext_{k-1}),  alpha = 1 - exp(-2 pi f_c dt).
This is the discrete form of a momentum observer with gain K_O = 2 pi f_c (whose output obeys
d tau_ext / dt = K_O (tau_ext_true - tau_ext)); in the simulator it needs no noisy acceleration
because the velocity difference is exactly what the integrator produced. The estimate is exact
only with `numSubSteps` 0 (one integrator step per tick); with sub-steps it is an average.

Joint friction is not modelled (zero in the URDF and here): the real FR3's estimator removes its
friction model, so friction would not appear in tau_ext anyway.

Torque reflex: `reflex_tripped()` is true when any |tau_ext_j| exceeds its threshold (default the
libfranka example collision thresholds 20, 20, 18, 18, 16, 14, 12 N m).

Kinematics (pad pose, Jacobian, IK) is computed in NumPy from the URDF's joint origins, so it never
touches the simulation state; tests check it against PyBullet's own link states and Jacobian.
The pad pose is that of link `pad_face`: the centre of the pad's outer face, z = outward normal.

Workspace note for scene design: with the pad face pointing +x (horizontal, toward the partner),
the FR3 needs its joint 6 near the upper limit 4.5169 when the pad is low and close. With joints
1, 3, 5 at zero the pad face can sit at x >= 0.57 m for z = 0.2 m above the base, x >= 0.48 m for
z = 0.3 m and x >= 0.35 m for z = 0.4 m; lower/closer targets force contorted solutions.

Rotor inertia: the URDF adds the FR3's reflected motor inertia (armature) as rotor discs on every
link; without it the paper's damping gains are unstable at 500 Hz (see the URDF header).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

ASSET_DIR = Path(__file__).resolve().parent / "assets"
DEFAULT_URDF_PATH = str(ASSET_DIR / "fr3.urdf")

ARM_JOINT_NAMES = tuple(f"fr3_joint{i}" for i in range(1, 8))
BASE_LINK_NAME = "fr3_link0"
FLANGE_LINK_NAME = "fr3_link8"
PAD_LINK_NAME = "pad"
PAD_FACE_LINK_NAME = "pad_face"
NUM_JOINTS = 7

# libfranka examples_common.cpp setDefaultBehavior: lower collision torque thresholds, N m.
LIBFRANKA_EXAMPLE_COLLISION_THRESHOLDS = (20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0)
FR3_TORQUE_LIMITS = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)


@dataclass
class RobotConfig:
    """Robot settings; the scene builds this from `conf/sim`. Vectors are per joint (7,)."""

    urdf_path: str = DEFAULT_URDF_PATH
    base_position: tuple = (0.0, 0.0, 0.0)
    base_orientation: tuple = (0.0, 0.0, 0.0, 1.0)  # quaternion xyzw
    torque_limits: tuple = FR3_TORQUE_LIMITS  # N m, |tau_cmd| is clipped to these
    reflex_thresholds: tuple = LIBFRANKA_EXAMPLE_COLLISION_THRESHOLDS  # N m on |tau_ext|
    # 10 Hz: smooths contact-solver impulses (time constant 16 ms) yet follows a 30 Hz
    # observation stream; Franka does not publish the cut-off of tau_ext_hat_filtered.
    estimator_cutoff_hz: float = 10.0
    control_dt: float = 0.002  # s, 500 Hz

    def __post_init__(self) -> None:
        for key in ("torque_limits", "reflex_thresholds"):
            value = np.asarray(getattr(self, key), dtype=float)
            if value.shape != (NUM_JOINTS,) or not np.all(value > 0):
                raise ValueError(
                    f"RobotConfig.{key} must be 7 positive numbers, got {getattr(self, key)!r}"
                )
        if len(self.base_position) != 3:
            raise ValueError(
                f"RobotConfig.base_position must be (x, y, z), got {self.base_position!r}"
            )
        if len(self.base_orientation) != 4:
            raise ValueError(
                "RobotConfig.base_orientation must be a quaternion xyzw, "
                f"got {self.base_orientation!r}"
            )
        if not self.control_dt > 0:
            raise ValueError(f"RobotConfig.control_dt must be > 0 s, got {self.control_dt!r}")
        nyquist_hz = 0.5 / self.control_dt
        if not 0 < self.estimator_cutoff_hz < nyquist_hz:
            raise ValueError(
                f"RobotConfig.estimator_cutoff_hz must be in (0, {nyquist_hz:g}) Hz, "
                f"got {self.estimator_cutoff_hz!r}"
            )
        if not Path(self.urdf_path).is_file():
            raise FileNotFoundError(f"RobotConfig.urdf_path: no such file {self.urdf_path!r}")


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


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw to a rotation (3, 3): R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotation_from_quaternion(quat_xyzw: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) to a rotation matrix (3, 3)."""
    x, y, z, w = np.asarray(quat_xyzw, dtype=float) / np.linalg.norm(quat_xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion_from_rotation(rotation: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) to a unit quaternion (x, y, z, w) with w >= 0 (Shepperd's method)."""
    m = rotation
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        quat = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        quat = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        quat = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        quat = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    quat = np.array(quat)
    quat /= np.linalg.norm(quat)
    return quat if quat[3] >= 0 else -quat


def rotation_error(rotation_target: np.ndarray, rotation_current: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) in world axes that turns the current orientation into the target."""
    quat = quaternion_from_rotation(rotation_target @ rotation_current.T)  # w >= 0: shortest way
    sin_half = np.linalg.norm(quat[:3])
    if sin_half < 1e-12:
        return 2.0 * quat[:3]
    return (2.0 * math.atan2(sin_half, quat[3]) / sin_half) * quat[:3]


def _float_list(values) -> list[float]:
    """PyBullet's dynamics calls want plain lists of Python floats."""
    return np.asarray(values, dtype=float).tolist()


def _homogeneous(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = translation
    return transform


def _rotation_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array(
        [[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
    )


def _parse_chain(urdf_path: str, tip_link: str) -> tuple[list[np.ndarray], np.ndarray]:
    """Read the joint origins from the URDF, base link to `tip_link`.

    Returns the 7 revolute-joint origin transforms (4, 4) (parent link frame -> joint frame, each
    joint rotating about its own z axis) and the fixed transform (4, 4) from link7 to `tip_link`.
    """
    root = ET.parse(urdf_path).getroot()
    joint_by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    chain = []
    link = tip_link
    while link in joint_by_child:
        joint = joint_by_child[link]
        chain.append(joint)
        link = joint.find("parent").get("link")
    if link != BASE_LINK_NAME:
        raise ValueError(
            f"{urdf_path}: chain from {tip_link!r} ends at {link!r}, not {BASE_LINK_NAME!r}"
        )
    chain.reverse()

    revolute_origins: list[np.ndarray] = []
    tail = np.eye(4)
    for joint in chain:
        origin = joint.find("origin")
        xyz = [float(v) for v in origin.get("xyz", "0 0 0").split()]
        rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
        transform = _homogeneous(rotation_from_rpy(*rpy), np.array(xyz))
        if joint.get("type") == "revolute":
            axis = joint.find("axis").get("xyz").split()
            if [float(v) for v in axis] != [0.0, 0.0, 1.0]:
                raise ValueError(f"{urdf_path}: joint {joint.get('name')!r} axis must be '0 0 1'")
            if revolute_origins and not np.allclose(tail, np.eye(4)):
                raise ValueError(f"{urdf_path}: fixed joint between arm joints is not supported")
            revolute_origins.append(transform)
        elif joint.get("type") == "fixed":
            tail = tail @ transform
        else:
            raise ValueError(f"{urdf_path}: unsupported joint type {joint.get('type')!r}")
    if len(revolute_origins) != NUM_JOINTS:
        raise ValueError(f"{urdf_path}: expected 7 revolute joints, found {len(revolute_origins)}")
    return revolute_origins, tail


# ----------------------------------------------------------------------------------------------
# The robot
# ----------------------------------------------------------------------------------------------


class FR3:
    """Torque-controlled FR3 in one PyBullet client (see the module docstring for conventions).

    Attributes (all (7,) float arrays unless noted):
        joint_lower, joint_upper: position limits from the URDF, rad
        velocity_limits: from the URDF, rad/s
        urdf_effort_limits: from the URDF, N m
        torque_limits: the clip applied to tau_cmd (config; not above the URDF's effort limits)
        reflex_thresholds: |tau_ext| thresholds, N m
        external_torque: filtered tau_ext estimate, N m (environment on robot)
        raw_external_torque: the unfiltered residual of the last tick, N m
        peak_external_torque: max |external_torque| per joint since the last reset, N m
        body_id, joint_indices (list[int]), pad_link, pad_face_link, flange_link (int)
    """

    def __init__(self, client: int, config: RobotConfig | None = None) -> None:
        self.client = client
        self.config = config if config is not None else RobotConfig()
        cfg = self.config
        self.dt = float(cfg.control_dt)
        self.body_id = p.loadURDF(
            cfg.urdf_path,
            basePosition=list(cfg.base_position),
            baseOrientation=list(cfg.base_orientation),
            useFixedBase=True,
            # without this flag PyBullet replaces the URDF inertias by ones of the collision shapes
            flags=p.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )

        joint_index_by_name: dict[str, int] = {}
        link_index_by_name: dict[str, int] = {}
        lower, upper, velocity, effort = [], [], [], []
        for j in range(p.getNumJoints(self.body_id, physicsClientId=client)):
            info = p.getJointInfo(self.body_id, j, physicsClientId=client)
            joint_index_by_name[info[1].decode()] = j
            link_index_by_name[info[12].decode()] = j
        missing = [n for n in ARM_JOINT_NAMES if n not in joint_index_by_name]
        missing += [
            n
            for n in (PAD_LINK_NAME, PAD_FACE_LINK_NAME, FLANGE_LINK_NAME)
            if n not in link_index_by_name
        ]
        if missing:
            raise ValueError(f"{cfg.urdf_path}: missing joints/links {missing}")
        self.joint_indices = [joint_index_by_name[n] for n in ARM_JOINT_NAMES]
        for j in self.joint_indices:
            info = p.getJointInfo(self.body_id, j, physicsClientId=client)
            if info[2] != p.JOINT_REVOLUTE:
                raise ValueError(f"{cfg.urdf_path}: joint {info[1].decode()!r} is not revolute")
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
                f"RobotConfig.torque_limits {tuple(self.torque_limits)} exceed the URDF effort "
                f"limits {tuple(self.urdf_effort_limits)} of {cfg.urdf_path}"
            )
        self.reflex_thresholds = np.asarray(cfg.reflex_thresholds, dtype=float)
        self.pad_link = link_index_by_name[PAD_LINK_NAME]
        self.pad_face_link = link_index_by_name[PAD_FACE_LINK_NAME]
        self.flange_link = link_index_by_name[FLANGE_LINK_NAME]

        # PyBullet's defaults that would distort the torque law: velocity motors holding every
        # joint (max force 0 switches them off), and link / joint damping.
        p.setJointMotorControlArray(
            self.body_id,
            self.joint_indices,
            p.VELOCITY_CONTROL,
            forces=[0.0] * NUM_JOINTS,
            physicsClientId=client,
        )
        for link in range(-1, p.getNumJoints(self.body_id, physicsClientId=client)):
            p.changeDynamics(
                self.body_id,
                link,
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
                physicsClientId=client,
            )

        # NumPy kinematics: joint origins from the URDF, base pose from PyBullet. PyBullet reports
        # the base's centre-of-mass frame, so undo the base link's local inertial offset.
        self._joint_origins, self._tail = _parse_chain(cfg.urdf_path, PAD_FACE_LINK_NAME)
        com_pos, com_orn = p.getBasePositionAndOrientation(self.body_id, physicsClientId=client)
        dynamics = p.getDynamicsInfo(self.body_id, -1, physicsClientId=client)
        inv_pos, inv_orn = p.invertTransform(dynamics[3], dynamics[4])
        base_pos, base_orn = p.multiplyTransforms(com_pos, com_orn, inv_pos, inv_orn)
        self._base_transform = _homogeneous(rotation_from_quaternion(base_orn), np.array(base_pos))

        self._alpha = low_pass_coefficient(cfg.estimator_cutoff_hz, self.dt)
        self._zero7 = [0.0] * NUM_JOINTS
        self._pending: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.external_torque = np.zeros(NUM_JOINTS)
        self.raw_external_torque = np.zeros(NUM_JOINTS)
        self.peak_external_torque = np.zeros(NUM_JOINTS)
        self.last_commanded_torque = np.zeros(NUM_JOINTS)

    # ------------------------------------------------------------------ state

    def reset(self, q: np.ndarray, qdot: np.ndarray | None = None) -> None:
        """Teleport to joint positions q (7,), velocities qdot (7,) (default rest).

        Clears the estimator filter, the peaks and any pending command.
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
        p.resetJointStatesMultiDof(
            self.body_id,
            self.joint_indices,
            targetValues=[[v] for v in q],
            targetVelocities=[[v] for v in qdot],
            physicsClientId=self.client,
        )
        self._pending = None
        self.external_torque = np.zeros(NUM_JOINTS)
        self.raw_external_torque = np.zeros(NUM_JOINTS)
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
        return np.array(
            p.calculateInverseDynamics(
                self.body_id,
                _float_list(q),
                _float_list(qdot),
                _float_list(qddot),
                physicsClientId=self.client,
            )
        )

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) (7, 7), kg m^2."""
        return np.array(
            p.calculateMassMatrix(self.body_id, _float_list(q), physicsClientId=self.client)
        )

    # ------------------------------------------------------------------ control tick

    def apply_impedance(self, q_desired: np.ndarray, K: np.ndarray, D: np.ndarray) -> np.ndarray:
        """Command the joint impedance torque for this tick; call once right before stepSimulation.

        q_desired (7,) rad, K (7,) N m/rad, D (7,) N m s/rad. Returns tau_cmd (7,) N m, clipped
        to `torque_limits` (gravity/Coriolis compensation included).
        """
        q_desired = np.asarray(q_desired, dtype=float)
        stiffness = np.asarray(K, dtype=float)
        damping = np.asarray(D, dtype=float)
        if (
            q_desired.shape != (NUM_JOINTS,)
            or stiffness.shape != (NUM_JOINTS,)
            or (damping.shape != (NUM_JOINTS,))
        ):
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
        p.setJointMotorControlArray(
            self.body_id,
            self.joint_indices,
            p.TORQUE_CONTROL,
            forces=tau.tolist(),
            physicsClientId=self.client,
        )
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
        self.external_torque = self.external_torque + self._alpha * (
            self.raw_external_torque - self.external_torque
        )
        np.maximum(
            self.peak_external_torque, np.abs(self.external_torque), out=self.peak_external_torque
        )

    def reflex_tripped(self) -> bool:
        """True when any |external_torque_j| exceeds reflex_thresholds_j (the FR3 torque reflex)."""
        return bool(np.any(np.abs(self.external_torque) > self.reflex_thresholds))

    # ------------------------------------------------------------------ kinematics (pure NumPy)

    def _joint_frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint origins (7, 3), joint axes (7, 3) in world, and the pad-face transform (4, 4)."""
        origins = np.empty((NUM_JOINTS, 3))
        axes = np.empty((NUM_JOINTS, 3))
        transform = self._base_transform
        for i in range(NUM_JOINTS):
            transform = transform @ self._joint_origins[i]
            origins[i] = transform[:3, 3]
            axes[i] = transform[:3, 2]
            transform = transform @ _rotation_z(q[i])
        return origins, axes, transform @ self._tail

    def pad_transform(self, q: np.ndarray) -> np.ndarray:
        """World transform (4, 4) of the pad-face frame at joint positions q (7,)."""
        return self._joint_frames(np.asarray(q, dtype=float))[2]

    def pad_pose(self, q: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Pad-face centre position (3,) m and orientation quaternion xyzw (4,); z = face normal.

        q None: the current simulated state (from PyBullet's link state); else FK at q.
        """
        if q is None:
            link = p.getLinkState(
                self.body_id,
                self.pad_face_link,
                computeForwardKinematics=True,
                physicsClientId=self.client,
            )
            return np.array(link[4]), np.array(link[5])
        transform = self.pad_transform(q)
        return transform[:3, 3].copy(), quaternion_from_rotation(transform[:3, :3])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian (6, 7) of the pad-face point, world axes, linear rows first."""
        origins, axes, pad = self._joint_frames(np.asarray(q, dtype=float))
        linear = np.cross(axes, pad[:3, 3] - origins)  # column i: z_i x (p - o_i)
        return np.vstack([linear.T, axes.T])

    def pose_error(self, q: np.ndarray, target_pos, target_quat) -> tuple[float, float]:
        """(position error m, orientation error rad) of the pad face at q against a target."""
        transform = self.pad_transform(q)
        position_error = np.linalg.norm(np.asarray(target_pos, dtype=float) - transform[:3, 3])
        angle_error = np.linalg.norm(
            rotation_error(rotation_from_quaternion(target_quat), transform[:3, :3])
        )
        return float(position_error), float(angle_error)

    def inverse_kinematics(
        self,
        target_pos,
        target_quat,
        q_rest: np.ndarray,
        q_init: np.ndarray | None = None,
        max_iterations: int = 100,
        position_tolerance: float = 1e-4,
        angle_tolerance: float = 1e-3,
        damping: float = 0.01,
        rest_gain: float = 0.2,
        limit_margin: float = 0.02,
        restarts: int = 4,
    ) -> np.ndarray:
        """Joint positions (7,) that put the pad face at target_pos (3,) / target_quat xyzw (4,).

        Damped least squares, dq = J^T (J J^T + lambda^2 I)^-1 e, plus a pull toward q_rest
        projected on the Jacobian's null space (I - J^+ J), which picks the elbow among the
        redundant solutions without disturbing the pad. Every iterate is clipped to the joint limits
        shrunk by `limit_margin` rad. Starts from q_init (default q_rest); if that run does not
        reach the tolerances (a local minimum at a joint limit), it retries up to `restarts` times
        from q_rest plus fixed pseudo-random offsets (deterministic) and returns the best result.
        Pure computation: the simulation state is not touched. Check the result with `pose_error`
        when the target may be unreachable (the best effort is returned).
        """
        target_pos = np.asarray(target_pos, dtype=float)
        rotation_target = rotation_from_quaternion(np.asarray(target_quat, dtype=float))
        q_rest = np.asarray(q_rest, dtype=float)
        if q_rest.shape != (NUM_JOINTS,):
            raise ValueError(
                f"FR3.inverse_kinematics: q_rest must have shape (7,), got {q_rest.shape}"
            )
        lower = self.joint_lower + limit_margin
        upper = self.joint_upper - limit_margin
        start = q_rest if q_init is None else np.asarray(q_init, dtype=float)
        offsets = np.random.default_rng(0).normal(0.0, 0.6, size=(restarts, NUM_JOINTS))
        best_q, best_cost = None, math.inf
        for attempt in range(restarts + 1):
            q_start = start if attempt == 0 else q_rest + offsets[attempt - 1]
            q, position_error, angle_error = self._damped_least_squares(
                target_pos,
                rotation_target,
                q_rest,
                np.clip(q_start, lower, upper),
                lower,
                upper,
                max_iterations,
                position_tolerance,
                angle_tolerance,
                damping,
                rest_gain,
            )
            cost = position_error + 0.1 * angle_error  # 1 cm ~ 0.1 rad
            if cost < best_cost:
                best_q, best_cost = q, cost
            if position_error < position_tolerance and angle_error < angle_tolerance:
                break
        return best_q

    def _damped_least_squares(
        self,
        target_pos: np.ndarray,
        rotation_target: np.ndarray,
        q_rest: np.ndarray,
        q: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        max_iterations: int,
        position_tolerance: float,
        angle_tolerance: float,
        damping: float,
        rest_gain: float,
    ) -> tuple[np.ndarray, float, float]:
        """One IK run from q (7,); returns (q, position error m, angle error rad)."""
        damping_matrix = damping**2 * np.eye(6)
        identity7 = np.eye(NUM_JOINTS)
        for _ in range(max_iterations + 1):
            origins, axes, pad = self._joint_frames(q)
            error = np.concatenate(
                [target_pos - pad[:3, 3], rotation_error(rotation_target, pad[:3, :3])]
            )
            position_error = float(np.linalg.norm(error[:3]))
            angle_error = float(np.linalg.norm(error[3:]))
            jac = np.vstack([np.cross(axes, pad[:3, 3] - origins).T, axes.T])
            null_projector = identity7 - np.linalg.pinv(jac, rcond=1e-4) @ jac
            rest_step = null_projector @ (rest_gain * (q_rest - q))
            converged = position_error < position_tolerance and angle_error < angle_tolerance
            if converged and np.max(np.abs(rest_step)) < 1e-4:
                break
            task_step = jac.T @ np.linalg.solve(jac @ jac.T + damping_matrix, error)
            step = task_step + rest_step
            largest = np.max(np.abs(step))
            if largest > 0.2:  # keep each iterate where the linearisation holds
                step *= 0.2 / largest
            q = np.clip(q + step, lower, upper)
        return q, position_error, angle_error
