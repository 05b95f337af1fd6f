"""Genetic-swarm optimisation: a GA, then a PSO started from it (second paper, Algorithm 1).

Phases (both are the same classes :func:`robotctl.optim.ga.ga` and :func:`robotctl.optim.pso.pso`
run, composed here):

1. GA (:class:`~robotctl.optim.ga.GeneticPhase`) for ``ga_iterations`` generations from the
   uniform initial population (iteration 0).
2. Hand-over (first PSO iteration, eq. 26-29, 33): the swarm's personal-best memory is the GA's
   final population; a fresh swarm is drawn uniform in [x_ga - r, x_ga + r] clipped to the box,
   x_ga the GA's best, r = handover_radius * (upper - lower) * U(0, 1)^dim one random vector;
   velocities zero. g starts as the better of x_ga and the new swarm's best.
3. PSO (:class:`~robotctl.optim.pso.SwarmPhase`), ``pso_iterations - 1`` velocity updates of eq. 31
   *with the social term added* (the printed minus sign is a typo, see DESIGN.md), with
   time-varying coefficients, i = 1 .. i_max = pso_iterations - 1:

       a = i / i_max,  b = 1 - a                           (eq. 37, 38)
       c1 = c1_end + (c1_start - c1_end) b   (1.8 b + 2.1)   (eq. 35: 3.9 -> 2.1, cognitive)
       c2 = c2_start + (c2_end - c2_start) a (1.8 a + 0.1)   (eq. 36: 0.1 -> 1.9, social)
       w_1 = w,  w_{i+1} = max(w_damp w_i, w_min)   (eq. 34 with w_damp = 0.95, the printed 0.05
                                                   being a typo; w_min is robotctl's, see below)

   Velocity clamp and wall rule as in :mod:`robotctl.optim.pso`.

Inertia floor ``w_min`` (default 0.3; ``w_min=0`` is the paper's schedule exactly). With pure
damping, w = 1.2 * 0.95^i is below 0.01 after ~95 iterations; the swarm then loses all momentum
and collapses onto g (every x = p = g, v = 0) and stops improving. Measured on 40 random reachable
targets of a proxy IK residual (distance in m; yaw + three pitch joints of the 5-DOF arm's link
lengths and joint limits, eq. 21-24) with the set-3 budget, population 40, 300 + 300 iterations:
w_min = 0 gives median 1.8e-11 and reaches 1e-12 in 28% of the runs, w_min = 0.3 gives median
1.4e-17 and reaches 1e-12 in all of them. With w = 0.3 and c1 + c2 = 4 the swarm
sits at the edge of PSO's second-order stability region: it keeps moving around g instead of
freezing, and its spread still shrinks as the personal bests close in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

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
from robotctl.optim.ga import GeneticOptions, genetic_phase
from robotctl.optim.pso import SwarmPhase


def tvac_schedule(
    updates: int, *, w: float, w_damp: float, w_min: float = 0.0, c1: tuple[float, float], c2: tuple[float, float]
) -> tuple[list[float], list[float], list[float]]:
    """(w_i, c1_i, c2_i) for i = 1 .. updates: damped, floored inertia (eq. 34) and eq. 35-38."""
    if updates <= 0:
        return [], [], []
    a = np.arange(1, updates + 1) / updates
    b = 1.0 - a
    c1s = c1[1] + (c1[0] - c1[1]) * b
    c2s = c2[0] + (c2[1] - c2[0]) * a
    ws = np.maximum(w * w_damp ** np.arange(updates), w_min)
    return ws.tolist(), c1s.tolist(), c2s.tolist()


@dataclass(frozen=True, kw_only=True)
class GsoOptions(GeneticOptions):
    """Options of GSO, GA then PSO (second paper, set 3): population 40, 300 GA + 300 PSO iterations.

    The budget ``iterations`` = n is split half and half: ``ga_iterations = n // 2``,
    ``pso_iterations = n - n // 2`` (:meth:`split_budget`); nfev = population * (1 +
    pso_iterations) + ga_iterations * (population - elite) unless the run stops early. The GA
    options are those of :class:`~robotctl.optim.ga.GeneticOptions`.
    """

    method: ClassVar[str] = "gso"

    ga_iterations: int = 300
    """GA generations after the initial population (set 3: 300); >= 0."""
    pso_iterations: int = 300
    """PSO iterations, the hand-over swarm included (set 3: 300); >= 0."""
    w: float = 1.2
    """Initial inertia (dimensionless, second paper: 1.2); >= 0."""
    w_damp: float = 0.95
    """Inertia factor per iteration, in [0, 1] (eq. 34: 0.95, the printed 0.05 being a typo)."""
    w_min: float = 0.3
    """Floor of the damped inertia (0 = the paper's schedule; see the module docstring); >= 0."""
    c1: tuple[float, float] = (3.9, 2.1)
    """(first, last) cognitive coefficient (eq. 35: 3.9 -> 2.1); >= 0."""
    c2: tuple[float, float] = (0.1, 1.9)
    """(first, last) social coefficient (eq. 36: 0.1 -> 1.9); >= 0."""
    velocity_clamp: float = 0.5
    """vmax per iteration as a fraction of the box width (upper - lower); > 0."""
    handover_radius: float = 0.25
    """Hand-over box half-width r = handover_radius * (upper - lower) * U(0, 1), as a fraction; > 0."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._set(
            ga_iterations=check_int("ga_iterations", self.ga_iterations, 0, maximum=MAX_COUNT),
            pso_iterations=check_int("pso_iterations", self.pso_iterations, 0, maximum=MAX_COUNT),
        )
        self._check_genetic()
        self._set(
            w=check_float("w", self.w, 0.0),
            w_damp=check_float("w_damp", self.w_damp, 0.0, 1.0),
            w_min=check_float("w_min", self.w_min, 0.0),
            c1=check_pair("c1", self.c1, 0.0),
            c2=check_pair("c2", self.c2, 0.0),
            velocity_clamp=check_float("velocity_clamp", self.velocity_clamp, 0.0, open_low=True),
            handover_radius=check_float("handover_radius", self.handover_radius, 0.0, open_low=True),
        )

    @classmethod
    def split_budget(cls, iterations: object) -> dict[str, int]:
        """``iterations`` = n as n // 2 GA generations and n - n // 2 PSO iterations (the second paper's halves)."""
        n = check_int("iterations", iterations, 0, maximum=MAX_COUNT)
        return {"ga_iterations": n // 2, "pso_iterations": n - n // 2}

    @property
    def total_iterations(self) -> int:
        """GA generations and PSO iterations together."""
        return self.ga_iterations + self.pso_iterations

    @property
    def evaluations(self) -> int:
        """Candidates of a whole run: population * (1 + pso_iterations) + ga_iterations * (population - elite)."""
        return self.population * (1 + self.pso_iterations) + self.ga_iterations * (self.population - self.elite)


def gso_phases(box: Box, options: GsoOptions) -> list[Phase]:
    """GSO's two phases: the GA, then the hand-over swarm with the time-varying coefficients."""
    ws, c1s, c2s = tvac_schedule(
        options.pso_iterations - 1,
        w=options.w,
        w_damp=options.w_damp,
        w_min=options.w_min,
        c1=options.c1,
        c2=options.c2,
    )
    swarm = SwarmPhase(
        box,
        iterations=options.pso_iterations,
        w=ws,
        c1=c1s,
        c2=c2s,
        velocity_clamp=options.velocity_clamp,
        handover_radius=options.handover_radius,
    )
    return [genetic_phase(box, options, options.ga_iterations), swarm]


def gso(
    objective: Objective,
    lower: object,
    upper: object,
    *,
    population: int = 40,
    ga_iterations: int = 300,
    pso_iterations: int = 300,
    seed: int = 0,
    crossover: float = 0.7,
    mutation: float = 0.3,
    elite: int = 2,
    mutation_scale: tuple[float, float] = (0.1, 1e-4),
    w: float = 1.2,
    w_damp: float = 0.95,
    w_min: float = 0.3,
    c1: tuple[float, float] = (3.9, 2.1),
    c2: tuple[float, float] = (0.1, 1.9),
    velocity_clamp: float = 0.5,
    handover_radius: float = 0.25,
    initial: object = None,
    callback: Callback | None = None,
    tol: float | None = None,
) -> OptimResult:
    """Minimise ``objective`` over [lower, upper] by GA then PSO (second paper, set 3 defaults).

    The keyword form of ``GSO.run(objective, lower, upper, GsoOptions(...), seed=...)``: the
    options are those of :class:`GsoOptions` (units and defaults there), the other arguments those
    of :meth:`robotctl.optim.base.Optimiser.run`; the callback sees records of phase "ga", then
    "pso", and ``tol`` stops either phase.
    """
    return GSO.call(locals())  # every parameter, forwarded: the options and run's arguments


GSO = register_optimiser(Optimiser("gso", GsoOptions, gso_phases, gso))
"""GSO (GA then PSO) in the registry."""
