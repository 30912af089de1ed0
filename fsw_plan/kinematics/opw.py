"""Closed-form kinematics of ortho-parallel arms with a spherical wrist (OPW).

Brandstoetter, Angerer, Hofbaur (2014), "An analytical solution of the inverse kinematics problem
of industrial serial manipulators with an ortho-parallel basis and a spherical wrist". Seven
lengths describe the arm (m): ``a1`` shoulder offset, ``a2`` elbow offset, ``b`` lateral offset,
``c1`` shoulder height, ``c2`` upper arm, ``c3`` forearm, ``c4`` wrist centre to flange.

The OPW angles ``theta`` relate to the robot's joint values ``q`` by ``theta = sign * q - offset``
(the convention of the ``opw_kinematics`` library), so one table of signs and offsets adapts a
vendor's zero and directions. The flange frame of these formulas is ``Rz(theta1) Ry(theta2 + theta3)
Rz(theta4) Ry(theta5) Rz(theta6)`` at the flange point; a robot model's tool frame differs from it
by a constant transform (:mod:`fsw_plan.kinematics.robot_ik` finds and checks it). All functions are
batched over leading axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Number of inverse-kinematics branches: shoulder front/back x elbow up/down x wrist flip.
N_BRANCHES = 8


@dataclass(frozen=True)
class OpwParameters:
    """The seven OPW lengths (m) and the joint signs and offsets (rad) of ``theta = s q - o``."""

    a1: float
    a2: float
    b: float
    c1: float
    c2: float
    c3: float
    c4: float
    signs: tuple[float, ...] = (1.0,) * 6
    offsets: tuple[float, ...] = (0.0,) * 6


def _rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, -s, zero], -1), np.stack([s, c, zero], -1),
                     np.stack([zero, zero, one], -1)], -2)


def _rot_y(angle):
    c, s = np.cos(angle), np.sin(angle)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, zero, s], -1), np.stack([zero, one, zero], -1),
                     np.stack([-s, zero, c], -1)], -2)


def opw_forward(params: OpwParameters, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flange rotation ``(..., 3, 3)`` and position ``(..., 3)`` (m) at joint values ``(..., 6)``."""
    theta = np.asarray(q, dtype=float) * np.asarray(params.signs) - np.asarray(params.offsets)
    t1, t2, t3, t4, t5, t6 = np.moveaxis(theta, -1, 0)
    psi3 = np.arctan2(params.a2, params.c3)
    k = np.hypot(params.a2, params.c3)
    cx1 = params.c2 * np.sin(t2) + k * np.sin(t2 + t3 + psi3) + params.a1
    cz1 = params.c2 * np.cos(t2) + k * np.cos(t2 + t3 + psi3)
    centre = np.stack([cx1 * np.cos(t1) - params.b * np.sin(t1),
                       cx1 * np.sin(t1) + params.b * np.cos(t1),
                       cz1 + params.c1], -1)
    rotation = (_rot_z(t1) @ _rot_y(t2 + t3)) @ (_rot_z(t4) @ _rot_y(t5) @ _rot_z(t6))
    return rotation, centre + params.c4 * rotation[..., :, 2]


def opw_inverse(params: OpwParameters, rotation: np.ndarray,
                position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All eight solutions for flange poses ``(..., 3, 3)``, ``(..., 3)`` (m).

    Returns ``q (..., 8, 6)`` (rad, each wrapped to ``(-pi, pi]``) and ``reachable (..., 8)``: a
    branch whose arm cannot reach the wrist centre is marked False (its angles are NaN). Joint
    limits are not applied here. At the wrist singularity (theta5 = 0) joints 4 and 6 are not
    determined and the angles returned for them are not a solution: callers keep away from it
    (the planner's minimum wrist angle).
    """
    rotation = np.asarray(rotation, dtype=float)
    position = np.asarray(position, dtype=float)
    a1, a2, b, c1, c2, c3 = params.a1, params.a2, params.b, params.c1, params.c2, params.c3
    centre = position - params.c4 * rotation[..., :, 2]
    cx, cy, cz = np.moveaxis(centre, -1, 0)
    with np.errstate(invalid="ignore"):
        nx1 = np.sqrt(cx ** 2 + cy ** 2 - b ** 2) - a1
        height = cz - c1
        s1_sq = nx1 ** 2 + height ** 2
        s2_sq = (nx1 + 2 * a1) ** 2 + height ** 2
        k_sq = a2 ** 2 + c3 ** 2
        s1, s2, k = np.sqrt(s1_sq), np.sqrt(s2_sq), np.sqrt(k_sq)
        base = np.arctan2(cy, cx)
        front = base - np.arctan2(b, nx1 + a1)
        back = base + np.arctan2(b, nx1 + a1) - np.pi
        elbow_front = np.arccos(_clip_reach((s1_sq + c2 ** 2 - k_sq) / (2 * s1 * c2)))
        elbow_back = np.arccos(_clip_reach((s2_sq + c2 ** 2 - k_sq) / (2 * s2 * c2)))
        reach_front = np.arccos(_clip_reach((s1_sq - c2 ** 2 - k_sq) / (2 * c2 * k)))
        reach_back = np.arccos(_clip_reach((s2_sq - c2 ** 2 - k_sq) / (2 * c2 * k)))
    aim_front = np.arctan2(nx1, height)
    aim_back = np.arctan2(nx1 + 2 * a1, height)
    elbow_bend = np.arctan2(a2, c3)
    theta1 = np.stack([front, front, back, back], -1)
    theta2 = np.stack([-elbow_front + aim_front, elbow_front + aim_front,
                       -elbow_back - aim_back, elbow_back - aim_back], -1)
    theta3 = np.stack([reach_front - elbow_bend, -reach_front - elbow_bend,
                       reach_back - elbow_bend, -reach_back - elbow_bend], -1)
    wrist = _wrist(rotation[..., None, :, :], theta1, theta2 + theta3)
    arm = np.stack([theta1, theta2, theta3], -1)
    theta = np.concatenate([np.repeat(arm, 2, axis=-2), wrist], -1)
    q = (theta + np.asarray(params.offsets)) * np.asarray(params.signs)
    q = np.pi - _turns_off(np.pi - q)              # wrapped to (-pi, pi]
    reachable = np.all(np.isfinite(q), axis=-1)
    return q, reachable


def _turns_off(angle):
    """``angle % 2 pi`` (rad, in ``[0, 2 pi)``), computed only where ``angle`` is outside that
    range (the remainder of an angle inside it is the angle itself); ``angle`` is overwritten."""
    turn = 2 * np.pi
    outside = np.signbit(angle) | (angle >= turn)     # -0.0 too: its remainder is +0.0
    angle[outside] %= turn
    return angle


def _clip_reach(cosine):
    """``cosine`` with rounding just beyond +-1 forgiven; NaN where the arm truly cannot reach."""
    tolerance = 1e-12
    cosine = np.where(np.abs(cosine) <= 1.0 + tolerance, np.clip(cosine, -1.0, 1.0), np.nan)
    return cosine


def _wrist(rotation, theta1, theta23):
    """Both wrist solutions ``(..., 4, 2, 3)`` -> flattened ``(..., 8, 3)`` for each arm branch."""
    s1, c1 = np.sin(theta1), np.cos(theta1)
    s23, c23 = np.sin(theta23), np.cos(theta23)
    r = rotation
    m = r[..., 0, 2] * s23 * c1 + r[..., 1, 2] * s23 * s1 + r[..., 2, 2] * c23
    theta4 = np.arctan2(r[..., 1, 2] * c1 - r[..., 0, 2] * s1,
                        r[..., 0, 2] * c23 * c1 + r[..., 1, 2] * c23 * s1 - r[..., 2, 2] * s23)
    theta5 = np.arctan2(np.sqrt(np.clip(1.0 - m ** 2, 0.0, None)), m)
    theta6 = np.arctan2(r[..., 0, 1] * s23 * c1 + r[..., 1, 1] * s23 * s1 + r[..., 2, 1] * c23,
                        -r[..., 0, 0] * s23 * c1 - r[..., 1, 0] * s23 * s1 - r[..., 2, 0] * c23)
    straight = np.stack([theta4, theta5, theta6], -1)
    flipped = np.stack([theta4 + np.pi, -theta5, theta6 - np.pi], -1)
    both = np.stack([straight, flipped], -2)
    return both.reshape(both.shape[:-3] + (N_BRANCHES, 3))
