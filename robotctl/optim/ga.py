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
the generation step, :class:`GaOptions` the options; :func:`ga` runs one GA,
:func:`robotctl.optim.gso.gso` runs one before its PSO.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from robotctl.errors import RobotctlError
from robotctl.optim.base import (
    Box,
    Callback,
    Objective,
    Optimiser,
    OptimResult,
    Phase,
    register_optimiser,
)
from robotctl.optim.checks import MAX_COUNT, check_float, check_int, check_pair
from robotctl.optim.options import OptimOptions


class GeneticPhase:
    """A sorted GA population over a box and the generation step described in the module docstring.

    Args:
        box: search box.
        iterations: generations to run.
        population: individuals (>= 2); each generation evaluates ``population - elite`` children.
        crossover: probability that a pair of parents is crossed (uniform crossover).
        mutation: probability that a gene is mutated.
        elite: individuals kept unchanged per generation, 0 <= elite < population (checked by
            :class:`GeneticOptions`).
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
        self._children_box = box.rows(self.n_children)

    def begin(self, rng: np.random.Generator, X: np.ndarray, F: np.ndarray) -> None:
        order = np.argsort(F, kind="stable")
        self.X = np.array(X, dtype=float)[order]
        self.F = np.array(F, dtype=float)[order]
        self._generation = 0
        self._draw(rng)

    def _draw(self, rng: np.random.Generator) -> None:
        """Every generation's random choices, made up front: what does not depend on the population.

        The draws are the same, in the same order, as one ``rng.random`` and one
        ``rng.standard_normal`` per generation would be (nothing else draws during the phase), and
        the arithmetic on them is the same elementwise, so a run is bit for bit what drawing
        generation by generation gives; numpy is called once per quantity, not once per generation.
        Per generation ``g``: ``self._genes[g]`` (children, dim) the index of each child's gene in
        the flattened sorted population (the tournament winner it comes from, after crossover),
        ``self._noise[g]`` (children, dim) the mutation (zero where a gene is not mutated).
        """
        gens, n, dim = self.iterations, self.X.shape[0], self.box.dim
        npairs, nc = self.n_pairs, self.n_children
        u = np.empty((gens, self._n_uniform))
        noise = np.empty((gens, nc, dim))
        for g in range(gens):
            rng.random(out=u[g])
            rng.standard_normal(out=noise[g])
        i = 0
        # binary tournaments on the sorted population: the lower index is the fitter one, so the
        # winner of indices floor(u1 n), floor(u2 n) is floor(min(u1, u2) n)
        t = u[:, i : i + 4 * npairs].reshape(gens, 2, 2 * npairs)
        i += 4 * npairs
        winners = (np.minimum(t[:, 0], t[:, 1]) * n).astype(np.intp).reshape(gens, 2, npairs)
        np.minimum(winners, n - 1, out=winners)  # guards u * n rounding up to n
        # uniform crossover of each pair with probability `crossover`
        cross = u[:, i : i + npairs] < self.crossover
        i += npairs
        swap = u[:, i : i + npairs * dim].reshape(gens, npairs, dim) < 0.5
        i += npairs * dim
        swap &= cross[:, :, None]
        # child a of pair j takes gene d from winner a, or from the other winner where the gene is
        # swapped: its index into the flattened sorted population (n, dim) is parent * dim + d
        own = np.repeat(winners * dim, dim, axis=2).reshape(gens, 2, npairs, dim)
        parent = np.where(swap[:, None], own[:, ::-1], own)  # (gens, 2, pairs, dim)
        parent += np.arange(dim)
        # Gaussian mutation of each gene with probability `mutation`
        k = np.minimum(np.arange(gens), self.sigma.shape[0] - 1)
        noise *= self.sigma[k][:, None, :]
        noise *= u[:, i:].reshape(gens, nc, dim) < self.mutation
        self._genes = parent.reshape(gens, 2 * npairs, dim)[:, :nc]
        self._noise = noise

    def ask(self, rng: np.random.Generator) -> np.ndarray:
        g = self._generation
        self._generation += 1
        children = self.X.take(self._genes[g])  # (children, dim): each gene from its parent (crossover)
        children += self._noise[g]
        return self._children_box.clip(children)

    def tell(self, X: np.ndarray, F: np.ndarray) -> np.ndarray:
        e = self.elite
        allX, allF = self._allX, self._allF
        allX[:e] = self.X[:e]
        allX[e:] = X
        allF[:e] = self.F[:e]
        allF[e:] = F
        order = allF.argsort(kind="stable")
        self.X = allX.take(order, axis=0)  # take: a quarter of the cost of fancy indexing on 40 rows
        self.F = allF[order]
        return self.F

    def population(self) -> tuple[np.ndarray, np.ndarray]:
        return self.X.copy(), self.F.copy()


@dataclass(frozen=True, kw_only=True)
class GeneticOptions(OptimOptions):
    """The GA options shared by :class:`GaOptions` and :class:`~robotctl.optim.gso.GsoOptions` (set-3 defaults)."""

    population: int = 40
    """Individuals (second paper: 40); >= 2."""
    crossover: float = 0.7
    """Probability of uniform crossover per pair of parents, in [0, 1] (second paper, set 3: 0.7)."""
    mutation: float = 0.3
    """Probability of Gaussian mutation per gene, in [0, 1] (second paper, set 3: 0.3)."""
    elite: int = 2
    """Best individuals carried over unchanged each generation; 0 <= elite < population."""
    mutation_scale: tuple[float, float] = (0.1, 1e-4)
    """(first, last) mutation sigma as a fraction of the box width, geometric in between; >= 0."""

    def _check_genetic(self) -> None:
        """Check and normalise the GA fields (population already checked)."""
        self._set(
            crossover=check_float("crossover", self.crossover, 0.0, 1.0),
            mutation=check_float("mutation", self.mutation, 0.0, 1.0),
            elite=check_int("elite", self.elite, 0),
            mutation_scale=check_pair("mutation_scale", self.mutation_scale, 0.0),
        )
        if self.elite >= self.population:
            raise RobotctlError(
                f"ga option elite: expected fewer than population={self.population}, found {self.elite}"
            )


def genetic_phase(box: Box, options: GeneticOptions, iterations: int) -> GeneticPhase:
    """The GA phase of ``options`` over ``box`` for ``iterations`` generations."""
    return GeneticPhase(
        box,
        iterations=iterations,
        population=options.population,
        crossover=options.crossover,
        mutation=options.mutation,
        elite=options.elite,
        mutation_scale=options.mutation_scale,
    )


@dataclass(frozen=True, kw_only=True)
class GaOptions(GeneticOptions):
    """Options of the real-coded GA (second paper, set 3 but 300 generations).

    The budget ``iterations`` is :attr:`iterations` itself; nfev = population + iterations *
    (population - elite) unless the run stops early.
    """

    method: ClassVar[str] = "ga"

    iterations: int = 300
    """Generations after the initial population (second paper: 300-400); >= 0."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._set(iterations=check_int("iterations", self.iterations, 0, maximum=MAX_COUNT))
        self._check_genetic()

    @property
    def total_iterations(self) -> int:
        """Generations: :attr:`iterations`."""
        return self.iterations

    @property
    def evaluations(self) -> int:
        """Candidates evaluated by a whole run: population + iterations * (population - elite)."""
        return self.population + self.iterations * (self.population - self.elite)


def ga_phases(box: Box, options: GaOptions) -> list[Phase]:
    """The one genetic phase of :func:`ga`."""
    return [genetic_phase(box, options, options.iterations)]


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

    The keyword form of ``GA.run(objective, lower, upper, GaOptions(...), seed=...)``: the options
    are those of :class:`GaOptions` (units and defaults there), the other arguments those of
    :meth:`robotctl.optim.base.Optimiser.run`. Selection is a binary tournament, offspring are
    clipped into the box; see the module docstring.
    """
    return GA.call(locals())  # every parameter, forwarded: the options and run's arguments


GA = register_optimiser(Optimiser("ga", GaOptions, ga_phases, ga))
"""The real-coded GA in the registry."""
