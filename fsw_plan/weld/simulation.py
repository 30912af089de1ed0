"""A simulated weld: the arm under the FSW process force profile, by exact statics.

The weld is a sequence of samples (:func:`weld_schedule`): the plunge, the forging force ramped
up at the first seam point; a dwell there; the traverse, one sample per seam point at the time
the travel speed gives it, with the forging force fluctuating at the spindle frequency and the
traverse and lateral forces on; the exit, the forging force ramped down at the last point.

At each sample the motors hold the commanded joint angles ``q`` and the workpiece pushes on the
tool tip with the process force ``F`` (fixed in the world: it comes from the workpiece). The
links turn to the exact, nonlinear static equilibrium of compliant joints and rigid links,

    K_theta (theta - q) = J(theta)^T [F; 0],

solved by the fixed-point iteration the virtual rig deflects its robot by
(:func:`fsw_ident.model.statics.equilibrium_deflection`) to a tolerance. A stiffness file with
joint laws beyond the linear spring (lost motion, a multilinear curve, a compensator:
``joint_models``) welds by them: the pose was taught under the arm's weight alone
(:func:`taught_state`: the plan's joints are the link-side angles there, the gearboxes carrying
gravity's and the compensator's torques), and each joint turns from that taught state to the
loaded one, ``theta = theta_t + (q - q_t) + f(tau_L) - f(tau_t)`` with
``tau = J(theta)^T [F; 0] - g(theta) + tau_c(theta)`` (the weight linearized about the taught
pose), so that a soft zone counts where the process force takes a joint's torque through zero.
The compensated command
(:func:`compensated_command`) is the ``q`` whose loaded tool pose is the planned one, under a
model stiffness: the first-order step ``q += J(theta)^-1 e`` (``e`` the pose error at the
equilibrium), iterated until ``e`` is below a tolerance. With the true stiffness as the model the
compensated weld lands on the seam to that tolerance; with a fitted one the remaining error is
what the identification error costs.

Arrays are batched over a leading sample axis; SI units (m, rad, N); forces and positions in the
robot's base frame unless said otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:     # annotations only: fsw-plan --help reads ForceProfile without Pinocchio
    from fsw_ident.model import RobotModel
    from fsw_plan.cell.cell_file import Process

#: Phases of a weld, in order.
PHASES = ("plunge", "dwell", "traverse", "exit")
#: Joint angle change (rad) at which the equilibrium iteration stops.
EQUILIBRIUM_TOLERANCE = 1e-14
#: Position (m) and rotation (rad) error at which the compensation iteration stops.
COMPENSATION_TOLERANCE = 1e-10
MAX_ITERATIONS = 50
#: Joint angle change (rad) an equilibrium with joint laws may still show after its iterations.
CONVERGED = 1e-10
#: The streams a cell records of a weld and their default rates (Hz; 0 leaves a stream out):
#: the controller's joint states, the F/T sensor, the link-side encoders, a tracker
#: (:mod:`fsw_plan.weld.recording`).
DEFAULT_RATES_HZ = {"joint_states": 500.0, "wrench": 1000.0, "joint_deflection": 500.0,
                    "tracker": 0.0}


@dataclass(frozen=True)
class ForceProfile:
    """How the process force varies over a weld (s, Hz, fractions)."""

    plunge_s: float = 10.0           # forging force ramped from 0 to its nominal value
    dwell_s: float = 5.0             # held at the first point before the traverse
    exit_s: float = 5.0              # ramped back to 0 at the last point
    ramp_samples: int = 10           # samples of each ramp
    fluctuation: float = 0.10        # relative amplitude of the forging force's oscillation
    spindle_hz: float = 10.0         # its frequency: the spindle's (600 rpm)

    def __post_init__(self):
        for name in ("plunge_s", "dwell_s", "exit_s", "spindle_hz"):
            if not np.isfinite(getattr(self, name)) or getattr(self, name) < 0:
                raise ValueError(f"{name} must be a non-negative number")
        if not 0.0 <= self.fluctuation < 1.0:
            raise ValueError("the fluctuation must be in 0 .. 1")
        if self.ramp_samples < 1:
            raise ValueError("a ramp needs at least one sample")


@dataclass(frozen=True)
class WeldSchedule:
    """The samples of a weld: ``point (K,)`` index of the seam point (into the plan's rows),
    ``phase (K,)`` index into :data:`PHASES`, ``time_s (K,)``, ``force_seam (K, 3)`` N: the
    force of the workpiece on the tool in seam axes (travel, lateral, normal)."""

    point: np.ndarray
    phase: np.ndarray
    time_s: np.ndarray
    force_seam: np.ndarray


def weld_schedule(traverse_time_s: np.ndarray, process: Process,
                  profile: ForceProfile = ForceProfile()) -> WeldSchedule:
    """The samples of a weld along points reached at ``traverse_time_s (N,)`` s (from 0)."""
    n = len(traverse_time_s)
    ramp = np.linspace(0.0, 1.0, profile.ramp_samples + 1)[1:]
    plunge_t = profile.plunge_s * (ramp - 1.0) - profile.dwell_s
    dwell_t = np.array([-0.5 * profile.dwell_s]) if profile.dwell_s > 0 else np.zeros(0)
    traverse_t = np.asarray(traverse_time_s, dtype=float)
    exit_t = traverse_t[-1] + profile.exit_s * ramp
    point = np.concatenate([np.zeros(len(plunge_t) + len(dwell_t), int), np.arange(n),
                            np.full(len(exit_t), n - 1)])
    phase = np.concatenate([np.zeros(len(plunge_t), int), np.ones(len(dwell_t), int),
                            np.full(n, 2), np.full(len(exit_t), 3)])
    time_s = np.concatenate([plunge_t, dwell_t, traverse_t, exit_t])
    return WeldSchedule(point, phase, time_s,
                        process_force(time_s, phase, traverse_t[-1], process, profile))


def phase_at(time_s: np.ndarray, traverse_end_s: float, profile: ForceProfile) -> np.ndarray:
    """``(K,)`` index into :data:`PHASES` of each time (s; the traverse from 0 to
    ``traverse_end_s``): the plunge before the dwell, the exit after the traverse."""
    return np.select([time_s < -profile.dwell_s, time_s < 0.0, time_s <= traverse_end_s],
                     [0, 1, 2], 3)


def process_force(time_s: np.ndarray, phase: np.ndarray, traverse_end_s: float,
                  process: Process, profile: ForceProfile = ForceProfile()) -> np.ndarray:
    """``(K, 3)`` N: the force of the workpiece on the tool in seam axes (travel, lateral,
    normal) at times ``time_s (K,)`` s of phases ``phase (K,)``: the forging force ramped up
    over the plunge (from 0 at ``-dwell_s - plunge_s``), held over the dwell, fluctuating at
    the spindle frequency over the traverse (``0 .. traverse_end_s``) with the traverse and
    lateral forces on, ramped down to 0 over the exit."""
    time_s = np.asarray(time_s, dtype=float)
    forging = process.forging_force
    plunge_start = -profile.dwell_s - profile.plunge_s
    rising = (np.clip((time_s - plunge_start) / profile.plunge_s, 0.0, 1.0)
              if profile.plunge_s > 0 else np.ones_like(time_s))
    falling = (1.0 - np.clip((time_s - traverse_end_s) / profile.exit_s, 0.0, 1.0)
               if profile.exit_s > 0 else np.zeros_like(time_s))
    fluctuating = 1.0 + profile.fluctuation * np.sin(2 * np.pi * profile.spindle_hz * time_s)
    normal = forging * np.choose(phase, [rising, np.ones_like(time_s), fluctuating, falling])
    moving = (phase == 2).astype(float)
    return np.stack([-process.forward_to_normal * forging * moving,
                     process.lateral_force * moving, normal], -1)


@dataclass(frozen=True)
class ReferenceState:
    """The state of the arm a weld's deflections are counted from, per sample: link-side
    angles ``theta (K, n)`` rad held by the motor command ``command (K, n)`` rad, the gearboxes'
    torques ``torque (K, n)`` N*m there, and the arm's weight linearized there, ``(g, dg/dtheta)``
    ((K, n), (K, n, n)), or None (left out)."""

    theta: np.ndarray
    command: np.ndarray
    torque: np.ndarray
    gravity: tuple[np.ndarray, np.ndarray] | None = None

    def at(self, rows: np.ndarray) -> "ReferenceState":
        """The states of samples ``rows`` (indices)."""
        gravity = None if self.gravity is None else tuple(g[rows] for g in self.gravity)
        return ReferenceState(self.theta[rows], self.command[rows], self.torque[rows], gravity)

    def with_command(self, command: np.ndarray) -> "ReferenceState":
        """The same state held by another command (the one the controller was taught)."""
        return replace(self, command=command)


def rigid_reference(q: np.ndarray,
                    gravity: tuple[np.ndarray, np.ndarray] | None = None) -> ReferenceState:
    """The unloaded, undeflected arm at ``q (K, n)`` rad (no torque in the gearboxes): the
    deflections counted from it are the whole ones; ``gravity`` linearized about ``q``."""
    return ReferenceState(q, q, np.zeros_like(q), gravity)


def taught_state(robot: RobotModel, theta: np.ndarray, joints) -> ReferenceState:
    """The arm taught at the link-side angles ``theta (K, n)`` rad under its weight alone, for
    ``joints`` (a compliance ``(n, n)`` or :class:`fsw_ident.model.JointModels`,
    :func:`fsw_plan.cell.robot_stiffness.deflection_model`).

    With joint laws the gearboxes carry gravity's and the compensators' torques there
    (:func:`fsw_plan.index.joint_deflection.taught_torque`), which sets where on its curve each
    joint works; the command is ``theta - f(tau_t)``. Linear springs (the paper's model) are
    taught as before, the weight left out: a spring's deflection from the taught state does not
    depend on where on its line it starts, only on gravity's own slope ``dg/dtheta`` (0.07 to
    0.19 % of the joint stiffness of the ZK3000-500), which the linear model leaves out."""
    from fsw_plan.index.joint_deflection import is_laws, taught_torque
    if not is_laws(joints):
        return rigid_reference(theta)
    from fsw_ident.model import gravity_and_slope
    gravity = gravity_and_slope(robot, theta)
    torque = taught_torque(gravity[0], joints, theta)
    return ReferenceState(theta, theta - joints.deflection(torque), torque, gravity)


def loaded_joints(robot: RobotModel, frame: str, q: np.ndarray, force: np.ndarray,
                  compliance, tolerance: float = EQUILIBRIUM_TOLERANCE,
                  gravity: tuple[np.ndarray, np.ndarray] | None = None,
                  reference: ReferenceState | None = None) -> np.ndarray:
    """``theta (K, n)``: link-side angles at the equilibrium ``theta - q = f(tau)`` of the
    commands ``q (K, n)`` rad under forces ``force (K, 3)`` N (base axes) at ``frame``'s origin;
    ``compliance`` is ``K_theta^-1`` (``f(tau) = C tau``) or the joint laws
    (:class:`fsw_ident.model.JointModels`, whose compensators add their torques), and the
    gearboxes carry ``tau = J(theta)^T [F; 0]``.

    With ``reference`` (a :class:`ReferenceState` of the same samples, e.g. the taught state,
    :func:`taught_state`) the deflection is counted from it: ``theta = theta_r + (q - q_r) +
    f(tau) - f(tau_r)``, the weight linearized about ``theta_r``, the law evaluated between the
    reference's gearbox torques and the loaded ones. Without it, from the rigid arm at ``q``
    (:func:`rigid_reference`), with ``gravity`` ``(g(q), dg/dq(q))`` ((K, n), (K, n, n);
    :func:`fsw_ident.model.gravity_and_slope`) the arm's weight sagging it too:
    ``- g(q) - dg/dq (theta - q)`` is added to the torque."""
    from fsw_ident.model import equilibrium_deflection
    from fsw_plan.index.joint_deflection import deflection_change, is_laws
    reference = rigid_reference(q, gravity) if reference is None else reference
    start = q + (reference.theta - reference.command)
    compensated = is_laws(compliance) and bool(compliance.compensators)

    def torque_of(deflection):
        theta = start + deflection
        jacobian = robot.jacobian(theta, frame)
        torque = np.einsum("kri,kr->ki", jacobian[:, :3, :], force)
        if reference.gravity is not None:
            torque = torque - reference.gravity[0] - np.einsum(
                "kij,kj->ki", reference.gravity[1], deflection + (start - reference.theta))
        if compensated:
            torque = torque + compliance.link_torque(theta)
        return torque

    def deflection_of(torque):
        return deflection_change(compliance, reference.torque, torque)

    deflection = equilibrium_deflection(torque_of, deflection_of, q.shape, MAX_ITERATIONS,
                                        tolerance)
    if is_laws(compliance):                       # a law's soft zone can be too soft to follow
        left = np.max(np.abs(deflection_of(torque_of(deflection)) - deflection), initial=0.0)
        if not left <= CONVERGED:
            raise ValueError(f"the statics did not converge in {MAX_ITERATIONS} iterations "
                             f"(a joint angle still changing by {left:.3g} rad): a joint law "
                             "softer than the arm's statics can follow")
    return start + deflection


def pose_error(robot: RobotModel, frame: str, theta: np.ndarray, target_rotation: np.ndarray,
               target_position: np.ndarray) -> np.ndarray:
    """``(K, 6)`` position (m) and small-angle rotation (rad) from ``frame`` at ``theta`` to the
    target pose, base axes."""
    from fsw_plan.kinematics.robot_ik import rotation_error
    rotation, position = robot.frame_pose(theta, frame)
    return np.concatenate([target_position - position, rotation_error(rotation, target_rotation)],
                          -1)


def compensated_command(robot: RobotModel, frame: str, q_planned: np.ndarray,
                        target_rotation: np.ndarray, target_position: np.ndarray,
                        force: np.ndarray, compliance,
                        tolerance: float = COMPENSATION_TOLERANCE,
                        reference: ReferenceState | None = None) -> tuple[np.ndarray, int]:
    """Commands ``(K, n)`` whose loaded pose (under ``force``, with the model ``compliance``, a
    matrix or joint laws as :func:`loaded_joints` takes them, its deflection counted from
    ``reference``) is the target pose (``(K, 3, 3)``, ``(K, 3)`` m, base frame), starting from
    the planned commands ``q_planned`` (the reference's command where there is one), and the
    number of iterations it took.

    Each iteration solves the equilibrium at the current command and moves the command by
    ``J(theta)^-1 e``; it converges at about the rate ``|C dJ^T F/dtheta|`` (a few iterations
    for a stiff arm). Raises ValueError if it has not reached ``tolerance`` after
    :data:`MAX_ITERATIONS`.
    """
    q = q_planned.copy()
    for iteration in range(1, MAX_ITERATIONS + 1):
        theta = loaded_joints(robot, frame, q, force, compliance, reference=reference)
        error = pose_error(robot, frame, theta, target_rotation, target_position)
        if np.max(np.abs(error), initial=0.0) <= tolerance:
            return q, iteration
        q = q + np.linalg.solve(robot.jacobian(theta, frame), error[..., None])[..., 0]
    raise ValueError(f"the compensated command did not converge in {MAX_ITERATIONS} iterations "
                     f"(pose error {np.max(np.abs(error)):.3g})")
