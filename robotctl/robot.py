"""An MJCF arm as robotctl sees it: controlled joints, torque limits, joint limits, encoders, g(q).

The controlled joints are the hinge joints driven by ``motor`` actuators (fixed gain, no bias, no
activation dynamics), in actuator order. Each actuator's torque limit is the tighter of
``ctrlrange * gain * gear`` and ``forcerange``; an actuator with neither is rejected, because
robotctl always clips commanded torque to a limit. Encoder counts per revolution come from the
MJCF's ``<custom><numeric name="encoder_counts" .../></custom>`` when present.

robotctl commands joint torque, so at load every controlled actuator of the compiled model is
normalised to unit gain and gear with ``ctrlrange = [-limit, limit]`` (control = joint torque, in
Nm) and MuJoCo's control clamp is kept on: MuJoCo's own clamp of the control to its range is the
torque saturation, applied before the torque acts (bit for bit ``min(max(tau, -limit), limit)``).
The file on disk is never edited.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from robotctl.errors import ModelError, UnknownNameError, first_line
from robotctl.resources import MJCF_DIR

BUILTIN_ROBOTS = ("reyes_3dof", "amiri_5dof")
"""Built-in robot names: ``mjcf/<name>/scene.xml``."""

END_EFFECTOR_SITE = "end_effector"
"""Name of the site whose position is the end-effector (IK, Cartesian metrics)."""


def robot_path(model: str, *, base_dir: Path | None = None) -> Path:
    """The MJCF file for a built-in robot name or a path (relative paths against ``base_dir``)."""
    if model in BUILTIN_ROBOTS:
        return MJCF_DIR / model / "scene.xml"
    path = Path(model).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if path.suffix.lower() != ".xml":
        raise UnknownNameError("robot", model, list(BUILTIN_ROBOTS) + ["<path to an MJCF .xml file>"])
    if not path.is_file():
        raise ModelError(f"robot {model!r}: no MJCF file at {path}")
    return path


def _is_motor(m: mujoco.MjModel, a: int) -> bool:
    return (
        m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
        and m.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
        and m.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
        and m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
        and m.jnt_type[m.actuator_trnid[a, 0]] == mujoco.mjtJoint.mjJNT_HINGE
    )


def _torque_limit(m: mujoco.MjModel, a: int, name: str) -> float:
    """The joint torque (Nm) actuator ``a`` can apply either way: the tightest of its control range
    (times gain and gear), its force range (times gear) and its joint's ``actuatorfrcrange``."""
    gear = float(m.actuator_gear[a, 0])
    limits = [np.inf]
    if m.actuator_ctrllimited[a]:
        limits += list(np.abs(m.actuator_ctrlrange[a] * m.actuator_gainprm[a, 0] * gear))
    if m.actuator_forcelimited[a]:
        limits += list(np.abs(m.actuator_forcerange[a] * gear))
    j = m.actuator_trnid[a, 0]
    if m.jnt_actfrclimited[j]:
        limits += list(np.abs(m.jnt_actfrcrange[j]))
    limit = float(min(limits))
    if not np.isfinite(limit) or limit <= 0:
        raise ModelError(f"actuator {name!r} has no torque limit: set ctrlrange or forcerange in the MJCF")
    return limit


@dataclass(eq=False)
class Robot:
    """A loaded arm. Arrays are indexed by controlled joint, shape ``(n,)`` unless said otherwise."""

    name: str
    path: Path
    model: mujoco.MjModel = field(repr=False)
    joint_names: tuple[str, ...]
    actuator_ids: np.ndarray  # (n,) int, actuator index of each controlled joint
    joint_ids: np.ndarray  # (n,) int, MuJoCo joint id of each controlled joint
    qpos_adr: np.ndarray  # (n,) int, address of each joint in qpos
    dof_adr: np.ndarray  # (n,) int, address of each joint in qvel / qfrc
    joint_limits: np.ndarray  # (n, 2) rad, (-inf, inf) where the joint is unlimited
    encoder_counts: np.ndarray | None  # (n,) counts per revolution, None = exact
    ee_site: int | None  # site id of END_EFFECTOR_SITE, None if the model has none
    qpos_index: slice | np.ndarray = field(init=False, repr=False)
    """``qpos_adr`` as a slice when contiguous (cheaper to index with), else the array."""
    dof_index: slice | np.ndarray = field(init=False, repr=False)
    """``dof_adr`` likewise: indexes qvel, qfrc_* and the rows of the mass matrix."""
    actuator_index: slice | np.ndarray = field(init=False, repr=False)
    """``actuator_ids`` likewise: indexes ctrl."""
    _gravity: Callable[[np.ndarray], np.ndarray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.qpos_index = _as_slice(self.qpos_adr)
        self.dof_index = _as_slice(self.dof_adr)
        self.actuator_index = _as_slice(self.actuator_ids)
        self._gravity = self.gravity_function()

    @classmethod
    def load(
        cls,
        model: str,
        *,
        base_dir: Path | None = None,
        physics_dt: float | None = None,
    ) -> Robot:
        """Load a built-in robot or an MJCF file (relative paths against ``base_dir``).

        ``physics_dt`` (s) overrides the MJCF's time step.
        """
        path = robot_path(model, base_dir=base_dir)
        try:
            m = mujoco.MjModel.from_xml_path(str(path))
        except ValueError as exc:
            raise ModelError(f"robot {model!r} ({path}): {first_line(exc, 'cannot compile')}") from None
        motors = [a for a in range(m.nu) if _is_motor(m, a)]
        if not motors:
            raise ModelError(
                f"robot {model!r} ({path}) has no torque actuators: robotctl drives hinge joints with "
                "<motor> actuators (fixed gain, no bias); position or velocity servos are not torque control"
            )
        joints = [int(m.actuator_trnid[a, 0]) for a in motors]
        names = tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}" for j in joints)
        act_names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"actuator{a}" for a in motors]
        if len(set(joints)) != len(joints):
            raise ModelError(f"robot {model!r}: more than one motor drives the same joint")
        limits = np.array([_torque_limit(m, a, n) for a, n in zip(motors, act_names, strict=True)])
        drive_by_torque(m, motors, limits)
        dof = m.jnt_dofadr[joints].astype(int)
        if physics_dt is not None:
            m.opt.timestep = physics_dt
        jl = np.tile([-np.inf, np.inf], (len(joints), 1))
        limited = m.jnt_limited[joints].astype(bool)
        jl[limited] = m.jnt_range[joints][limited]
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, END_EFFECTOR_SITE)
        return cls(
            name=model if model in BUILTIN_ROBOTS else path.stem,
            path=path,
            model=m,
            joint_names=names,
            actuator_ids=np.array(motors, dtype=int),
            joint_ids=np.array(joints, dtype=int),
            qpos_adr=m.jnt_qposadr[joints].astype(int),
            dof_adr=dof,
            joint_limits=jl,
            encoder_counts=_encoder_counts(m, len(joints)),
            ee_site=site if site >= 0 else None,
        )

    def adopt(self, model: mujoco.MjModel, *, where: str = "model") -> tuple[mujoco.MjModel, np.ndarray]:
        """A copy of ``model`` (a variant of this arm: other masses, friction, payload) driven as this one is.

        Checks that it has this arm's layout (sizes, the controlled actuators on the same joints),
        normalises its controlled actuators like :meth:`load` does, and returns it with its torque
        limits ``(n,)`` Nm. :class:`ModelError` (naming ``where``) when the layouts differ.
        """
        m, own = copy.copy(model), self.model
        sizes = ("nq", "nv", "nu", "njnt", "nbody")
        different = [k for k in sizes if getattr(m, k) != getattr(own, k)]
        if different or not np.array_equal(m.actuator_trnid[self.actuator_ids, 0], self.joint_ids):
            what = ", ".join(f"{k} {getattr(m, k)} (the robot's {getattr(own, k)})" for k in different)
            why = what or "its actuators drive other joints"
            raise ModelError(f"{where}: not a variant of robot {self.name!r}: {why}")
        names = [f"actuator{a}" for a in self.actuator_ids]
        limits = np.array([_torque_limit(m, a, n) for a, n in zip(self.actuator_ids, names, strict=True)])
        drive_by_torque(m, self.actuator_ids, limits)
        return m, limits

    def copy(self) -> Robot:
        """The same arm on a copy of its model: later edits of either are not seen by the other."""
        return dataclasses.replace(self, model=copy.copy(self.model))

    @property
    def n_joints(self) -> int:
        """Number of controlled joints."""
        return len(self.joint_names)

    @property
    def torque_limits(self) -> np.ndarray:
        """Torque limit per joint, Nm, symmetric: the applied torque is clipped to +-limit (a copy).

        The limit lives in the model (its controls' range, see the module docstring); setting this
        property sets that range.
        """
        return self.model.actuator_ctrlrange[self.actuator_ids, 1].copy()

    @torque_limits.setter
    def torque_limits(self, limits: np.ndarray) -> None:
        limits = np.broadcast_to(np.asarray(limits, dtype=float), (self.n_joints,))
        self.model.actuator_ctrlrange[self.actuator_ids] = np.stack([-limits, limits], axis=1)

    @property
    def damping(self) -> np.ndarray:
        """Viscous friction per joint, Nm s/rad."""
        return self.model.dof_damping[self.dof_adr].copy()

    @property
    def frictionloss(self) -> np.ndarray:
        """Static (dry) friction per joint, Nm."""
        return self.model.dof_frictionloss[self.dof_adr].copy()

    def gravity_function(self) -> Callable[[np.ndarray], np.ndarray]:
        """A lean g(q) for hot loops: ``q`` (rad, ``(n,)``) -> g(q) (Nm, ``(n,)``).

        The model's own generalised gravity force at zero velocity: forward kinematics, then
        recursive Newton-Euler without inertial terms (not ``qfrc_bias``, which also holds Coriolis
        terms), on an ``MjData`` of its own, so no simulation's state is touched. Joints that are not
        controlled sit at the model's reference position. The result is a view of a buffer that the
        next call overwrites: copy it to keep it.
        """
        m, d = self.model, mujoco.MjData(self.model)
        qi, di, bias = self.qpos_index, self.dof_index, np.zeros(self.model.nv)
        kinematics, com_pos, rne = mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_rne
        view = bias[di] if isinstance(di, slice) else None

        def gravity(q: np.ndarray) -> np.ndarray:
            d.qpos[qi] = q
            kinematics(m, d)
            com_pos(m, d)
            rne(m, d, 0, bias)
            return view if view is not None else bias[di]

        return gravity

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque g(q) in Nm at joint positions ``q`` (rad), shape ``(n,)`` or ``(B, n)``.

        The torque that holds the arm still at ``q`` (see :meth:`gravity_function`); a new array.
        """
        q = np.asarray(q, dtype=float)
        if q.ndim == 2:
            return np.stack([self._gravity(row).copy() for row in q])
        return self._gravity(q).copy()

    def joint_index(self, name: str) -> int:
        """Index of a controlled joint by name; :class:`UnknownNameError` lists the joints."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise UnknownNameError("joint", name, list(self.joint_names)) from None


def drive_by_torque(m: mujoco.MjModel, actuators: list[int] | np.ndarray, limits: np.ndarray) -> None:
    """Controls of ``actuators`` become joint torques (Nm) clamped by MuJoCo to +-``limits``.

    Unit gain and gear, ``ctrlrange = +-limit`` with the clamp on; the force ranges folded into
    ``limits`` (:func:`_torque_limit`) are switched off, so the control range is the one limit.
    """
    m.actuator_gainprm[actuators, 0] = 1.0
    m.actuator_gear[actuators, 0] = 1.0
    m.actuator_ctrllimited[actuators] = 1
    m.actuator_ctrlrange[actuators] = np.stack([-limits, limits], axis=1)
    m.actuator_forcelimited[actuators] = 0
    m.jnt_actfrclimited[m.actuator_trnid[actuators, 0]] = 0
    m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CLAMPCTRL)


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """A contiguous ascending index array as a slice (cheaper to index with), else the array."""
    if index.size and np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        return slice(int(index[0]), int(index[0]) + index.size)
    return index


def _encoder_counts(m: mujoco.MjModel, n: int) -> np.ndarray | None:
    idx = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, "encoder_counts")
    if idx < 0:
        return None
    adr, size = m.numeric_adr[idx], m.numeric_size[idx]
    counts = np.array(m.numeric_data[adr : adr + size], dtype=float)
    if counts.shape != (n,):
        raise ModelError(f"custom numeric encoder_counts has {counts.size} values, the robot has {n} joints")
    return counts
