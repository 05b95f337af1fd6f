"""Particle swarm optimisation with Clerc-Kennedy constriction (first paper, section 6.1, eq. 17).

The swarm update, per particle i and iteration j (all (dim,) vectors, elementwise products)::

    v_i^{j+1} = w v_i^j + c1 r1 (p_i - x_i^j) + c2 r2 (g - x_i^j)     (17a; second paper eq. 31 with +)
    x_i^{j+1} = x_i^j + v_i^{j+1}                                      (17b; second paper eq. 30)

p_i is particle i's best position so far, g the swarm's best (second paper eq. 32), r1, r2 fresh
U(0, 1) draws per particle and dimension. The constriction of the first paper: phi = phi1 + phi2,
chi = 2 kappa / |2 - phi - sqrt(phi^2 - 4 phi)|, w = chi, c1 = chi phi1, c2 = chi phi2; with
phi1 = phi2 = 2.05 and kappa = 1: chi = 0.72984, c1 = c2 = 1.49618.

Rules that the paper leaves open, chosen here:

- initial velocities are zero (as in the second paper, eq. 33);
- the velocity is clamped componentwise to [-vmax, vmax], vmax = velocity_clamp * (upper - lower)
  (default 0.5: half the box per iteration);
- a position that leaves the box is clipped to the bound it crossed, and that velocity component is
  set to zero (the particle stops at the wall and is pulled back by the attractors).

:class:`SwarmPhase` holds the swarm state and the update; :class:`PsoOptions` the options;
:func:`pso` runs one swarm with constant coefficients, :func:`robotctl.optim.gso.gso` runs one with
time-varying ones after a GA.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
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
from robotctl.optim.checks import check_float
from robotctl.optim.options import WholePopulationOptions

UPDATES_PER_DRAW = 32
"""Velocity updates whose uniforms one ``rng.random`` call draws (:meth:`SwarmPhase._uniforms`)."""


def constriction(phi1: float = 2.05, phi2: float = 2.05, kappa: float = 1.0) -> tuple[float, float, float]:
    """(w, c1, c2) = (chi, chi phi1, chi phi2) of Clerc-Kennedy constriction (first paper, eq. 17).

    chi = 2 kappa / |2 - phi - sqrt(phi^2 - 4 phi)|, phi = phi1 + phi2 > 4 required.
    """
    phi = phi1 + phi2
    if not phi > 4.0:
        raise RobotctlError(f"pso constriction: expected phi1 + phi2 > 4, found {phi!r}")
    chi = 2.0 * kappa / abs(2.0 - phi - math.sqrt(phi * phi - 4.0 * phi))
    return chi, chi * phi1, chi * phi2


class SwarmPhase:
    """A PSO swarm over a box: state (x, v, p, g) and the update of eq. 17 / eq. 30-31.

    Args:
        box: search box.
        iterations: swarm iterations to run (each evaluates the whole swarm once).
        w, c1, c2: one coefficient per velocity update, in order (length >= number of updates).
        velocity_clamp: vmax as a fraction of the box width.
        handover_radius: None: ``begin`` takes the evaluated population as the swarm (positions and
            personal bests), the first iteration is a velocity update. A float: ``begin`` keeps the
            handed-over population only as personal-best memory and the first iteration evaluates a
            fresh swarm uniform in [x_best - r, x_best + r] (clipped to the box), where x_best is the
            handed-over best and r = handover_radius * width * U(0, 1)^dim, one random vector (the
            second paper's eq. 27-29, with r scaled by the box width); velocities start at zero
            (eq. 33); later iterations are velocity updates.
    """

    def __init__(
        self,
        box: Box,
        *,
        iterations: int,
        w: Sequence[float],
        c1: Sequence[float],
        c2: Sequence[float],
        velocity_clamp: float,
        handover_radius: float | None = None,
        name: str = "pso",
    ) -> None:
        self.box = box
        self.iterations = iterations
        self.name = name
        # 0-d arrays and (n, dim) bounds: the same numbers, without numpy's scalar conversion and broadcasting
        self.w, self.c1, self.c2 = ([np.array(float(c)) for c in cs] for cs in (w, c1, c2))
        self.vmax = velocity_clamp * box.width
        self._updates = iterations - (handover_radius is not None)
        self.handover_radius = handover_radius
        self._update = 0
        self._pending: np.ndarray | None = None

    def begin(self, rng: np.random.Generator, X: np.ndarray, F: np.ndarray) -> None:
        self.p = np.array(X, dtype=float)
        self.pf = np.array(F, dtype=float)
        g = int(self.pf.argmin())
        self.g = self.p[g].copy()
        self._g_rows = np.tile(self.g, (self.p.shape[0], 1))  # g on every row
        self.v = np.zeros_like(self.p)
        self._update = 0
        self._block, self._block_start = np.empty((0,)), 0
        n = self.p.shape[0]
        self._rows = self.box.rows(n)
        self._vmax_rows = np.tile(self.vmax, (n, 1))
        self._vmin_rows = -self._vmax_rows
        if self.handover_radius is None:
            self.x = self.p.copy()
            self._pending = None
        else:
            box = self.box
            r = self.handover_radius * box.width * rng.random(box.dim)
            lo = np.maximum(box.lower, self.g - r)
            hi = np.minimum(box.upper, self.g + r)
            self._pending = box.clip(lo + (hi - lo) * rng.random(self.p.shape))

    def ask(self, rng: np.random.Generator) -> np.ndarray:
        if self._pending is not None:
            self.x, self._pending = self._pending, None
            return self.x
        k = self._update
        self._update = k + 1
        x, v, rows = self.x, self.v, self._rows
        r = self._uniforms(rng, k)
        # eq. 17a: v = w v + c1 r1 (p - x) + c2 r2 (g - x), clamped to [-vmax, vmax]
        v *= self.w[k]
        t = self.p - x
        t *= r[0]
        t *= self.c1[k]
        v += t
        np.subtract(self._g_rows, x, out=t)
        t *= r[1]
        t *= self.c2[k]
        v += t
        np.minimum(v, self._vmax_rows, out=v)
        np.maximum(v, self._vmin_rows, out=v)
        # eq. 17b, then the wall: clip the position, zero the velocity component that crossed
        x += v
        y = np.minimum(x, rows.upper)
        np.maximum(y, rows.lower, out=y)
        np.copyto(v, 0.0, where=y != x)
        self.x = y
        return y

    def _uniforms(self, rng: np.random.Generator, k: int) -> np.ndarray:
        """(2, n, dim) the r1, r2 of velocity update ``k``, drawn :data:`UPDATES_PER_DRAW` updates at a time.

        One ``rng.random((m, 2, n, dim))`` gives the numbers ``m`` draws of ``(2, n, dim)`` would, in
        order, and nothing else draws during the phase; a block never reaches past the phase's last
        update, so the generator leaves the phase where drawing update by update leaves it (a run
        stopped early draws at most one block further, and nothing draws after it).
        """
        i = k - self._block_start
        if i >= self._block.shape[0]:
            m = max(min(UPDATES_PER_DRAW, self._updates - k), 1)
            self._block = rng.random((m, 2, *self.x.shape))
            self._block_start, i = k, 0
        return self._block[i]

    def tell(self, X: np.ndarray, F: np.ndarray) -> np.ndarray:
        better = self.pf > F
        np.copyto(self.p, X, where=better[:, None])
        np.copyto(self.pf, F, where=better)
        i = int(self.pf.argmin())
        if better[i]:  # else the best particle is the one it was, unchanged (the others only fell)
            self.g = self.p[i].copy()
            self._g_rows[:] = self.g
        return F

    def population(self) -> tuple[np.ndarray, np.ndarray]:
        return self.p.copy(), self.pf.copy()


@dataclass(frozen=True, kw_only=True)
class PsoOptions(WholePopulationOptions):
    """Options of constricted PSO (first paper, section 6.1); defaults: 25 particles, 15 iterations.

    ``population`` is the particles (first paper: 25), ``iterations`` the velocity updates after the
    initial swarm (first paper: 15), the budget itself; nfev = population * (iterations + 1)
    unless the run stops early.
    """

    method: ClassVar[str] = "pso"

    phi1: float = 2.05
    """Cognitive constriction parameter (dimensionless); phi1 + phi2 > 4."""
    phi2: float = 2.05
    """Social constriction parameter (dimensionless)."""
    kappa: float = 1.0
    """Constriction scale (dimensionless): chi = 2 kappa / |2 - phi - sqrt(phi^2 - 4 phi)|."""
    w: float | None = None
    """Inertia (dimensionless, >= 0); None: chi (0.7298 with the defaults)."""
    c1: float | None = None
    """Cognitive coefficient (>= 0); None: chi phi1 (1.4962)."""
    c2: float | None = None
    """Social coefficient (>= 0); None: chi phi2 (1.4962)."""
    velocity_clamp: float = 0.5
    """vmax per iteration as a fraction of the box width (upper - lower); > 0."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._set(velocity_clamp=check_float("velocity_clamp", self.velocity_clamp, 0.0, open_low=True))
        constriction(self.phi1, self.phi2, self.kappa)  # phi1 + phi2 > 4, else RobotctlError
        for name in ("w", "c1", "c2"):
            value = getattr(self, name)
            if value is not None:
                self._set(**{name: check_float(name, value, 0.0)})

    def coefficients(self) -> tuple[float, float, float]:
        """(w, c1, c2) of every velocity update: the given ones, else the constriction's chi, chi phi1, chi phi2."""
        w0, c10, c20 = constriction(self.phi1, self.phi2, self.kappa)
        return (
            w0 if self.w is None else self.w,
            c10 if self.c1 is None else self.c1,
            c20 if self.c2 is None else self.c2,
        )


def swarm_phases(box: Box, options: PsoOptions) -> list[Phase]:
    """The one swarm phase of :func:`pso`: constant coefficients, no hand-over."""
    w, c1, c2 = options.coefficients()
    n = options.iterations
    return [SwarmPhase(box, iterations=n, w=[w] * n, c1=[c1] * n, c2=[c2] * n, velocity_clamp=options.velocity_clamp)]


def pso(
    objective: Objective,
    lower: object,
    upper: object,
    *,
    population: int = 25,
    iterations: int = 15,
    seed: int = 0,
    phi1: float = 2.05,
    phi2: float = 2.05,
    kappa: float = 1.0,
    w: float | None = None,
    c1: float | None = None,
    c2: float | None = None,
    velocity_clamp: float = 0.5,
    initial: object = None,
    callback: Callback | None = None,
    tol: float | None = None,
) -> OptimResult:
    """Minimise ``objective`` over the box [lower, upper] by constricted PSO (first paper, eq. 17).

    The keyword form of ``PSO.run(objective, lower, upper, PsoOptions(...), seed=...)``: the
    options are those of :class:`PsoOptions` (units and defaults there), the other arguments those
    of :meth:`robotctl.optim.base.Optimiser.run`. The initial swarm is uniform in the box (plus
    ``initial``), velocities start at zero; a position leaving the box is clipped to the bound and
    that velocity component zeroed; see the module docstring for the update.
    """
    return PSO.call(locals())  # every parameter, forwarded: the options and run's arguments


PSO = register_optimiser(Optimiser("pso", PsoOptions, swarm_phases, pso))
"""Constricted PSO in the registry."""
