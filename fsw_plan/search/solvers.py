"""Solvers of :class:`fsw_plan.search.weld_problem.WeldProblem`, interchangeable, batched over
points.

- :func:`genetic`: the paper's GA (docs/planner.md): population 50, binary (Gray-coded) genes
  of 0.01 deg resolution, roulette wheel on the raw fitness, uniform crossover with rate 0.8,
  bit-flip mutation, 100 generations; the paper leaves the mutation rate and elitism open: we
  flip each bit with probability 1 / genome length and keep the 2 best. With ``improved=True``
  the mutants are then turned by the paper's improved mutation: the tool's attitude rotated
  about its x, y, z axes by whole multiples of 0.01 deg up to 1 deg, the positioner re-solved
  for that attitude (least squares through
  :meth:`~fsw_plan.search.weld_problem.WeldProblem.attitude_jacobian`).
- :func:`grid_search` and :func:`differential_evolution` (scipy): baselines at a given budget.

Each returns a :class:`SolverResult`: the best candidate per point, the best fitness after each
generation (for convergence comparisons) and, when asked, the archive of everything evaluated,
from which the seam path picks its candidates. Evaluation counts are nominal (population x
generations); repeated genomes within a generation are evaluated once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

if TYPE_CHECKING:                # imported where used: fsw-plan --help stays fast
    from fsw_plan.search.weld_problem import WeldProblem

SOLVERS = ("ga", "ga-improved", "de", "grid")
#: Damping of the improved mutation's least squares (the attitude Jacobian's columns are unit
#: rotations, so this is about a 0.1 rad^2 floor on its normal matrix).
ATTITUDE_DAMPING = 1e-2


@dataclass(frozen=True)
class GaSettings:
    """The paper's GA (population, generations, crossover) and our readings of the rest."""

    population: int = 50
    generations: int = 100
    crossover: float = 0.8
    gray: bool = True                          # Gray-coded binary genes
    elite: int = 2                             # best individuals kept unchanged
    bit_mutation: float | None = None          # per bit; None: 1 / genome length
    resolution: float = np.radians(0.01)       # rad per step of the binary encoding
    attitude_step: float = np.radians(0.01)    # rad, improved mutation
    attitude_max: float = np.radians(1.0)      # rad, improved mutation
    attitude_mutation: float = 0.5             # probability per child, improved mutation

    @property
    def budget(self) -> int:
        return self.population * self.generations


@dataclass(frozen=True)
class SolverResult:
    """``x (M, d)`` rad, ``fitness (M,)``, ``history (M, G)`` best fitness after each generation,
    ``evaluations`` per point (nominal), ``archive_x (M, E, d)`` / ``archive_fitness (M, E)``."""

    name: str
    x: np.ndarray
    fitness: np.ndarray
    history: np.ndarray
    evaluations: int
    archive_x: np.ndarray | None
    archive_fitness: np.ndarray | None


Progress = Callable[[float], None]


def _no_progress(fraction: float) -> None:
    return None


def genetic(problem: WeldProblem, rng: np.random.Generator, settings: GaSettings = GaSettings(),
            improved: bool = False, archive: bool = True,
            progress: Progress = _no_progress) -> SolverResult:
    """Run the (improved) GA at every point of ``problem`` at once."""
    lower, upper = problem.lower, problem.upper
    bits = np.maximum(1, np.ceil(np.log2((upper - lower) / settings.resolution + 1))).astype(int)
    length = int(bits.sum())
    weights = [2 ** np.arange(b - 1, -1, -1, dtype=np.int64) for b in bits]
    starts = np.concatenate([[0], np.cumsum(bits)])
    levels = 2 ** bits - 1
    m, p = problem.seam.count, settings.population
    bit_mutation = 1.0 / length if settings.bit_mutation is None else settings.bit_mutation

    def decode(genomes):
        if settings.gray:
            genomes = np.concatenate([np.logical_xor.accumulate(
                genomes[..., starts[j]:starts[j + 1]], axis=-1) for j in range(len(bits))], -1)
        integers = np.stack([genomes[..., starts[j]:starts[j + 1]].astype(np.int64) @ weights[j]
                             for j in range(len(bits))], -1)
        return integers, lower + integers * (upper - lower) / levels

    def encode(x):
        integers = np.rint((np.clip(x, lower, upper) - lower) / (upper - lower) * levels)
        integers = integers.astype(np.int64)
        if settings.gray:
            integers = integers ^ (integers >> 1)
        return np.concatenate([((integers[..., j:j + 1] >> np.arange(b - 1, -1, -1)) & 1) == 1
                               for j, b in enumerate(bits)], -1)

    genomes = rng.random((m, p, length)) < 0.5
    history = np.zeros((m, settings.generations))
    best_x, best_fitness = np.zeros((m, len(bits))), np.full(m, -np.inf)
    archive_x, archive_f = [], []
    for generation in range(settings.generations):
        integers, x = decode(genomes)
        fitness = _evaluate_unique(problem, integers, x)
        if archive:
            archive_x.append(x)
            archive_f.append(fitness)
        leader = np.argmax(fitness, axis=1)
        leader_fitness = fitness[np.arange(m), leader]
        better = leader_fitness > best_fitness
        best_fitness = np.where(better, leader_fitness, best_fitness)
        best_x[better] = x[np.arange(m), leader][better]
        history[:, generation] = best_fitness
        progress((generation + 1) / settings.generations)
        if generation == settings.generations - 1:
            break
        parents = genomes[np.arange(m)[:, None], _roulette(fitness, rng)]
        children = _uniform_crossover(parents, settings.crossover, rng)
        children = children ^ (rng.random(children.shape) < bit_mutation)
        if improved:
            children = _attitude_mutation(problem, children, decode, encode, settings, rng)
        elite = np.argsort(-fitness, axis=1)[:, :settings.elite]
        children[:, :settings.elite] = genomes[np.arange(m)[:, None], elite]
        genomes = children
    return SolverResult("ga-improved" if improved else "ga", best_x, best_fitness, history,
                        settings.budget,
                        np.concatenate(archive_x, 1) if archive else None,
                        np.concatenate(archive_f, 1) if archive else None)


def _evaluate_unique(problem: WeldProblem, integers: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Fitness ``(M, P)``, each distinct genome of a point evaluated once."""
    m, p, d = x.shape
    keys = np.concatenate([np.repeat(np.arange(m), p)[:, None], integers.reshape(-1, d)], 1)
    unique, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    rows = unique[:, 0]
    fitness = problem.at_points(rows).evaluate(x.reshape(-1, d)[first][:, None, :]).fitness[:, 0]
    return fitness[inverse.reshape(-1)].reshape(m, p)


def _roulette(fitness: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``(M, P)`` indices drawn with probability proportional to fitness (uniform if all 0)."""
    m, p = fitness.shape
    total = fitness.sum(axis=1, keepdims=True)
    weights = np.where(total > 0, fitness, 1.0)
    cumulative = np.cumsum(weights, axis=1)
    draws = rng.random((m, p)) * cumulative[:, -1:]
    return np.minimum((cumulative[:, None, :] <= draws[:, :, None]).sum(-1), p - 1)


def _uniform_crossover(parents: np.ndarray, rate: float, rng: np.random.Generator) -> np.ndarray:
    """Pairs (0, 1), (2, 3), ... swap each bit with probability 1/2, a pair with ``rate``."""
    m, p, length = parents.shape
    pairs = p // 2
    first, second = parents[:, 0:2 * pairs:2], parents[:, 1:2 * pairs:2]
    swap = (rng.random((m, pairs, length)) < 0.5) & (rng.random((m, pairs, 1)) < rate)
    children = parents.copy()
    children[:, 0:2 * pairs:2] = np.where(swap, second, first)
    children[:, 1:2 * pairs:2] = np.where(swap, first, second)
    return children


def _attitude_mutation(problem, children, decode, encode, settings, rng):
    """The improved mutation on a random share of ``children`` (see the module docstring)."""
    chosen = rng.random(children.shape[:2]) < settings.attitude_mutation
    if not chosen.any():
        return children
    rows, columns = np.nonzero(chosen)
    _, x = decode(children[rows, columns])
    steps = int(round(settings.attitude_max / settings.attitude_step))
    rotation = settings.attitude_step * rng.integers(-steps, steps + 1, (len(rows), 3))
    single = problem.at_points(rows)
    jacobian = single.attitude_jacobian(x[:, None, :])[:, 0]
    # damped least squares (J^T J + mu I) dx = J^T w: where two axes line up (the rotate axis and
    # a free spindle on a flat seam) the step stays small instead of blowing up
    transposed = np.swapaxes(jacobian, -1, -2)
    damping = ATTITUDE_DAMPING * np.eye(jacobian.shape[-1])
    change = np.linalg.solve(transposed @ jacobian + damping,
                             transposed @ rotation[..., None])[..., 0]
    change = np.clip(change, -3 * settings.attitude_max, 3 * settings.attitude_max)
    children = children.copy()
    children[rows, columns] = encode(x + change)
    return children


def grid_search(problem: WeldProblem, budget: int, archive: bool = True,
                progress: Progress = _no_progress, chunk: int = 200_000) -> SolverResult:
    """The best of a regular grid of about ``budget`` candidates per point (ends included)."""
    d = problem.dimension
    per_axis = max(2, int(np.floor(budget ** (1.0 / d) + 1e-9)))
    axes = [np.linspace(lo, hi, per_axis) for lo, hi in zip(problem.lower, problem.upper)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, d)
    m = problem.seam.count
    fitness = np.zeros((m, len(grid)))
    rows_per_call = max(1, chunk // len(grid))
    for start in range(0, m, rows_per_call):
        stop = min(m, start + rows_per_call)
        batch = np.broadcast_to(grid, (stop - start,) + grid.shape)
        fitness[start:stop] = problem.at_points(np.arange(start, stop)).evaluate(batch).fitness
        progress(stop / m)
    best = np.argmax(fitness, axis=1)
    best_fitness = fitness[np.arange(m), best]
    return SolverResult("grid", grid[best], best_fitness, best_fitness[:, None], len(grid),
                        np.broadcast_to(grid, (m,) + grid.shape) if archive else None,
                        fitness if archive else None)


def differential_evolution(problem: WeldProblem, budget: int, rng: np.random.Generator,
                           population: int = 50, archive: bool = True,
                           progress: Progress = _no_progress) -> SolverResult:
    """scipy's differential evolution at each point, ``budget`` evaluations per point."""
    import scipy.optimize
    m, d = problem.seam.count, problem.dimension
    generations = max(1, budget // population)
    bounds = list(zip(problem.lower, problem.upper))
    best_x, best_fitness = np.zeros((m, d)), np.zeros(m)
    history = np.zeros((m, generations))
    archive_x, archive_f = [], []
    for row in range(m):
        single = problem.at_points([row])
        seen_x, seen_f = [], []

        def objective(x_columns):
            x = np.atleast_2d(x_columns.T)
            fitness = single.evaluate(x[None]).fitness[0]
            seen_x.append(x)
            seen_f.append(fitness)
            return -fitness

        scipy.optimize.differential_evolution(
            objective, bounds, popsize=max(1, population // d), maxiter=generations - 1,
            tol=0.0, atol=0.0, polish=False, init="latinhypercube", vectorized=True,
            updating="deferred", rng=np.random.default_rng(rng.integers(2 ** 63)))
        evaluated_x, evaluated_f = np.concatenate(seen_x), np.concatenate(seen_f)
        leader = int(np.argmax(evaluated_f))
        best_x[row], best_fitness[row] = evaluated_x[leader], evaluated_f[leader]
        per_generation = np.maximum.accumulate([f.max() for f in seen_f])[:generations]
        history[row] = np.pad(per_generation, (0, generations - len(per_generation)), "edge")
        if archive:
            archive_x.append(evaluated_x)
            archive_f.append(evaluated_f)
        progress((row + 1) / m)
    if archive:
        size = min(len(f) for f in archive_f)
        archive_x = np.stack([x[:size] for x in archive_x])
        archive_f = np.stack([f[:size] for f in archive_f])
    return SolverResult("de", best_x, best_fitness, history, generations * population,
                        archive_x if archive else None, archive_f if archive else None)
