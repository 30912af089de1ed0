"""Each joint's law fitted from the observations: lost motion, a stiffness that grows with torque,
a gravity compensator (:mod:`fsw_ident.model.joint_laws`), by the constrained least squares of
the linear fit.

A law's deflection depends on the torque the gearbox carries, not only on its change. At a
loaded plateau ``k`` the gearbox of joint ``i`` carries ``tau_R = -g_i(theta_R)`` at the pose's
reference (gravity alone) and ``tau_L = tau_R + dtau`` loaded (``dtau`` the observations'
torque, the gravity change taken off); the measured change is ``f(tau_L) - f(tau_R)``. For a
fixed shape (lost motion's ``tau0``, a multilinear law's breakpoint ``T1``, the friction torque
``tau_f``) each law is linear in its parameters:

* ``linear``: ``c dtau`` (``c = 1/k``);
* ``lost-motion``: ``c dtau + b [tanh(tau_L/tau0) - tanh(tau_R/tau0)] / 2``: ``(c, b)``;
* ``multilinear`` (two slopes): the segments' shares of ``tau_L`` minus ``tau_R``: ``(c1, c2)``;
* ``compensator``: ``c [dtau + u_cos dcos(theta) + u_sin dsin(theta)]`` (the harmonic
  compensator at the link-side angles of the reference and the loaded plateau):
  ``(c, c u_cos, c u_sin)``;
* ``hysteresis`` (a linear gearbox and a friction torque ``tau_f``, the shape):
  ``c (e_L - e_R)``, ``e`` the spring's torque at each plateau by the play operator
  (:mod:`fsw_ident.model.hysteresis`) over the plateaus' gearbox torques in time order and
  those of gravity along the moves between poses (straight in joint space), from the first
  pose's reference on the mean curve: ``(c,)``;
* ``lost-motion+hysteresis`` and ``multilinear+hysteresis`` (the gearbox law and a friction
  torque beside it, two shapes: ``(tau0, tau_f)`` or ``(T1, tau_f)``): the gearbox law's terms
  at the spring's torques, ``basis(e_L) - basis(e_R)``: its parameters.

So the fit is the linear fit's weighted least squares in more columns (the same whitening of
each pose's correlated plateaus, the same reweighting of each set-up to its residuals, cvxpy
and Clarabel under bounds: each compliance within ``k_bounds``, ``b >= 0``), with a search of
each nonlinear joint's shape (a grid, then a bounded 1-D minimization of the residuals;
coordinate-wise when several joints have one, or a joint two: a combined law's two shapes start
from the best point of their grids' product). The statistical covariance of the parameters is
the linear fit's (the information matrix and the residuals), with the shapes counted as
parameters: in the degrees of freedom, and in the covariance through the prediction's derivative
by each shape at its optimum (Gauss-Newton), which widens the other parameters' intervals by
what the shape's uncertainty leaves open.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cvxpy as cp
import numpy as np
from scipy import optimize, stats

from fsw_ident.errors import InputError
from fsw_ident.fit.observations import Observations
from fsw_ident.fit.relinearization import deflected_configuration
from fsw_ident.fit.stiffness_fit import (FitResult, FitSettings, deflection_rows,
                                         parameter_covariance, reweighted_scales,
                                         set_up_design, solved, stiffness_uncertainty,
                                         whitened_design)
from fsw_ident.model import hysteresis, lost_motion, multilinear
from fsw_ident.model.compensator import HarmonicCompensator, harmonic_basis
from fsw_ident.model.gravity import gravity_torque
from fsw_ident.model.joint_laws import JointLaw, JointModels
from fsw_ident.model.robot import RobotModel

#: The gearbox laws that hysteresis may join on one joint: the combined law's name -> the
#: gearbox's law (its shape is the pair of the gearbox's and the friction torque).
COMBINED_LAWS = {"lost-motion+hysteresis": "lost-motion",
                 "multilinear+hysteresis": "multilinear"}
#: The laws a joint can be fitted with (``compensator``: a linear gearbox and a compensator).
FITTED_LAWS = ("linear", "lost-motion", "multilinear", "hysteresis", "compensator",
               *COMBINED_LAWS)
#: Each law's parameters, in the order of its columns.
LAW_PARAMETERS = {"linear": ("c",), "lost-motion": ("c", "width_rad"),
                  "multilinear": ("c_low", "c"), "hysteresis": ("c",),
                  "compensator": ("c", "c_u_cos", "c_u_sin"),
                  "lost-motion+hysteresis": ("c", "width_rad"),
                  "multilinear+hysteresis": ("c_low", "c")}
#: The widest soft zone the fit allows, rad (about 170 arcmin: far beyond any reducer).
MAX_WIDTH = 0.05
#: The points at which a move between poses (straight in joint space, as robots move
#: point-to-point) is followed, for the friction's state at the next pose's reference.
MOVE_POINTS = 64
#: The shapes searched, as fractions of the largest gearbox torque a joint carried.
SHAPE_GRIDS = {"lost-motion": np.geomspace(0.004, 1.0, 19),
               "multilinear": np.geomspace(0.03, 0.7, 12),
               "hysteresis": np.geomspace(0.002, 0.3, 16)}


@dataclass(frozen=True)
class LawData:
    """Per loaded plateau and joint (K, n): the torque change ``torque`` (N*m, the observations'),
    the gearbox's torque at the reference ``reference_torque`` (N*m) and the link-side angles of
    the reference and the loaded plateau (rad); ``history`` (M, n) the gearbox torques (N*m) of
    every plateau of the recording, references too, in time order, and each row's index in it,
    ``at`` (K,), and its reference's, ``reference_at`` (K,)."""

    torque: np.ndarray
    reference_torque: np.ndarray
    reference_angle: np.ndarray
    loaded_angle: np.ndarray
    history: np.ndarray
    at: np.ndarray
    reference_at: np.ndarray

    def subset(self, rows: np.ndarray) -> "LawData":
        """The rows ``rows``; the history stays the whole recording's."""
        return replace(self, torque=self.torque[rows],
                       reference_torque=self.reference_torque[rows],
                       reference_angle=self.reference_angle[rows],
                       loaded_angle=self.loaded_angle[rows], at=self.at[rows],
                       reference_at=self.reference_at[rows])

    def median_angle(self, joint: int) -> float:
        """The median link-side angle (rad) of ``joint`` at the references: where a fitted
        compensator's stiffness is taken as zero, the joint's k its whole stiffness."""
        return float(np.median(self.reference_angle[:, joint]))

    def largest_torque(self, joint: int) -> float:
        """The largest gearbox torque (N*m) joint ``joint`` carried at any plateau."""
        both = np.concatenate([self.reference_torque[:, joint],
                               self.reference_torque[:, joint] + self.torque[:, joint]])
        return float(np.max(np.abs(both), initial=0.0))


def law_data(observations: Observations, deflected: Observations, robot: RobotModel,
             compliance: np.ndarray) -> LawData:
    """The torques and angles the laws need, from the observations at the commanded angles,
    those at the deflected arm (their torques) and the linear fit's compliance (n, n), which
    gives the link-side angles where no joint-side deflection is logged."""
    reference_offset, load_deflection = deflected_configuration(observations, compliance, robot)
    reference = observations.q + reference_offset
    reference_torque = -gravity_torque(robot, reference)
    starts = np.flatnonzero(np.r_[True, observations.pose[1:] != observations.pose[:-1]])
    step = np.linspace(0.0, 1.0, MOVE_POINTS + 2)[None, 1:-1, None]
    before, after = reference[starts[:-1], None], reference[starts[1:], None]
    moves = before + step * (after - before)                       # (P - 1, m, n)
    move_torque = -gravity_torque(robot, moves.reshape(-1, moves.shape[-1])).reshape(moves.shape)
    history, at, reference_at = plateau_history(starts, reference_torque, deflected.torque,
                                                move_torque)
    return LawData(deflected.torque, reference_torque, reference, reference + load_deflection,
                   history, at, reference_at)


def plateau_history(starts: np.ndarray, reference_torque: np.ndarray, torque: np.ndarray,
                    move_torque: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The gearbox torques (M, n) N*m a recording passed through, in time order: for each pose
    the torques of the move into it ``move_torque`` (P - 1, m, n) (every pose but the first),
    its reference's, then its rows'; and each row's index in it and its reference's (K,). The
    rows are in time order, each pose's together, the poses starting at rows ``starts`` (P,);
    ``reference_torque`` their references' torques and ``torque`` their changes (K, n)."""
    bounds = np.r_[starts, len(torque)]
    parts, at, reference_at = [], np.zeros(len(torque), dtype=int), np.zeros(len(torque), int)
    size = 0
    for block in range(len(starts)):
        if block:
            parts.append(move_torque[block - 1])
            size += move_torque.shape[1]
        rows = slice(bounds[block], bounds[block + 1])
        parts += [reference_torque[bounds[block]][None], reference_torque[rows] + torque[rows]]
        reference_at[rows] = size
        at[rows] = size + 1 + np.arange(bounds[block + 1] - bounds[block])
        size += 1 + bounds[block + 1] - bounds[block]
    return np.concatenate(parts), at, reference_at


def plateau_branches(data: LawData, friction_torque: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """``(K, n)`` each row's hysteresis branch (:mod:`fsw_ident.model.hysteresis`) with the
    friction torques ``friction_torque`` (n,) N*m, at the loaded plateau and at its reference."""
    elastic = hysteresis.elastic_torque(data.history, friction_torque)
    branch = hysteresis.branch(data.history, elastic, friction_torque)
    return branch[data.at], branch[data.reference_at]


def torque_rises(data: LawData) -> np.ndarray:
    """``(K, n)`` whether each row's gearbox torque rose from the plateau before it (loading)."""
    return data.history[data.at] > data.history[data.at - 1]


def gearbox_law(law: str) -> str:
    """The gearbox's law of a fitted law (``hysteresis``'s: linear)."""
    return "linear" if law == "hysteresis" else COMBINED_LAWS.get(law, law)


def split_shape(law: str, shape):
    """A law's shape as ``(the gearbox law's shape, the friction torque)``: None where the
    gearbox law has none, 0 where there is no friction (a std given as the shape is split
    alike)."""
    if law == "hysteresis":
        return None, shape
    if law in COMBINED_LAWS:
        return shape
    return shape, 0.0


def shape_parts(law: str) -> tuple[str, ...]:
    """The searched shapes of ``law``, each named by its grid in :data:`SHAPE_GRIDS`: a
    combined law's gearbox shape, then its friction torque."""
    if law in COMBINED_LAWS:
        return (COMBINED_LAWS[law], "hysteresis")
    return (law,) if law in SHAPE_GRIDS else ()


def law_columns(law: str, shape, data: LawData, joint: int) -> np.ndarray:
    """``(K, p)`` the deflection changes (rad) of ``joint`` per unit of each of the law's
    parameters (:data:`LAW_PARAMETERS`), for the shape ``shape`` where it has one: lost
    motion's ``tau0``, the breakpoint or the friction torque (N*m, searched), a combined law's
    pair of its gearbox's and the friction torque, the compensator's reference angle (rad,
    :meth:`LawData.median_angle`)."""
    change = data.torque[:, joint]
    reference = data.reference_torque[:, joint]
    loaded = reference + change
    shape, friction = split_shape(law, shape)
    if friction:                                  # the gearbox law at the spring's torques
        elastic = hysteresis.elastic_torque(data.history[:, joint], friction)
        loaded, reference = elastic[data.at], elastic[data.reference_at]
        change = loaded - reference
    law = gearbox_law(law)
    if law == "lost-motion":
        return lost_motion.basis(loaded, shape) - lost_motion.basis(reference, shape)
    if law == "multilinear":
        return multilinear.basis(loaded, (shape,)) - multilinear.basis(reference, (shape,))
    if law == "compensator":                      # the shape: the reference angle, rad
        angle_change = (harmonic_basis(data.loaded_angle[:, joint], shape)
                        - harmonic_basis(data.reference_angle[:, joint], shape))
        return np.column_stack([change, angle_change])
    return change[:, None]


@dataclass(frozen=True)
class _Design:
    """The columns of a choice of laws: ``mapped`` (K, p, n), each parameter's joint and name,
    and its bounds."""

    mapped: np.ndarray
    owner: list[tuple[int, str]]
    low: np.ndarray
    high: np.ndarray


def law_design(laws: dict[int, str], shapes: dict[int, float], data: LawData,
               k_bounds: tuple[float, float]) -> _Design:
    """The columns of ``laws`` (joint index -> law; the others linear) at ``shapes`` (joint
    index -> N*m), with each parameter's bounds (compliances within ``k_bounds``, N*m/rad)."""
    count, n = data.torque.shape
    columns, owner = [], []
    for joint in range(n):
        law = laws.get(joint, "linear")
        block = law_columns(law, shapes.get(joint), data, joint)
        for index, name in enumerate(LAW_PARAMETERS[law]):
            column = np.zeros((count, n))
            column[:, joint] = block[:, index]
            columns.append(column)
            owner.append((joint, name))
    c_low, c_high = 1.0 / k_bounds[1], 1.0 / k_bounds[0]
    low = np.array([c_low if name.startswith("c") and not name.startswith("c_u") else
                    0.0 if name == "width_rad" else -np.inf for _, name in owner])
    high = np.array([c_high if name.startswith("c") and not name.startswith("c_u") else
                     MAX_WIDTH if name == "width_rad" else np.inf for _, name in owner])
    return _Design(np.stack(columns, axis=1), owner, low, high)


def scaled_lstsq(matrix: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Least squares with the columns scaled to unit norm first (the parameters differ by many
    orders of magnitude: rad/(N*m), rad, N*m)."""
    norms = np.linalg.norm(matrix, axis=0)
    norms[norms == 0] = 1.0
    solution, *_ = np.linalg.lstsq(matrix / norms, target, rcond=None)
    return solution / norms


def bounded_least_squares(matrix: np.ndarray, target: np.ndarray, low: np.ndarray,
                          high: np.ndarray) -> np.ndarray:
    """``min |A x - b|^2`` under ``low <= x <= high`` (infinite: no bound): the unbounded
    solution when it keeps the bounds (exact; a conic solver's tolerance is then the only
    error), else cvxpy and Clarabel on the columns scaled to unit norm and the rows reduced by
    QR."""
    unbounded = scaled_lstsq(matrix, target)
    if np.all((unbounded >= low) & (unbounded <= high)):
        return unbounded
    norms = np.linalg.norm(matrix, axis=0)
    norms[norms == 0] = 1.0
    r = np.linalg.qr(np.column_stack([matrix / norms, target]), mode="r")
    p = matrix.shape[1]
    r11, r1 = r[:p, :p], r[:p, p]
    size = max(np.linalg.norm(r1), 1e-300)
    z = cp.Variable(p)
    constraints = [z[m] >= low[m] * norms[m] for m in range(p) if np.isfinite(low[m])]
    constraints += [z[m] <= high[m] * norms[m] for m in range(p) if np.isfinite(high[m])]
    problem = cp.Problem(cp.Minimize(cp.sum_squares(r11 @ z / size - r1 / size)), constraints)
    return np.clip(solved(problem, z) / norms, low, high)


class WhitenedColumns:
    """The whitened design columns (by the plateaus' own scatter) of each joint's law at a
    shape, made once each and kept: the searches and the cross-validation try many shapes and
    laws of the same plateaus, and whitening is linear, column by column."""

    def __init__(self, observations: Observations, data: LawData):
        self.observations, self.data = observations, data
        count, n = data.torque.shape
        self.n = n
        rows = deflection_rows(observations, np.zeros((count, 1, n)))
        self._whitening = [(r.name, r.whitening()) for r in rows]
        self.target = np.concatenate([w @ r.target for (_, w), r in zip(self._whitening, rows)])
        self._blocks: dict[tuple, np.ndarray] = {}

    def block(self, joint: int, law: str, shape: float | None) -> np.ndarray:
        """The whitened columns of ``joint``'s ``law`` at ``shape``."""
        key = (joint, law, shape)
        if key not in self._blocks:
            self._blocks[key] = self.whitened(joint, law_columns(law, shape, self.data, joint))
        return self._blocks[key]

    def whitened(self, joint: int, columns: np.ndarray) -> np.ndarray:
        """``columns`` (K, p), deflection changes of ``joint`` (rad), as the set-ups see them,
        whitened."""
        mapped = np.zeros((columns.shape[0], columns.shape[1], self.n))
        mapped[:, :, joint] = columns
        return np.concatenate([
            w @ set_up_design(name, self.observations, mapped).reshape(-1, columns.shape[1])
            for name, w in self._whitening])

    def design(self, laws: dict[int, str], shapes: dict[int, float]) -> np.ndarray:
        """The whitened design of ``laws`` (the others linear) at ``shapes``."""
        return np.column_stack([self.block(j, laws.get(j, "linear"), shapes.get(j))
                                for j in range(self.n)])

    def fit(self, laws: dict[int, str], shapes: dict[int, float]) -> tuple[float, np.ndarray]:
        """The unbounded fit of ``laws`` at ``shapes``: its ``chi^2`` and parameters."""
        matrix = self.design(laws, shapes)
        x = scaled_lstsq(matrix, self.target)
        residual = matrix @ x - self.target
        return float(residual @ residual), x


def shape_grid(part: str, data: LawData, joint: int) -> np.ndarray:
    """The shapes (N*m) searched for ``joint``'s shape ``part`` (a key of
    :data:`SHAPE_GRIDS`): fractions of its largest torque."""
    return SHAPE_GRIDS[part] * max(data.largest_torque(joint), 1e-9)


def search_shapes(columns: WhitenedColumns, laws: dict[int, str],
                  start: dict[int, float] | None = None, only: tuple[int, ...] | None = None,
                  sweeps: int = 2) -> dict[int, float]:
    """Each nonlinear joint's shape (N*m; a combined law's pair) that minimizes the ``chi^2``:
    a grid search, then a bounded 1-D minimization between the best point's neighbours; shape
    by shape (``only`` those joints'; the others at ``start``), ``sweeps`` times when there are
    several. A joint without a shape in ``start`` starts from its grid's middle, a combined
    law's from the best point of its two grids' product (:func:`_product_start`). A
    compensator's reference angle is the references' median, not searched."""
    data = columns.data
    shapes = dict(start or {})
    for joint, law in laws.items():
        if law == "compensator":
            shapes.setdefault(joint, data.median_angle(joint))
    searched = [(joint, part) for joint, part in shape_coordinates(laws)
                if only is None or joint in only]
    starting = [joint for joint in dict.fromkeys(j for j, _ in searched) if joint not in shapes]
    for joint in starting:
        middles = tuple(float(np.median(shape_grid(part, data, joint)))
                        for part in shape_parts(laws[joint]))
        shapes[joint] = middles if laws[joint] in COMBINED_LAWS else middles[0]
    for joint in starting:
        if laws[joint] in COMBINED_LAWS:
            shapes[joint] = _product_start(columns, laws, shapes, joint)

    def chi2_at(joint, part, log_shape):
        return columns.fit(laws, moved_shape(shapes, laws, joint, part,
                                             float(np.exp(log_shape))))[0]

    for _ in range(sweeps if len(searched) > 1 else 1):
        for joint, part in searched:
            grid = np.log(shape_grid(shape_parts(laws[joint])[part], data, joint))
            best = int(np.argmin([chi2_at(joint, part, value) for value in grid]))
            bracket = (grid[max(best - 1, 0)], grid[min(best + 1, len(grid) - 1)])
            found = optimize.minimize_scalar(lambda value: chi2_at(joint, part, value),
                                             bounds=bracket, method="bounded",
                                             options={"xatol": 1e-4})
            shapes = moved_shape(shapes, laws, joint, part, float(np.exp(found.x)))
    return shapes


def _product_start(columns: WhitenedColumns, laws: dict[int, str], shapes: dict, joint: int
                   ) -> tuple[float, float]:
    """Where a combined law's search starts: the best point of its two grids' product, every
    other point of each (the search then scans each whole grid in turn; the other joints at
    ``shapes``)."""
    grids = [shape_grid(part, columns.data, joint)[::2] for part in shape_parts(laws[joint])]
    pairs = [(float(a), float(b)) for a in grids[0] for b in grids[1]]
    return min(pairs, key=lambda pair: columns.fit(laws, {**shapes, joint: pair})[0])


def shape_coordinates(laws: dict[int, str]) -> list[tuple[int, int]]:
    """The searched shapes as ``(joint, part)``: each shape of lost motion, multilinear,
    hysteresis and the combined laws (two), in joint order."""
    return [(joint, part) for joint in sorted(laws)
            for part in range(len(shape_parts(laws[joint])))]


def shape_value(shapes: dict, laws: dict[int, str], joint: int, part: int) -> float:
    """``joint``'s shape ``part`` (N*m) in ``shapes``."""
    return shapes[joint][part] if laws[joint] in COMBINED_LAWS else shapes[joint]


def moved_shape(shapes: dict, laws: dict[int, str], joint: int, part: int, value: float
                ) -> dict:
    """``shapes`` with ``joint``'s shape ``part`` at ``value`` (a combined law's pair keeps its
    other shape)."""
    if laws[joint] not in COMBINED_LAWS:
        return {**shapes, joint: value}
    pair = list(shapes[joint])
    pair[part] = value
    return {**shapes, joint: tuple(pair)}


def _shape_columns(observations, data, laws, shapes, k_bounds, x, scales) -> list[np.ndarray]:
    """The whitened derivative of the prediction by each searched shape (central differences
    in the shape), for the parameters' covariance."""
    columns = []
    for joint, part in shape_coordinates(laws):
        value = shape_value(shapes, laws, joint, part)
        step = 1e-4 * value
        predictions = []
        for shape in (value + step, value - step):
            moved = moved_shape(shapes, laws, joint, part, shape)
            design = law_design(laws, moved, data, k_bounds)
            matrix, _ = whitened_design(deflection_rows(observations, design.mapped), scales)
            predictions.append(matrix @ x)
        columns.append((predictions[0] - predictions[1]) / (2.0 * step))
    return columns


@dataclass
class JointModelFit:
    """The fit of each joint's law: ``laws`` (joint index -> law, the nonlinear ones), the
    ``models`` (:class:`JointModels`, k the high-load slopes), the :class:`FitResult` of the
    high-load slopes (the linear fit's shape: what the stiffness file's ``k_theta`` is), and per
    joint name the parameters' ``std`` and ``interval95`` (the file's keys)."""

    laws: dict[int, str]
    models: JointModels
    result: FitResult
    uncertainty: dict[str, dict]


def fit_joint_models(observations: Observations, data: LawData, laws: dict[int, str],
                     settings: FitSettings, linear: FitResult) -> JointModelFit:
    """Fit ``laws`` (joint index -> one of :data:`FITTED_LAWS`; the others linear) to the
    observations at the deflected arm; ``linear`` is the linear fit of the same observations
    (the joints it cannot identify stay so)."""
    names = observations.joint_names
    n = len(names)
    shapes = search_shapes(WhitenedColumns(observations, data), laws)
    searched = shape_coordinates(laws)
    design = law_design(laws, shapes, data, settings.k_bounds)
    rows = deflection_rows(observations, design.mapped)
    p = len(design.owner)
    equations = {r.name: int(r.used.size) for r in rows}
    dof = sum(equations.values()) - p - len(searched)
    if dof <= 0:
        raise InputError(f"too few plateaus for the joint models: {sum(equations.values())} "
                         f"equations for {p + len(searched)} unknowns")
    scales, scatter_ratio = reweighted_scales(
        rows, lambda matrix, target: bounded_least_squares(matrix, target, design.low,
                                                           design.high), p + len(searched))
    matrix, target = whitened_design(rows, scales)
    x = bounded_least_squares(matrix, target, design.low, design.high)
    residual = matrix @ x - target
    variance_factor = float(residual @ residual) / dof
    # the shapes linearized at their optimum join the parameters: their uncertainty widens the
    # others' (Gauss-Newton); the shapes' own variances follow the parameters'
    full = np.column_stack([matrix] + _shape_columns(observations, data, laws, shapes,
                                                     settings.k_bounds, x, scales))
    covariance = parameter_covariance(full.T @ full, variance_factor)
    shape_std = {joint: shapes[joint] for joint, _ in searched}   # their stds, in that form
    for k, (joint, part) in enumerate(searched):
        shape_std = moved_shape(shape_std, laws, joint, part,
                                float(np.sqrt(max(covariance[p + k, p + k], 0.0))))
    covariance = covariance[:p, :p]
    slope = [design.owner.index((i, "c")) for i in range(n)]
    c = x[slope]
    slope_covariance = covariance[np.ix_(slope, slope)]
    pairs = [(i, i) for i in range(n)]
    k = 1.0 / c
    k_std, relative, interval = stiffness_uncertainty("diagonal", c, slope_covariance, pairs,
                                                      np.diag(k), dof)
    quantile = stats.t.ppf(0.975, dof)
    reasons = dict(linear.reasons)
    for i, name in enumerate(names):
        if name not in reasons and i in laws and not relative[i] <= settings.max_relative_std:
            reasons[name] = (f"with its {laws[i]} law the data leave it uncertain by "
                             f"{100 * relative[i]:.0f} % (more than "
                             f"{100 * settings.max_relative_std:.0f} %)")
    identified = np.array([name not in reasons for name in names])
    models, uncertainty = _models(names, laws, shapes, shape_std, design, x, covariance,
                                  k, k_std, quantile, interval)
    residual_rms = {}
    for r in rows:
        error = r.matrix[r.used] @ x - r.target[r.used]
        residual_rms[f"{r.name}_{r.unit}"] = float(np.sqrt(np.mean(error ** 2)))
    at_bound = [names[i] for i in range(n)
                if min(abs(c[i] - design.low[slope[i]]) / design.low[slope[i]],
                       abs(c[i] - design.high[slope[i]]) / design.high[slope[i]]) < 1e-3]
    result = replace(linear, k_theta=k, k_std=np.diag(k_std).copy(), relative_std=relative,
                     interval95=interval, identified=identified, reasons=reasons,
                     at_bound=at_bound, residual_rms=residual_rms, scatter_ratio=scatter_ratio,
                     equations=equations, degrees_of_freedom=dof, compliance=np.diag(c),
                     covariance=slope_covariance, noise_scale=dict(scales))
    return JointModelFit(dict(laws), models, result, uncertainty)


def _models(names, laws, shapes, shape_std, design, x, covariance, k, k_std, quantile,
            interval95_of_slope):
    """The fitted :class:`JointModels` and each nonlinear joint's parameters' std and 95 %
    intervals (the stiffness file's keys)."""
    def at(joint, name):
        return design.owner.index((joint, name))

    def std_of(m):
        return float(np.sqrt(max(covariance[m, m], 0.0)))

    result_laws, compensators, uncertainty = [], {}, {}
    for i, name in enumerate(names):
        law = laws.get(i, "linear")
        gearbox = gearbox_law(law)
        shape, friction = split_shape(law, shapes.get(i))
        spread, friction_spread = split_shape(law, shape_std.get(i))
        stiffness = float(k[i])
        std, interval = {}, {}
        if gearbox == "lost-motion":
            m = at(i, "width_rad")
            width = float(x[m])
            result_laws.append(JointLaw(gearbox, stiffness, width, shape,
                                        friction_torque=friction))
            std["width_rad"] = std_of(m)
            interval["width_rad"] = _interval(width, std_of(m), quantile, 0.0)
            std["torque_scale_nm"] = spread
            interval["torque_scale_nm"] = _interval(shape, spread, quantile, 0.0)
        elif gearbox == "multilinear":
            m = at(i, "c_low")
            low_slope = 1.0 / x[m]
            result_laws.append(JointLaw(gearbox, stiffness, slopes=(float(low_slope),),
                                        breakpoints=(shape,), friction_torque=friction))
            std["stiffness_nm_per_rad"] = [std_of(m) * low_slope ** 2, float(k_std[i, i])]
            interval["stiffness_nm_per_rad"] = [
                _compliance_interval(x[m], std_of(m), quantile),
                list(interval95_of_slope[i])]
            std["breakpoints_nm"] = [spread]
            interval["breakpoints_nm"] = [_interval(shape, spread, quantile, 0.0)]
        else:
            result_laws.append(JointLaw("linear", stiffness, friction_torque=friction))
        if friction:
            std["friction_torque_nm"] = friction_spread
            interval["friction_torque_nm"] = _interval(friction, friction_spread, quantile, 0.0)
        if law == "compensator":
            slope, cos_term, sin_term = at(i, "c"), at(i, "c_u_cos"), at(i, "c_u_sin")
            c = x[slope]
            values = {}
            for key, m in (("u_cos_nm", cos_term), ("u_sin_nm", sin_term)):
                gradient = np.zeros(len(x))
                gradient[m], gradient[slope] = 1.0 / c, -x[m] / c ** 2
                values[key] = float(x[m] / c)
                spread = float(np.sqrt(max(gradient @ covariance @ gradient, 0.0)))
                std[key] = spread
                interval[key] = _interval(values[key], spread, quantile)
            compensators[i] = HarmonicCompensator(values["u_cos_nm"], values["u_sin_nm"],
                                                  shapes[i])
        if std or interval:
            uncertainty[name] = _finite({"std": std, "interval95": interval})
    return JointModels(tuple(result_laws), compensators), uncertainty


def _compliance_interval(c: float, std: float, quantile: float) -> list[float]:
    """The 95 % interval of ``k = 1/c`` from ``c``'s std (the linear fit's form)."""
    low = c - quantile * std
    return [1.0 / (c + quantile * std), 1.0 / low if low > 0 else np.inf]


def _finite(value):
    """``value`` (numbers in nested lists and dicts) with floats for numbers and None for
    infinity and NaN (JSON has neither: a parameter the data do not determine)."""
    if isinstance(value, dict):
        return {key: _finite(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(item) for item in value]
    return float(value) if np.isfinite(value) else None


def _interval(value: float, std: float, quantile: float, lowest: float = -np.inf) -> list[float]:
    """``value +- quantile * std``, the low end at least ``lowest``."""
    return [max(value - quantile * std, lowest), value + quantile * std]
