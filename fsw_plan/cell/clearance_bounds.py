"""Cheap lower bounds of the distances of a cell's collision pairs, batched in numpy.

Every body is enclosed in its bounding box (coal's local AABB, in the body's frame) and in the
sphere around that box; the floor is a half space. For a pair, the distance of the two spheres, and
of each sphere to the other body's box, are lower bounds of the bodies' distance (each enclosing
volume contains its body); against a half space, the box's distance to its plane is. A pair whose
bound exceeds the clearance by :data:`GUARD` cannot come closer than the clearance: the exact query
(:meth:`fsw_plan.cell.collision.CellGeometry.clear`) is needed only for the other pairs, and not at
all for a configuration where every pair is so proven. The bounds never call a pair closer than it
is; they only spare queries whose answer they know.

The bodies' placements come from the cell model's own joints (Pinocchio's joint placements and
axes) through :func:`fsw_ident.model.kinematics.joint_frames`, one serial chain per machine; a model
with a joint other than a revolute one has no bounds (every pair is queried).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import coal
import numpy as np
import pinocchio as pin

from fsw_ident.model import Chain, joint_frames, revolute_axis

#: m added to the clearance a bound must exceed: far more than coal's tolerance on a distance,
#: so that a pair the bounds prove clear is one coal finds clear too.
GUARD = 1e-4
#: Configurations at which a pair's boxes are tried before the rest (see ``unproven``).
SAMPLE = 64
#: A pair the spheres leave open at a larger share of a batch's configurations is queried
#: without trying the boxes: refining one costs about as much as querying it.
REFINE_SHARE = 0.5
#: Configurations whose sphere bounds are computed together: the pairs' gaps of a block stay in
#: the processor's cache (a whole batch's do not; about 4x the time).
BLOCK = 128


@dataclass(frozen=True, eq=False)
class ClearanceBounds:
    """Enclosing volumes of a cell's bodies (see the module docstring), in their joints' frames.

    ``chains``: per machine, the model's joint indices ``(n,)``, their entries in a
    configuration ``(n,)`` and their :class:`Chain` (its first placement in the world frame); ``joint (B,)`` each body's joint (0: the world);
    ``rotation (B, 3, 3)``, ``center (B, 3)``, ``half (B, 3)`` its box's axes, centre and
    half-extents (m), ``radius (B,)`` its sphere's about the box's centre (the box's own, or
    tighter where the shape tells: a cylinder's, a mesh's farthest vertex); ``plane (B, 4)`` a half space's outward
    normal and offset (``n . x <= d`` inside), NaN for the other bodies; ``pairs (P, 2)``.
    """

    chains: tuple[tuple[np.ndarray, np.ndarray, Chain], ...]
    joint: np.ndarray
    rotation: np.ndarray
    center: np.ndarray
    half: np.ndarray
    radius: np.ndarray
    plane: np.ndarray
    pairs: np.ndarray

    def frames(self, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotation ``(J, 3, 3, N)`` and origin ``(J, 3, N)`` of every joint of the model
        (index 0: the world) at configurations ``joints (N, nq)`` rad, the configurations last
        (each joint's and each coordinate's values side by side, as the bounds gather them)."""
        n = len(joints)
        count = 1 + sum(len(ids) for ids, _, _ in self.chains)
        rotation, origin = np.empty((count, 3, 3, n)), np.empty((count, 3, n))
        rotation[0], origin[0] = np.eye(3)[..., None], 0.0
        for ids, entries, chain in self.chains:
            turned, moved = joint_frames(chain, joints[:, entries])
            rotation[ids], origin[ids] = np.moveaxis(turned, 0, -1), np.moveaxis(moved, 0, -1)
        return rotation, origin

    def unproven(self, joints: np.ndarray, clearance: float) -> np.ndarray:
        """``(N, P)`` False where the bounds prove a pair at ``joints (N, nq)`` (rad) at least
        ``clearance`` (m) apart, True elsewhere: first the spheres (or a sphere and a half
        space); where they do not tell, the smaller body's sphere against the larger one's box
        (or the box against the half space), for the pairs the spheres leave open at no more
        than :data:`REFINE_SHARE` of the configurations. A pair the boxes leave unproven at
        some of the first :data:`SAMPLE` configurations it needs them at is not refined at the
        rest (it will be queried anyway)."""
        rotation, origin = self.frames(np.asarray(joints, dtype=float))
        at = np.take(rotation, self.joint, axis=0)                     # (B, 3, 3, N)
        center = np.take(origin, self.joint, axis=0) + np.einsum("bkln,bl->bkn", at,
                                                                  self.center)
        needed = clearance + GUARD
        solid, other = self._solid, self._other
        spheres, planes = self._sphere_pairs, self._plane_pairs
        unproven = np.empty((len(self.pairs), len(joints)), dtype=bool)      # (P, N)
        reach = (needed + self.radius[solid[spheres]] + self.radius[other[spheres]]) ** 2
        for start in range(0, len(joints), BLOCK):
            block = center[..., start:start + BLOCK]
            gap = np.take(block, solid[spheres], axis=0)
            gap -= np.take(block, other[spheres], axis=0)
            unproven[spheres, start:start + BLOCK] = \
                np.einsum("pkn,pkn->pn", gap, gap) <= reach[:, None]
        if planes.size:
            bodies, which = np.unique(other[planes], return_inverse=True)
            normal, offset = self._plane(at, origin, bodies)
            height = np.einsum("pkn,pkn->pn", np.take(normal, which, axis=0),
                               np.take(center, solid[planes], axis=0))
            unproven[planes] = height - np.take(offset, which, axis=0) \
                <= (needed + self.radius[solid[planes]])[:, None]
        # pairs the spheres leave open at most configurations are left to the exact query
        columns, rows = np.nonzero(unproven & (unproven.mean(axis=1) <= REFINE_SHARE)[:, None])
        sample = np.arange(columns.size) - np.searchsorted(columns, columns) < SAMPLE
        r, c = rows[sample], columns[sample]
        proven = self._box_bound(at, origin, center, r, c) > needed
        unproven[c, r] = ~proven
        # the rest, of the pairs the boxes proved at every configuration of the sample
        rest = ~sample & ~np.isin(columns, c[~proven])
        r, c = rows[rest], columns[rest]
        unproven[c, r] = ~(self._box_bound(at, origin, center, r, c) > needed)
        return unproven.T

    @cached_property
    def _solid(self) -> np.ndarray:
        """``(P,)`` each pair's body that is not a half space (no pair has two)."""
        return np.where(self._swap, self.pairs[:, 1], self.pairs[:, 0])

    @cached_property
    def _other(self) -> np.ndarray:
        return np.where(self._swap, self.pairs[:, 0], self.pairs[:, 1])

    @cached_property
    def _swap(self) -> np.ndarray:
        return ~np.isnan(self.plane[self.pairs[:, 0], 0])

    @cached_property
    def _on_plane(self) -> np.ndarray:
        return ~np.isnan(self.plane[self._other, 0])

    @cached_property
    def _sphere_pairs(self) -> np.ndarray:
        """Indices of the pairs of two solid bodies."""
        return np.nonzero(~self._on_plane)[0]

    @cached_property
    def _plane_pairs(self) -> np.ndarray:
        """Indices of the pairs of a solid body and a half space."""
        return np.nonzero(self._on_plane)[0]

    def _plane(self, at, origin, bodies, rows=slice(None)):
        """World normals ``(k, 3, ...)`` and offsets ``(k, ...)`` of the half spaces ``bodies
        (k,)`` at configurations ``rows`` (all of them, the configurations last; or one per
        body)."""
        normal = np.einsum("kij...,kj->ki...", at[bodies, :, :, rows], self.plane[bodies, :3])
        offset = self.plane[bodies, 3, None] if isinstance(rows, slice) else self.plane[bodies, 3]
        return normal, offset + np.einsum("ki...,ki...->k...", normal,
                                          origin[self.joint[bodies], :, rows])

    def _box_bound(self, at, origin, center, rows, columns) -> np.ndarray:
        """``(k,)`` lower bound (m) of the distance of pairs ``columns`` at configurations
        ``rows`` from the boxes: the smaller body's sphere to the larger one's box, or the box
        to the half space."""
        a, b = self._solid[columns], self._other[columns]
        plane = self._on_plane[columns]
        bound = np.empty(rows.size)
        pair = ~plane
        # the smaller body's sphere against the larger one's box
        small, large = a[pair], b[pair]
        turn = self.radius[small] > self.radius[large]
        small, large = np.where(turn, large, small), np.where(turn, small, large)
        r = rows[pair]
        gap = center[small, :, r] - center[large, :, r]
        bound[pair] = _sphere_to_box(_in_frame(self.rotation[large],
                                               _in_frame(at[large, :, :, r], gap)),
                                     self.half[large], self.radius[small])
        r, ar = rows[plane], a[plane]
        normal, offset = self._plane(at, origin, b[plane], r)
        extent = np.abs(_in_frame(self.rotation[ar], _in_frame(at[ar, :, :, r], normal)))
        bound[plane] = np.einsum("ki,ki->k", normal, center[ar, :, r]) - offset \
            - np.einsum("ki,ki->k", extent, self.half[ar])
        return bound


def _in_frame(rotation: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``(k, 3)`` vectors ``(k, 3)`` in the frames whose axes are ``rotation (k, 3, 3)``'s
    columns: ``R^T v``."""
    return np.einsum("kji,kj->ki", rotation, vector)


def _sphere_to_box(local: np.ndarray, half: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Distance (m) from spheres of ``radius (k,)`` centred at ``local (k, 3)`` in the frames of
    boxes centred at the origin with half-extents ``half (k, 3)``; negative: they overlap."""
    return np.linalg.norm(np.maximum(np.abs(local) - half, 0.0), axis=-1) - radius


def cell_bounds(model: pin.Model, geometry: pin.GeometryModel,
                pairs: np.ndarray) -> ClearanceBounds | None:
    """The :class:`ClearanceBounds` of a cell model and its checked ``pairs``; None when a joint
    is not revolute or the joints are not serial chains from the world."""
    chains, ids = [], []
    for index in range(1, model.njoints):
        axis = revolute_axis(model.joints[index])
        if axis is None:
            return None
        parent = model.parents[index]
        if parent == 0 and ids:
            chains.append(ids)
            ids = []
        elif parent != 0 and (not ids or parent != ids[-1][0]):
            return None
        ids.append((index, model.jointPlacements[index], axis))
    if ids:
        chains.append(ids)
    built = tuple((np.array([index for index, _, _ in chain]),
                   np.array([model.idx_qs[index] for index, _, _ in chain]),
                   Chain(np.array([placement.rotation for _, placement, _ in chain]),
                         np.array([placement.translation for _, placement, _ in chain]),
                         np.array([axis for _, _, axis in chain])))
                  for chain in chains)
    bodies = geometry.geometryObjects
    rotation, center, half = np.zeros((len(bodies), 3, 3)), np.zeros((len(bodies), 3)), \
        np.zeros((len(bodies), 3))
    radius, plane = np.zeros(len(bodies)), np.full((len(bodies), 4), np.nan)
    for index, body in enumerate(bodies):
        placement = body.placement
        rotation[index] = placement.rotation
        if isinstance(body.geometry, coal.Halfspace):
            normal = np.asarray(body.geometry.n, dtype=float)
            normal = placement.rotation @ (normal / np.linalg.norm(normal))
            offset = body.geometry.d / np.linalg.norm(body.geometry.n)
            plane[index] = [*normal, offset + normal @ placement.translation]
            continue
        shape = body.geometry
        shape.computeLocalAABB()
        swept = shape.getSweptSphereRadius()
        low = np.asarray(shape.aabb_local.min_, dtype=float) - swept
        high = np.asarray(shape.aabb_local.max_, dtype=float) + swept
        center[index] = placement.translation + placement.rotation @ (low + high) / 2
        half[index] = (high - low) / 2
        radius[index] = min(np.linalg.norm(half[index]),
                            _enclosing_radius(shape, (low + high) / 2) + swept)
    return ClearanceBounds(built, np.array([body.parentJoint for body in bodies]), rotation,
                           center, half, radius, plane, np.asarray(pairs, dtype=int))


def _enclosing_radius(shape: coal.CollisionGeometry, center: np.ndarray) -> float:
    """Radius (m) of a sphere about ``center`` (the shape's frame) that holds the shape, where
    the shape tells a tighter one than its box's; infinite otherwise."""
    if isinstance(shape, coal.Sphere):
        return shape.radius + np.linalg.norm(center)
    if isinstance(shape, (coal.Cylinder, coal.Cone)):
        return np.hypot(shape.radius, shape.halfLength) + np.linalg.norm(center)
    if isinstance(shape, coal.Capsule):
        return shape.radius + shape.halfLength + np.linalg.norm(center)
    if isinstance(shape, coal.ConvexBase):
        return float(np.max(np.linalg.norm(np.asarray(shape.points()) - center, axis=-1)))
    return np.inf
