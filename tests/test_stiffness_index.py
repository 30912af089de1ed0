"""The stiffness index V_f and its variants."""

import numpy as np
import pytest

from fsw_plan.stiffness_index import stiffness_index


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
