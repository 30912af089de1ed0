"""Type B uncertainty of an identified stiffness (GUM, JCGM 100:2008, 4.3).

The fit's statistical standard deviation (``k_theta_std``) comes from the scatter of the data. An
error of the equipment that is the same in every recording made with it does not scatter and
is not in it; each is assessed from what is known about the equipment and propagated through
the fit's own linearised normal equations (``dx = A^+ db`` with ``A`` the fit's whitened design
and ``x`` the compliances):

* ``ft_calibration``: the F/T sensor's calibration scales every wrench by ``1 + e``, and with
  it the load's torque ``J^T W``, but not the change of the gravity torque the fit takes off it
  (that comes from the robot model): ``u(k)/k`` is ``u(e)`` where the gravity change is
  negligible, and follows the load's share of the torque otherwise. From the ``.cal`` file's
  ``AccuracyPercent`` (expanded, 95 %: ``u = U / 2``) or an option.
* ``tracker_scale``: the tracker's length measurement scales every displacement by ``1 + e``
  (``u(e)`` from its maximum permissible error per metre as a rectangular bound, ``a / sqrt 3``).
* ``encoder_resolution``: a secondary encoder of resolution ``q`` reads within ``+- q/2``; where
  its noise is too small to dither that away, each plateau's deflection change is off by up to
  ``q`` (two rectangular readings: ``u = q / sqrt 6``), independently from plateau to plateau.
* ``gravity_model``: the fit takes the change of the gravity torque between the unloaded and the
  loaded arm off the load's torque (``observations.py``); it comes from the robot model's
  masses, and a relative error ``e`` of it shifts the compliances by ``e`` times the share that
  the gravity change has in them.

The terms are independent; their covariances add, and the combined standard deviation is
``sqrt(u_statistical^2 + u_B^2)``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from fsw_ident.fit.observations import Observations
from fsw_ident.fit.stiffness_fit import (FitResult, compliance_basis, design_rows,
                                         stiffness_uncertainty)

TERMS = ("ft_calibration", "tracker_scale", "encoder_resolution", "gravity_model")


@dataclass(frozen=True)
class Equipment:
    """Standard uncertainties of the equipment's systematic errors (None: not assessed).

    ``ft_scale`` and ``tracker_scale`` relative, ``encoder_resolution_rad`` the encoders'
    resolution (rad), ``gravity_model`` relative (of the robot model's gravity torque change).
    ``sensor``: what identifies the F/T sensor (serial, calibration file and its sha256), or
    None when unknown.
    """

    ft_scale: float | None = None
    tracker_scale: float | None = None
    encoder_resolution_rad: float | None = None
    gravity_model: float | None = None
    sensor: dict | None = None


@dataclass
class Budget:
    """The Type B terms of one fit: per term the relative standard uncertainty it was assessed
    with (``inputs``) and the standard deviation of each ``k_ii`` it causes (N*m/rad; NaN for a
    term not assessed); ``covariance`` (p, p) their sum for the compliance parameters."""

    inputs: dict[str, float | None]
    k_std: dict[str, np.ndarray]
    covariance: np.ndarray

    def total(self, result: FitResult) -> np.ndarray:
        """(n,) the combined Type B standard deviation of each ``k_ii`` (N*m/rad)."""
        return _k_uncertainty(result, self.covariance)[0]


def _k_uncertainty(result: FitResult, covariance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n,) standard deviation of each ``k_ii`` and its (n, 2) 95 % interval (N*m/rad) for a
    ``covariance`` of the compliance parameters, as the fit's statistical ones are made; NaN
    for the joints taken from a prior (these data say nothing of them)."""
    _, pairs = compliance_basis(len(result.joint_names), result.model)
    k_std, _, interval = stiffness_uncertainty(
        result.model, _parameters(result, pairs), covariance, pairs,
        np.linalg.inv(result.compliance), max(result.degrees_of_freedom, 1))
    std = np.diag(k_std).copy()
    std[result.from_prior] = np.nan
    interval[result.from_prior] = np.nan
    return std, interval


def _parameters(result: FitResult, pairs) -> np.ndarray:
    return np.array([result.compliance[i, j] for i, j in pairs])


def systematic_budget(observations: Observations, result: FitResult,
                      equipment: Equipment) -> Budget:
    """The Type B terms of ``result``, the fit of ``observations`` (as it was made: the same
    weights, the joints from a prior held fixed)."""
    n = len(observations.joint_names)
    basis, pairs = compliance_basis(n, result.model)
    x = _parameters(result, pairs)
    free = [m for m, (i, j) in enumerate(pairs)
            if not (result.from_prior[i] or result.from_prior[j])]
    rows = design_rows(observations, basis)
    whitened = [r.whiten(np.column_stack([r.matrix, r.target]), result.noise_scale[r.name])
                for r in rows]
    design = np.concatenate([w[:, :-1] for w in whitened])
    solve = np.linalg.pinv(design[:, free])                    # (p_free, m): dx = solve @ db

    def from_torque(change: np.ndarray) -> np.ndarray:
        """dx from a change of every plateau's torque (K, n): the rows change by it."""
        changed = design_rows(replace(observations, torque=change), basis)
        rows_change = np.concatenate([r.whiten(r.matrix, result.noise_scale[r.name])
                                      for r in changed])
        return -(solve @ (rows_change @ x))

    def outer(shift: np.ndarray) -> np.ndarray:
        full = np.zeros(len(pairs))
        full[free] = shift
        return np.outer(full, full)

    inputs = {"ft_calibration": equipment.ft_scale, "tracker_scale": equipment.tracker_scale,
              "encoder_resolution": equipment.encoder_resolution_rad,
              "gravity_model": equipment.gravity_model}
    covariances: dict[str, np.ndarray | None] = dict.fromkeys(TERMS)
    if equipment.ft_scale is not None:
        # J^T W, the load's torque before gravity's change is taken off
        load_torque = (observations.torque if observations.gravity_change is None
                       else observations.torque + observations.gravity_change)
        covariances["ft_calibration"] = outer(equipment.ft_scale * from_torque(load_torque))
    tracker = [k for k, r in enumerate(rows) if r.name == "tracker"]
    if equipment.tracker_scale is not None and tracker:
        target = np.concatenate([w[:, -1] if k in tracker else np.zeros(len(w))
                                 for k, w in enumerate(whitened)])
        covariances["tracker_scale"] = outer(equipment.tracker_scale * (solve @ target))
    if equipment.encoder_resolution_rad is not None and any(r.name == "joint_deflection"
                                                            for r in rows):
        per_change = equipment.encoder_resolution_rad / np.sqrt(6.0)
        covariance = np.zeros((len(free), len(free)))
        starts = np.cumsum([0] + [len(w) for w in whitened])      # each row set's first row
        for offset, r in zip(starts, rows):
            if r.name != "joint_deflection":
                continue
            for block_rows, factor in r.factors(result.noise_scale[r.name]):
                # each raw row's own error of per_change, whitened as the fit whitens its block
                # (L^-1), then through the solve: the block's share of the shifts
                columns = solve[:, offset:offset + len(block_rows)]
                offset += len(block_rows)
                shifts = per_change * np.linalg.solve(factor.T, columns.T).T
                covariance += shifts @ shifts.T
        full = np.zeros((len(pairs), len(pairs)))
        full[np.ix_(free, free)] = covariance
        covariances["encoder_resolution"] = full
    if equipment.gravity_model is not None and observations.gravity_change is not None:
        covariances["gravity_model"] = outer(equipment.gravity_model
                                             * from_torque(-observations.gravity_change))
    total = sum((c for c in covariances.values() if c is not None),
                np.zeros((len(pairs), len(pairs))))
    k_std = {name: (_k_uncertainty(result, c)[0] if c is not None else np.full(n, np.nan))
             for name, c in covariances.items()}
    return Budget(inputs, k_std, total)


def combined_uncertainty(result: FitResult, budget: Budget) -> tuple[np.ndarray, np.ndarray]:
    """(n,) combined standard deviation of each ``k_ii`` (statistical and Type B) and its
    (n, 2) 95 % interval (N*m/rad), as the fit's statistical interval is made."""
    return _k_uncertainty(result, result.covariance + budget.covariance)
