"""One IK solve's outcome (:class:`IkResult`), the verdict names and the residual tolerance."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from robotctl.end_effector import EndEffector
    from robotctl.ik.collision import Contact

REACHED, UNREACHABLE, LIMITS, NOT_CONVERGED = "reached", "unreachable", "limits", "not_converged"
IN_COLLISION = "in_collision"
"""Verdicts of :attr:`IkResult.verdict`; see :mod:`robotctl.ik`."""

VERDICTS = (REACHED, UNREACHABLE, LIMITS, NOT_CONVERGED, IN_COLLISION)

DEFAULT_TOL = 1e-9
"""Residual (m) below which a target counts as reached."""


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
    time_s: float  # the solve up to its answer (the method's runs, rescue, search, near choice); not the verdict's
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
    closest: np.ndarray | None = None  # the closest (collision-free) point found: unreachable, limits, in_collision
    closest_distance: float | None = None
    closest_q: np.ndarray | None = None  # in_collision: the pose (n,) of the closest collision-free point
    contacts: list[Contact] = field(default_factory=list)  # the penetrating pairs at q, deepest first (none: free)
    found_by: str | None = None  # reached: the stage of the solve that found q (the method, a later run, a search)
    near_distance: float | None = None  # rad: from the preferred pose (near=) over the joints IK moves
    orientation: np.ndarray | None = None  # (4,) goal orientation of the site (w, x, y, z), if one was given
    orientation_error: float | None = None  # rad: angle between the site's orientation and the goal
    end_effector: EndEffector | None = None  # the point moved (site, or body and offset), and the rule that chose it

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
            "closest_q": None
            if self.closest_q is None
            else dict(zip(self.joint_names, self.closest_q.tolist(), strict=True)),  # fmt: skip
            "contacts": [c.as_dict() for c in self.contacts],
            "found_by": self.found_by,
            "near_distance_rad": self.near_distance,
            "orientation": None if self.orientation is None else self.orientation.tolist(),
            "orientation_error_rad": self.orientation_error,
            "end_effector": None if self.end_effector is None else self.end_effector.as_dict(),
        }


def format_point(p: np.ndarray) -> str:
    """``(x, y, z)`` with 6 significant digits each (messages)."""
    return "(" + ", ".join(f"{v:.6g}" for v in p) + ")"
