"""The IK solver of one arm: its variables and box, the method runs, attempts, rescue and verdict.

:class:`IkSolver` holds what does not change between targets (the free joints and their box,
the batched forward kinematics the optimisers minimise, the reach sphere, the damped
least-squares engine); :meth:`IkSolver.solve` solves one target: the early exit for a target
beyond the reach, up to ``attempts`` runs of the method (each optionally refined), the dls
rescue of ``refine=True``, the search that keeps what it finds (``diagnose``), the ``near``
choice, then the verdict (:mod:`robotctl.ik.reachability`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from functools import partial
from typing import Any

import mujoco
import numpy as np

from robotctl.end_effector import EndEffectorChoice
from robotctl.errors import ModelError, RobotctlError, SpecError, whole_number
from robotctl.ik import DEFAULT_NEAR
from robotctl.ik.collision import CollisionFree, Collisions, penalised
from robotctl.ik.dls import REFINE_STEPS, DampedLeastSquares
from robotctl.ik.near import nearest, preferred_pose
from robotctl.ik.options import SET3, AutoOptions, DlsOptions, check_method, resolve_options
from robotctl.ik.reachability import beyond_reach, judge, search, unreachable
from robotctl.ik.result import DEFAULT_TOL, IkResult
from robotctl.kinematics import Kinematics, kinematics_for, reach_sphere
from robotctl.optim.options import MethodOptions
from robotctl.robot import Robot
from robotctl.seeds import derived_seeds, generator

MAX_COORDINATE = 1e6
"""m: the largest coordinate of a target (1000 km; beyond it the residual's square would leave floating point)."""

DEFAULT_ATTEMPTS = 3
"""Runs of a method per solve at most: a run that ends above tol is repeated with a fresh seed."""

REFINE_HANDOVER = 1e-6
"""With refinement, the optimisers stop at this residual (m) and damped least squares finishes."""

POLISH_STEPS = 300
"""``auto``: steps at most that continue the closest dls descent before the swarm is tried."""

SWARM_FINISH_STEPS = 60
"""Damped least-squares steps at most that finish ``auto``'s fallback swarm."""

WIDE_STARTS = 100
"""``auto`` with a goal orientation: descents from uniform random starts at most before the swarm. Near a wrist
singularity next to a joint limit the restarts (each the nearest to the target's position of 32 points) can all
lead to the same near miss (the wrist flipped and pressed against the limit, 5e-6 to 1e-4 away) while some 6 %
of uniform starts reach the target; the swarm on the pose error rarely does."""


class IkSolver:
    """IK of one robot's end-effector site with some joints held; reuse it for many targets.

    ``fixed`` maps joint names to held values; None means the robot's default
    (:attr:`Robot.ik_held_joints`, from its model's defaults file: joint5 = 1.57 rad for amiri_5dof),
    ``{}`` holds nothing.

    Attributes:
        free: (m,) indices of the IK variables among the robot's controlled joints.
        lower, upper: (m,) their box (joint limits; an unlimited hinge gets [-pi, pi]).
        kinematics: batched forward kinematics of the free joints (what the optimisers minimise).
        centre, reach: the reach sphere, (3,) m and m.
        dls: the damped least-squares engine (``dls`` method, refinement, closest-point search).
    """

    def __init__(self, robot: Robot, *, fixed: Mapping[str, float] | None = None) -> None:
        site = robot.end_effector.site
        self.robot = robot
        self.fixed = self._checked_fixed(robot.ik_held_joints if fixed is None else fixed)
        held = {robot.joint_index(n) for n in self.fixed}
        self.free = np.array([j for j in range(robot.n_joints) if j not in held], dtype=int)
        if self.free.size == 0:
            raise SpecError("every joint is fixed: nothing left for IK to move")
        self.lower, self.upper = self._box()
        joint_ids = robot.joint_ids
        fixed_ids = {int(joint_ids[robot.joint_index(n)]): v for n, v in self.fixed.items()}
        self.kinematics: Kinematics = kinematics_for(robot.model, site, joint_ids[self.free], fixed=fixed_ids)
        self.centre, self.reach = reach_sphere(robot.model, site, fixed=fixed_ids)
        self.dls = DampedLeastSquares(
            robot, self.free, self.lower, self.upper, self.fixed, positions=self.kinematics.position
        )
        self.collisions = Collisions(robot, self.free, self.fixed)

    def _checked_fixed(self, fixed: Mapping[str, float]) -> dict[str, float]:
        """The held joints, each a controlled joint within its limits, as floats."""
        lim = self.robot.joint_limits
        for name, value in fixed.items():
            j = self.robot.joint_index(name)  # UnknownNameError lists the joints
            if not lim[j, 0] - 1e-12 <= value <= lim[j, 1] + 1e-12:
                raise SpecError(f"fixed joint {name} = {value:g} is outside its limits [{lim[j, 0]:g}, {lim[j, 1]:g}]")
        return {name: float(v) for name, v in fixed.items()}

    def _box(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of the free joints: their limits, [-pi, pi] for an unlimited hinge."""
        robot = self.robot
        lim = robot.joint_limits
        lower, upper = lim[self.free, 0].copy(), lim[self.free, 1].copy()
        for k, j in enumerate(self.free):
            if not (np.isfinite(lower[k]) and np.isfinite(upper[k])):
                if robot.model.jnt_type[robot.joint_ids[j]] != mujoco.mjtJoint.mjJNT_HINGE:
                    raise ModelError(f"joint {robot.joint_names[j]} is an unlimited slide: IK needs a bounded box")
                lower[k], upper[k] = max(lower[k], -math.pi), min(upper[k], math.pi)
        return lower, upper

    # ---- helpers ----------------------------------------------------------------------------

    @property
    def n_free(self) -> int:
        """Number of IK variables."""
        return int(self.free.size)

    @property
    def fk_calls(self) -> int:
        """Forward-kinematics evaluations of the damped least-squares engine so far."""
        return self.dls.fk_calls

    def full(self, q_free: np.ndarray) -> np.ndarray:
        """Every controlled joint, (n,): the free ones from ``q_free``, the fixed ones held."""
        q = np.zeros(self.robot.n_joints)
        for n, v in self.fixed.items():
            q[self.robot.joint_index(n)] = v
        q[self.free] = q_free
        return q

    def position(self, q_free: np.ndarray) -> np.ndarray:
        """End-effector position (m, world) of free-joint vector(s), (m,) -> (3,) or (B, m) -> (B, 3)."""
        return self.kinematics.position(q_free)

    def residual(self, q_free: np.ndarray, target: np.ndarray) -> float:
        """The residual of ``q_free`` (m,): the site's distance to ``target`` (m, from the batched forward
        kinematics), or with a goal orientation the norm of the position and rotation errors (m and rad)."""
        if self.dls.orientation is None:
            return float(np.linalg.norm(self.position(q_free) - target))
        e = self.dls.error(q_free, target)
        return float(np.sqrt(e @ e))

    def refine(self, q_free: np.ndarray, target: np.ndarray, *, steps: int = REFINE_STEPS) -> tuple[np.ndarray, float]:
        """A few damped least-squares steps from ``q_free``, down to rounding or until they stall."""
        return self.dls.refine(q_free, target, steps=steps)

    # ---- solve ------------------------------------------------------------------------------

    def solve(
        self,
        target: Sequence[float] | np.ndarray,
        *,
        method: str = "gso",
        seed: int = 0,
        tol: float = DEFAULT_TOL,
        refine: bool = False,
        attempts: int = DEFAULT_ATTEMPTS,
        options: Mapping[str, Any] | MethodOptions | None = None,
        diagnose: bool = True,
        near: np.ndarray | None = None,
        orientation: Sequence[float] | np.ndarray | None = None,
    ) -> IkResult:
        """Joint angles putting the end-effector on ``target`` (m, world) without collision; see :mod:`robotctl.ik`.

        ``attempts``: a run that ends above ``tol``, or in collision, is repeated with a fresh seed
        (derived from ``seed``) up to this many runs in all (the optimisers' runs after one that
        collided minimise the distance plus a penetration penalty); the best is kept, time and nfev
        count every run. ``options`` override the method's :data:`~robotctl.ik.options.SET3`
        defaults (:func:`~robotctl.ik.options.resolve_options`). With ``diagnose`` (one solve) a
        method that falls short is followed by a multi-start damped least-squares search whose
        collision-free pose within ``tol`` is the answer (:attr:`IkResult.found_by`), and which
        tells the limits from a collision; with ``diagnose=False`` a result above ``tol`` gets the
        verdict ``not_converged`` without it (statistics runs: what the method alone reached).
        ``near`` (every controlled joint, rad, ``(n,)``): prefer, among the collision-free solutions
        found, the nearest to this pose (:func:`~robotctl.ik.near.nearest`).
        ``orientation``: the site's goal orientation too, a unit quaternion (w, x, y, z) or roll, pitch,
        yaw (rad, extrinsic X-Y-Z), world frame (dls and auto only); the residual is then
        ``sqrt(position error^2 + angle error^2)`` (m and rad) and both errors are reported.
        """
        target, seed, opts = self._checked(
            target, method=method, seed=seed, tol=tol, attempts=attempts, options=options
        )
        near_free = None if near is None else self._checked_near(near)
        self.dls.orientation = None if orientation is None else goal_quaternion(orientation, method)
        try:
            return self._solve(target, method, seed, tol, refine, attempts, opts, diagnose, near_free)
        finally:
            self.dls.orientation = None

    def _solve(
        self,
        target: np.ndarray,
        method: str,
        seed: int,
        tol: float,
        refine: bool,
        attempts: int,
        opts: MethodOptions,
        diagnose: bool,
        near_free: np.ndarray | None,
    ) -> IkResult:
        """:meth:`solve` of a checked request (the goal orientation, if any, set on :attr:`dls`)."""
        distance = float(np.linalg.norm(target - self.centre))
        base = {
            "target": target,
            "joint_names": self.robot.joint_names,
            "method": method,
            "refined": refine,
            "seed": seed,
            "tol": tol,
            "distance": distance,
            "reach": self.reach,
            "centre": self.centre.copy(),
            "fixed": dict(self.fixed),
            "end_effector": self.robot.end_effector,
        }
        guard = CollisionFree(self.collisions)
        if beyond_reach(self, distance, tol):
            return unreachable(self, target, base, seed=seed, guard=guard, near=near_free)
        t0 = time.perf_counter()
        label = f"{method}{' + refine' if refine else ''}"
        q, r, collided, nfev, iterations, used, run = self._attempts(
            method, target, seed=seed, tol=tol, refine=refine, opts=opts, attempts=attempts, guard=guard, near=near_free
        )
        found_by = label if run == 1 else f"{label}, run {run} of {used}"
        rescued = False
        if refine and (r > tol or collided) and method not in ("dls", "auto"):
            q, r, rescued, n_k, it_k = self._rescue(target, q, r, seed=seed, tol=tol, guard=guard)
            collided = collided and not rescued
            nfev, iterations = nfev + n_k, iterations + it_k
            found_by = f"damped least squares from random starts, after the runs of {label} ended above tol"
        searched = None
        if diagnose and (r > tol or collided):  # keep what the search finds: a free pose within tol is the answer
            why = "reached the target in collision" if collided else "ended above tol"
            calls0 = self.fk_calls
            searched = search(self, target, q, seed=seed, tol=tol, guard=guard, near=near_free)
            nfev += self.fk_calls - calls0
            if searched[1] <= tol and guard.free(searched[0]):
                q, r, collided = searched[0], searched[1], False
                found_by = f"a damped least-squares search after every run of {label} {why}"
        if near_free is not None and r <= tol and not collided:
            q = nearest(self.dls, q, target, near_free, tol=tol, guard=guard, seed=seed)
            if refine:  # the nearer solution is within tol; refinement polishes it to rounding as it did the first
                q2, r2 = self.refine(q, target)
                q = q2 if r2 <= tol and guard.free(q2) else q
        elapsed = time.perf_counter() - t0
        common = {**base, "residual": self.residual(q, target), "time_s": elapsed, "nfev": nfev}
        common.update(iterations=iterations, attempts=used, rescued=rescued, found_by=found_by)
        return judge(
            self, target, q, common, tol=tol, diagnose=diagnose, seed=seed, label=label, guard=guard,
            collided=collided, searched=searched, near=near_free,
        )  # fmt: skip

    def _checked_near(self, near: np.ndarray) -> np.ndarray:
        """The free joints (m,) of a preferred pose of every controlled joint (n,), clipped into the box."""
        near = np.asarray(near, dtype=float).reshape(-1)
        if near.shape != (self.robot.n_joints,) or not np.isfinite(near).all():
            raise SpecError(
                f"IK near: expected {self.robot.n_joints} finite joint positions (rad, "
                f"{', '.join(self.robot.joint_names)}), got {near.tolist()}"
            )
        return np.clip(near[self.free], self.lower, self.upper)

    def _checked(
        self,
        target: Sequence[float] | np.ndarray,
        *,
        method: str,
        seed: int,
        tol: float,
        attempts: int,
        options: Mapping[str, Any] | MethodOptions | None,
    ) -> tuple[np.ndarray, int, MethodOptions]:
        """The checked request of :meth:`solve`: (target (3,), seed, the method's options)."""
        check_method(method)
        target = np.asarray(target, dtype=float).reshape(-1)
        if target.shape != (3,) or not (np.abs(target) <= MAX_COORDINATE).all():
            raise SpecError(
                f"IK target: expected three numbers within +-{MAX_COORDINATE:g} m (x, y, z), got {target.tolist()}"
            )
        if not (tol >= 0 and math.isfinite(tol)):
            raise SpecError(f"IK tol: expected a finite number >= 0, got {tol!r}")
        whole_number(attempts, what="IK attempts", minimum=1)
        return target, int(seed), resolve_options(method, options)

    def _attempts(
        self,
        method: str,
        target: np.ndarray,
        *,
        seed: int,
        tol: float,
        refine: bool,
        opts: MethodOptions,
        attempts: int,
        guard: CollisionFree,
        near: np.ndarray | None,
    ) -> tuple[np.ndarray, float, bool, int, int, int, int]:
        """Up to ``attempts`` runs, until one ends within ``tol`` without collision.

        Returns (best q, its residual, whether it collides, nfev, iterations, runs, the best one's run
        (1-based)): the best is a collision-free answer within ``tol`` if any run found one, else the
        closest answer above ``tol``, else (every run reached the target in collision) the first colliding one.
        """
        best: tuple[np.ndarray, float, bool, int] | None = None
        nfev = iterations = used = 0
        for k in range(attempts):
            attempt_seed = seed if k == 0 else derived_seeds(seed, k + 1)[k]
            penalty = guard.hit is not None  # a run reached the target in collision: the next ones avoid it
            q, r, n_k, it_k = self._attempt(
                method,
                target,
                seed=attempt_seed,
                tol=tol,
                refine=refine,
                opts=opts,
                guard=guard,
                penalty=penalty,
                start=near if k == 0 else None,
            )
            nfev, iterations, used = nfev + n_k, iterations + it_k, k + 1
            collides = r <= tol and not guard(q)
            if best is None or (best[2], best[1]) > (collides, r):
                best = (q, r, collides, k + 1)
            if best[1] <= tol and not best[2]:
                break
        if best is None:  # attempts >= 1 is checked before
            raise RobotctlError(f"IK attempts: expected an integer >= 1, got {attempts!r}")
        return best[0], best[1], best[2], nfev, iterations, used, best[3]

    def _attempt(
        self,
        method: str,
        target: np.ndarray,
        *,
        seed: int,
        tol: float,
        refine: bool,
        opts: MethodOptions,
        guard: CollisionFree,
        penalty: bool,
        start: np.ndarray | None,
    ) -> tuple[np.ndarray, float, int, int]:
        """One run of ``method`` (then refinement): (q_free, residual, nfev, iterations).

        dls starts at ``start`` (None: the box centre) and restarts when a descent reaches the
        target in collision; an optimiser minimises the distance, plus the penetration penalty
        (:func:`~robotctl.ik.collision.penalised`) with ``penalty``.
        """
        calls0 = self.fk_calls
        if isinstance(opts, DlsOptions):
            rng = generator(seed)
            q, r, iterations = self.dls.solve(target, rng=rng, tol=tol, options=opts, start=start, accept=guard)
            nfev = 0
            if isinstance(opts, AutoOptions) and not (r <= tol and guard(q)):
                # the closest descent may be creeping along a joint limit: let it go on, then the swarm
                q2, r2, taken = self.dls.descend(q, target, steps=POLISH_STEPS, tol=tol, mu=1e-6, stall=30)
                iterations += taken
                if r2 <= tol and guard(q2):
                    q, r = q2, r2
                else:
                    q, r, nfev, it_k = self._fallback(target, opts, rng=rng, seed=seed, tol=tol, guard=guard)
                    iterations += it_k
        else:
            # with refinement the optimiser only has to land in the target's basin: it hands over
            # at REFINE_HANDOVER and the damped least-squares steps finish to rounding
            stop = max(tol, REFINE_HANDOVER) if refine else tol
            objective = self.kinematics.distance_function(target)
            if penalty:
                objective = penalised(objective, self.collisions)
            from robotctl.optim.base import OPTIMISERS  # the registry loads the method's module, and only it

            result = OPTIMISERS.get(method).run(objective, self.lower, self.upper, opts, seed=seed, tol=stop)
            q, nfev, iterations = np.array(result.x), int(result.nfev), int(result.iterations)
            r = float(np.linalg.norm(self.position(q) - target)) if penalty else float(result.fun)
        if refine:
            q2, r2 = self.refine(q, target)
            if r2 < r:
                q, r = q2, r2
        return q, r, nfev + self.fk_calls - calls0, iterations

    def _fallback(
        self,
        target: np.ndarray,
        opts: AutoOptions,
        *,
        rng: np.random.Generator,
        seed: int,
        tol: float,
        guard: CollisionFree,
    ) -> tuple[np.ndarray, float, int, int]:
        """``auto`` after its descents and the polish missed: for a pose target the wide search
        (:meth:`_wide`, from ``rng``), then (or for a position at once) the swarm (:meth:`_swarm`);
        the first within ``tol`` without collision, else the closest. Returns (q, residual, swarm nfev,
        steps and iterations of both)."""
        taken = 0
        if self.dls.orientation is not None:
            q, r, taken = self._wide(target, opts, rng=rng, tol=tol, guard=guard)
            if r <= tol and guard.free(q):
                return q, r, 0, taken
        q2, r2, nfev, it_k = self._swarm(target, opts, seed=seed, tol=tol, guard=guard)
        if self.dls.orientation is not None and r < r2 and not (r2 <= tol and guard.free(q2)):
            return q, r, nfev, taken + it_k
        return q2, r2, nfev, taken + it_k

    def _swarm(
        self, target: np.ndarray, opts: AutoOptions, *, seed: int, tol: float, guard: CollisionFree
    ) -> tuple[np.ndarray, float, int, int]:
        """``auto``'s fallback: a short PSO on the distance (plus the penalty once a pose collided), then a descent.

        Returns (q, residual, swarm nfev, iterations of both).
        """
        objective = self.kinematics.distance_function(target)
        if self.dls.orientation is not None:  # the pose error: MuJoCo's orientation, a forward kinematics a row
            objective = partial(self.dls.residuals, target=target)
        if guard.hit is not None:
            objective = penalised(objective, self.collisions)
        from robotctl.optim.base import OPTIMISERS

        swarm = OPTIMISERS.get("pso").run(
            objective, self.lower, self.upper, opts.swarm(), seed=seed, tol=max(tol, REFINE_HANDOVER)
        )
        q, r, taken = self.dls.descend(np.array(swarm.x), target, steps=SWARM_FINISH_STEPS, tol=tol, mu=opts.damping)
        return q, r, int(swarm.nfev), int(swarm.iterations) + taken

    def _wide(
        self, target: np.ndarray, opts: AutoOptions, *, rng: np.random.Generator, tol: float, guard: CollisionFree
    ) -> tuple[np.ndarray, float, int]:
        """``auto``'s search for a pose target after the polish: descents from up to :data:`WIDE_STARTS` uniform
        random starts (``rng``), each as a restart of the dls part; (the first within ``tol`` without collision,
        else the closest; its residual; steps taken)."""
        starts = (self.dls.random_start(rng) for _ in range(WIDE_STARTS))
        return self.dls.best_descent(
            target, starts, tol=tol, steps=opts.steps, mu=opts.damping, creep=opts.creep, accept=guard
        )

    def _rescue(
        self, target: np.ndarray, q: np.ndarray, r: float, *, seed: int, tol: float, guard: CollisionFree
    ) -> tuple[np.ndarray, float, bool, int, int]:
        """After every run ended above ``tol`` (or in collision): the dls method (set 3) from ``q`` and random starts.

        Returns (q, r, rescued, nfev, iterations): the dls answer if it reaches the target without
        collision, or misses it by less (rescued True), else ``q``, ``r`` unchanged; nfev and
        iterations are the rescue's.
        """
        calls0 = self.fk_calls
        q2, r2, iterations = self.dls.solve(
            target, rng=generator(seed), tol=tol, options=SET3["dls"], start=q, accept=guard
        )
        nfev = self.fk_calls - calls0
        if (r2 <= tol and guard(q2)) or (r > tol and r2 < r):
            return q2, r2, True, nfev, iterations
        return q, r, False, nfev, iterations


def goal_quaternion(values: Sequence[float] | np.ndarray, method: str) -> np.ndarray:
    """A goal orientation as a unit quaternion (4,): given as one (w, x, y, z), or as roll, pitch, yaw (rad,
    extrinsic X-Y-Z, MuJoCo's ``mju_euler2Quat``); only the dls and auto methods solve for one."""
    if method not in ("dls", "auto"):
        raise SpecError(f"IK orientation: only the dls and auto methods solve orientation targets, not {method}")
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.size not in (3, 4) or not np.isfinite(v).all() or (v.size == 4 and not v.any()):
        raise SpecError(f"IK orientation: expected a quaternion w x y z or roll pitch yaw (rad), got {v.tolist()}")
    quat = np.zeros(4)
    if v.size == 3:
        mujoco.mju_euler2Quat(quat, v, "XYZ")
    else:
        scaled = v / np.abs(v).max()  # a quaternion's length is not part of it: no overflow for huge components
        quat[:] = scaled / np.linalg.norm(scaled)
    return quat


def solve_ik(
    robot: Robot | str,
    target: Sequence[float] | np.ndarray,
    *,
    method: str = "gso",
    seed: int = 0,
    tol: float = DEFAULT_TOL,
    refine: bool = False,
    attempts: int = DEFAULT_ATTEMPTS,
    fixed: Mapping[str, float] | None = None,
    options: Mapping[str, Any] | None = None,
    near: str | Sequence[float] | np.ndarray | None = DEFAULT_NEAR,
    orientation: Sequence[float] | np.ndarray | None = None,
    site: str | None = None,
    body: str | None = None,
    offset: Sequence[float] | None = None,
) -> IkResult:
    """One IK solve: what ``robotctl ik --target X Y Z`` answers, with the same options and defaults.

    ``robot``: a loaded arm, or a built-in name or MJCF path, loaded as ``robotctl ik`` loads it (its
    servos count as joints, IK needs no torque). Its end effector: ``site``, or ``body`` with an
    ``offset`` (m, in the body's frame), else the default rule (a site ``end_effector``, else
    ``attachment_site``, else the last body of the controlled chain). ``fixed``: the joints held, rad (None: the robot's
    default, amiri_5dof's joint5 = 1.57; ``{}``: none; ``--fix joint=value`` adds to the default).
    ``near``: the pose preferred among the solutions (:func:`~robotctl.ik.near.preferred_pose`: the
    ``home`` keyframe by default, a keyframe's name, angles, or None). The rest as
    :meth:`IkSolver.solve`; build an :class:`IkSolver` yourself to solve many targets.
    """
    if isinstance(robot, str):
        chosen = site is not None or body is not None or offset is not None
        choice = EndEffectorChoice(site=site, body=body, offset=tuple(offset or (0.0, 0.0, 0.0))) if chosen else None
        robot = Robot.load(robot, actuators="kinematic", end_effector=choice)
    elif site is not None or body is not None or offset is not None:
        if site is not None:
            robot.site(site)  # NoFrameError names the model's sites
        raise SpecError(
            "site, body, offset: give the end effector with the robot's name or path (a loaded robot has its own)"
        )
    return IkSolver(robot, fixed=fixed).solve(
        target,
        method=method,
        seed=seed,
        tol=tol,
        refine=refine,
        attempts=attempts,
        options=options,
        near=preferred_pose(near, robot),
        orientation=orientation,
    )
