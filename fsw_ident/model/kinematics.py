"""Batched forward kinematics, Jacobians and kinematic Hessians of a serial revolute chain.

Conventions (used by everything that imports this module):

* SI units: metres, radians.
* A chain is ``n`` revolute joints. Joint ``i`` is placed relative to the frame of joint ``i-1``
  (joint 0 relative to the world) by a fixed rotation and translation, then turns by ``q_i`` about
  its unit ``axis`` given in its own frame. This is how Pinocchio stores a model.
* A point of interest ("frame") is rigidly attached to one joint's frame.
* Jacobians are ``6 x n`` with world-aligned axes at the point, linear part first (Pinocchio's
  ``LOCAL_WORLD_ALIGNED``): ``[v; w] = J @ dq``.
* Every function takes joint angles of shape ``(..., n)`` and vectorises over the leading axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Chain:
    """Fixed geometry of a serial revolute chain (arrays are read-only).

    Attributes:
        placement_rotation: ``(n, 3, 3)`` rotation of joint ``i``'s frame in its parent's frame.
        placement_translation: ``(n, 3)`` origin of joint ``i``'s frame in its parent's frame, m.
        axis: ``(n, 3)`` unit rotation axis of joint ``i`` in its own frame.
    """

    placement_rotation: np.ndarray
    placement_translation: np.ndarray
    axis: np.ndarray

    def __post_init__(self):
        for name in ("placement_rotation", "placement_translation", "axis"):
            array = np.array(getattr(self, name), dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        # Rfix @ Rot(axis, q) = A + sin(q) B + (1 - cos(q)) C with Rodrigues' formula.
        skew = skew_matrix(self.axis)
        rodrigues = np.stack(
            [self.placement_rotation, self.placement_rotation @ skew,
             self.placement_rotation @ skew @ skew], axis=1)
        rodrigues.setflags(write=False)
        object.__setattr__(self, "_rodrigues", rodrigues)

    @property
    def n_joints(self) -> int:
        return self.axis.shape[0]

    def with_base_placement(self, rotation, translation) -> "Chain":
        """The same chain mounted with its base at ``(rotation, translation)`` in a new world."""
        rotation = np.asarray(rotation, dtype=float)
        placement_rotation = self.placement_rotation.copy()
        placement_translation = self.placement_translation.copy()
        placement_rotation[0] = rotation @ placement_rotation[0]
        placement_translation[0] = rotation @ placement_translation[0] + np.asarray(translation)
        return Chain(placement_rotation, placement_translation, self.axis)


def skew_matrix(vector: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` cross-product matrix of ``(..., 3)`` vectors: ``skew(a) @ b == a x b``."""
    vector = np.asarray(vector, dtype=float)
    x, y, z = vector[..., 0], vector[..., 1], vector[..., 2]
    zero = np.zeros_like(x)
    return np.stack([np.stack([zero, -z, y], -1),
                     np.stack([z, zero, -x], -1),
                     np.stack([-y, x, zero], -1)], -2)


def rows_times(matrices: np.ndarray, constant: np.ndarray) -> np.ndarray:
    """``matrices (..., r, k) @ constant`` (``(k, m)`` or ``(k,)``) as one product of all the
    stack's rows with ``constant``: the same dot products as numpy's product of each matrix
    (bit for bit with the BLAS measured; the plans were compared byte for byte), without a
    product call per matrix (several times faster on small matrices)."""
    flat = matrices.reshape(-1, matrices.shape[-1]) @ constant
    return flat.reshape(matrices.shape[:-1] + np.shape(constant)[1:])


def joint_frames(chain: Chain, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World placement of every joint frame after its motion.

    Returns:
        ``(rotation, origin)``: ``(..., n, 3, 3)`` and ``(..., n, 3)`` (m).
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1] != chain.n_joints:
        raise ValueError(f"expected {chain.n_joints} joint angles, got {q.shape[-1]}")
    batch, n = q.shape[:-1], chain.n_joints
    sin, versine = np.sin(q), 1.0 - np.cos(q)
    rotations, origins = np.empty(batch + (n, 3, 3)), np.empty(batch + (n, 3))
    local, term = np.empty(batch + (3, 3)), np.empty(batch + (3, 3))
    rotation = np.broadcast_to(np.eye(3), batch + (3, 3))
    origin = np.zeros(batch + (3,))
    for i in range(n):
        # each frame written in place (no list of frames stacked at the end), the same
        # operations in the same order as origin + R t_i and R (a + sin b + (1 - cos) c)
        np.add(origin, rows_times(rotation, chain.placement_translation[i]),
               out=origins[..., i, :])
        a, b, c = chain._rodrigues[i]
        np.multiply(sin[..., i, None, None], b, out=local)
        np.add(a, local, out=local)
        np.multiply(versine[..., i, None, None], c, out=term)
        local += term
        np.matmul(rotation, local, out=rotations[..., i, :, :])
        rotation, origin = rotations[..., i, :, :], origins[..., i, :]
    return rotations, origins


def frame_pose(chain: Chain, q: np.ndarray, parent: int, rotation: np.ndarray,
               translation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World rotation ``(..., 3, 3)`` and position ``(..., 3)`` (m) of a frame.

    The frame is attached to joint ``parent`` (0-based; -1 for the world) at ``rotation``,
    ``translation`` in that joint's frame.
    """
    return _frame_pose(joint_frames(chain, q), q, parent, rotation, translation)


def _frame_pose(frames, q, parent, rotation, translation):
    if parent < 0:
        batch = np.shape(q)[:-1]
        return (np.broadcast_to(rotation, batch + (3, 3)).copy(),
                np.broadcast_to(translation, batch + (3,)).copy())
    joint_rotation, joint_origin = frames[0][..., parent, :, :], frames[1][..., parent, :]
    return (rows_times(joint_rotation, rotation),
            joint_origin + rows_times(joint_rotation, translation))


def world_axes(chain: Chain, frames: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """``(..., n, 3)`` world axis ``R_j a_j`` of every joint."""
    rotation = frames[0]
    axes = np.empty(rotation.shape[:-1])
    for j in range(chain.n_joints):
        axes[..., j, :] = rows_times(rotation[..., j, :, :], chain.axis[j])
    return axes


def jacobian(chain: Chain, q: np.ndarray, parent: int, translation: np.ndarray) -> np.ndarray:
    """``(..., 6, n)`` Jacobian of the point ``translation`` (m) in joint ``parent``'s frame.

    Column ``j`` is ``[z_j x (p - o_j); z_j]`` for the joints that carry the point, zero for the
    others, with ``z_j`` the world axis and ``o_j`` the origin of joint ``j``.
    """
    return jacobian_of_frames(chain, joint_frames(chain, q), q, parent, translation)


def jacobian_of_frames(chain: Chain, frames: tuple[np.ndarray, np.ndarray], q: np.ndarray,
                       parent: int, translation: np.ndarray) -> np.ndarray:
    """:func:`jacobian` from the joint frames of :func:`joint_frames` at ``q``, for a caller
    that uses them for more (the bodies' centres of mass of gravity's torques)."""
    _, point = _frame_pose(frames, q, parent, np.eye(3), translation)
    axes = world_axes(chain, frames)
    linear = np.cross(axes, point[..., None, :] - frames[1])
    result = np.concatenate([linear, axes], axis=-1)  # (..., n, 6)
    result[..., parent + 1:, :] = 0.0
    return np.swapaxes(result, -1, -2)


def wrench_torque_map(chain: Chain, q: np.ndarray, parent: int, rotation: np.ndarray,
                      translation: np.ndarray) -> np.ndarray:
    """``(..., n, 6)`` joint torques per unit wrench ``[F; M]`` given in the axes of a frame and
    acting at its origin: ``J^T diag(R, R)``, with ``R`` the frame's world rotation."""
    frames = joint_frames(chain, q)
    frame_rotation, _ = _frame_pose(frames, q, parent, rotation, translation)
    transposed = np.swapaxes(jacobian_of_frames(chain, frames, q, parent, translation), -1, -2)
    return np.concatenate([transposed[..., :3] @ frame_rotation,
                           transposed[..., 3:] @ frame_rotation], axis=-1)


def kinematic_hessian(chain: Chain, q: np.ndarray, parent: int,
                      translation: np.ndarray) -> np.ndarray:
    """``(..., n, 6, n)`` derivatives of :func:`jacobian`: ``H[..., i, :, j] = dJ[:, j] / dq_i``.

    Turning joint ``i`` rotates everything it carries about ``z_i`` through ``o_i``: for
    ``i <= j`` the axis ``z_j`` and the lever ``p - o_j`` of column ``j`` turn with it; for ``i > j``
    only the point ``p`` moves, by ``z_i x (p - o_i)``.
    """
    frames = joint_frames(chain, q)
    _, point = _frame_pose(frames, q, parent, np.eye(3), translation)
    z = world_axes(chain, frames)                        # (..., n, 3)
    lever = point[..., None, :] - frames[1]              # (..., n, 3): p - o_j
    n = chain.n_joints
    zi = z[..., :, None, :]                              # joint i along axis -3
    zj = z[..., None, :, :]                              # joint j along axis -2
    lever_j = lever[..., None, :, :]
    lever_i = lever[..., :, None, :]
    # i <= j: d z_j = z_i x z_j, d(p - o_j) = z_i x (p - o_j)
    dz_proximal = np.cross(zi, zj)
    dv_proximal = np.cross(dz_proximal, lever_j) + np.cross(zj, np.cross(zi, lever_j))
    # i > j: d z_j = 0, d p = z_i x (p - o_i)
    dv_distal = np.cross(zj, np.cross(zi, lever_i))
    proximal = np.arange(n)[:, None] <= np.arange(n)[None, :]   # [i, j]
    dv = np.where(proximal[..., None], dv_proximal, dv_distal)
    dz = np.where(proximal[..., None], dz_proximal, 0.0)
    carried = np.arange(n) <= parent
    mask = (carried[:, None] & carried[None, :])[..., None]
    hessian = np.concatenate([dv, dz], axis=-1) * mask   # (..., i, j, 6)
    return np.swapaxes(hessian, -1, -2)
