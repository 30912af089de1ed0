"""The cell's collision bodies at given joints as the planner sees them (what ``fsw-plan
check-cell`` reports and draws).

For each configuration (robot joints, positioner joints, rad): the smallest distance over the
checked pairs and the pair, every pair closer than the clearance, and a PNG of the bodies
(matplotlib 3D: boxes, cylinders and spheres drawn as their surfaces, meshes as their convex
hull's vertices, the floor as a square around the cell).
"""

from __future__ import annotations

from pathlib import Path

import coal
import numpy as np
from matplotlib.figure import Figure

from fsw_ident.files import save_png
from fsw_plan.cell.collision import CellGeometry


def close_pairs(geometry: CellGeometry, distances: np.ndarray, clearance: float) -> list[dict]:
    """Every checked pair closer than ``clearance`` (m), nearest first, from the ``(P,)``
    distances of the pairs at one configuration (:meth:`CellGeometry.pair_distances`)."""
    found = [{"pair": geometry.pair_name(i), "distance_mm": 1e3 * distance}
             for i, distance in enumerate(distances) if distance < clearance]
    return sorted(found, key=lambda item: item["distance_mm"])


def _surface(shape, rotation, translation):
    """``(X, Y, Z)`` grids of a primitive's surface in the cell frame, or None."""
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, 1, 2))
    if isinstance(shape, coal.Box):
        half = np.asarray(shape.halfSide)
        faces = []
        for axis in range(3):
            for sign in (-1, 1):
                others = [a for a in range(3) if a != axis]
                a, b = np.meshgrid([-1, 1], [-1, 1])
                point = np.zeros((2, 2, 3))
                point[..., axis] = sign
                point[..., others[0]], point[..., others[1]] = a, b
                faces.append(point * half)
        return [_placed(face, rotation, translation) for face in faces]
    if isinstance(shape, coal.Cylinder):
        radius, half = shape.radius, shape.halfLength
        side = np.stack([radius * np.cos(u), radius * np.sin(u), half * (2 * v - 1)], -1)
        rim = np.linspace(0, radius, 2)[:, None]
        caps = [np.stack([rim * np.cos(u[0]), rim * np.sin(u[0]), np.full((2, 24), z)], -1)
                for z in (-half, half)]
        return [_placed(p, rotation, translation) for p in [side, *caps]]
    if isinstance(shape, coal.Sphere):
        a, b = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
        r = shape.radius
        ball = np.stack([r * np.sin(b) * np.cos(a), r * np.sin(b) * np.sin(a), r * np.cos(b)], -1)
        return [_placed(ball, rotation, translation)]
    return None


def _placed(points, rotation, translation):
    return points @ rotation.T + translation


def plot_bodies(path: Path, geometry: CellGeometry, joints: np.ndarray, title: str,
                near: set[str]) -> None:
    """A 3D view of the bodies at ``joints (8,)``; bodies named in ``near`` drawn in red."""
    figure = Figure(figsize=(9, 8), layout="constrained")
    axes = figure.add_subplot(projection="3d")
    placements = geometry.placements(joints)
    points = []
    for body, name, (rotation, translation) in zip(geometry.geometry.geometryObjects,
                                                   geometry.names, placements):
        shape = body.geometry
        machine = name.split("/", 1)[0]
        color = "tab:red" if name in near else {
            "robot": "tab:orange", "positioner": "tab:blue", "workpiece": "tab:green",
            "fixture": "tab:purple"}.get(machine, "tab:gray")
        if isinstance(shape, coal.Halfspace):
            continue
        surfaces = _surface(shape, rotation, translation)
        if surfaces is None:              # a mesh's convex hull: its vertices
            vertices = np.asarray(shape.points()) @ rotation.T + translation
            axes.scatter(*vertices.T, s=1, color=color)
            points.append(vertices)
            continue
        for surface in surfaces:
            axes.plot_surface(*np.moveaxis(surface, -1, 0), color=color, alpha=0.35,
                              linewidth=0)
            points.append(surface.reshape(-1, 3))
    every = np.concatenate(points)
    low, high = every.min(0), every.max(0)
    centre, half = (low + high) / 2, (high - low).max() / 2
    if "floor" in geometry.names:
        index = geometry.names.index("floor")
        z = geometry.geometry.geometryObjects[index].geometry.d
        grid = np.linspace(-half, half, 2)
        fx, fy = np.meshgrid(centre[0] + grid, centre[1] + grid)
        axes.plot_surface(fx, fy, np.full_like(fx, z), color="tab:gray", alpha=0.15)
    axes.set_xlim(centre[0] - half, centre[0] + half)
    axes.set_ylim(centre[1] - half, centre[1] + half)
    bottom = min(low[2], 0.0) - 0.05
    axes.set_zlim(bottom, bottom + 2 * half)
    axes.set_box_aspect((1, 1, 1))
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_zlabel("z (m)")
    axes.view_init(elev=25, azim=-60)
    axes.set_title(title, fontsize="small")
    save_png(figure, path, "--png")
