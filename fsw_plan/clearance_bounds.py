"""Cheap lower bounds of the distances of a cell's collision pairs, batched in numpy.

Every body is enclosed in its bounding box (coal's local AABB, in the body's frame) and in the
sphere around that box; the floor is a half space. For a pair, the distance of the two spheres,
and of each sphere to the other body's box, are lower bounds of the bodies' distance (each
enclosing volume contains its body); against a half space, the box's distance to its plane is.
A pair whose bound exceeds the clearance by :data:`GUARD` cannot come closer than the
clearance: the exact query (:meth:`fsw_plan.collision.CellGeometry.clear`) is needed only for the
other pairs, and not at all for a configuration where every pair is so proven. The bounds never
call a pair closer than it is; they only spare queries whose answer they know.

The bodies' placements come from the cell model's own joints (Pinocchio's joint placements and
axes) through :func:`fsw_ident.kinematics.joint_frames`, one serial chain per machine; a model
with a joint other than a revolute one has no bounds (every pair is queried).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import coal
import numpy as np
import pinocchio as pin

from fsw_ident.kinematics import Chain, joint_frames

#: m added to the clearance a bound must exceed: far more than coal's tolerance on a distance,
#: so that a pair the bounds prove clear is one coal finds clear too.
GUARD = 1e-4
#: Configurations at which a pair's boxes are tried before the rest (see ``unproven``).
SAMPLE = 64
#: A pair the spheres leave open at a larger share of a batch's configurations is queried
#: without trying the boxes: refining one costs about as much as querying it.
REFINE_SHARE = 0.5
_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
         "JointModelRZ": (0.0, 0.0, 1.0)}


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
        """World rotation ``(N, J, 3, 3)`` and origin ``(N, J, 3)`` of every joint of the model
        (index 0: the world) at configurations ``joints (N, nq)`` rad."""
        n = len(joints)
        count = 1 + sum(len(ids) for ids, _, _ in self.chains)
        rotation = np.broadcast_to(np.eye(3), (n, count, 3, 3)).copy()
        origin = np.zeros((n, count, 3))
        for ids, entries, chain in self.chains:
            rotation[:, ids], origin[:, ids] = joint_frames(chain, joints[:, entries])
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
        at = rotation[:, self.joint]                                   # (N, B, 3, 3)
        center = origin[:, self.joint] + np.einsum("nbij,bj->nbi", at, self.center)
        needed = clearance + GUARD
        solid, other, on_plane = self._solid, self._other, self._on_plane
        spheres = ~on_plane
        reach = needed + self.radius[solid] + np.where(on_plane, 0.0, self.radius[other])
        gap = np.take(center, solid[spheres], axis=1) - np.take(center, other[spheres], axis=1)
        unproven = np.zeros((len(joints), len(self.pairs)), dtype=bool)
        unproven[:, spheres] = np.einsum("npi,npi->np", gap, gap) <= reach[spheres] ** 2
        if on_plane.any():
            normal, offset = self._plane(at, origin, slice(None), other[on_plane])
            unproven[:, on_plane] = np.einsum("npi,npi->np", normal,
                                              center[:, solid[on_plane]]) - offset \
                <= reach[on_plane]
        # pairs the spheres leave open at most configurations are left to the exact query
        columns, rows = np.nonzero((unproven & (unproven.mean(axis=0) <= REFINE_SHARE)).T)
        sample = np.arange(columns.size) - np.searchsorted(columns, columns) < SAMPLE
        r, c = rows[sample], columns[sample]
        proven = self._box_bound(at, origin, center, r, c) > needed
        unproven[r, c] = ~proven
        # the rest, of the pairs the boxes proved at every configuration of the sample
        rest = ~sample & ~np.isin(columns, c[~proven])
        r, c = rows[rest], columns[rest]
        unproven[r, c] = ~(self._box_bound(at, origin, center, r, c) > needed)
        return unproven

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

    def _plane(self, at, origin, rows, bodies):
        """World normals and offsets of the half spaces ``bodies`` at configurations ``rows``."""
        normal = np.einsum("...ij,...j->...i", at[rows, bodies], self.plane[bodies, :3])
        offset = self.plane[bodies, 3] + np.einsum("...i,...i->...", normal,
                                                   origin[rows, self.joint[bodies]])
        return normal, offset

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
        gap = center[r, small] - center[r, large]
        bound[pair] = _sphere_to_box(_in_frame(self.rotation[large], _in_frame(at[r, large], gap)),
                                     self.half[large], self.radius[small])
        r, ar = rows[plane], a[plane]
        normal, offset = self._plane(at, origin, r, b[plane])
        extent = np.abs(_in_frame(self.rotation[ar], _in_frame(at[r, ar], normal)))
        bound[plane] = np.einsum("ki,ki->k", normal, center[r, ar]) - offset \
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
        joint = model.joints[index]
        kind = joint.shortname()
        if kind == "JointModelRevoluteUnaligned":
            axis = np.array(joint.extract().axis, dtype=float)
        elif kind in _AXES:
            axis = np.array(_AXES[kind])
        else:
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
