"""The controller interface (an abstract base class, its whole contract here) and its registry."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from robotctl.control.context import ControlContext
from robotctl.errors import SpecError
from robotctl.registry import Registry


class GainsError(SpecError):
    """The gains given to law ``law`` are not the ones it declares: ``missing`` and ``unknown`` gain names."""

    def __init__(self, law: str, declared: tuple[str, ...], missing: list[str], unknown: list[str]) -> None:
        self.law, self.declared, self.missing, self.unknown = law, declared, missing, unknown
        wrong = f"missing {', '.join(missing)}" if missing else f"unknown {', '.join(unknown)}"
        super().__init__(f"{law} needs gains {', '.join(declared)}; {wrong}")


class ScalarGainError(SpecError):
    """Gain ``gain`` of law ``law`` is one number for the whole law, but was given differing values per joint."""

    def __init__(self, law: str, gain: str, values: np.ndarray) -> None:
        self.law, self.gain, self.values = law, gain, values
        super().__init__(
            f"{law}: gain {gain} is one number for the whole law, not one per joint; got {values.tolist()}"
        )


class GravityOptionError(SpecError):
    """A gravity-compensation option given to law ``law``, whose own terms hold g(q)."""

    def __init__(self, law: str) -> None:
        self.law = law
        super().__init__(f"{law} has no gravity_compensation option (its law holds g(q) itself); leave it out")


@dataclass(frozen=True)
class DesignTarget:
    """What a law's gains are designed for (``gains: auto``), per controlled joint, ``(n,)`` each.

    ``omega``: the closed-loop bandwidth wanted, rad/s; ``damping_ratio``: of the closed loop's
    dominant pair; ``inertia``: the joint's inertia the design assumes, kg m^2 (the largest diagonal
    entry of M(q) over the task, armature included); ``budget``: the torque left for control, Nm (the
    limit minus the largest |g| over the task), for a law with a torque parameter of its own;
    ``control_dt``: the control period, s.
    """

    omega: np.ndarray
    damping_ratio: float
    inertia: np.ndarray
    budget: np.ndarray
    control_dt: float


class GainDesignError(SpecError):
    """Law ``law`` does not say how its gains are designed (no :meth:`Controller.design_gains`)."""

    def __init__(self, law: str) -> None:
        self.law = law
        super().__init__(
            f"{law} does not say how to design its gains: give them, or define the classmethod "
            "design_gains(target) on the class (robotctl.control.DesignTarget -> gains per joint)"
        )


class Controller(ABC):
    """A control law: per-joint gains, an optional gravity-compensation term, optional state.

    The contract, whole: a subclass sets :attr:`gain_names` (the gains a spec must give, e.g.
    ``("kp", "kv")``), :attr:`gravity_compensation_default`, :attr:`needs` (the context fields
    computed on request), :attr:`scalar_gains` and :attr:`clips`, and implements :meth:`torque`
    (``robotctl check`` needs nothing more: it differences the law's own code,
    :mod:`robotctl.analysis.law`); a law whose gains ``gains: auto`` may design implements
    :meth:`design_gains`. The engine calls :meth:`reset` once before the first tick of every run,
    with the run's context (its shape ``(B, n)`` and control period ``dt`` are then final), and
    :meth:`torque` at every tick. The gains are checked against :attr:`gain_names` here, once
    (:class:`GainsError`); a gravity option for a law without one is a :class:`GravityOptionError`.

    Gains are ``(n,)`` (the same for every rollout) or ``(B, n)`` (one row per rollout, e.g. the
    candidates of a tuning iteration, the samples of a sweep: :meth:`with_gains`).
    """

    gain_names: ClassVar[tuple[str, ...]] = ()
    gravity_compensation_default: ClassVar[bool | None] = True
    """Whether g(q_meas) is added unless the spec says; None: the law has no such option (its bias forces hold g)."""
    needs: ClassVar[frozenset[str]] = frozenset()
    """Context fields of :data:`~robotctl.control.context.ON_REQUEST` the law reads (``"mass_matrix"``,
    ``"bias"``, ``"task_space"``, ``"inverse_mass_matrix"`` at the measured state; ``"gravity_ref"``,
    ``"mass_matrix_ref"``, ``"bias_ref"`` at the reference): the engine computes them only for such a law."""
    scalar_gains: ClassVar[frozenset[str]] = frozenset()
    """Gains that are one number for the whole law, not one per joint (a task-space stiffness, a damping ratio):
    a spec gives one value (broadcast to every joint like any gain), differing values per joint are refused
    (:class:`ScalarGainError`), and tuning searches one dimension for each."""
    clips: ClassVar[bool] = False
    """Whether the law clips its arguments to a domain (then :meth:`clipped_ticks` counts the ticks)."""
    description: ClassVar[str] = ""

    def __init__(self, gains: Mapping[str, np.ndarray], *, gravity_compensation: bool | None = None) -> None:
        self.check_gain_names(gains)
        self.gains = {k: np.asarray(gains[k], dtype=float) for k in self.gain_names}
        for k in self.scalar_gains:
            values = self.gains[k]
            if values.size and np.any(values != values[..., :1]):
                raise ScalarGainError(type(self).__name__, k, values)
        self.check_gravity_option(gravity_compensation)
        self.gravity_compensation = bool(
            self.gravity_compensation_default if gravity_compensation is None else gravity_compensation
        )

    @classmethod
    def check_gain_names(cls, names: Mapping[str, object] | Sequence[str]) -> None:
        """:class:`GainsError` unless ``names`` (the gains given) are exactly :attr:`gain_names`."""
        missing = [g for g in cls.gain_names if g not in names]
        extra = [g for g in names if g not in cls.gain_names]
        if missing or extra:
            raise GainsError(cls.__name__, cls.gain_names, missing, extra)

    @classmethod
    def check_gravity_option(cls, gravity_compensation: bool | None) -> None:
        """:class:`GravityOptionError` when a gravity option is given to a law without one."""
        if cls.gravity_compensation_default is None and gravity_compensation is not None:
            raise GravityOptionError(cls.__name__)

    @property
    def gravity_option(self) -> bool | None:
        """The gravity option as a spec gives it: None for a law without one, else whether g(q) is added."""
        return None if self.gravity_compensation_default is None else self.gravity_compensation

    def with_gains(self, gains: Mapping[str, np.ndarray]) -> Controller:
        """The same law, with the same gravity option, on other gains (each ``(n,)`` or ``(B, n)``)."""
        return type(self)(gains, gravity_compensation=self.gravity_option)

    @property
    def uses_gravity(self) -> bool:
        """Whether :attr:`ControlContext.gravity` must be computed (it costs a MuJoCo call per tick)."""
        return self.gravity_compensation

    def gain_rows(self, shape: tuple[int, int]) -> dict[str, np.ndarray]:
        """Every gain broadcast to ``shape`` ``(B, n)``, contiguous (same-shape operands are cheapest)."""
        return {k: np.ascontiguousarray(np.broadcast_to(v, shape)) for k, v in self.gains.items()}

    def reset(self, ctx: ControlContext) -> None:  # noqa: B027 - an optional hook: a law without state needs none
        """Prepare for a run: clear state, size buffers to ``ctx.shape``; ``ctx.dt`` is the period."""

    @abstractmethod
    def torque(self, ctx: ControlContext) -> np.ndarray:
        """Commanded torque (Nm, ``(B, n)``) at this tick; may be a buffer the next call overwrites."""

    @classmethod
    def design_gains(cls, target: DesignTarget) -> dict[str, np.ndarray]:
        """The law's gains, ``(n,)`` each by :attr:`gain_names`, that give each joint of inertia
        ``target.inertia`` the closed-loop bandwidth ``target.omega`` with ``target.damping_ratio``
        (linearised at rest on the goal). A law that does not implement it cannot have ``gains: auto``
        (:class:`GainDesignError`)."""
        raise GainDesignError(cls.__name__)

    @classmethod
    def designable(cls) -> bool:
        """Whether the law implements :meth:`design_gains`."""
        return cls.design_gains.__func__ is not Controller.design_gains.__func__  # type: ignore[attr-defined]

    def clipped_ticks(self, error: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """Per joint, how many ticks had an argument clipped to the controller's domain.

        ``error`` and ``qdot`` are a logged run, shape ``(K, n)``; result shape ``(n,)`` int.
        Only atanh clips (its domain is (-1, 1)); the others return zeros.
        """
        return np.zeros(error.shape[-1], dtype=int)


CONTROLLERS: Registry[type[Controller]] = Registry("controller")
"""Controller classes by spec name (``pd``, ``atanh``, ``asinh``, ``pid``, ``computed_torque``, ``pd_plus``,
``osc``)."""
