"""Whether a protocol can tell each joint's laws apart (:mod:`fsw_ident.fit.joint_model_choice`),
before it runs, and the load steps it lacks.

From the protocol's plateaus in time order, each joint's gearbox torque ``tau = J^T W - g(q)``
(N*m, at the commanded angles: the deflections change it by far less than the zones below) is
read against the joint's *zone* ``z``: the catalogues give lost motion at about +-3 % of the
rated torque, so ``z`` is 3 % of the joint's effort limit in the robot model (3 % of the largest
torque the protocol reaches where the model gives none). A law is told from the linear spring
when the plateaus show what sets it apart:

* ``lost-motion``: at least :data:`NEAR_ZERO_PLATEAUS` loaded plateaus within ``+-z`` (small
  steps near zero torque, where the zone bends) and plateaus beyond ``z`` of both signs (the zone
  passed through). A joint that gravity holds beyond ``z`` at every plateau never enters its
  zone: lost motion cannot matter there, and is not asked for;
* ``hysteresis``: a torque level (within ``z``) that one pose reaches both loading (a rise of
  more than ``z`` from the plateau before) and unloading (a fall of more than ``z``): the two
  branches compared at one torque;
* ``multilinear``: at least :data:`SLOPE_LEVELS` torque magnitudes more than ``z`` apart (steps
  below and above a breakpoint).

Where a law cannot be told apart, the steps proposed are increments that put the joint within
``+-z`` of zero torque, and the negatives of the load directions that turn it most and have
none yet (both signs of torque; the unloaded holds after them are reached loading and
unloading).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fsw_ident.model.gravity import gravity_torque
from fsw_ident.model.robot import RobotModel
from fsw_ident.model.statics import load_torque
from fsw_ident.rig.load_test import LoadProtocol

#: The share of the rated torque over which catalogues give lost motion.
ZONE_SHARE = 0.03
#: Effort limits at or above this (N*m) are no rating: a model file's stand-in for unlimited.
UNRATED_NM = 1e8
#: Plateaus needed within the zone to see it bend, each loaded by a step of at least
#: :data:`STEP_SHARE` of the zone (an unloaded hold near zero torque shows no bend).
NEAR_ZERO_PLATEAUS = 2
STEP_SHARE = 0.3
#: Torque magnitudes needed, more than a zone apart, to place a breakpoint.
SLOPE_LEVELS = 3


@dataclass
class JointLawVerdict:
    """What the protocol shows of one joint's law: its zone ``zone_nm`` (N*m), the plateaus
    within it, whether the plateaus reach both signs beyond it, the torque levels, whether one
    level is reached loading and unloading; each law (``distinguishes``: law -> bool; lost
    motion left out where gravity holds the joint beyond its zone) and the steps proposed."""

    joint: str
    zone_nm: float
    near_zero: int
    both_signs: bool
    levels: int
    loading_and_unloading: bool
    reaches_zone: bool
    distinguishes: dict[str, bool]
    proposals: list[str] = field(default_factory=list)

    @property
    def missing(self) -> list[str]:
        """The laws the protocol cannot tell from the linear spring at this joint."""
        return [law for law, told in self.distinguishes.items() if not told]


def plateau_torques(robot: RobotModel, protocol: LoadProtocol, wrench_frame: str
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The gearbox torques (M, n) N*m of the protocol's holds in time order, the loads' share
    of them ``J^T W`` (M, n) N*m, and each hold's pose (M,)."""
    times, poses, loads = protocol.schedule
    holds = [m for m in range(1, len(times))
             if np.array_equal(poses[m], poses[m - 1]) and np.array_equal(loads[m], loads[m - 1])]
    q, wrench = poses[holds], loads[holds]
    pose_index = np.cumsum(np.r_[True, np.any(q[1:] != q[:-1], axis=1)]) - 1
    loaded = load_torque(robot, q, wrench, wrench_frame)
    return loaded - gravity_torque(robot, q), loaded, pose_index


def joint_law_verdicts(robot: RobotModel, protocol: LoadProtocol, wrench_frame: str
                       ) -> list[JointLawVerdict]:
    """Per joint, whether ``protocol`` tells its laws apart, and the steps it lacks."""
    torque, step, pose = plateau_torques(robot, protocol, wrench_frame)
    rated = np.asarray(robot.pin_model.effortLimit, dtype=float)
    verdicts = []
    for joint, name in enumerate(robot.joint_names):
        tau = torque[:, joint]
        largest = float(np.max(np.abs(tau), initial=0.0))
        zone = ZONE_SHARE * (rated[joint] if 0 < rated[joint] < UNRATED_NM else largest)
        near_zero = int(np.count_nonzero((np.abs(tau) <= zone)
                                         & (np.abs(step[:, joint]) >= STEP_SHARE * zone)))
        both_signs = bool(np.any(tau > zone) and np.any(tau < -zone))
        levels = _levels(np.abs(tau), zone)
        loop = _loading_and_unloading(tau, pose, zone)
        reaches = bool(np.any(np.abs(tau) <= zone) or both_signs)
        distinguishes = {"multilinear": levels >= SLOPE_LEVELS, "hysteresis": loop}
        if reaches:
            distinguishes["lost-motion"] = near_zero >= NEAR_ZERO_PLATEAUS and both_signs
        verdict = JointLawVerdict(name, zone, near_zero, both_signs, levels, loop, reaches,
                                  distinguishes)
        verdict.proposals = _proposals(verdict, robot, protocol, wrench_frame, joint)
        verdicts.append(verdict)
    return verdicts


def _levels(magnitude: np.ndarray, zone: float) -> int:
    """How many torque magnitudes more than ``zone`` apart the plateaus hold."""
    levels, last = 0, -np.inf
    for value in np.sort(magnitude):
        if value - last > zone:
            levels, last = levels + 1, value
    return levels


def _loading_and_unloading(tau: np.ndarray, pose: np.ndarray, zone: float) -> bool:
    """Whether one pose reaches a torque level (within ``zone``) by a rise and by a fall, each
    more than ``zone`` from the plateau before."""
    change = np.r_[0.0, np.diff(tau)]
    change[np.r_[True, pose[1:] != pose[:-1]]] = 0.0       # a pose's first hold: after a move
    for p in np.unique(pose):
        rows = pose == p
        rising, falling = tau[rows & (change > zone)], tau[rows & (change < -zone)]
        if rising.size and falling.size and np.min(
                np.abs(rising[:, None] - falling[None, :])) <= zone:
            return True
    return False


def _proposals(verdict: JointLawVerdict, robot: RobotModel, protocol: LoadProtocol,
               wrench_frame: str, joint: int) -> list[str]:
    """The steps that would let the protocol tell ``verdict``'s missing laws apart."""
    missing = verdict.missing
    if not missing:
        return []
    q = protocol.poses
    gravity = gravity_torque(robot, q)[:, joint]                               # (P,)
    unit = np.stack([load_torque(robot, q, np.repeat(load[None], len(q), axis=0),
                                 wrench_frame)[:, joint] for load in protocol.loads], axis=1)
    loads = np.asarray(protocol.loads, dtype=float)
    unit_loads = loads / np.maximum(np.linalg.norm(loads, axis=1, keepdims=True), 1e-300)
    mirrored = np.any(unit_loads @ unit_loads.T < -1.0 + 1e-9, axis=1)     # its negative too
    strength = np.where(mirrored, -1.0, np.max(np.abs(unit), axis=0))
    strongest = [d for d in np.argsort(-strength) if not mirrored[d]][:2]
    proposals = []
    if "lost-motion" in missing and verdict.near_zero < NEAR_ZERO_PLATEAUS:
        fraction = _small_increment(gravity, unit, verdict.zone_nm)
        if fraction is not None:
            proposals.append(f"an increment of {fraction:g} (within +-{verdict.zone_nm:.3g} "
                             "N*m of zero torque)")
    if ("lost-motion" in missing and not verdict.both_signs) or "hysteresis" in missing:
        if strongest:
            directions = ", ".join(str(d + 1) for d in sorted(strongest))
            proposals.append(f"the negatives of load directions {directions} (both signs of "
                             "torque, each reached loading and unloading)")
        else:
            proposals.append("larger loads or other poses (every load direction is there "
                             "with both signs, and the torque keeps its sign)")
    if "multilinear" in missing:
        proposals.append(f"increments at {SLOPE_LEVELS} or more torque levels more than "
                         f"{verdict.zone_nm:.3g} N*m apart")
    return proposals


def _small_increment(gravity: np.ndarray, unit: np.ndarray, zone: float) -> float | None:
    """The largest increment (a multiple of 0.05 up to 0.5) that puts the joint within half its
    zone of zero torque, by a step of at least :data:`STEP_SHARE` of it, at some pose and load
    direction, from its gravity torques (P,) and its torque per unit of each load (P, D); None
    where no load brings it there."""
    for fraction in np.arange(0.5, 0.0, -0.05):
        step = fraction * unit
        inside = (np.abs(step - gravity[:, None]) <= 0.5 * zone) & (np.abs(step)
                                                                   >= STEP_SHARE * zone)
        if np.any(inside):
            return float(np.round(fraction, 2))
    return None
