"""Joint stiffness from observations: weighted, bounded least squares in the compliances.

Both measurement set-ups are linear in the joint compliance ``C = K_theta^-1``
(:mod:`fsw_ident.fit.observations`): ``dtheta = C tau`` and ``dp = J_t[:3] C tau``. With ``C``
written as a sum of basis matrices (the diagonal for ``model="diagonal"``, the upper triangle for
``model="full"``), every observation is a row of a design matrix ``A`` in the parameters ``x``.

The fit:

1. weights the rows by the covariance of the plateau means (generalized least squares: the
   plateaus of a pose share its reference plateau, so their errors are correlated), then rescales
   each set-up's covariance so that its residuals match it (one reweighting pass), so joint and
   tool-side data combine by their actual scatter;
2. reduces ``[A b]`` by a QR factorisation to a square problem, so the solve does not grow with
   the number of plateaus, and solves it with cvxpy and Clarabel under physical bounds on each
   ``k_i`` (``model="full"``: ``C`` symmetric positive definite, a semidefinite constraint);
3. takes the covariance of ``x`` from the information matrix and the residuals, and the standard
   deviation and 95 % interval of each ``k_i`` from it (``k = 1/c``, delta method);
4. names each joint the data cannot support, and why: no load turned it, the tracker target lies
   on its axis, its deflection cannot be told apart from another joint's, or the data leave it
   uncertain beyond ``max_relative_std``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
from scipy import stats

from fsw_ident.errors import InputError
from fsw_ident.fit.observations import Observations, predicted_joint_deflection, predicted_point

MODELS = ("diagonal", "full")

#: A joint counts as turned by the loads when some plateau's torque about it exceeds this many
#: standard deviations of the torque that the wrench noise alone makes.
TORQUE_SIGNIFICANCE = 10.0

#: Residuals above this many times the plateaus' own scatter point to a model or frame error.
SCATTER_WARNING = 5.0


@dataclass(frozen=True)
class FitSettings:
    """Model and limits of the fit: ``k_bounds`` in N*m/rad, ``max_relative_std`` as a fraction;
    ``joint_laws`` (joint name, law) pairs fitted beyond the linear spring
    (:mod:`fsw_ident.fit.joint_model_fit`), and with ``choose_laws`` the other joints' laws
    chosen by held-out prediction (:mod:`fsw_ident.fit.joint_model_choice`); both only with the
    diagonal model."""

    model: str = "diagonal"
    k_bounds: tuple[float, float] = (1e3, 1e11)
    max_relative_std: float = 0.3
    joint_laws: tuple[tuple[str, str], ...] = ()
    choose_laws: bool = False


@dataclass
class FitResult:
    """Identified joint stiffness with its uncertainty.

    ``k_theta`` is (n,) for the diagonal model, (n, n) for the full one (N*m/rad); ``k_std`` has
    the same shape; ``relative_std``, ``interval95`` (n, 2), ``identified``, ``from_prior`` are per
    joint (the diagonal entries for the full model). ``reasons`` maps a joint to why it is not
    identified.
    """

    joint_names: tuple[str, ...]
    model: str
    k_theta: np.ndarray
    k_std: np.ndarray
    relative_std: np.ndarray
    interval95: np.ndarray
    identified: np.ndarray
    from_prior: np.ndarray
    reasons: dict[str, str]
    at_bound: list[str]
    residual_rms: dict[str, float]
    scatter_ratio: dict[str, float]
    equations: dict[str, int]
    degrees_of_freedom: int
    condition_number: float
    compliance: np.ndarray = field(repr=False)
    #: ``(p, p)`` statistical covariance of the compliance parameters (those of
    #: :func:`compliance_basis`), (rad/(N*m))^2
    covariance: np.ndarray = field(repr=False, default=None)
    #: each set-up's factor on its plateau covariance after the reweighting (the fit's weights)
    noise_scale: dict[str, float] = field(default_factory=dict)

    def warnings(self) -> list[str]:
        """What a person should check before trusting the result."""
        notes = [f"the {setup} residuals are {ratio:.0f} times the plateaus' own scatter: check "
                 "--target-frame, the wrench frame and the robot model"
                 for setup, ratio in self.scatter_ratio.items() if ratio > SCATTER_WARNING]
        notes += [f"{name} ended at a bound of the fit (k_bounds): the data push it outside "
                  "physical values" for name in self.at_bound]
        return notes

    def predict_joint_deflection(self, torque: np.ndarray) -> np.ndarray:
        """``(K, n)`` joint deflections (rad) for joint torques ``(K, n)`` (N*m)."""
        return predicted_joint_deflection(self.compliance, torque)

    def predict_point(self, target_jacobian: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """``(K, 3)`` target displacements (m) for ``(K, 3, n)`` Jacobians and torques."""
        return predicted_point(self.compliance, target_jacobian, torque)

    @property
    def supported_compliance(self) -> np.ndarray:
        """The compliance with the joints the data do not determine (neither identified nor
        from a prior) set to zero: their fitted values are arbitrary."""
        supported = self.identified | self.from_prior
        return self.compliance * np.outer(supported, supported)


def compliance_basis(n: int, model: str) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """``(p, n, n)`` basis matrices of C and the ``(i, j)`` entry each parameter is."""
    if model == "diagonal":
        pairs = [(i, i) for i in range(n)]
    elif model == "full":
        pairs = [(i, j) for i in range(n) for j in range(i, n)]
    else:
        raise ValueError(f"unknown model '{model}' (choose from {', '.join(MODELS)})")
    basis = np.zeros((len(pairs), n, n))
    for m, (i, j) in enumerate(pairs):
        basis[m, i, j] = basis[m, j, i] = 1.0
    return basis, pairs


@dataclass
class _Rows:
    """Design rows of one set-up: ``matrix`` (m, p), ``target`` (m,), and how they correlate:
    ``blocks`` lists the rows of one pose and one measured component, whose errors share the
    pose's reference plateau: covariance ``diag(se_loaded^2) + se_reference^2 11^T``."""

    name: str
    unit: str
    matrix: np.ndarray
    target: np.ndarray
    se_loaded: np.ndarray
    se_reference: np.ndarray
    blocks: list[np.ndarray]

    @property
    def used(self) -> np.ndarray:
        return np.concatenate(self.blocks) if self.blocks else np.zeros(0, dtype=int)

    def factors(self, scale: float):
        """Per block: its rows and the Cholesky factor of its covariance times ``scale^2``."""
        for rows in self.blocks:
            covariance = np.diag(self.se_loaded[rows] ** 2) + self.se_reference[rows[0]] ** 2
            yield rows, np.linalg.cholesky(covariance) * scale

    def whiten(self, values: np.ndarray, scale: float) -> np.ndarray:
        """``values`` (one row per row of the set-up, any columns) with unit, uncorrelated
        errors (generalized least squares): each block multiplied by the inverse Cholesky factor
        of its covariance (times ``scale^2``); the rows in block order (:attr:`used`)."""
        # numpy's solve, not scipy's solve_triangular: for these small blocks the latter's
        # BLAS threads cost about 10 ms a call on a busy machine (the result is the same)
        return np.concatenate([np.linalg.solve(factor, values[rows])
                               for rows, factor in self.factors(scale)])

    def whitening(self, scale: float = 1.0):
        """The sparse operator of :meth:`whiten`: ``whiten(values, scale) ==
        whitening(scale) @ values`` (for many columns at once, made once)."""
        from scipy import sparse
        inverses, order = [], []
        for rows, factor in self.factors(scale):
            inverses.append(np.linalg.inv(factor))
            order.append(rows)
        order = np.concatenate(order) if order else np.zeros(0, dtype=int)
        selection = sparse.csr_matrix((np.ones(order.size), (np.arange(order.size), order)),
                                      shape=(order.size, self.matrix.shape[0]))
        if not inverses:
            return selection
        return sparse.block_diag(inverses, format="csr") @ selection

    def whitened(self, scale: float) -> tuple[np.ndarray, np.ndarray]:
        """Rows and targets whitened (:meth:`whiten`)."""
        both = self.whiten(np.column_stack([self.matrix, self.target]), scale)
        return both[:, :-1], both[:, -1]


def design_rows(observations: Observations, basis: np.ndarray) -> list[_Rows]:
    """The design rows of every set-up present in the observations."""
    mapped = np.einsum("mij,kj->kmi", basis, observations.torque)        # (K, p, n): E_m tau_k
    return deflection_rows(observations, mapped)


def deflection_rows(observations: Observations, mapped: np.ndarray) -> list[_Rows]:
    """The design rows of every set-up present, from ``mapped`` (K, p, n): each plateau's joint
    deflection changes (rad) per unit of each parameter."""
    rows = []
    if observations.joint_deflection is not None:
        rows.append(_set_up_rows("joint_deflection", "rad", observations,
                                 set_up_design("joint_deflection", observations, mapped),
                                 observations.joint_deflection))
    if observations.point is not None:
        rows.append(_set_up_rows("tracker", "m", observations,
                                 set_up_design("tracker", observations, mapped),
                                 observations.point))
    return rows


def set_up_design(name: str, observations: Observations, mapped: np.ndarray) -> np.ndarray:
    """``(K, d, p)`` what set-up ``name`` measures per unit of each parameter, from ``mapped``
    (K, p, n) joint deflection changes: those (joint_deflection) or the target's (tracker)."""
    if name == "joint_deflection":
        return np.swapaxes(mapped, 1, 2)
    return np.einsum("kri,kmi->krm", observations.target_jacobian, mapped)


def _set_up_rows(name, unit, observations, matrix, delta) -> _Rows:
    """Rows from a (K, d, p) design and the (K, d) deltas, ordered plateau by plateau."""
    count, components, parameters = matrix.shape
    floor = _floor(delta.se)
    se_loaded = np.maximum(delta.se_loaded, floor).reshape(-1)
    se_reference = np.maximum(delta.se_reference, floor).reshape(-1)
    usable = (np.isfinite(se_loaded) & np.isfinite(se_reference)
              & np.isfinite(delta.value.reshape(-1)))
    row = np.arange(count * components).reshape(count, components)
    blocks = []
    for pose in np.unique(observations.pose):
        for component in range(components):
            members = row[observations.pose == pose, component]
            members = members[usable[members]]
            if members.size:
                blocks.append(members)
    return _Rows(name, unit, matrix.reshape(-1, parameters), delta.value.reshape(-1),
                 se_loaded, se_reference, blocks)


def _floor(se: np.ndarray) -> float:
    """A tenth of the median standard error: no row may dominate by luck."""
    finite = se[np.isfinite(se) & (se > 0)]
    return 0.1 * float(np.median(finite)) if finite.size else 1.0


def bounded_least_squares(matrix: np.ndarray, target: np.ndarray, basis: np.ndarray, model: str,
                          bounds: tuple[float, float], fixed: dict[int, float]
                          ) -> tuple[np.ndarray, list[int]]:
    """Bounded weighted least squares (rows already weighted); ``fixed`` params keep their
    values. Returns ``x`` and the free parameters that ended at a bound."""
    p = matrix.shape[1]
    free = [m for m in range(p) if m not in fixed]
    x_fixed = np.zeros(p)
    for m, value in fixed.items():
        x_fixed[m] = value
    target = target - matrix @ x_fixed
    reduced = matrix[:, free]
    start, *_ = np.linalg.lstsq(reduced, target, rcond=None)
    diagonal = [k for k, m in enumerate(free) if basis[m].trace() > 0]
    scale = np.median(np.abs(start[diagonal])) if diagonal else 1e-7
    scale = scale if np.isfinite(scale) and scale > 0 else 1e-7
    r = np.linalg.qr(np.column_stack([reduced * scale, target]), mode="r")
    r11, r1 = r[:len(free), :len(free)], r[:len(free), len(free)]
    norm = max(np.linalg.norm(r1), 1e-300)
    z = cp.Variable(len(free))
    c_low, c_high = 1.0 / bounds[1] / scale, 1.0 / bounds[0] / scale
    objective = cp.Minimize(cp.sum_squares(r11 @ z / norm - r1 / norm))
    constraints = []
    if model == "diagonal":
        constraints = [z >= c_low, z <= c_high]
    else:
        n = basis.shape[1]
        fixed_part = sum((value / scale) * basis[m] for m, value in fixed.items()) if fixed \
            else np.zeros((n, n))
        matrix_expression = fixed_part + sum(z[k] * basis[m] for k, m in enumerate(free))
        constraints = [matrix_expression >> c_low * np.eye(n),
                       cp.diag(matrix_expression) <= c_high]
    x = x_fixed.copy()
    x[free] = solved(cp.Problem(objective, constraints), z) * scale
    at_bound = []
    if model == "diagonal":
        for k, m in enumerate(free):           # the solver's accuracy, not exact equality
            if min(abs(z.value[k] - c_low) / c_low, abs(z.value[k] - c_high) / c_high) < 1e-3:
                at_bound.append(m)
    return x, at_bound


def solved(problem: cp.Problem, variable: cp.Variable) -> np.ndarray:
    """The value of ``variable`` at the solution of ``problem`` (Clarabel); InputError when the
    solver fails."""
    try:
        problem.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as error:
        raise InputError(f"the least-squares solver failed ({error})") from None
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or variable.value is None:
        raise InputError(f"the least-squares solver failed (status {problem.status})")
    return variable.value


def fit_stiffness(observations: Observations, settings: FitSettings = FitSettings(),
                  prior: np.ndarray | None = None,
                  prior_joints: frozenset[str] = frozenset()) -> FitResult:
    """Identify K_theta from the observations.

    ``prior`` (n,) or (n, n) N*m/rad supplies the joints named in ``prior_joints``: their
    compliance entries are fixed at the prior's instead of being fitted.
    """
    names = observations.joint_names
    n = len(names)
    basis, pairs = compliance_basis(n, settings.model)
    rows = design_rows(observations, basis)
    if not rows:
        raise InputError("no deflection measurement (joint_deflection or tracker) to fit")
    fixed = _fixed_parameters(pairs, names, prior, prior_joints)
    p_free = len(pairs) - len(fixed)
    equations = {r.name: int(r.used.size) for r in rows}
    dof = sum(equations.values()) - p_free
    if dof <= 0:
        raise InputError(f"too few plateaus: {observations.count} loaded plateaus give "
                         f"{sum(equations.values())} equations for {p_free} unknowns")
    scales, scatter_ratio = reweighted_scales(
        rows, lambda matrix, target: bounded_least_squares(matrix, target, basis,
                                                           settings.model, settings.k_bounds,
                                                           fixed)[0], p_free)
    matrix, target = whitened_design(rows, scales)
    x, bound_params = bounded_least_squares(matrix, target, basis, settings.model,
                                            settings.k_bounds, fixed)
    residual = matrix @ x - target
    variance_factor = float(residual @ residual) / dof
    free = [m for m in range(len(pairs)) if m not in fixed]
    information = matrix[:, free].T @ matrix[:, free]
    covariance = np.zeros((len(pairs), len(pairs)))
    covariance[np.ix_(free, free)] = parameter_covariance(information, variance_factor)
    compliance = np.einsum("m,mij->ij", x, basis)
    k_matrix = np.linalg.inv(compliance)
    k_std_matrix, relative, interval = stiffness_uncertainty(settings.model, x, covariance,
                                                             pairs, k_matrix, dof)
    condition = _condition(matrix[:, free])
    prior_flags = np.array([name in prior_joints for name in names]) if prior is not None \
        else np.zeros(n, dtype=bool)
    relative[prior_flags] = np.nan             # taken from the prior: these data say nothing
    interval[prior_flags] = np.nan
    k_std_matrix[prior_flags, :] = np.nan
    k_std_matrix[:, prior_flags] = np.nan
    reasons = diagnose(observations, matrix, free, pairs, relative, settings, prior_flags)
    identified = np.array([name not in reasons and not prior_flags[i]
                           for i, name in enumerate(names)])
    residual_rms = {}
    for r in rows:
        error = r.matrix[r.used] @ x - r.target[r.used]
        residual_rms[f"{r.name}_{r.unit}"] = float(np.sqrt(np.mean(error ** 2)))
    diagonal_model = settings.model == "diagonal"
    return FitResult(
        joint_names=names, model=settings.model,
        k_theta=np.diag(k_matrix).copy() if diagonal_model else k_matrix,
        k_std=np.diag(k_std_matrix).copy() if diagonal_model else k_std_matrix,
        relative_std=relative, interval95=interval, identified=identified,
        from_prior=prior_flags, reasons=reasons,
        at_bound=[names[pairs[m][0]] for m in bound_params if pairs[m][0] == pairs[m][1]],
        residual_rms=residual_rms, scatter_ratio=scatter_ratio, equations=equations,
        degrees_of_freedom=dof,
        condition_number=condition, compliance=compliance, covariance=covariance,
        noise_scale=dict(scales))


def reweighted_scales(rows: list[_Rows], solve, parameters: int
                      ) -> tuple[dict[str, float], dict[str, float]]:
    """Each set-up's factor on its plateau covariance, so that its residuals match it: fit
    (``solve(matrix, target) -> x``), rescale, twice; and the first fit's ratio of each set-up's
    residuals to the plateaus' own scatter. ``parameters``: how many the fit frees, shared out
    by the set-ups' numbers of equations."""
    equations = sum(r.used.size for r in rows)
    scales = {r.name: 1.0 for r in rows}
    scatter_ratio: dict[str, float] = {}
    for _ in range(2):                 # fit, rescale each set-up to its residuals, twice
        matrix, target = whitened_design(rows, scales)
        x = solve(matrix, target)
        for r in rows:
            whitened_matrix, whitened_target = r.whitened(scales[r.name])
            residual = whitened_matrix @ x - whitened_target
            share = r.used.size / equations
            chi2 = float(residual @ residual)
            ratio = np.sqrt(max(chi2 / max(r.used.size - share * parameters, 1.0), 1e-12))
            scatter_ratio.setdefault(r.name, float(ratio))
            scales[r.name] *= ratio
    return scales, scatter_ratio


def whitened_design(rows: list[_Rows],
                    scales: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """All set-ups' rows whitened (each set-up's covariance times ``scales[name]^2``)."""
    parts = [r.whitened(scales[r.name]) for r in rows]
    return np.concatenate([m for m, _ in parts]), np.concatenate([t for _, t in parts])


def _fixed_parameters(pairs, names, prior, prior_joints) -> dict[int, float]:
    if prior is None or not prior_joints:
        return {}
    prior_matrix = np.diag(prior) if np.ndim(prior) == 1 else np.asarray(prior)
    prior_compliance = np.linalg.inv(prior_matrix)
    chosen = {names.index(name) for name in prior_joints}
    return {m: float(prior_compliance[i, j]) for m, (i, j) in enumerate(pairs)
            if i in chosen or j in chosen}


def parameter_covariance(information: np.ndarray, variance_factor: float) -> np.ndarray:
    """``variance_factor * information^-1``, with infinite variance for the parameters in the
    directions the information does not reach (a rank-deficient design)."""
    scale = np.sqrt(np.maximum(np.diag(information), 1e-300))
    normalized = information / np.outer(scale, scale)
    values, vectors = np.linalg.eigh(normalized)
    reached = values > 1e-12 * max(values[-1], 1e-300)
    inverse = (vectors[:, reached] / values[reached]) @ vectors[:, reached].T
    covariance = variance_factor * inverse / np.outer(scale, scale)
    unreached = np.any(np.abs(vectors[:, ~reached]) > 1e-3, axis=1)
    covariance[unreached, :] = 0.0
    covariance[:, unreached] = 0.0
    covariance[unreached, unreached] = np.inf
    return covariance


def stiffness_uncertainty(model, x, covariance, pairs, k_matrix, dof):
    """Standard deviation of K's entries, relative std and 95 % interval of each k_ii."""
    n = k_matrix.shape[0]
    quantile = stats.t.ppf(0.975, dof)
    if model == "diagonal":
        c, c_std = x, np.sqrt(np.maximum(np.diag(covariance), 0.0))
        k_std = np.diag(c_std / c ** 2)
        relative = c_std / c
        low = 1.0 / (c + quantile * c_std)
        high = np.where(c - quantile * c_std > 0, 1.0 / np.maximum(c - quantile * c_std, 1e-300),
                        np.inf)
        return k_std, relative, np.column_stack([low, high])
    # full: dK = -K dC K, with dC = sum_m dx_m E_m
    basis, _ = compliance_basis(n, "full")
    sensitivity = -np.einsum("ab,mbc,cd->mad", k_matrix, basis, k_matrix)   # dK/dx_m
    flat = sensitivity.reshape(len(pairs), -1)
    with np.errstate(invalid="ignore"):
        variance = np.einsum("ma,mn,na->a", flat, covariance, flat)
    k_std = np.sqrt(np.maximum(np.nan_to_num(variance, nan=np.inf), 0.0)).reshape(n, n)
    diagonal = np.diag(k_matrix)
    relative = np.diag(k_std) / diagonal
    half = quantile * np.diag(k_std)
    return k_std, relative, np.column_stack([np.maximum(diagonal - half, 0.0), diagonal + half])


def _normalized_spectrum(columns: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Singular values (ascending) and right singular vectors (columns) of the design with unit
    columns, from its p x p Gram matrix (the rows may be many); and the usable columns."""
    norms = np.linalg.norm(columns, axis=0)
    usable = np.flatnonzero(norms > 0)
    normalized = columns[:, usable] / norms[usable]
    values, vectors = np.linalg.eigh(normalized.T @ normalized)
    return np.sqrt(np.maximum(values, 0.0)), vectors, usable


def _condition(matrix: np.ndarray) -> float:
    singular, _, usable = _normalized_spectrum(matrix)
    if len(usable) < matrix.shape[1] or singular[0] <= 0:
        return float("inf")
    return float(singular[-1] / singular[0])


def _weak_directions(columns: np.ndarray, pairs, n: int) -> list[np.ndarray]:
    """Per-joint weights (n,) of the directions of the normalized design that the data barely
    reach (singular values below 5 % of the largest), weakest first."""
    singular, vectors, usable = _normalized_spectrum(columns)
    if usable.size == 0:
        return []
    directions = []
    for k in range(len(singular)):              # ascending: weakest first
        if singular[k] >= 0.05 * singular[-1]:
            break
        weights = np.zeros(n)
        for value, m in zip(np.abs(vectors[:, k]), usable):
            i, j = pairs[m]
            weights[i] = max(weights[i], value)
            weights[j] = max(weights[j], value)
        directions.append(weights)
    return directions


def diagnose(observations: Observations, matrix: np.ndarray, free: list[int], pairs, relative,
             settings: FitSettings, prior_flags: np.ndarray) -> dict[str, str]:
    """Why each joint that the data cannot support is not identified (joint name -> reason)."""
    names = observations.joint_names
    reasons: dict[str, str] = {}
    largest_torque = np.abs(observations.torque).max(axis=0) if observations.count \
        else np.zeros(len(names))
    with np.errstate(divide="ignore", invalid="ignore"):
        significance = np.nan_to_num(np.abs(observations.torque) / observations.torque_noise,
                                     nan=0.0, posinf=np.inf).max(axis=0) \
            if observations.count else np.zeros(len(names))
    joint_side = observations.joint_deflection is not None
    lever = (np.linalg.norm(observations.target_jacobian, axis=1).max(axis=0)
             if observations.target_jacobian is not None else None)
    for i, name in enumerate(names):
        if prior_flags[i]:
            continue
        if significance[i] < TORQUE_SIGNIFICANCE:
            reasons[name] = (f"no load turned it (the torque about its axis was "
                             f"{largest_torque[i]:.2g} N*m at most, within the wrench noise)")
        elif not joint_side and lever is not None and lever[i] < 1e-9:
            reasons[name] = (f"the tracker target ({observations.target_frame}) lies on its axis "
                             "at every pose, so its deflection does not move the target")
    weak = _weak_directions(matrix[:, free], [pairs[m] for m in free], len(names))
    for i, name in enumerate(names):
        if name in reasons or prior_flags[i]:
            continue
        if not np.isfinite(relative[i]) or relative[i] > settings.max_relative_std:
            uncertain = (f"uncertain by {100 * relative[i]:.0f} %" if relative[i] < 1e4
                         else "not determined")
            partners = next((sorted(set(np.flatnonzero(v > 0.2)) - {i}) for v in weak
                             if v[i] > 0.2), [])
            if partners:
                others = ", ".join(names[j] for j in partners)
                reasons[name] = (f"its deflection cannot be told apart from {others}'s in these "
                                 f"data ({uncertain}); add poses or load directions")
                continue
            detail = ""
            if not joint_side and lever is not None and lever[i] < 0.05:
                detail = f"; the tracker target is only {1e3 * lever[i]:.1f} mm from its axis"
            reasons[name] = (f"the data leave it {uncertain} (more than "
                             f"{100 * settings.max_relative_std:.0f} %){detail}; use larger loads, "
                             "more poses or a prior")
    return reasons
