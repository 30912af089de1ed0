"""The stiffness index V_f and its variants."""

import numpy as np
import pytest

from fsw_plan.index.evaluate import stiffness_of_compliance
from fsw_plan.index.stiffness_index import stiffness_index


def test_paper_form_by_hand():
    # lambda_t1 = 2000 N/mm, lambda_t3 = 2500 N/mm: ratio 0.8
    expected = np.hypot(2000, 2500) * np.exp(-abs(0.8 - 0.75))
    assert stiffness_index(2.0e6, 2.5e6) == pytest.approx(expected, rel=1e-12)
    assert stiffness_index(2.0e6, 2.5e6, "squared") == pytest.approx(
        np.hypot(2000, 2500) * np.exp(-(0.05 ** 2)), rel=1e-12)
    assert stiffness_index(2.0e6, 2.5e6, "magnitude") == pytest.approx(np.hypot(2000, 2500))


def test_index_is_largest_at_the_force_ratio():
    lambda_t3 = 2.0e6
    ratios = np.linspace(0.2, 2.0, 181)
    shape = stiffness_index(ratios * lambda_t3, lambda_t3) / np.hypot(ratios, 1) / 2e3
    assert ratios[np.argmax(shape)] == pytest.approx(0.75)
    assert stiffness_index(0.75 * lambda_t3, lambda_t3) == pytest.approx(
        stiffness_index(0.75 * lambda_t3, lambda_t3, "magnitude"))
    assert stiffness_index(1e6, 1e6, ratio=1.0) == pytest.approx(np.hypot(1e3, 1e3))


def test_unknown_variant():
    with pytest.raises(ValueError, match="unknown V_f variant 'volume'"):
        stiffness_index(1e6, 1e6, "volume")


def test_travel_variant_takes_lambda_t1_along_the_travel_direction_by_hand():
    """A diagonal compliance (kx, ky, kz N/m) with the normal along z: the section's radius
    along a travel direction t in the x-y plane is 1 / |C t|."""
    kx, ky, kz = 2.0e6, 3.0e6, 2.5e6
    compliance = np.diag([1 / kx, 1 / ky, 1 / kz, 1e-6, 1e-6, 1e-6])
    normal = np.array([0.0, 0.0, 1.0])
    along_x = stiffness_of_compliance(compliance, normal, "compliance", "travel",
                                      travel=np.array([1.0, 0.0, 0.0]))
    assert along_x.vf == pytest.approx(np.hypot(2000, 2500) * np.exp(-abs(0.8 - 0.75)),
                                       rel=1e-12)
    along_y = stiffness_of_compliance(compliance, normal, "compliance", "travel",
                                      travel=np.array([0.0, 2.0, 0.0]))     # not unit: scaled
    assert along_y.vf == pytest.approx(np.hypot(3000, 2500) * np.exp(-abs(1.2 - 0.75)),
                                       rel=1e-12)
    diagonal = stiffness_of_compliance(compliance, normal, "compliance", "travel",
                                       travel=np.array([1.0, 1.0, 0.0]))
    radius = 1e-3 / np.sqrt((1 / kx ** 2 + 1 / ky ** 2) / 2)                # N/mm
    assert diagonal.vf == pytest.approx(np.hypot(radius, 2500)
                                        * np.exp(-abs(radius / 2500 - 0.75)), rel=1e-12)
    # the paper's reading takes the section's major semi-axis, whatever the travel direction
    paper = stiffness_of_compliance(compliance, normal, "compliance", "paper")
    assert paper.vf == pytest.approx(along_y.vf, rel=1e-12)
    with pytest.raises(ValueError, match="needs the travel direction"):
        stiffness_of_compliance(compliance, normal, "compliance", "travel")
