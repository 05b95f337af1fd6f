"""Inverse kinematics of an arm's end-effector site as minimisation, and a reachability verdict.

IK is the second paper's minimisation (eq. 17): find joint angles within the joint limits
(eq. 21-24) that minimise the Euclidean distance from the end-effector site to a target point
(world frame, m). Joints named in ``fixed`` are held (the 5-DOF arm's wrist, joint 5, at
1.57 rad: eq. 25); the others are the search variables.

Methods:

- ``gso``, ``ga``, ``pso``: the optimisers of :mod:`robotctl.optim` on the batched distance of
  :mod:`robotctl.kinematics`, with the second paper's set-3 parameters as defaults (Table 3:
  population 40; GSO = GA 300 generations then PSO 300 iterations; GA 400 generations, PSO 400
  iterations; crossover 0.7, mutation 0.3). They stop early once the distance is <= ``tol``.
- ``dls``: damped least squares (Levenberg-Marquardt) on MuJoCo's site Jacobian (``mj_jacSite``):
  dq = J^T (J J^T + mu I)^-1 e, steps clipped to the joint limits (a joint at a limit that the
  step pushes outward is frozen for that step), mu adapted (down on success, up on failure),
  restarted from seeded random points when it stalls; the classic baseline.
- ``refine=True`` finishes any method with damped least-squares steps from its answer (the
  optimisers then stop at :data:`REFINE_HANDOVER` and the steps polish to rounding). When every
  run of the method ends in a basin without the target (the polish stalls above ``tol``), the
  ``dls`` method (restarts from seeded random points) finishes, and ``IkResult.rescued`` says so.
- ``attempts``: a run that ends above ``tol`` is repeated with a fresh seed, up to
  :data:`DEFAULT_ATTEMPTS` runs. A single GSO run with the set-3 budget lands in a wrong basin
  for a few % of targets (local minima at joint-limit corners, e.g. the arm leaning back over the
  top when the yaw limit forbids turning round); repeated runs fail together less often, but not
  independently (the hard targets are hard for every seed).

Verdict (:attr:`IkResult.verdict`):

- ``reached``: distance <= ``tol``;
- ``unreachable``: the target is farther from the reach centre than the reach (the arm's link
  lengths summed, from the model: :func:`robotctl.kinematics.reach_sphere`); reported at once,
  with the closest point a quick damped least-squares search finds;
- ``limits``: inside the reach sphere but not reached, and a multi-start bounded search does no
  better than ``tol`` either: the joint limits (or the fixed joints) forbid it; the closest
  reachable point found and its distance are reported (a numerical search, not a proof);
- ``not_converged``: the method stopped above ``tol`` but the search reaches the target, so the
  method, not the arm, fell short.
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from robotctl.errors import ModelError, RobotctlError, SpecError, UnknownNameError
from robotctl.kinematics import Kinematics, kinematics_for, reach_sphere
from robotctl.robot import Robot
from robotctl.spec import read_yaml

METHODS = ("gso", "ga", "pso", "dls")
"""IK methods, registry order."""

DEFAULT_TOL = 1e-9
"""Residual (m) below which a target counts as reached."""

DEFAULT_FIXED: dict[str, dict[str, float]] = {"amiri_5dof": {"joint5": 1.57}}
"""Joints held during IK unless told otherwise, per built-in robot (second paper, eq. 25)."""

SET3: dict[str, dict[str, Any]] = {
    "gso": {"population": 40, "ga_iterations": 300, "pso_iterations": 300, "crossover": 0.7, "mutation": 0.3},
    "ga": {"population": 40, "iterations": 400, "crossover": 0.7, "mutation": 0.3},
    "pso": {"population": 40, "iterations": 400},
    "dls": {"restarts": 20, "steps": 60, "damping": 1e-4},
}
"""Default options per method: the second paper's set 3 (Table 3) for the optimisers."""

TABLE5_TARGETS = Path(__file__).resolve().parent.parent / "configs" / "table5_targets.yaml"
"""The nine targets of the second paper's Table 5 (world frame, m)."""

REACHED, UNREACHABLE, LIMITS, NOT_CONVERGED = "reached", "unreachable", "limits", "not_converged"

DEFAULT_ATTEMPTS = 3
"""Runs of a method per solve at most: a run that ends above tol is repeated with a fresh seed."""

REFINE_HANDOVER = 1e-6
"""With refinement, the optimisers stop at this residual (m) and damped least squares finishes."""

_REFINE_STEPS = 30
_DIAGNOSE_RESTARTS = 24
_MU_DOWN, _MU_UP = 0.3, 4.0  # Levenberg-Marquardt damping after an accepted / a rejected step


@dataclass
class IkResult:
    """One IK solve. Angles in rad (m for slide joints), positions in m, world frame."""

    target: np.ndarray  # (3,)
    q: np.ndarray  # (n,) every controlled joint, fixed ones included
    joint_names: tuple[str, ...]
    position: np.ndarray  # (3,) end-effector at q
    residual: float  # ||position - target||
    method: str
    refined: bool
    seed: int
    tol: float
    time_s: float  # the method (and refinement) only, not the verdict search
    nfev: int  # objective rows (optimisers) or forward-kinematics evaluations (dls, refine)
    iterations: int
    verdict: str
    message: str
    distance: float  # target from the reach centre
    reach: float
    centre: np.ndarray  # (3,)
    attempts: int = 1  # runs of the method (a run above tol is repeated with a fresh seed)
    rescued: bool = False  # refine: the method's runs all ended above tol, dls restarts finished
    fixed: dict[str, float] = field(default_factory=dict)
    closest: np.ndarray | None = None  # closest reachable point found (unreachable / limits)
    closest_distance: float | None = None

    @property
    def reached(self) -> bool:
        """True when the residual is below the tolerance."""
        return self.verdict == REACHED

    def as_dict(self) -> dict[str, Any]:
        """Plain-JSON form (what ``robotctl ik --json`` prints)."""
        return {
            "target": self.target.tolist(),
            "method": self.method,
            "refined": self.refined,
            "seed": self.seed,
            "reached": self.reached,
            "verdict": self.verdict,
            "message": self.message,
            "q": dict(zip(self.joint_names, self.q.tolist(), strict=True)),
            "fixed": self.fixed,
            "position": self.position.tolist(),
            "residual_m": self.residual,
            "tol_m": self.tol,
            "time_s": self.time_s,
            "nfev": self.nfev,
            "iterations": self.iterations,
            "attempts": self.attempts,
            "rescued": self.rescued,
            "distance_m": self.distance,
            "reach_m": self.reach,
            "reach_centre": self.centre.tolist(),
            "closest_point": None if self.closest is None else self.closest.tolist(),
            "closest_distance_m": self.closest_distance,
        }


def parse_fix(items: Sequence[str]) -> dict[str, float]:
    """``["joint5=1.57", ...]`` -> ``{"joint5": 1.57}``; values may use ``pi``."""
    from robotctl.spec import parse_number

    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise SpecError(f"--fix {item!r}: expected joint=value, e.g. joint5=1.57")
        try:
            out[name.strip()] = parse_number(value)
        except ValueError as exc:
            raise SpecError(f"--fix {item!r}: {exc}") from None
    return out


def parse_methods(text: str) -> list[str]:
    """``"ga,pso,gso"`` -> the list; an unknown name is an error that lists the known ones."""
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise SpecError(f"--method {text!r}: expected one or more of {', '.join(METHODS)}")
    for name in names:
        if name not in METHODS:
            raise UnknownNameError("IK method", name, list(METHODS))
    if len(set(names)) != len(names):
        raise SpecError(f"--method {text!r}: a method is named twice")
    return names


def load_targets(path: str | Path) -> dict[str, np.ndarray]:
    """A targets file: YAML ``targets:`` mapping name -> [x, y, z] (m, world), or a list of points."""
    path = Path(path)
    data = read_yaml(path, what="targets")
    if not isinstance(data, dict) or "targets" not in data:
        raise SpecError(f"{path}: expected a mapping with a `targets:` key (name: [x, y, z] in m)")
    unknown = sorted(set(data) - {"targets", "description", "frame", "units", "robot", "source"})
    if unknown:
        raise SpecError(f"{path}: {unknown[0]}: unknown key")
    if data.get("frame", "world") != "world" or data.get("units", "m") != "m":
        raise SpecError(f"{path}: targets must be in the world frame, in m (frame: world, units: m)")
    return parse_targets(data["targets"], where=f"{path}: targets")


def parse_targets(raw: Any, *, where: str) -> dict[str, np.ndarray]:
    """Targets given as a mapping name -> [x, y, z] or a list of [x, y, z] (named T1, T2, ...)."""
    if isinstance(raw, list):
        raw = {f"T{i + 1}": p for i, p in enumerate(raw)}
    if not isinstance(raw, dict) or not raw:
        raise SpecError(f"{where}: expected a non-empty mapping name: [x, y, z] or a list of [x, y, z]")
    from robotctl.spec import parse_number

    out: dict[str, np.ndarray] = {}
    for name, point in raw.items():
        try:
            if not isinstance(point, list | tuple) or len(point) != 3:
                raise ValueError("expected [x, y, z]")
            xyz = np.array([parse_number(v) if isinstance(v, str) else float(v) for v in point], float)
            if isinstance(point[0], bool) or not np.isfinite(xyz).all():
                raise ValueError("expected three finite numbers")
        except (TypeError, ValueError) as exc:
            raise SpecError(f"{where}.{name}: {exc}, got {point!r}") from None
        out[str(name)] = xyz
    return out


class IkSolver:
    """IK of one robot's end-effector site with some joints held; reuse it for many targets.

    ``fixed`` maps joint names to held values; None means the robot's default
    (:data:`DEFAULT_FIXED`: joint5 = 1.57 rad for amiri_5dof), ``{}`` holds nothing.
    """

    def __init__(self, robot: Robot, *, fixed: Mapping[str, float] | None = None) -> None:
        if robot.ee_site is None:
            raise ModelError(f"robot {robot.name!r} has no site named 'end_effector'; IK needs one")
        self.robot = robot
        m = robot.model
        fixed = dict(DEFAULT_FIXED.get(robot.name, {}) if fixed is None else fixed)
        lim = robot.joint_limits
        for name, value in fixed.items():
            j = robot.joint_index(name)  # UnknownNameError lists the joints
            if not lim[j, 0] - 1e-12 <= value <= lim[j, 1] + 1e-12:
                raise SpecError(f"fixed joint {name} = {value:g} is outside its limits [{lim[j, 0]:g}, {lim[j, 1]:g}]")
        self.fixed = {name: float(v) for name, v in fixed.items()}
        fixed_idx = {robot.joint_index(n) for n in self.fixed}
        self.free = np.array([j for j in range(robot.n_joints) if j not in fixed_idx], dtype=int)
        if self.free.size == 0:
            raise SpecError("every joint is fixed: nothing left for IK to move")
        joint_ids = robot.joint_ids
        self._joint_ids = joint_ids
        lower, upper = lim[self.free, 0].copy(), lim[self.free, 1].copy()
        for k, j in enumerate(self.free):
            if not (np.isfinite(lower[k]) and np.isfinite(upper[k])):
                if m.jnt_type[joint_ids[j]] != mujoco.mjtJoint.mjJNT_HINGE:
                    raise ModelError(f"joint {robot.joint_names[j]} is an unlimited slide: IK needs a bounded box")
                lower[k], upper[k] = max(lower[k], -math.pi), min(upper[k], math.pi)
        self.lower, self.upper = lower, upper
        fixed_ids = {int(joint_ids[robot.joint_index(n)]): v for n, v in self.fixed.items()}
        self.kinematics: Kinematics = kinematics_for(m, robot.ee_site, joint_ids[self.free], fixed=fixed_ids)
        self.centre, self.reach = reach_sphere(m, robot.ee_site, fixed=fixed_ids)
        self._data = mujoco.MjData(m)
        for n, v in self.fixed.items():
            self._data.qpos[robot.qpos_adr[robot.joint_index(n)]] = v
        self._qadr = robot.qpos_adr[self.free]
        self._dadr = robot.dof_adr[self.free]
        self._jacp = np.zeros((3, m.nv))
        self.fk_calls = 0

    # ---- helpers ----------------------------------------------------------------------------

    @property
    def n_free(self) -> int:
        """Number of IK variables."""
        return int(self.free.size)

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

    def _site(self, q_free: np.ndarray) -> np.ndarray:
        d = self._data
        d.qpos[self._qadr] = q_free
        mujoco.mj_kinematics(self.robot.model, d)
        self.fk_calls += 1
        return d.site_xpos[self.robot.ee_site].copy()

    def _jacobian(self) -> np.ndarray:
        """Site Jacobian (3, m) at the configuration of the last :meth:`_site` call (mj_jacSite)."""
        m, d = self.robot.model, self._data
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSite(m, d, self._jacp, None, self.robot.ee_site)
        return self._jacp[:, self._dadr]

    # ---- damped least squares -------------------------------------------------------------

    def _dls_descend(
        self,
        q: np.ndarray,
        target: np.ndarray,
        *,
        steps: int,
        tol: float,
        mu: float,
        stall: int = 10,
    ) -> tuple[np.ndarray, float, int]:
        """Levenberg-Marquardt from ``q`` within the box; returns (q, residual, steps taken).

        Stops at ``tol``, after ``steps`` steps, or after ``stall`` rejected steps in a row.
        """
        lo, hi = self.lower, self.upper
        q = np.clip(np.asarray(q, float), lo, hi)
        e = target - self._site(q)
        r = float(np.sqrt(e @ e))
        taken = rejected = 0
        eye = np.eye(3)
        while taken < steps and r > tol and rejected < stall:
            taken += 1
            J = self._jacobian()
            free = np.ones(q.size, dtype=bool)
            dq = np.zeros_like(q)
            for _ in range(q.size):
                Jf = J[:, free]
                dq[:] = 0.0
                dq[free] = Jf.T @ np.linalg.solve(Jf @ Jf.T + mu * eye, e)
                pushing = free & (((q <= lo) & (dq < 0)) | ((q >= hi) & (dq > 0)))
                if not pushing.any():
                    break
                free &= ~pushing
                if not free.any():
                    dq[:] = 0.0
                    break
            step = float(np.abs(dq).max())
            if step > 1.0:
                dq *= 1.0 / step
            q_new = np.clip(q + dq, lo, hi)
            e_new = target - self._site(q_new)
            r_new = float(np.sqrt(e_new @ e_new))
            if r_new < r:
                q, e, r = q_new, e_new, r_new
                mu = max(mu * _MU_DOWN, 1e-15)
                rejected = 0
            else:
                self._site(q)  # back to the accepted configuration for the next Jacobian
                mu *= _MU_UP
                rejected += 1
        return q, r, taken

    def _dls(
        self,
        target: np.ndarray,
        *,
        rng: np.random.Generator,
        tol: float,
        restarts: int,
        steps: int,
        damping: float,
        iterations: int | None = None,
        start: np.ndarray | None = None,
    ) -> tuple[np.ndarray, float, int]:
        """Damped least squares with restarts; returns (best q, its residual, steps taken in all).

        ``steps`` bounds each start's descent, ``iterations`` (None: no bound) the steps of all
        starts together.
        """
        best_q, best_r = None, math.inf
        total = 0
        for k in range(restarts + 1):
            budget = steps if iterations is None else min(steps, iterations - total)
            if k > 0 and budget <= 0:
                break
            if k == 0:
                q0 = 0.5 * (self.lower + self.upper) if start is None else start
            else:
                q0 = self.lower + (self.upper - self.lower) * rng.random(self.n_free)
            q, r, taken = self._dls_descend(q0, target, steps=max(budget, 0), tol=tol, mu=damping)
            total += taken
            if best_q is None or r < best_r:
                best_q, best_r = q, r
            if best_r <= tol:
                break
        if best_q is None:  # restarts < 0: the options are checked before, so this is a caller's bug
            raise RobotctlError(f"damped least squares: expected restarts >= 0, got {restarts!r}")
        return best_q, best_r, total

    def refine(self, q_free: np.ndarray, target: np.ndarray, *, steps: int = _REFINE_STEPS) -> tuple[np.ndarray, float]:
        """A few damped least-squares steps from ``q_free``, down to rounding or until they stall."""
        q, r, _ = self._dls_descend(q_free, np.asarray(target, float), steps=steps, tol=0.0, mu=1e-6, stall=3)
        return q, r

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
        options: Mapping[str, Any] | None = None,
        diagnose: bool = True,
    ) -> IkResult:
        """Joint angles putting the end-effector on ``target`` (m, world); see the module docstring.

        ``attempts``: a run that ends above ``tol`` is repeated with a fresh seed (derived from
        ``seed``) up to this many runs in all; the best is kept, time and nfev count every run.
        ``options`` override the method's :data:`SET3` defaults (:func:`resolve_options`). With
        ``diagnose=False`` a result above ``tol`` gets the verdict ``not_converged`` without the
        multi-start search that tells the limits from the method (statistics runs).
        """
        if method not in METHODS:
            raise UnknownNameError("IK method", method, list(METHODS))
        target = np.asarray(target, dtype=float).reshape(-1)
        if target.shape != (3,) or not np.isfinite(target).all():
            raise SpecError(f"IK target: expected three finite numbers (x, y, z in m), got {target.tolist()}")
        if not (tol >= 0 and math.isfinite(tol)):
            raise SpecError(f"IK tol: expected a finite number >= 0, got {tol!r}")
        seed = int(seed)
        if isinstance(attempts, bool) or not isinstance(attempts, int | np.integer) or attempts < 1:
            raise SpecError(f"IK attempts: expected an integer >= 1, got {attempts!r}")
        opts = resolve_options(method, options)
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
        }
        where = f"{_fmt_point(target)} is {distance:.6g} m from the reach centre {_fmt_point(self.centre)}"
        if distance - self.reach > tol:
            t0 = time.perf_counter()
            q, r = self._closest(target, rng=np.random.default_rng(seed), restarts=4, start=None)
            elapsed = time.perf_counter() - t0
            p = self.position(q)
            msg = (
                f"unreachable: {where}, beyond the arm's reach of {self.reach:.6g} m; "
                f"closest point found {_fmt_point(p)}, {r:.3g} m away"
            )
            return IkResult(
                **base,
                q=self.full(q),
                position=p,
                residual=r,
                time_s=elapsed,
                nfev=0,
                iterations=0,
                attempts=0,
                verdict=UNREACHABLE,
                message=msg,
                closest=p,
                closest_distance=r,
            )

        t0 = time.perf_counter()
        best: tuple[np.ndarray, float] | None = None
        nfev = iterations = used = 0
        for k in range(attempts):
            attempt_seed = seed if k == 0 else derived_seeds(seed, k + 1)[k]
            q, r, n_k, it_k = self._attempt(method, target, seed=attempt_seed, tol=tol, refine=refine, opts=opts)
            nfev, iterations, used = nfev + n_k, iterations + it_k, k + 1
            if best is None or r < best[1]:
                best = (q, r)
            if best[1] <= tol:
                break
        if best is None:  # attempts >= 1 is checked above
            raise RobotctlError(f"IK attempts: expected an integer >= 1, got {attempts!r}")
        rescued = False
        if refine and best[1] > tol and method != "dls":
            # every run ended in a basin without the target: damped least squares from seeded
            # random starts (the dls method) finishes the job, and the result says so
            calls0 = self.fk_calls
            q, r, it_k = self._dls(target, rng=np.random.default_rng(seed), tol=tol, start=best[0], **SET3["dls"])
            nfev, iterations = nfev + self.fk_calls - calls0, iterations + it_k
            if r < best[1]:
                best, rescued = (q, r), True
        elapsed = time.perf_counter() - t0
        q = best[0]
        p = self.position(q)
        r = float(np.linalg.norm(p - target))  # the same number, from the batched forward kinematics
        common = {**base, "q": self.full(q), "position": p, "residual": r, "time_s": elapsed, "nfev": nfev}
        common.update(iterations=iterations, attempts=used, rescued=rescued)
        label = f"{method}{' + refine' if refine else ''}"
        if r <= tol:
            how = " (after the method's runs ended above tol, by damped least squares from random starts)"
            return IkResult(
                **common,
                verdict=REACHED,
                message=f"reached: residual {r:.3g} m <= tol {tol:.3g} m{how if rescued else ''}",
            )
        if not diagnose:
            return IkResult(
                **common, verdict=NOT_CONVERGED, message=f"not reached: {label} residual {r:.3g} m > tol {tol:.3g} m"
            )
        qc, rc = self._closest(target, rng=np.random.default_rng(seed), restarts=_DIAGNOSE_RESTARTS, start=q, tol=tol)
        if rc <= tol:
            return IkResult(
                **common,
                verdict=NOT_CONVERGED,
                message=(
                    f"not reached: {label} stopped at residual {r:.3g} m > tol {tol:.3g} m, but the target is "
                    f"reachable (a damped least-squares search gets to {rc:.3g} m); raise the budget or use --refine"
                ),
            )
        if rc < r:  # the search found a closer point than the method: that is the best attempt
            pc = self.position(qc)
            common.update(q=self.full(qc), position=pc, residual=float(np.linalg.norm(pc - target)))
        pc = common["position"]
        rc = common["residual"]
        held = f" with {', '.join(f'{k} = {v:g}' for k, v in self.fixed.items())} held" if self.fixed else ""
        return IkResult(
            **common,
            verdict=LIMITS,
            message=(
                f"not reachable within the joint limits{held}: {where}, inside the reach of {self.reach:.6g} m, "
                f"but the closest reachable point found is {_fmt_point(pc)}, {rc:.3g} m away"
            ),
            closest=pc,
            closest_distance=rc,
        )

    def _attempt(
        self, method: str, target: np.ndarray, *, seed: int, tol: float, refine: bool, opts: dict[str, Any]
    ) -> tuple[np.ndarray, float, int, int]:
        """One run of ``method`` (then refinement): (q_free, residual, nfev, iterations)."""
        calls0 = self.fk_calls
        if method == "dls":
            q, r, iterations = self._dls(target, rng=np.random.default_rng(seed), tol=tol, **opts)
            nfev = 0
        else:
            from robotctl.optim import get_optimizer

            # with refinement the optimiser only has to land in the target's basin: it hands over
            # at REFINE_HANDOVER and the damped least-squares steps finish to rounding
            stop = max(tol, REFINE_HANDOVER) if refine else tol
            result = get_optimizer(method)(
                self.kinematics.distance_function(target), self.lower, self.upper, seed=seed, tol=stop, **opts
            )
            q, r, nfev, iterations = np.array(result.x), float(result.fun), int(result.nfev), int(result.iterations)
        if refine:
            q2, r2 = self.refine(q, target)
            if r2 < r:
                q, r = q2, r2
        return q, r, nfev + self.fk_calls - calls0, iterations

    def _closest(
        self,
        target: np.ndarray,
        *,
        rng: np.random.Generator,
        restarts: int,
        start: np.ndarray | None,
        tol: float = 0.0,
    ) -> tuple[np.ndarray, float]:
        """Closest reachable point: multi-start bounded damped least squares, best of all starts.

        Stops as soon as a start gets within ``tol`` of the target.
        """
        best_q, best_r = None, math.inf
        starts = [start] if start is not None else []
        starts.append(0.5 * (self.lower + self.upper))
        starts += [self.lower + (self.upper - self.lower) * rng.random(self.n_free) for _ in range(restarts)]
        for q0 in starts:
            q, r, _ = self._dls_descend(q0, target, steps=300, tol=tol, mu=1e-4, stall=12)
            if best_q is None or r < best_r:
                best_q, best_r = q, r
            if best_r <= tol:
                break
        if best_q is None:  # there is always the centre start; kept as a planned error, not an assert
            raise RobotctlError("closest-point search: no start point")
        return best_q, best_r


def method_options(method: str) -> set[str]:
    """Names of the options ``method`` takes (``options=`` of :meth:`IkSolver.solve`).

    Every method takes ``iterations``, its budget (see :func:`resolve_options`).
    """
    if method == "dls":
        return set(SET3["dls"]) | {"iterations"}
    from robotctl.optim import get_optimizer

    params = inspect.signature(get_optimizer(method)).parameters
    names = {n for n, p in params.items() if p.kind == p.KEYWORD_ONLY} - {"seed", "tol", "initial", "callback"}
    return names | {"iterations"}


def _check_int(method: str, key: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise SpecError(f"IK option {key} of {method}: expected an integer >= {minimum}, got {value!r}")
    return int(value)


def resolve_options(method: str, options: Mapping[str, Any] | None) -> dict[str, Any]:
    """The keyword arguments of one run of ``method``: its :data:`SET3` defaults with ``options`` on top.

    An option ``method`` does not take, or a bad ``dls`` value, is a one-line :class:`SpecError`
    naming the option (the optimisers check their own). ``iterations`` is the method's budget:
    ga and pso generations / iterations; gso half GA, half PSO (``ga_iterations = iterations // 2``,
    ``pso_iterations`` the rest; either given too wins); dls damped least-squares steps over all
    its restarts together.
    """
    opts = dict(SET3[method])
    options = dict(options or {})
    known = method_options(method)
    for key in options:
        if key not in known:
            raise SpecError(f"IK option {key!r} is not an option of {method}; known: {', '.join(sorted(known))}")
    if method == "gso" and "iterations" in options:
        n = _check_int(method, "iterations", options.pop("iterations"), 0)
        opts.update(ga_iterations=n // 2, pso_iterations=n - n // 2)
    opts.update(options)
    if method == "dls":
        opts["restarts"] = _check_int(method, "restarts", opts["restarts"], 0)
        opts["steps"] = _check_int(method, "steps", opts["steps"], 1)
        if opts.get("iterations") is not None:
            opts["iterations"] = _check_int(method, "iterations", opts["iterations"], 0)
        damping = opts["damping"]
        if (
            isinstance(damping, bool)
            or not isinstance(damping, int | float | np.integer | np.floating)
            or not (math.isfinite(damping) and damping > 0)
        ):
            raise SpecError(f"IK option damping of dls: expected a finite number > 0, got {damping!r}")
        opts["damping"] = float(damping)
    return opts


def _fmt_point(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.6g}" for v in p) + ")"


def solve_ik(
    robot: Robot | str,
    target: Sequence[float] | np.ndarray,
    *,
    method: str = "gso",
    seed: int = 0,
    tol: float = DEFAULT_TOL,
    refine: bool = False,
    fixed: Mapping[str, float] | None = None,
    options: Mapping[str, Any] | None = None,
) -> IkResult:
    """One IK solve (builds an :class:`IkSolver`; keep one yourself to solve many targets)."""
    if isinstance(robot, str):
        robot = Robot.load(robot)
    return IkSolver(robot, fixed=fixed).solve(target, method=method, seed=seed, tol=tol, refine=refine, options=options)


def derived_seeds(seed: int, count: int) -> list[int]:
    """``count`` independent seeds from one (numpy SeedSequence), for runs or targets."""
    return [int(s) for s in np.random.SeedSequence(int(seed)).generate_state(count)]


def waypoint_schedule(spec: Any, robot: Robot, q0: np.ndarray) -> Any:
    """The :class:`~robotctl.tasks.Schedule` of an ``ik_waypoints`` task: every target solved first.

    Each target is solved with the task's ``ik`` settings, seeded from ``ik.seed`` (the spec's seed
    if unset) through a numpy SeedSequence, one seed per target. A target the arm cannot reach
    (verdict ``unreachable`` or ``limits``) is left out with a warning in ``Schedule.warnings``;
    one the method fell short of (``not_converged``) is kept with its best attempt and a warning.
    """
    from robotctl.tasks import waypoints

    task, where = spec.task, spec.where
    settings = task.ik
    if task.targets is None:
        points = load_targets(TABLE5_TARGETS)
    elif isinstance(task.targets, str):
        points = load_targets(spec.resolve_path(task.targets))
    else:
        points = parse_targets(task.targets, where=f"{where}: task.targets")
    try:
        solver = IkSolver(robot, fixed=settings.fix)
    except (SpecError, UnknownNameError) as exc:
        raise SpecError(f"{where}: task.ik.fix: {exc}") from None
    except ModelError as exc:
        raise SpecError(f"{where}: task: {exc}") from None
    seed = spec.seed_of(settings.seed)
    q_points, targets, infos, warnings, skipped = [], [], [], [], []
    for (name, point), s in zip(points.items(), derived_seeds(seed, len(points)), strict=True):
        try:
            res = solver.solve(
                point,
                method=settings.method,
                seed=s,
                tol=settings.tol,
                refine=settings.refine,
                attempts=settings.attempts,
                options=settings.options,
            )
        except SpecError as exc:
            raise SpecError(f"{where}: task.ik: {exc}") from None
        if res.verdict in (UNREACHABLE, LIMITS):
            warnings.append(f"target {name} skipped, {res.message}")
            skipped.append(name)
            continue
        if res.verdict == NOT_CONVERGED:
            warnings.append(f"target {name}: {res.message}; its best attempt is used")
        q_points.append(res.q)
        targets.append(point)
        infos.append(
            {
                "target": name,
                "target_xyz": _fmt_point(point),
                "ik_residual_m": res.residual,
                "ik_time_s": res.time_s,
            }
        )
    if not q_points:
        raise SpecError(f"{where}: task.targets: no target can be reached: {'; '.join(warnings)}")
    return waypoints(
        q0,
        np.array(q_points),
        hold=task.hold,
        transition=task.transition,
        targets=targets,
        infos=infos,
        warnings=warnings,
        skipped=skipped,
    )
