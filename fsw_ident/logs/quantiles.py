"""Exact medians and quantiles of a stream of numbers, in bounded memory.

A long recording's statistics (the median sample period, the wrench's noise level, a clock's
median offset) are order statistics of millions of values that arrive a chunk at a time.
:class:`StreamQuantile` keeps every distinct value (with how many times it came) until it holds
``budget`` of them; then only a window of values around the wanted rank (a quarter of the
budget on either side, by rank) and counts of those below and above it, which keep the window's
ranks exact. At the end a
wanted rank inside the window is exact, and the result is the number numpy's ``median`` /
``quantile`` (linear method) gives on the whole array. A rank the window lost (the stream's
distribution drifted further than the window reaches) is found by reading the stream again
with :attr:`StreamQuantile.hint`: a coarse count of all values (in 2**16 bins of their float64
bit pattern), and if that reading loses it too, a third that keeps those bins.
"""

from __future__ import annotations

import numpy as np

_SHIFT = 48                                   # 16 bits: sign, exponent, 4 mantissa bits
_BINS = 1 << (64 - _SHIFT)
BUDGET = 1 << 18                              # distinct values kept before it narrows


def _keys(values: np.ndarray) -> np.ndarray:
    """Unsigned integers that order like the float64 ``values`` (no NaN)."""
    bits = np.ascontiguousarray(values, dtype=np.float64).view(np.uint64)
    negative = (bits >> np.uint64(63)).astype(bool)
    return np.where(negative, ~bits, bits | np.uint64(1 << 63))


def _bins(values: np.ndarray) -> np.ndarray:
    return (_keys(values) >> np.uint64(_SHIFT)).astype(np.int64)


def _linear(n: int, probability: float) -> tuple[int, int, float]:
    """numpy's linear quantile of ``n`` sorted values: the two ranks and the weight."""
    virtual = (n - 1) * probability
    if virtual >= n - 1:
        return n - 1, n - 1, 0.0
    previous = int(np.floor(virtual))
    return previous, previous + 1, float(virtual - previous)


def _lerp(a: float, b: float, t: float) -> float:
    """numpy's interpolation between two order statistics (``_lerp``)."""
    difference = b - a
    return float(b - difference * (1 - t)) if t >= 0.5 else float(a + difference * t)


def _merge(values: np.ndarray, weights: np.ndarray, more: np.ndarray, counts: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """Two sorted arrays of distinct values, with how many times each came, as one (a stable
    sort of two sorted runs merges them in linear time)."""
    both = np.concatenate([values, more])
    order = np.argsort(both, kind="stable")
    both, weights = both[order], np.concatenate([weights, counts])[order]
    first = np.flatnonzero(np.concatenate([[True], both[1:] != both[:-1]]))
    return both[first], np.add.reduceat(weights, first) if len(first) else weights


class StreamQuantile:
    """The exact quantile ``probability`` of every value :meth:`add` is given (see the module
    docstring; 0.5 as ``np.median`` computes it).

    ``hint``: a previous reading's :attr:`hint` when it lost the rank: ``"count"`` (count the
    values in coarse bins too, to know where the rank lies if it is lost again) or the bins to
    keep (then every value of them is kept); ``budget``: distinct values kept before the
    window narrows (equal values are kept once, with a count). With ``squares``, the sum of the
    squares of the values below the window is kept too (:meth:`square_sum_at_most`, a trimmed
    RMS).
    """

    def __init__(self, probability: float, hint: tuple[int, int] | str | None = None,
                 budget: int = BUDGET, squares: bool = False):
        self.probability, self.budget, self.squares = probability, budget, squares
        self.hint_bins = hint if isinstance(hint, tuple) else None
        self.total = 0
        self.nan = False                                      # a NaN came: the result is NaN
        self.counts = (np.zeros(_BINS, dtype=np.int64)        # every value, coarsely
                       if hint is not None else None)
        self.low, self.high = -np.inf, np.inf                 # the window, inclusive
        self.below = self.above = 0                           # values outside it
        self.below_squares = 0.0                              # with squares
        self.values = np.zeros(0)                             # in the window: sorted, distinct
        self.weights = np.zeros(0, dtype=np.int64)            # how many times each came
        self.fresh: list[np.ndarray] = []                     # in the window, not merged yet
        self.kept_count = 0
        self.hint: tuple[int, int] | str | None = None    # set by result(): the rank was lost

    @property
    def count(self) -> int:
        return self.total

    def add(self, values: np.ndarray) -> None:
        values = np.asarray(values, dtype=np.float64).ravel()
        if not len(values):
            return
        if np.isnan(values).any():             # as numpy: a NaN makes the quantile NaN
            self.nan = True
            values = values[~np.isnan(values)]
        self.total += len(values)
        if self.counts is not None:
            bins = _bins(values)
            self.counts += np.bincount(bins, minlength=_BINS)
        if self.hint_bins is not None:
            lower, higher = bins < self.hint_bins[0], bins > self.hint_bins[1]
        else:
            lower, higher = values < self.low, values > self.high
        inside = ~(lower | higher)
        self.below += int(np.count_nonzero(lower))
        self.above += int(np.count_nonzero(higher))
        if self.squares:
            self.below_squares += float(np.sum(values[lower] ** 2))
        self.fresh.append(values[inside])
        self.kept_count += len(self.fresh[-1])
        if self.kept_count > self.budget:
            self._narrow()

    def _merged(self) -> tuple[np.ndarray, np.ndarray]:
        """The values kept, sorted and distinct, and how many times each came."""
        if self.fresh:
            fresh, counts = np.unique(np.concatenate(self.fresh), return_counts=True)
            self.fresh = []
            self.values, self.weights = _merge(self.values, self.weights, fresh,
                                               counts.astype(np.int64))
        return self.values, self.weights

    def _narrow(self) -> None:
        """Merge equal values; if more than half the budget are left, keep those within a
        quarter budget (by rank) of the wanted rank's estimate."""
        values, weights = self._merged()
        self.kept_count = len(values)
        if len(values) <= self.budget // 2 or self.hint_bins is not None:
            return
        cumulative = np.cumsum(weights)
        ranks = [rank - self.below for rank in _linear(self.count, self.probability)[:2]]
        at = np.searchsorted(cumulative, ranks, side="right")
        reach = self.budget // 4
        first = int(max(min(at) - reach, 0))
        last = int(min(max(at) + reach, len(values) - 1))
        self.low, self.high = float(values[first]), float(values[last])
        self.below += int(cumulative[first - 1]) if first else 0
        if self.squares:
            self.below_squares += float(np.sum(values[:first] ** 2 * weights[:first]))
        self.above += int(cumulative[-1] - cumulative[last])
        self.values = values[first:last + 1].copy()         # not views: the rest goes
        self.weights = weights[first:last + 1].copy()
        self.kept_count = last + 1 - first

    def result(self) -> float | None:
        """The quantile (NaN for no values), or None when the window lost the rank (then
        :attr:`hint` holds the bins that a second reading keeps)."""
        total = self.count
        if total == 0 or self.nan:
            return float("nan")
        values, weights = self._merged()
        cumulative = np.cumsum(weights)
        kept = int(cumulative[-1]) if len(cumulative) else 0
        previous, following, gamma = _linear(total, self.probability)
        if not (0 <= previous - self.below and following - self.below < kept):
            if self.counts is None:
                self.hint = "count"           # the next reading counts where the values lie
            else:
                counts = np.cumsum(self.counts)
                self.hint = (int(np.searchsorted(counts, previous, side="right")),
                             int(np.searchsorted(counts, following, side="right")))
            return None
        a, b = (float(values[np.searchsorted(cumulative, rank - self.below, side="right")])
                for rank in (previous, following))
        if self.probability == 0.5:
            return float(np.mean(np.array([a, b]))) if total % 2 == 0 else a
        return _lerp(a, b, gamma)

    def square_sum_at_most(self, limit: float) -> tuple[float, int]:
        """The sum of the squares of the values at or below ``limit`` (the quantile
        :meth:`result` found, or above it), and how many there are (made with ``squares``)."""
        if not self.squares:
            raise ValueError("square_sum_at_most needs a StreamQuantile made with squares")
        values, weights = self._merged()
        mine = int(np.searchsorted(values, limit, side="right"))
        return (self.below_squares + float(np.sum(values[:mine] ** 2 * weights[:mine])),
                self.below + int(weights[:mine].sum()))
