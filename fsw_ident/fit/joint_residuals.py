"""Which joint carries the misfit of a fit of joint laws, and the shape its data show, in words
a person acts on.

Each joint in turn is freed by one effect that none of the laws of
:data:`fsw_ident.fit.joint_model_fit.FITTED_LAWS` follows, a column or two beside its law's (the
others keep theirs), and the fit is taken again; the joint and effect that lower the residuals
most carry the misfit. The columns are deflection changes of that joint, so the tracker's rows,
which mix the joints, see each through the design (the target's Jacobian) as they see the laws:
a joint is blamed for what its own deflection explains, at every set-up at once. A nonlinear
joint is freed both with its law kept and as a linear spring (its law may be the wrong one
taken for the nearest: lost motion for a stiffness that grows with torque), the better counted.

The effects, each a change of the joint's deflection between the reference and the loaded
plateau (``tau_R``, ``tau_L`` its gearbox torques, N*m):

* ``torque-sign``: another compliance under positive torque, ``max(tau_L, 0) - max(tau_R, 0)``
  (with the law's ``c dtau``: odd and even parts of the deflection in the torque);
* ``torque-curve``: a compliance that changes smoothly with ``|tau|``, ``tau_L^3 - tau_R^3``;
* ``angle``: a compliance that changes with the joint's angle (the pose), ``dtau (theta -
  median)``;
* ``loading``: another compliance when the torque rose to the plateau than when it fell;
* ``stiffness-drift``: a compliance that changes across the test (thermal), ``t_L tau_L - t_R
  tau_R`` (``t`` the plateau's time from the test's middle, s);
* ``zero-drift``: a deflection that grows with the time from the reference to the plateau
  (creep, or the zero's thermal drift): ``t_L - t_R``, s.

The residuals are whitened by the plateaus' own scatter (about 1 for a model that predicts to
the noise): ``RMS / noise`` is ``sqrt(chi^2 / (equations - parameters))``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fsw_ident.fit.joint_model_choice import IMPROVEMENT
from fsw_ident.fit.joint_model_fit import (LAW_PARAMETERS, LawData, WhitenedColumns,
                                           bounded_least_squares, law_design, scaled_lstsq,
                                           torque_rises)
from fsw_ident.fit.observations import Observations

#: The effects a joint is freed by, in the order they are tried.
EFFECTS = ("torque-sign", "torque-curve", "angle", "loading", "stiffness-drift", "zero-drift")
#: Joints freed one after another at most (the worst first).
MOST_JOINTS = 3


@dataclass(frozen=True)
class JointMisfit:
    """A joint ``joint`` (index) whose ``effect`` lowers the residuals from ``before`` to
    ``after`` times the plateaus' scatter (RMS / noise), and what its data show (``shape``,
    with the fitted numbers)."""

    joint: int
    effect: str
    before: float
    after: float
    shape: str


def plateau_times(observations: Observations) -> tuple[np.ndarray, np.ndarray] | None:
    """``(K,)`` each loaded plateau's middle time and its reference's (s, from the recording's
    first plateau), or None when the rows are not the recording's loaded plateaus in order."""
    segmentation = observations.segmentation
    reference = np.asarray(segmentation.is_reference, dtype=bool)
    loaded = np.flatnonzero(~reference)
    if loaded.size != observations.count:
        return None
    middle = np.mean(segmentation.plateau_span, axis=1)
    middle = middle - middle[0]
    pose = np.asarray(segmentation.plateau_pose)
    first = {int(p): int(np.flatnonzero(reference & (pose == p))[0]) for p in np.unique(pose)}
    return middle[loaded], middle[[first[int(p)] for p in pose[loaded]]]


def effect_columns(effect: str, data: LawData, times: tuple[np.ndarray, np.ndarray] | None,
                   joint: int) -> np.ndarray | None:
    """``(K, 1)`` the deflection change (rad) of ``joint`` per unit of ``effect``'s parameter
    (the module docstring); None when the data cannot show it (no plateau times)."""
    change = data.torque[:, joint]
    reference = data.reference_torque[:, joint]
    loaded = reference + change
    if effect == "torque-sign":
        column = np.maximum(loaded, 0.0) - np.maximum(reference, 0.0)
    elif effect == "torque-curve":
        column = loaded ** 3 - reference ** 3
    elif effect == "angle":
        angle = data.reference_angle[:, joint]
        column = change * (angle - np.median(angle))
    elif effect == "loading":
        column = change * torque_rises(data)[:, joint]
    elif times is None:
        return None
    elif effect == "stiffness-drift":
        middle = np.median(times[0])
        column = (times[0] - middle) * loaded - (times[1] - middle) * reference
    else:
        column = times[0] - times[1]
    return column[:, None]


class _Freed:
    """The whitened design of a fit's laws with extra columns on chosen joints, and its fits
    under the laws' bounds (the extra columns free)."""

    def __init__(self, columns: WhitenedColumns, shapes: dict, k_bounds: tuple[float, float]):
        self.columns, self.shapes, self.k_bounds = columns, dict(shapes), k_bounds
        self.extra: list[np.ndarray] = []

    def ratio(self, laws: dict[int, str], extra: list[np.ndarray], bounded: bool = True
              ) -> tuple[float, np.ndarray]:
        """RMS / noise of ``laws`` with the whitened ``extra`` columns, and the parameters;
        without the bounds when not ``bounded`` (never above the bounded one)."""
        matrix = np.column_stack([self.columns.design(laws, self.shapes)] + extra)
        if bounded:
            design = law_design(laws, self.shapes, self.columns.data, self.k_bounds)
            free = np.full(len(extra), np.inf)
            x = bounded_least_squares(matrix, self.columns.target, np.r_[design.low, -free],
                                      np.r_[design.high, free])
        else:
            x = scaled_lstsq(matrix, self.columns.target)
        residual = matrix @ x - self.columns.target
        dof = max(residual.size - matrix.shape[1], 1)
        return float(np.sqrt(residual @ residual / dof)), x

    def slope_index(self, laws: dict[int, str], joint: int) -> int:
        """The column of ``joint``'s compliance ``c`` (its law's high-load slope) in the
        design of ``laws``."""
        start = sum(len(LAW_PARAMETERS[laws.get(j, "linear")]) for j in range(joint))
        return start + LAW_PARAMETERS[laws.get(joint, "linear")].index("c")


def joint_misfits(columns: WhitenedColumns, laws: dict[int, str], shapes: dict,
                  k_bounds: tuple[float, float]) -> list[JointMisfit]:
    """The joints that carry the misfit of ``laws`` (joint index -> law; the others linear) at
    ``shapes`` (:func:`fsw_ident.fit.joint_model_fit.search_shapes`') on the plateaus of
    ``columns``, fitted under the laws' bounds (each stiffness within ``k_bounds``, N*m/rad),
    worst first: each joint and effect that lowers the residuals below
    :data:`fsw_ident.fit.joint_model_choice.IMPROVEMENT` times those before it (the
    choice's own rule for a candidate), taken in turn (at most :data:`MOST_JOINTS`); empty
    when no joint does."""
    freed = _Freed(columns, shapes, k_bounds)
    data = columns.data
    times = plateau_times(columns.observations)
    names = columns.observations.joint_names
    current_laws = dict(laws)
    before, _ = freed.ratio(current_laws, [])
    found: list[JointMisfit] = []
    while len(found) < MOST_JOINTS:
        trials = []
        for joint in range(len(names)):
            if any(m.joint == joint for m in found):
                continue
            variants = [current_laws]
            if joint in current_laws:
                variants.append({j: law for j, law in current_laws.items() if j != joint})
            for effect in EFFECTS:
                column = effect_columns(effect, data, times, joint)
                if column is None or not np.any(column):
                    continue
                whitened = freed.columns.whitened(joint, column)
                for variant in variants:
                    unbounded, _ = freed.ratio(variant, freed.extra + [whitened], bounded=False)
                    trials.append((unbounded, joint, effect, variant, whitened))
        best = None
        # the bounded fits in the order of the unbounded ones, which none can beat
        for unbounded, joint, effect, variant, whitened in sorted(trials, key=lambda t: t[0]):
            if best is not None and unbounded >= best[0]:
                break
            after, x = freed.ratio(variant, freed.extra + [whitened])
            if best is None or after < best[0]:
                best = (after, joint, effect, variant, whitened, x)
        if best is None or not best[0] < IMPROVEMENT * before:
            break
        after, joint, effect, variant, whitened, x = best
        c = x[freed.slope_index(variant, joint)]
        shape = describe_effect(effect, c, x[-1], data, times, joint)
        found.append(JointMisfit(joint, effect, before, after, shape))
        current_laws = variant
        freed.extra.append(whitened)
        before = after
    return found


def _k(compliance: float) -> str:
    """A compliance (rad/(N*m)) as the stiffness a person reads."""
    return f"{1.0 / compliance:.3g}" if compliance > 0 else "no positive stiffness"


def describe_effect(effect: str, c: float, extra: float, data: LawData,
                    times: tuple[np.ndarray, np.ndarray] | None, joint: int) -> str:
    """What ``effect`` fitted on ``joint`` says, with its numbers: ``c`` the joint's compliance
    (rad/(N*m)), ``extra`` the effect's parameter (:func:`effect_columns`' unit)."""
    if effect == "torque-sign":
        positive, negative = c + extra, c
        word = "stiffer" if positive < negative else "softer"
        return (f"{word} under positive torque than negative: {_k(positive)} vs "
                f"{_k(negative)} N*m/rad (a stiffness no law makes odd in the torque)")
    if effect == "torque-curve":
        top = data.largest_torque(joint)
        return (f"the stiffness changes with |tau| along a curve none of the laws follow: about "
                f"{_k(c)} N*m/rad near zero torque, {_k(c + 3 * extra * top ** 2)} at |tau| = "
                f"{top:.3g} N*m")
    if effect == "angle":
        angle = data.reference_angle[:, joint]
        middle = np.median(angle)
        low, high = (float(np.min(angle)), float(np.max(angle)))
        return (f"the stiffness changes with the joint's angle (the pose): "
                f"{_k(c + extra * (low - middle))} N*m/rad at {np.degrees(low):.0f} deg, "
                f"{_k(c + extra * (high - middle))} at {np.degrees(high):.0f} deg")
    if effect == "loading":
        return (f"loading and unloading differ in slope, not by a friction torque: "
                f"{_k(c + extra)} N*m/rad loading vs {_k(c)} unloading")
    start, end = float(np.min(times[0])), float(np.max(times[0]))
    if effect == "stiffness-drift":
        middle = np.median(times[0])
        return (f"the stiffness drifts during the test (thermal?): "
                f"{_k(c + extra * (start - middle))} N*m/rad at the start, "
                f"{_k(c + extra * (end - middle))} after {end - start:.0f} s")
    return (f"the deflection drifts with the time since the pose's reference (creep, or the "
            f"zero's thermal drift): {60 * extra:.2g} rad per minute")


def describe_misfits(misfits: list[JointMisfit], names) -> str:
    """The joints of ``misfits`` and what their data show, as a person would say it
    (``"joint_5: stiffer under positive torque than negative: 4.8e+06 vs 4e+06 N*m/rad (...);
    freed by that, the residuals fall from 3.3 to 1.07 times the scatter"``)."""
    return "; ".join(f"{names[m.joint]}: {m.shape}; freed by that, the residuals fall from "
                     f"{m.before:.3g} to {m.after:.3g} times the scatter" for m in misfits)
