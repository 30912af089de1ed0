"""The planning problem at a batch of seam points, apart from any solver.

Decision variables per point, rad: the positioner's tilt and rotation, and (option
``spindle_range``) the tool's rotation about its own axis, which an axisymmetric FSW tool leaves
free. For a candidate the positioner carries the seam point and the tool is set on it: axis
along the normal, tilted back by the process's travel angle (the top of the tool behind its tip,
so the heel of the shoulder trails lower), x along the travel direction turned by the spindle
angle. Every IK branch of the robot is solved and the fitness is the best branch's: with
``objective="deflection"`` (the default) ``1 / (weighted deviation in mm + 1 um)``, the weighted
deviation being ``sqrt(sum_i (w_i d_i)^2)`` of the tool's predicted deviation ``d`` under the
process forces in seam axes (travel, lateral, normal) with the weights ``w`` (with joint laws
beyond the linear spring, from the taught state under the arm's weight to the loaded one:
:mod:`fsw_plan.index.joint_deflection`, V_f then from the joints' tangent stiffness at the
loaded state); with
``objective="vf"`` the paper's index V_f (N/mm).
Infeasible candidates (no branch inside the joint limits less a margin, too close to a wrist
singularity, or colliding: two checked bodies of the cell closer than ``clearance``,
:mod:`fsw_plan.cell.collision`) have fitness 0. The collision check, the costly one, runs only on
the branches that pass the others, best first: a candidate's fitness is that of its best
collision-free branch; :meth:`WeldProblem.clear` checks any other branch a caller uses.
:meth:`WeldProblem.evaluate` takes ``(M, P, d)`` candidates for the problem's ``M`` points at
once.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property, partial
from typing import TYPE_CHECKING, Callable

import numpy as np

from fsw_ident.model import JointStiffness
from fsw_plan.cell.robot_stiffness import deflection_model
from fsw_plan.index.cartesian import KFD_READINGS, cartesian_compliance
from fsw_plan.index.deflection import in_seam_axes, process_force
from fsw_plan.index.evaluate import stiffness_of_compliance
from fsw_plan.index.joint_deflection import (is_laws, joint_deflection, loaded_compliance,
                                             taught_torque)
from fsw_plan.index.stiffness_index import VF_VARIANTS
from fsw_plan.kinematics.wrist_twin import twins_statics

if TYPE_CHECKING:                # annotations only: fsw-plan --help need not load Pinocchio
    from fsw_plan.cell.cell_file import Cell
    from fsw_plan.cell.seam import Seam

OBJECTIVES = ("deflection", "vf")
#: Default weights of the deviation along travel, lateral and normal (docs/planner.md): a lag
#: along the seam moves the weld along its own line, an offset across it or a change of the
#: plunge depth moves it off the joint, so travel counts less.
DEFAULT_WEIGHTS = (0.5, 1.0, 1.0)
#: Added to the weighted deviation (mm) in the fitness, so that a zero deviation is finite.
DEVIATION_FLOOR_MM = 1e-3


def _twin_rows(used: np.ndarray, member: np.ndarray,
               valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each of the ``valid (..., S)`` branches (in ``np.nonzero`` order) as its wrist-twin pair,
    of the pairs ``used (..., S / 2)`` (each evaluated at its ``member``, 0 or 1): the pair's
    index among the used ones (``np.nonzero`` order) and whether the branch is the other member,
    the twin (:mod:`fsw_plan.kinematics.wrist_twin`)."""
    pair_row = np.full(used.shape, -1)
    pair_row[used] = np.arange(np.count_nonzero(used))
    branch = np.nonzero(valid)
    pair = branch[:-1] + (branch[-1] // 2,)
    return pair_row[pair], branch[-1] % 2 != member[pair]


def weighted_deviation(deviation: np.ndarray, weights) -> np.ndarray:
    """``(...)`` weighted length ``sqrt(sum_i (w_i d_i)^2)`` of ``(..., 3)`` deviations in seam
    axes (travel, lateral, normal), in the units of ``deviation``."""
    return np.linalg.norm(deviation * np.asarray(weights, dtype=float), axis=-1)


@dataclass(frozen=True)
class ProblemSettings:
    """What is optimised and how V_f is read (docs/paper-readings.md)."""

    objective: str = "deflection"
    weights: tuple[float, float, float] = DEFAULT_WEIGHTS   # travel, lateral, normal
    kfd: str = "compliance"
    vf_variant: str = "paper"
    spindle_range: float = 0.0     # rad, half-width of the free spindle rotation; 0: tied to travel
    min_wrist_angle: float = np.radians(10.0)   # rad: a smaller |q5| counts as a wrist singularity
    limit_margin: float = np.radians(5.0)       # rad kept clear of every robot joint limit
    clearance: float | None = 0.02   # m between the checked collision bodies; None: no checks

    def __post_init__(self):
        for value, choices, what in ((self.objective, OBJECTIVES, "objective"),
                                     (self.kfd, KFD_READINGS, "K_fd reading"),
                                     (self.vf_variant, VF_VARIANTS, "V_f variant")):
            if value not in choices:
                raise ValueError(f"unknown {what} {value!r} (choose from {', '.join(choices)})")
        weights = np.asarray(self.weights, dtype=float)
        if weights.shape != (3,) or not np.all(np.isfinite(weights)) or np.any(weights < 0) \
                or not np.any(weights > 0):
            raise ValueError("the deviation weights must be 3 non-negative finite numbers "
                             f"(travel, lateral, normal), not all zero; got {self.weights}")


@dataclass(frozen=True)
class Evaluation:
    """Every IK branch of ``(M, P)`` candidates: ``S`` solutions each.

    ``q (M, P, S, 6)`` rad, ``valid (M, P, S)``, ``deviation (M, P, S, 3)`` m in seam axes
    (travel, lateral, normal), ``fitness (M, P, S)``, ``vf (M, P, S)`` N/mm; invalid branches
    have fitness 0 and NaN values. With collision checks, the branches ranked above a
    candidate's best clear one are invalid (they collide); the branches below it are not
    checked. ``vf`` is computed when first asked for (``vf_of``) unless the objective needs it:
    the solvers of the deflection objective never do.
    """

    x: np.ndarray
    q: np.ndarray
    valid: np.ndarray
    deviation: np.ndarray
    fitness_by_branch: np.ndarray
    vf_of: Callable[[], np.ndarray] = field(repr=False)
    best_branch: np.ndarray = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "best_branch", np.argmax(self.fitness_by_branch, axis=-1))

    @cached_property
    def vf(self) -> np.ndarray:
        return self.vf_of()

    @property
    def fitness(self) -> np.ndarray:
        """``(M, P)`` fitness of each candidate's best branch (0: infeasible)."""
        return np.take_along_axis(self.fitness_by_branch, self.best_branch[..., None], -1)[..., 0]


@dataclass(frozen=True, eq=False)
class WeldProblem:
    """The planning problem at the points of ``seam`` (see the module docstring)."""

    cell: Cell
    stiffness: JointStiffness
    seam: Seam
    settings: ProblemSettings = ProblemSettings()

    @cached_property
    def joints(self):
        """How the robot deflects: the stiffness file's joint laws, or its compliance
        (:func:`fsw_plan.cell.robot_stiffness.deflection_model`)."""
        return deflection_model(self.stiffness)

    @property
    def dimension(self) -> int:
        return 3 if self.settings.spindle_range > 0 else 2

    @property
    def lower(self) -> np.ndarray:
        lower = self.cell.positioner.search_lower
        return np.append(lower, -self.settings.spindle_range) if self.dimension == 3 else lower

    @property
    def upper(self) -> np.ndarray:
        upper = self.cell.positioner.search_upper
        return np.append(upper, self.settings.spindle_range) if self.dimension == 3 else upper

    def default_candidate(self) -> np.ndarray:
        """``(d,)`` the cell's default positioner angles (spindle tied to the travel direction)."""
        default = self.cell.positioner.default
        return np.append(default, 0.0) if self.dimension == 3 else default

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """The robot's joint limits less the margin (rad): what the planner may use."""
        robot, margin = self.cell.robot, self.settings.limit_margin
        return robot.lower_limits + margin, robot.upper_limits - margin

    def at_points(self, keep: np.ndarray) -> "WeldProblem":
        """The same problem at the seam points ``keep`` (indices or mask)."""
        return self._replaced(seam=self.seam.subset(keep))

    def _replaced(self, **changes) -> "WeldProblem":
        """The problem with ``changes`` (its seam or settings), the joint laws parsed once."""
        problem = replace(self, **changes)
        if "joints" in self.__dict__:
            problem.__dict__["joints"] = self.__dict__["joints"]
        return problem

    def points(self, x: np.ndarray):
        """Seam point, normal and travel direction in the robot base frame, ``(M, P, 3)`` each."""
        rotation, translation = self.cell.table_in_robot_base(x[..., :2])
        point = translation + np.einsum("...ij,...j->...i", rotation,
                                        self.seam.points[:, None, :])
        normal = np.einsum("...ij,...j->...i", rotation, self.seam.normals[:, None, :])
        tangent = np.einsum("...ij,...j->...i", rotation, self.seam.tangents[:, None, :])
        return point, normal, tangent

    def tool_rotation(self, x: np.ndarray, normal: np.ndarray, tangent: np.ndarray) -> np.ndarray:
        """``(M, P, 3, 3)`` tool frame in the robot base frame (columns x, y, z = tool axis)."""
        tilt = self.cell.process.tool_tilt
        axis = np.sin(tilt) * tangent - np.cos(tilt) * normal
        x_axis = np.cos(tilt) * tangent + np.sin(tilt) * normal
        y_axis = np.cross(axis, x_axis)
        if self.dimension == 3:
            spin = x[..., 2:3]
            x_axis, y_axis = (np.cos(spin) * x_axis + np.sin(spin) * y_axis,
                              np.cos(spin) * y_axis - np.sin(spin) * x_axis)
        return np.stack([x_axis, y_axis, axis], -1)

    def _solutions(self, x: np.ndarray):
        """Normals, travel directions (base frame), IK solutions and their feasibility."""
        point, normal, tangent = self.points(x)
        tool = self.tool_rotation(x, normal, tangent)
        q, valid = self.cell.ik.solve(tool, point, *self.joint_limits())
        valid = valid & (np.abs(np.sin(q[..., 4])) >= np.sin(self.settings.min_wrist_angle))
        return normal, tangent, q, valid

    @property
    def checks_collisions(self) -> bool:
        return self.cell.geometry is not None and self.settings.clearance is not None

    def clear(self, x: np.ndarray, q: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """``mask (...)`` less the configurations that collide: robot joints ``q (..., 6)`` at
        candidates ``x (..., d)`` (rad); only the masked ones are checked."""
        if not self.checks_collisions or not mask.any():
            return mask
        result = mask.copy()
        result[mask] = self.cell.geometry.clear(
            np.concatenate([q[mask], x[mask][:, :2]], -1), self.settings.clearance)
        return result

    def first_clear(self, x: np.ndarray, q: np.ndarray, ranked: np.ndarray,
                    order: np.ndarray | None = None) -> np.ndarray:
        """Index ``(...)`` of the first collision-free entry along the last axis of ``ranked
        (..., R)`` (entries to try, in order; -1 if none): entry ``k`` is configuration ``q[...,
        order[..., k], :]`` (6 joints) at candidate ``x[..., order[..., k], :]`` (``q (..., R,
        6)``, ``x (..., R, d)``; without ``order`` entry ``k`` is the ``k``-th). Each round
        checks one entry per row, so mostly one check per row."""
        found = np.full(ranked.shape[:-1], -1)
        pending = ranked.copy()
        while True:
            rows = np.nonzero((found < 0) & pending.any(axis=-1))
            if not rows[0].size:
                return found
            entry = np.argmax(pending[rows], axis=-1)
            at = rows + (entry,)
            where = at if order is None else rows + (order[at],)
            ok = self.clear(x[where], q[where], np.ones(entry.shape, dtype=bool))
            found[tuple(r[ok] for r in rows)] = entry[ok]
            pending[at] = False

    def best_clear(self, x: np.ndarray, q: np.ndarray,
                   fitness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The ranking of entries ``fitness (..., R)`` (configurations ``q (..., R, 6)`` at
        candidates ``x (..., R, d)``, rad), best first and the first of equals first: ``order
        (..., R)`` (indices into R), and the rank ``(...)`` in it of the best collision-free
        entry of a positive fitness, -1 if none (:meth:`first_clear`)."""
        order = np.argsort(-fitness, axis=-1, kind="stable")
        return order, self.first_clear(x, q, np.take_along_axis(fitness > 0, order, -1), order)

    def first_feasible(self, x: np.ndarray) -> np.ndarray:
        """``(M,)`` index of the first of candidates ``x (M, P, d)`` with a feasible IK branch
        (no stiffness), -1 where none is: collisions are checked only until one is found."""
        x = np.asarray(x, dtype=float)
        _, _, q, valid = self._solutions(x)
        m, p, branches = valid.shape
        if not self.checks_collisions:
            found = valid.any(axis=-1)
            return np.where(found.any(axis=-1), np.argmax(found, axis=-1), -1)
        x_branches = np.broadcast_to(x[..., None, :], q.shape[:-1] + x.shape[-1:])
        first = self.first_clear(x_branches.reshape(m, p * branches, -1),
                                 q.reshape(m, p * branches, 6), valid.reshape(m, -1))
        return np.where(first >= 0, first // branches, -1)

    def evaluate(self, x: np.ndarray) -> Evaluation:
        """All branches of candidates ``x (M, P, d)`` (rad) at the problem's ``M`` points."""
        x = np.asarray(x, dtype=float)
        normal, tangent, q, valid = self._solutions(x)
        # A closed-form branch and its wrist-flipped twin (joint 5 negated, joints 4 and 6 turned
        # by pi) differ only in the sign of joint 5's Jacobian column, so with a diagonal K_theta
        # they have the same J C J^T: one of each pair is evaluated. With joint laws the twins'
        # gravity torques and joint 5's torque differ: both are evaluated, from the forward
        # kinematics of one (fsw_plan.kinematics.wrist_twin).
        laws = is_laws(self.joints)
        twins = self.cell.ik.closed_form and self.stiffness.is_diagonal
        if twins:
            pairs = valid.reshape(valid.shape[:-1] + (-1, 2))
            member = np.where(pairs[..., 0], 0, 1)
            q_pairs = q.reshape(q.shape[:-2] + (-1, 2, 6))
            q_used = np.take_along_axis(q_pairs, member[..., None, None], -2)[..., 0, :]
            used = pairs.any(axis=-1)
        else:
            q_used, used = q, valid
        chosen = np.nonzero(used)
        if twins and laws:
            jacobian, gravity = twins_statics(self.cell.robot, self.cell.ik.frame,
                                              q_used[chosen], *_twin_rows(used, member, valid))
            q_used, used, chosen = q, valid, np.nonzero(valid)
        else:
            jacobian = self.cell.robot.jacobian(q_used[chosen], self.cell.ik.frame)
            gravity = None
        shared = twins and not laws          # one branch of each pair stands for both
        at = chosen[:-1]
        deviation = np.full(used.shape + (3,), np.nan)
        compliance = self.stiffness.compliance()
        if chosen[0].size:
            # J C J^T F from right to left: the 6 x 6 compliance only where V_f is asked for
            force = process_force(normal[at], tangent[at], self.cell.process)
            linear = jacobian[:, :3]
            joint_load = np.swapaxes(linear, -1, -2) @ force[..., None]
            if laws:
                # from the taught state (the arm's weight alone) to the loaded one, by the laws;
                # V_f from the tangent compliance at the loaded state, made if V_f is asked for
                theta = q_used[chosen]
                if gravity is None:
                    from fsw_ident.model import gravity_torque
                    gravity = gravity_torque(self.cell.robot, theta, distinct=True)
                taught = taught_torque(gravity, self.joints, theta)
                turn, loaded = joint_deflection(self.joints, taught, joint_load[..., 0], theta)
                displacement = (linear @ turn[..., None])[..., 0]
                compliance = partial(loaded_compliance, self.joints, taught, loaded, theta)
            else:
                displacement = (linear @ (compliance @ joint_load))[..., 0]
            deviation[chosen] = in_seam_axes(displacement, normal[at], tangent[at])
        vf_of = partial(self._vf, jacobian, compliance, chosen, normal[at], tangent[at],
                        used.shape, valid if shared else None)
        if shared:
            deviation = np.where(valid[..., None], np.repeat(deviation, 2, axis=-2), np.nan)
        if self.settings.objective == "vf":
            vf = vf_of()
            fitness = np.where(valid, vf, 0.0)
            vf_of = partial(np.copy, vf)
        else:
            weighted_mm = 1e3 * weighted_deviation(deviation, self.settings.weights)
            fitness = np.where(valid, 1.0 / (weighted_mm + DEVIATION_FLOOR_MM), 0.0)
        fitness = np.nan_to_num(fitness)
        if self.checks_collisions:
            order, best = self.best_clear(
                np.broadcast_to(x[..., None, :], q.shape[:-1] + x.shape[-1:]), q, fitness)
            # every branch ranked before the first clear one collides
            rank = np.argsort(order, axis=-1)
            collides = (rank < np.where(best < 0, order.shape[-1], best)[..., None]) & valid
            valid = valid & ~collides
            fitness = np.where(collides, 0.0, fitness)
        return Evaluation(x, q, valid, deviation, fitness, vf_of)

    def best(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The best of candidates ``x (M, P, d)`` at each point, as :meth:`evaluate`'s fitness
        ranks them (the first of equals): index ``(M,)`` and fitness ``(M,)`` (0 where none is
        feasible). Collisions are checked down the ranking of all branches until a clear one,
        not at every candidate."""
        x = np.asarray(x, dtype=float)
        evaluation = self._replaced(settings=replace(self.settings, clearance=None)).evaluate(x)
        m, p, branches = evaluation.fitness_by_branch.shape
        flat = evaluation.fitness_by_branch.reshape(m, p * branches)
        if self.checks_collisions:
            x_flat = np.broadcast_to(x[:, :, None, :], (m, p, branches, x.shape[-1]))
            order, first = self.best_clear(x_flat.reshape(m, p * branches, -1),
                                           evaluation.q.reshape(m, p * branches, 6), flat)
        else:
            order = np.argsort(-flat, axis=-1, kind="stable")
            first = np.where(flat.max(axis=-1) > 0, 0, -1)
        entry = order[np.arange(m), np.maximum(first, 0)]
        return (np.where(first >= 0, entry // branches, 0),
                np.where(first >= 0, flat[np.arange(m), entry], 0.0))

    def _vf(self, jacobian, joint_compliance, chosen, normal, tangent, shape,
            twins_valid) -> np.ndarray:
        """V_f (N/mm) of the evaluated branches ``chosen`` (indices into ``shape``; their
        Jacobians ``(n, 6, 6)``, joint compliances ``(6, 6)``, or a function giving them
        ``(n, 6, 6)`` (the laws' tangent compliances), normal and travel directions ``(n, 3)``),
        NaN elsewhere;
        ``twins_valid``: the branch mask when one of each wrist twin was evaluated (see
        :meth:`evaluate`), None otherwise."""
        vf = np.full(shape, np.nan)
        if chosen[0].size:
            if callable(joint_compliance):
                joint_compliance = joint_compliance()
            compliance = cartesian_compliance(jacobian, joint_compliance)
            vf[chosen] = stiffness_of_compliance(
                compliance, normal, self.settings.kfd, self.settings.vf_variant,
                self.cell.process.forward_to_normal, travel=tangent).vf
        if twins_valid is None:
            return vf
        return np.where(twins_valid, np.repeat(vf, 2, axis=-1), np.nan)

    def attitude_jacobian(self, x: np.ndarray) -> np.ndarray:
        """``(M, P, 3, d)``: rotation of the tool (rad, about its own x, y, z) per unit of ``x``.

        Turning the positioner turns the workpiece and with it the tool set on the seam; turning
        the spindle angle turns the tool about its own axis.
        """
        _, normal, tangent = self.points(x)
        tool = self.tool_rotation(x, normal, tangent)
        axes_cell = self.cell.positioner.joint_axes(x[..., :2])
        axes_base = np.einsum("ji,...jk->...ik", self.cell.robot_base_rotation, axes_cell)
        columns = np.swapaxes(tool, -1, -2) @ axes_base
        if self.dimension == 3:
            spindle = np.broadcast_to([0.0, 0.0, 1.0], columns.shape[:-1])[..., None]
            columns = np.concatenate([columns, spindle], -1)
        return columns
