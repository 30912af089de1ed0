"""Exact quantiles of a stream in bounded memory: numpy's numbers on the whole array."""

import numpy as np
import pytest

from fsw_ident.logs.quantiles import StreamQuantile

DISTRIBUTIONS = {
    "normal": lambda rng, n: rng.normal(size=n),
    "absolute": lambda rng, n: np.abs(rng.normal(size=n)),
    "rounded to steps": lambda rng, n: np.round(3 * rng.normal(size=n)) / 7,
    "two modes": lambda rng, n: np.concatenate([rng.normal(size=n // 2),
                                                5 + rng.normal(size=n - n // 2)]),
    "drifting": lambda rng, n: np.linspace(0.0, 9.0, n) + rng.normal(size=n),
}


def _streamed(values, pieces, probability, budget, hint=None):
    quantile = StreamQuantile(probability, hint=hint, budget=budget, squares=True)
    for piece in np.split(values, pieces):
        quantile.add(piece)
    return quantile


@pytest.mark.parametrize("kind", list(DISTRIBUTIONS))
def test_streamed_quantiles_are_numpys(kind):
    rng = np.random.default_rng(len(kind))
    second_readings = 0
    for _ in range(12):
        n = int(rng.integers(1, 60_000))
        values = DISTRIBUTIONS[kind](rng, n)
        pieces = np.sort(rng.integers(0, n, size=int(rng.integers(0, 20))))
        budget = int(rng.integers(50, 3000))
        for probability, expected in ((0.5, np.median(values)),
                                      (0.98, np.quantile(values, 0.98))):
            quantile = _streamed(values, pieces, probability, budget)
            result = quantile.result()
            while result is None:                # the window lost the rank: read again
                second_readings += 1
                quantile = _streamed(values, pieces, probability, budget, quantile.hint)
                result = quantile.result()
            assert result == expected
        kept = values <= result
        total, count = quantile.square_sum_at_most(result)
        assert count == kept.sum()
        assert total == pytest.approx(np.sum(np.where(kept, values, 0.0) ** 2), rel=1e-12)
    if kind == "drifting":
        assert second_readings        # the window loses the rank: the second reading finds it


def test_memory_does_not_grow_with_the_stream():
    rng = np.random.default_rng(3)
    quantile = StreamQuantile(0.5, budget=5000)
    values = 1.0 + np.abs(rng.normal(size=(50, 20_000)))
    for piece in values:
        quantile.add(piece)
        assert quantile.kept_count <= 5000 + len(piece)
    assert quantile.count == values.size and quantile.kept_count <= 5000
    assert quantile.result() == np.median(values)


def test_equal_values_are_kept_once():
    """Quantized values (sample periods, clock offsets) keep as many values as are distinct."""
    quantile = StreamQuantile(0.5, budget=1000)
    values = np.round(np.random.default_rng(4).normal(size=(40, 50_000)), 2)
    for piece in values:
        quantile.add(piece)
        assert quantile.kept_count <= 1000 + len(piece)
    assert quantile.kept_count < 1000 and quantile.result() == np.median(values)


def test_a_nan_makes_the_quantile_nan_as_in_numpy():
    quantile = StreamQuantile(0.5, budget=8)
    quantile.add(np.arange(20.0))
    quantile.add(np.array([np.nan, 3.0]))
    quantile.add(np.arange(30.0))
    assert np.isnan(quantile.result()) and np.isnan(np.median([1.0, np.nan, 3.0]))
