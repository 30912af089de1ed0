"""The paper's stiffness index V_f from the tangent-plane section of the stiffness ellipsoid.

The typeset formula was lost in the paper's text; the reading implemented by default
(docs/paper-readings.md, ``V_f``) is

    V_f = sqrt(lambda_t1^2 + lambda_t3^2) * exp(-|lambda_t1 / lambda_t3 - r|),  r = 3/4,

with the lambdas in N/mm, as in the paper's Table 3. ``r`` is the ratio of the forward (traverse)
resistance to the normal (forging) force. Variants, selectable by name:

* ``paper``: the form above;
* ``squared``: ``exp(-(lambda_t1 / lambda_t3 - r)^2)`` as the shape factor;
* ``magnitude``: ``sqrt(lambda_t1^2 + lambda_t3^2)`` alone;
* ``travel`` (ours, not the paper's text): the paper's form with ``lambda_t1`` read as the
  section's radius along the travel direction instead of its major semi-axis, after the paper's
  own sentence that lambda_t1 resists the forward force. :func:`stiffness_index` only sees the
  lambdas: the caller passes that radius as ``lambda_t1``
  (:func:`fsw_plan.index.evaluate.stiffness_of_compliance` does, given the travel direction).
"""

from __future__ import annotations

import numpy as np

#: Names of the selectable forms of V_f.
VF_VARIANTS = ("paper", "squared", "magnitude", "travel")
#: Variants whose lambda_t1 is the radius along the travel direction.
ALONG_TRAVEL_VARIANTS = ("travel",)

#: Forward resistance over normal (forging) force in FSW (the paper's 3/4).
FORWARD_TO_NORMAL_RATIO = 0.75


def stiffness_index(lambda_t1: np.ndarray, lambda_t3: np.ndarray, variant: str = "paper",
                    ratio: float = FORWARD_TO_NORMAL_RATIO) -> np.ndarray:
    """V_f in N/mm from ``lambda_t1`` and ``lambda_t3`` given in N/m (SI)."""
    magnitude = 1e-3 * np.hypot(lambda_t1, lambda_t3)
    mismatch = lambda_t1 / lambda_t3 - ratio
    if variant in ("paper", "travel"):
        return magnitude * np.exp(-np.abs(mismatch))
    if variant == "squared":
        return magnitude * np.exp(-mismatch ** 2)
    if variant == "magnitude":
        return magnitude
    raise ValueError(f"unknown V_f variant '{variant}' (choose from {', '.join(VF_VARIANTS)})")
