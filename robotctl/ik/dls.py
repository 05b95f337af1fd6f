"""Damped least squares (Levenberg-Marquardt) on MuJoCo's site Jacobian, within the joint-limit box.

One step from q (the free joints, (m,)) towards a target point (world, m)::

    e = target - x(q)                         (3,) position error, m
    dq = J^T (J J^T + mu I)^-1 e              J = d x / d q, (3, m), from ``mj_jacSite``
    q <- clip(q + dq, lower, upper)

With a goal orientation (:attr:`DampedLeastSquares.orientation`) e and J get three rows more: the
rotation from the site's frame to the goal's as a world rotation vector (``mju_subQuat``, rad) and
the rotational Jacobian (``mj_jacSite``'s ``jacr``), so position and orientation are solved together
(an error of 1 rad weighs as 1 m).

A joint at a limit that the step pushes outward is frozen for that step (dq solved again without
it); a step longer than 1 (rad or m) in any joint is scaled down to 1. A step that lowers the
residual is accepted and mu falls (x 0.3, to :data:`MU_FLOOR` at least); otherwise it is rejected
and mu rises (x 4). A descent stops at ``tol``, after ``steps`` steps, or after ``stall`` rejected steps in a row.
:meth:`DampedLeastSquares.best_descent` is the one loop over several starts (the best descent of
all); :meth:`DampedLeastSquares.solve` is the ``dls`` IK method on it (a descent from the box
centre, then seeded random restarts), :meth:`DampedLeastSquares.refine` the polish of ``refine=True``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from robotctl.errors import RobotctlError
from robotctl.ik.choice import first_nearest
from robotctl.ik.options import DlsOptions
from robotctl.robot import Robot, as_slice

if TYPE_CHECKING:
    from robotctl.ik.collision import CollisionFree

REFINE_STEPS = 30
"""Damped least-squares steps of a refinement at most."""

CREEP_FLOOR = 1e-4
"""m: below this residual a descent is never given up for creeping (it converges there, fast or slow)."""

RESTART_CANDIDATES = 32
"""Random points a restart of :meth:`DampedLeastSquares.solve` chooses its start from (the one nearest the target)."""

MU_FLOOR = 1e-10
"""m^2: the damping never falls below this. Near a joint-limit corner the frozen system is nearly
singular; without a floor the step would amplify the last bits of the linear solve (and so differ
with the BLAS kernel); with it, rounding moves a step by about 1e-16 / MU_FLOOR of the error."""

_MU_DOWN, _MU_UP = 0.3, 4.0  # Levenberg-Marquardt damping factor after an accepted / a rejected step


def solve_damped(A: np.ndarray, e: np.ndarray) -> np.ndarray:
    """y (k,) with ``A y = e`` for the damped normal matrix ``A = J J^T + mu I`` (k, k; overwritten),
    by MuJoCo's Cholesky (``mju_cholFactor``, ``mju_cholSolve``; A is positive definite for mu > 0).

    Which solver it is must not matter to an answer: the damping floor (:data:`MU_FLOOR`) keeps A
    far enough from singular that solvers agree to rounding, and the choices between solutions
    (:mod:`robotctl.ik.near`) do not hang on rounding (a test swaps in ``numpy.linalg.solve``).
    """
    y = np.empty(e.size)
    mujoco.mju_cholFactor(A, 0.0)
    mujoco.mju_cholSolve(y, A, e)
    return y


class DampedLeastSquares:
    """Levenberg-Marquardt for the end-effector site of ``robot``, over the joints ``free``.

    Args:
        robot: the arm; its ``end_effector`` is the point moved.
        free: (m,) indices (into the robot's controlled joints) of the IK variables.
        lower, upper: (m,) finite box of the free joints (rad, m for slides).
        fixed: held joints by name -> value (rad or m), set once in the private ``MjData``.
        positions: batched forward kinematics of the free joints, (B, m) -> (B, 3) m (the solver's
            compiled :class:`~robotctl.kinematics.Kinematics`), for choosing restart points; None:
            restarts start at plain random points.

    ``fk_calls`` counts the forward-kinematics evaluations (``mj_kinematics``) so far.
    """

    def __init__(
        self,
        robot: Robot,
        free: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        fixed: Mapping[str, float],
        *,
        positions: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self._positions = positions
        self.model = robot.model
        self.site_id = robot.end_effector.site
        self.lower, self.upper = lower, upper
        self._lower_list, self._upper_list = lower.tolist(), upper.tolist()  # the box is fixed
        self._joints = range(lower.size)
        self._data = mujoco.MjData(self.model)
        for name, value in fixed.items():
            self._data.qpos[robot.qpos_adr[robot.joint_index(name)]] = value
        self._qadr = robot.qpos_adr[free]
        self._dadr = robot.dof_adr[free]
        # views into the data and the Jacobian buffer, made once (a view costs more than the arithmetic on it)
        index = as_slice(self._qadr)
        self._qpos = self._data.qpos[index] if isinstance(index, slice) else None
        self._xpos = self._data.site_xpos[self.site_id]
        self._xmat9 = self._data.site_xmat[self.site_id]
        self._xmat = self._xmat9.reshape(3, 3)
        self._jac = np.zeros((6, self.model.nv))
        self._jacp, self._jacr = self._jac[:3], self._jac[3:]
        self._all_dofs = np.array_equal(self._dadr, np.arange(self.model.nv))
        self._quat, self._rot = np.zeros(4), np.zeros(3)
        self._normal = {k: (A, A.reshape(-1)[:: k + 1]) for k in (3, 6) for A in [np.empty((k, k))]}
        """k -> the damped normal matrix's buffer (k, k) and a view of its diagonal, for k error rows."""
        self.orientation: np.ndarray | None = None
        """Goal orientation of the site (unit quaternion w, x, y, z, world frame); None: position only."""
        self.fk_calls = 0

    @property
    def n_free(self) -> int:
        """Number of IK variables, m."""
        return int(self._qadr.size)

    def centre(self) -> np.ndarray:
        """(m,) the middle of the box: the first start of every search."""
        return 0.5 * (self.lower + self.upper)

    def random_start(self, rng: np.random.Generator) -> np.ndarray:
        """(m,) a point uniform in the box (one ``rng.random(m)`` draw)."""
        return self.lower + (self.upper - self.lower) * rng.random(self.n_free)

    def restart_start(self, rng: np.random.Generator, target: np.ndarray) -> np.ndarray:
        """(m,) where a restart of :meth:`solve` begins: of :data:`RESTART_CANDIDATES` uniform points
        (one ``rng.random((k, m))`` draw), the one whose site is nearest ``target``; a plain
        :meth:`random_start` without batched kinematics."""
        if self._positions is None:
            return self.random_start(rng)
        Q = self.lower + (self.upper - self.lower) * rng.random((RESTART_CANDIDATES, self.n_free))
        gap = self._positions(Q) - target
        return Q[int(np.einsum("ij,ij->i", gap, gap).argmin())]

    def site(self, q_free: np.ndarray) -> np.ndarray:
        """(3,) end-effector position (m, world) at ``q_free``; the data stays at that configuration."""
        self._move(q_free)
        return self._xpos.copy()

    def _move(self, q_free: np.ndarray) -> None:
        """The data at ``q_free`` (m,): the free joints set, ``mj_kinematics``, one more in :attr:`fk_calls`."""
        if self._qpos is None:
            self._data.qpos[self._qadr] = q_free
        else:
            self._qpos[:] = q_free
        mujoco.mj_kinematics(self.model, self._data)
        self.fk_calls += 1

    def error(self, q_free: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The error to drive to zero at ``q_free``: ``target - position`` (3,) m, and with :attr:`orientation`
        set, the rotation from the site's frame to the goal's, as a world-frame rotation vector (3,) rad,
        after it: (6,). The data stays at that configuration."""
        self._move(q_free)
        goal = self.orientation
        if goal is None:
            return target - self._xpos
        e = np.empty(6)
        np.subtract(target, self._xpos, out=e[:3])
        self._rotation_error(goal, out=e[3:])
        return e

    def _rotation_error(self, goal: np.ndarray, *, out: np.ndarray) -> None:
        """Into ``out`` (3,): the rotation from the site's frame at the data's configuration to ``goal`` (unit
        quaternion w, x, y, z), as a world-frame rotation vector, rad."""
        mujoco.mju_mat2Quat(self._quat, self._xmat9)
        mujoco.mju_subQuat(self._rot, goal, self._quat)  # in the site's frame
        np.matmul(self._xmat, self._rot, out=out)

    def residuals(self, Q: np.ndarray, target: np.ndarray) -> np.ndarray:
        """(B,) the residual ``sqrt(e @ e)`` of each row of ``Q`` (B, m), e its :meth:`error` (m, and rad with
        :attr:`orientation`): the same numbers to the bit as row by row, with one MuJoCo forward
        kinematics a row and the rest of the numpy work on the whole batch where that keeps them."""
        E = np.empty((len(Q), 6 if self.orientation is not None else 3))
        P = E[:, :3]
        goal = self.orientation
        for b, q in enumerate(Q):
            self._move(q)
            P[b] = self._xpos
            if goal is not None:
                self._rotation_error(goal, out=E[b, 3:])
        np.subtract(target, P, out=P)
        return np.sqrt([e @ e for e in E])

    def jacobian(self) -> np.ndarray:
        """(3, m) site Jacobian at the configuration of the last :meth:`site` call (``mj_jacSite``);
        (6, m), the rotational rows after, with :attr:`orientation` set.

        Column-major (Fortran order) whichever joints are free: BLAS rounds :meth:`step`'s products
        by the layout of their operands, so one layout keeps every step the same to the bit."""
        m, d = self.model, self._data
        mujoco.mj_comPos(m, d)
        if self.orientation is None:
            mujoco.mj_jacSite(m, d, self._jacp, None, self.site_id)
            jac = self._jacp
        else:
            mujoco.mj_jacSite(m, d, self._jacp, self._jacr, self.site_id)
            jac = self._jac
        return jac.copy(order="F") if self._all_dofs else jac[:, self._dadr]

    def step(self, J: np.ndarray, e: np.ndarray, q: np.ndarray, mu: float) -> np.ndarray:
        """(m,) the damped least-squares step for error ``e`` (k,), joints pushed out of the box frozen.

        ``(J J^T + mu I) y = e`` is solved by :func:`solve_damped`, then ``dq = J^T y``; while a joint at
        a limit would move outward, it is frozen (its column dropped) and the step solved again.
        """
        at = q.tolist()  # the few joints at a limit, in Python: cheaper than numpy's masks on (m,) arrays
        lower, upper = self._lower_list, self._upper_list
        lows = [j for j in self._joints if at[j] <= lower[j]]
        highs = [j for j in self._joints if at[j] >= upper[j]]
        dq = self._damped_step(J, e, mu)
        frozen: set[int] = set()
        while lows or highs:
            now = dq.tolist()
            pushing = [j for j in lows if now[j] < 0] + [j for j in highs if now[j] > 0]
            if not pushing:
                break
            frozen.update(pushing)
            free = np.array([j for j in self._joints if j not in frozen], dtype=int)
            if not free.size:
                return np.zeros(q.size)
            dq = np.zeros(q.size)
            dq[free] = self._damped_step(J[:, free], e, mu)
        listed = dq.tolist()  # the largest |dq_i|: cheaper in Python than in numpy for a few
        biggest = max(max(listed), -min(listed))
        if biggest > 1.0:
            dq *= 1.0 / biggest
        return dq

    def _damped_step(self, J: np.ndarray, e: np.ndarray, mu: float) -> np.ndarray:
        """``J^T (J J^T + mu I)^-1 e`` (m,): J (k, m) the Jacobian of the joints that move, e (k,) the error;
        ``J J^T + mu I`` is formed in a buffer of its own size (:func:`solve_damped` overwrites it)."""
        A, diagonal = self._normal[e.size]
        np.matmul(J, J.T, out=A)
        diagonal += mu
        return J.T @ solve_damped(A, e)

    def descend(
        self,
        q: np.ndarray,
        target: np.ndarray,
        *,
        steps: int,
        tol: float,
        mu: float,
        stall: int = 10,
        creep: int | None = None,
        admissible: Callable[[np.ndarray], bool] | None = None,
    ) -> tuple[np.ndarray, float, int]:
        """Levenberg-Marquardt from ``q`` (m,) within the box; returns (q, residual, steps taken).

        The residual is ``|error|`` (:meth:`error`): m, and with an orientation m and rad together.

        Stops at ``tol`` (m), after ``steps`` steps, or after ``stall`` rejected steps in a row;
        ``mu`` is the initial damping (m^2). With ``creep`` = k it also gives up when the residual,
        still above :data:`CREEP_FLOOR`, has not halved in the last k steps (a descent creeping
        into a local minimum at the joint limits: a restart does better than the rest of its steps).
        With ``admissible`` (e.g. collision-free), a step to a pose it turns down is rejected like
        one that does not lower the residual: the descent stays where ``admissible`` holds.
        """
        lo, hi = self.lower, self.upper
        q = np.minimum(np.maximum(np.asarray(q, float), lo), hi)  # np.clip, without its Python wrapper
        e = self.error(q, target)
        r = math.sqrt(e @ e)
        taken = rejected = 0
        trail = [r]
        while taken < steps and r > tol and rejected < stall:
            if creep is not None and taken >= creep and r > CREEP_FLOOR and r > 0.5 * trail[taken - creep]:
                break
            taken += 1
            q_new = q + self.step(self.jacobian(), e, q, mu)
            np.maximum(q_new, lo, out=q_new)
            np.minimum(q_new, hi, out=q_new)
            e_new = self.error(q_new, target)
            r_new = math.sqrt(e_new @ e_new)
            if r_new < r and (admissible is None or admissible(q_new)):
                q, e, r = q_new, e_new, r_new
                mu = max(mu * _MU_DOWN, MU_FLOOR)
                rejected = 0
            else:
                self._move(q)  # back to the accepted configuration for the next Jacobian
                mu *= _MU_UP
                rejected += 1
            trail.append(r)
        return q, r, taken

    def best_descent(
        self,
        target: np.ndarray,
        starts: Iterable[np.ndarray],
        *,
        tol: float,
        steps: int,
        mu: float,
        stall: int = 10,
        creep: int | None = None,
        total: int | None = None,
        accept: CollisionFree | None = None,
        margin: float = 0.0,
        near: np.ndarray | None = None,
    ) -> tuple[np.ndarray, float, int]:
        """Descents from each of ``starts`` in turn (drawn lazily), the best of them: (q, residual, steps taken).

        Each descent takes ``steps`` steps at most (:meth:`descend` with ``mu``, ``stall``,
        ``creep``), all together ``total`` (None: no bound; the first descent always runs). It
        stops at the first descent within ``tol`` that ``accept`` accepts (no collision); one it
        turns down is a failed start, never the answer while another start is free. Else the best
        is the closest end, collision-free ones before colliding ones; of ends within ``margin``
        (m) of the closest, the one nearest ``near`` (:func:`robotctl.ik.choice.first_nearest`; None:
        the first found), so that the choice does not hang on the last bits of the distances.
        """
        ends: list[tuple[bool, float, np.ndarray]] = []
        taken = 0
        for q0 in starts:
            budget = steps if total is None else min(steps, total - taken)
            if ends and budget <= 0:
                break
            q, r, k = self.descend(q0, target, steps=max(budget, 0), tol=tol, mu=mu, stall=stall, creep=creep)
            taken += k
            collides = accept is not None and not (accept(q) if r <= tol else accept.free(q))
            if r <= tol and not collides:
                return q, r, taken
            ends.append((collides, r, q))
        if not ends:  # no start at all: a caller's bug
            raise RobotctlError("damped least squares: no start point")
        colliding, closest = min((c, r) for c, r, _ in ends)
        pool = [(r, q) for c, r, q in ends if c == colliding and r <= closest + margin]
        q = first_nearest([q for _, q in pool], near) if margin > 0 else pool[0][1]
        return q, next(r for r, p in pool if p is q), taken

    def solve(
        self,
        target: np.ndarray,
        *,
        rng: np.random.Generator,
        tol: float,
        options: DlsOptions,
        start: np.ndarray | None = None,
        accept: CollisionFree | None = None,
    ) -> tuple[np.ndarray, float, int]:
        """The ``dls`` method: descents with restarts; returns (best q, its residual in m, steps taken in all).

        The first descent starts at ``start`` (None: the box centre), the ``options.restarts``
        others at restart points (:meth:`restart_start`); each takes ``options.steps`` steps at
        most, all together ``options.iterations`` (None: no bound), by :meth:`best_descent`.
        """

        def starts() -> Iterator[np.ndarray]:
            yield self.centre() if start is None else start
            for _ in range(options.restarts):
                yield self.restart_start(rng, target)

        return self.best_descent(
            target, starts(), tol=tol, steps=options.steps, mu=options.damping, creep=options.creep,
            total=options.iterations, accept=accept,
        )  # fmt: skip

    def refine(self, q_free: np.ndarray, target: np.ndarray, *, steps: int = REFINE_STEPS) -> tuple[np.ndarray, float]:
        """A few damped least-squares steps from ``q_free``, down to rounding or until they stall: (q, residual)."""
        q, r, _ = self.descend(q_free, np.asarray(target, float), steps=steps, tol=0.0, mu=1e-6, stall=3)
        return q, r
