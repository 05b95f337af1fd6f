"""Real-coded genetic algorithm (second paper, section 3 and Algorithm 1, lines 5-23).

One generation, on a population kept sorted by fitness (ascending, as in the paper):

1. elitism: the ``elite`` best individuals pass unchanged (and are not re-evaluated);
2. selection: binary tournament - two individuals drawn uniformly with replacement, the fitter one
   is a parent (on the sorted population, the one with the lower index);
3. crossover (probability ``crossover`` per pair of parents): uniform crossover, each gene swapped
   between the two children with probability 1/2; otherwise the children copy their parents;
4. mutation (probability ``mutation`` per gene): Gaussian, x_j += N(0, sigma_j^2) with
   sigma_j = s_k * (upper_j - lower_j), s_k falling geometrically from ``mutation_scale[0]`` in the
   first generation to ``mutation_scale[1]`` in the last (coarse search first, refinement last);
5. the mutated children are clipped into the box, evaluated, merged with the elites and sorted.

The result of the GA is the first individual of the last sorted population (eq. 26), which is also
the best point ever evaluated, because of elitism. :class:`GeneticPhase` holds the population and
the generation step; :func:`ga` runs one, :func:`robotctl.optim.gso.gso` runs one before its PSO.
"""

from __future__ import annotations

import numpy as np

from robotctl.errors import RobotctlError
from robotctl.optim.base import (
    OPTIMIZERS,
    Box,
    Callback,
    Objective,
    OptimResult,
    check_float,
    check_int,
    check_pair,
    make_rng,
    minimise,
)


class GeneticPhase:
    """A sorted GA population over a box and the generation step described in the module docstring.

    Args:
        box: search box.
        iterations: generations to run.
        population: individuals (>= 2); each generation evaluates ``population - elite`` children.
        crossover: probability that a pair of parents is crossed (uniform crossover).
        mutation: probability that a gene is mutated.
        elite: individuals kept unchanged per generation, 0 <= elite < population.
        mutation_scale: (first, last) Gaussian mutation scale as a fraction of the box width.
    """

    def __init__(
        self,
        box: Box,
        *,
        iterations: int,
        population: int,
        crossover: float,
        mutation: float,
        elite: int,
        mutation_scale: tuple[float, float],
        name: str = "ga",
    ) -> None:
        if elite >= population:
            raise RobotctlError(f"ga option elite: expected fewer than population={population}, found {elite}")
        self.box = box
        self.iterations = iterations
        self.name = name
        self.crossover = crossover
        self.mutation = mutation
        self.elite = elite
        self.n_children = population - elite
        self.n_pairs = (self.n_children + 1) // 2
        s0, s1 = mutation_scale
        steps = max(iterations - 1, 1)
        s = s0 * (s1 / s0) ** (np.arange(max(iterations, 1)) / steps) if s0 > 0 else np.zeros(max(iterations, 1))
        self.sigma = s[:, None] * box.width  # (generations, dim)
        self._generation = 0
        self._n_uniform = 4 * self.n_pairs + self.n_pairs * (box.dim + 1) + self.n_children * box.dim
        self._allX = np.empty((population, box.dim))
        self._allF = np.empty(population)

    def begin(self, rng: np.random.Generator, X: np.ndarray, F: np.ndarray) -> None:
        order = np.argsort(F, kind="stable")
        self.X = np.array(X, dtype=float)[order]
        self.F = np.array(F, dtype=float)[order]
        self._generation = 0

    def ask(self, rng: np.random.Generator) -> np.ndarray:
        n, dim = self.X.shape
        npairs, nc = self.n_pairs, self.n_children
        u = rng.random(self._n_uniform)
        i = 0
        # binary tournaments on the sorted population: the lower index is the fitter one, so the
        # winner of indices floor(u1 n), floor(u2 n) is floor(min(u1, u2) n)
        t = u[i : i + 4 * npairs].reshape(2, 2 * npairs)
        i += 4 * npairs
        winners = (np.minimum(t[0], t[1]) * n).astype(np.intp).reshape(2, npairs)
        np.minimum(winners, n - 1, out=winners)  # guards u * n rounding up to n
        parents = self.X[winners]  # (2, npairs, dim)
        # uniform crossover of each pair with probability `crossover`
        cross = u[i : i + npairs] < self.crossover
        i += npairs
        swap = u[i : i + npairs * dim].reshape(npairs, dim) < 0.5
        i += npairs * dim
        swap &= cross[:, None]
        children = np.where(swap, parents[::-1], parents).reshape(2 * npairs, dim)[:nc]
        # Gaussian mutation of each gene with probability `mutation`
        k = min(self._generation, self.sigma.shape[0] - 1)
        self._generation += 1
        noise = rng.standard_normal((nc, dim))
        noise *= self.sigma[k]
        noise *= u[i:].reshape(nc, dim) < self.mutation
        children += noise
        return self.box.clip(children)

    def tell(self, X: np.ndarray, F: np.ndarray) -> np.ndarray:
        e = self.elite
        allX, allF = self._allX, self._allF
        allX[:e] = self.X[:e]
        allX[e:] = X
        allF[:e] = self.F[:e]
        allF[e:] = F
        order = np.argsort(allF, kind="stable")
        self.X = allX[order]
        self.F = allF[order]
        return self.F

    def population(self) -> tuple[np.ndarray, np.ndarray]:
        return self.X.copy(), self.F.copy()


def genetic_phase(
    box: Box,
    *,
    iterations: int,
    population: int,
    crossover: float,
    mutation: float,
    elite: int,
    mutation_scale: object,
) -> GeneticPhase:
    """Validate the GA options (RobotctlError naming the option) and build the phase."""
    return GeneticPhase(
        box,
        iterations=iterations,
        population=population,
        crossover=check_float("crossover", crossover, 0.0, 1.0),
        mutation=check_float("mutation", mutation, 0.0, 1.0),
        elite=check_int("elite", elite, 0),
        mutation_scale=check_pair("mutation_scale", mutation_scale, 0.0),
    )


@OPTIMIZERS.register("ga")
def ga(
    objective: Objective,
    lower: object,
    upper: object,
    *,
    population: int = 40,
    iterations: int = 300,
    seed: int = 0,
    crossover: float = 0.7,
    mutation: float = 0.3,
    elite: int = 2,
    mutation_scale: tuple[float, float] = (0.1, 1e-4),
    initial: object = None,
    callback: Callback | None = None,
    tol: float | None = None,
) -> OptimResult:
    """Minimise ``objective`` over the box [lower, upper] by a real-coded GA (second paper, set 3).

    Args:
        objective: batched, (population, dim) -> (population,), lower is better, inf = infeasible.
        lower, upper: (dim,) finite bounds, lower < upper.
        population: individuals (paper: 40).
        iterations: generations after the initial population (paper: 300-400); nfev = population +
            iterations * (population - elite) unless stopped early.
        seed: seed of the one ``np.random.default_rng`` every draw comes from.
        crossover: probability of uniform crossover per pair of parents (paper set 3: 0.7).
        mutation: probability of mutation per gene (paper set 3: 0.3).
        elite: best individuals carried over unchanged each generation.
        mutation_scale: (first, last) Gaussian mutation sigma as a fraction of the box width,
            geometric in between.
        initial: optional (k, dim) rows (k <= population) placed in the initial population, clipped.
        callback: called with each :class:`IterationRecord`; returning True stops after it.
        tol: stop as soon as the best fitness is <= tol (``converged=True``).

    Selection is a binary tournament, offspring are clipped into the box; see the module docstring.
    """
    box = Box.from_bounds(lower, upper)
    population = check_int("population", population, 2)
    iterations = check_int("iterations", iterations, 0)
    phase = genetic_phase(
        box,
        iterations=iterations,
        population=population,
        crossover=crossover,
        mutation=mutation,
        elite=elite,
        mutation_scale=mutation_scale,
    )
    return minimise(
        objective,
        box,
        [phase],
        method="ga",
        population=population,
        rng=make_rng(seed),
        initial=initial,
        callback=callback,
        tol=tol,
    )
