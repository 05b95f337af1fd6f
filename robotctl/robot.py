"""An MJCF arm as robotctl sees it: controlled joints, torque limits, joint limits, encoders, end effector, g(q).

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

The end effector (:class:`~robotctl.end_effector.EndEffector`) is resolved once at load
(:mod:`robotctl.end_effector`): a site, or a body with an offset, named or by the default rule; a
body's becomes a site robotctl adds to the compiled model. A site or body the model lacks is one
:class:`~robotctl.end_effector.NoFrameError`.
A built-in robot is a folder of ``mjcf/`` with a ``robotctl.yaml`` beside its MJCF, robotctl's
defaults for that arm (:func:`model_defaults`: the joints IK holds).
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from robotctl.actuators import Conversion, actuator_kind, actuator_name, convert_servos, is_motor, servos
from robotctl.end_effector import EndEffector, EndEffectorChoice, NoFrameError, add_site, compiled, names, resolve
from robotctl.errors import ModelError, UnknownNameError, first_line
from robotctl.resources import MJCF_DIR, MODEL_DEFAULTS_FILE, built_in_robots

BUILTIN_ROBOTS = built_in_robots()
"""Built-in robot names: the folders ``mjcf/<name>/`` with robotctl's defaults file; loaded from their ``scene.xml``."""

MODEL_DEFAULTS = ("description", "ik_held_joints")
"""Keys of a model's defaults file: ``description`` (one line, what ``robotctl list`` says of the arm) and
``ik_held_joints`` (joint name -> rad, the joints IK holds unless told)."""

ACTUATOR_MODES = ("as_is", "torque", "kinematic")
"""How :meth:`Robot.load` takes a model's actuators: its torque motors as they are (``robot.actuators: as_is``),
its servos converted to torque motors too (``torque``), or ``kinematic``: like ``torque``, but a servo without a
force range gets no torque limit (infinite) instead of an error: for kinematics only (IK, listing a model)."""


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


def model_defaults(path: Path) -> dict[str, Any]:
    """robotctl's defaults for the MJCF file ``path``: the :data:`~robotctl.resources.MODEL_DEFAULTS_FILE` beside it
    (every key of :data:`MODEL_DEFAULTS`: ``description`` text, ``""`` unset; ``ik_held_joints`` joint -> rad,
    empty unset or without the file); a bad file is a ModelError."""
    file = path.parent / MODEL_DEFAULTS_FILE
    out: dict[str, Any] = {"description": "", "ik_held_joints": {}}
    if not file.is_file():
        return out
    from robotctl.plain_yaml import YamlError, parse

    try:
        data = parse(file.read_text(encoding="utf-8"), where=str(file)) or {}
    except YamlError as exc:
        raise ModelError(str(exc)) from None
    unknown = sorted(set(data) - set(MODEL_DEFAULTS)) if isinstance(data, dict) else ["(not a mapping)"]
    if unknown:
        raise ModelError(f"{file}: {unknown[0]}: unknown key; known: {', '.join(MODEL_DEFAULTS)}")
    description, held = data.get("description", ""), data.get("ik_held_joints", {})
    if not isinstance(description, str):
        raise ModelError(f"{file}: description: expected one line of text, got {description!r}")
    if not isinstance(held, dict) or not all(isinstance(v, int | float) for v in held.values()):
        raise ModelError(f"{file}: ik_held_joints: expected joint: value (rad) pairs, got {held!r}")
    return {"description": description, "ik_held_joints": {str(k): float(v) for k, v in held.items()}}


def _torque_limit(m: mujoco.MjModel, a: int, name: str, *, unlimited: bool = False) -> float:
    """The joint torque (Nm) actuator ``a`` can apply either way: the tightest of its control range
    (times gain and gear), its force range (times gear) and its joint's ``actuatorfrcrange``
    (none: a :class:`ModelError`, or infinity with ``unlimited``)."""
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
    if unlimited and limit == np.inf:
        return limit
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
    end_effector: EndEffector  # the point IK moves and the Cartesian metrics follow (robotctl.end_effector)
    conversions: tuple[Conversion, ...] = ()  # servos turned into torque motors at load (robot.actuators: torque)
    ik_held_joints: dict[str, float] = field(default_factory=dict)
    """Joints IK holds unless told otherwise (name -> rad): the defaults file of the model's folder
    (:func:`model_defaults`) when the arm is that folder's (loaded by its name or its ``scene.xml``)."""
    qpos_index: slice | np.ndarray = field(init=False, repr=False)
    """``qpos_adr`` as a slice when contiguous (cheaper to index with), else the array."""
    dof_index: slice | np.ndarray = field(init=False, repr=False)
    """``dof_adr`` likewise: indexes qvel, qfrc_* and the rows of the mass matrix."""
    actuator_index: slice | np.ndarray = field(init=False, repr=False)
    """``actuator_ids`` likewise: indexes ctrl."""
    _gravity: Callable[[np.ndarray], np.ndarray] | None = field(init=False, repr=False, default=None)
    """:meth:`gravity_torque`'s evaluator, made on its first use (an ``MjData`` costs about 0.3 ms)."""

    def __post_init__(self) -> None:
        self.qpos_index = as_slice(self.qpos_adr)
        self.dof_index = as_slice(self.dof_adr)
        self.actuator_index = as_slice(self.actuator_ids)

    def __getstate__(self) -> dict[str, object]:
        """The arm as data (picklable by the standard library): its g(q) evaluator is made again where it is used."""
        return {**self.__dict__, "_gravity": None}

    @classmethod
    def load(
        cls,
        model: str,
        *,
        base_dir: Path | None = None,
        physics_dt: float | None = None,
        actuators: str = "as_is",
        torque_limits: Sequence[float] | np.ndarray | None = None,
        end_effector: str | EndEffectorChoice | None = None,
    ) -> Robot:
        """Load a built-in robot or an MJCF file (relative paths against ``base_dir``).

        ``physics_dt`` (s) overrides the MJCF's time step. ``actuators="torque"`` turns the model's
        servos on hinge joints into torque motors (:mod:`robotctl.actuators`); with ``"as_is"`` a
        model whose hinge joints are driven by servos only (no torque motor) is rejected with a
        message naming the option, and in a model with motors too the servos stay as they are
        (uncontrolled joints). ``torque_limits`` (Nm, one per controlled joint or one for all)
        replace the model's limits. ``end_effector``: a site's name, or an
        :class:`~robotctl.end_effector.EndEffectorChoice` (a site, or a body with an offset); None:
        the default rule (:func:`robotctl.end_effector.resolve`). A name the model lacks is a
        :class:`~robotctl.end_effector.NoFrameError` listing the model's sites (or bodies).
        """
        if actuators not in ACTUATOR_MODES:
            raise UnknownNameError("robot.actuators mode", actuators, list(ACTUATOR_MODES))
        path = robot_path(model, base_dir=base_dir)
        label = model if model in BUILTIN_ROBOTS else (path.parent.name if path.stem == "scene" else path.stem)
        m = _compile(mujoco.MjModel.from_xml_path, str(path), model, path)
        convert = actuators != "as_is"
        controlled = [a for a in range(m.nu) if is_motor(m, a) or (convert and a in servos(m))]
        joints = [int(m.actuator_trnid[a, 0]) for a in controlled]
        joint_names = tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}" for j in joints)
        given = _given_limits(torque_limits, label, joint_names)
        choice = EndEffectorChoice(site=end_effector) if isinstance(end_effector, str) else end_effector
        ee = resolve(m, choice or EndEffectorChoice(), joints, label) if controlled else None
        conversions: tuple[Conversion, ...] = ()
        mjspec = None
        if convert and servos(m):
            mjspec = mujoco.MjSpec.from_file(str(path))
            limits = None if given is None else dict(zip(joint_names, given, strict=True))
            unlimited = actuators == "kinematic"
            conversions = convert_servos(mjspec, m, limits=limits, where=f"robot {label!r}", unlimited=unlimited)
        elif not controlled:
            _reject_servos(m, model, path)
        if ee is not None and ee.kind == "body":
            mjspec = mujoco.MjSpec.from_file(str(path)) if mjspec is None else mjspec
            add_site(mjspec, ee)
        if mjspec is not None:
            m = _compile(lambda _: mjspec.compile(), str(path), model, path)
        if not controlled or ee is None:
            raise ModelError(
                f"robot {model!r} ({path}) has no torque actuators: robotctl drives hinge joints with "
                "<motor> actuators (fixed gain, no bias), or servos with robot.actuators: torque"
            )
        act_names = [actuator_name(m, a) for a in controlled]
        if len(set(joints)) != len(joints):
            raise ModelError(f"robot {model!r}: more than one actuator drives the same joint")
        _refuse_what_cannot_run(m, controlled, joints, f"robot {model!r} ({path})")
        limits = np.array(
            [
                _torque_limit(m, a, n, unlimited=actuators == "kinematic")
                for a, n in zip(controlled, act_names, strict=True)
            ]
        )
        drive_by_torque(m, controlled, limits if given is None else given)
        dof = m.jnt_dofadr[joints].astype(int)
        if physics_dt is not None:
            m.opt.timestep = physics_dt
        jl = np.tile([-np.inf, np.inf], (len(joints), 1))
        limited = m.jnt_limited[joints].astype(bool)
        jl[limited] = m.jnt_range[joints][limited]
        return cls(
            name=label,
            path=path,
            model=m,
            joint_names=joint_names,
            actuator_ids=np.array(controlled, dtype=int),
            joint_ids=np.array(joints, dtype=int),
            qpos_adr=m.jnt_qposadr[joints].astype(int),
            dof_adr=dof,
            joint_limits=jl,
            encoder_counts=_encoder_counts(m, len(joints)),
            end_effector=compiled(m, ee),
            conversions=conversions,
            ik_held_joints=model_defaults(path)["ik_held_joints"] if label == path.parent.name else {},
        )

    def mjspec(self) -> mujoco.MjSpec:
        """The model's ``MjSpec`` with the edits made at load (servos converted, a body end effector's site),
        for variants of this arm."""
        spec = mujoco.MjSpec.from_file(str(self.path))
        if self.conversions:
            m = spec.compile()
            convert_servos(spec, m, limits={c.joint: c.limit for c in self.conversions})
        if self.end_effector.kind == "body":
            add_site(spec, self.end_effector)
        return spec

    @property
    def site_names(self) -> tuple[str, ...]:
        """Names of the model's named sites, in model order (not the one robotctl adds for a body end effector)."""
        return names(self.model, mujoco.mjtObj.mjOBJ_SITE, self.model.nsite)

    def site(self, name: str, *, field: str = "robot.end_effector") -> int:
        """The id of the model's site ``name``; :class:`~robotctl.end_effector.NoFrameError` (naming ``field``)
        listing the sites when there is none."""
        site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)
        if site < 0:
            raise NoFrameError(self.name, "site", name, self.site_names, field=field)
        return site

    @property
    def keyframe_names(self) -> tuple[str, ...]:
        """Names of the model's named keyframes, in model order."""
        return names(self.model, mujoco.mjtObj.mjOBJ_KEY, self.model.nkey)

    def keyframe(self, name: str) -> np.ndarray:
        """The controlled joints' positions (rad, ``(n,)``) in keyframe ``name``; an unknown name lists them."""
        k = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, name)
        if k < 0:
            if not self.keyframe_names:
                raise ModelError(f"robot {self.name!r} has no keyframes, so no pose named {name!r}")
            raise UnknownNameError(f"keyframe of robot {self.name!r}", name, list(self.keyframe_names))
        return self.model.key_qpos[k, self.qpos_adr].copy()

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
        if self._gravity is None:
            self._gravity = self.gravity_function()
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


def _compile(how: Callable[[str], mujoco.MjModel], file: str, model: str, path: Path) -> mujoco.MjModel:
    """``how(file)``, a compile error as one line naming the robot."""
    try:
        return how(file)
    except ValueError as exc:
        raise ModelError(f"robot {model!r} ({path}): {first_line(exc, 'cannot compile')}") from None


def _reject_servos(m: mujoco.MjModel, model: str, path: Path) -> None:
    """A :class:`ModelError` naming ``robot.actuators: torque`` when servos drive hinge joints of ``m`` (no motor)."""
    found = servos(m)
    if not found:
        return
    kinds: dict[str, list[str]] = {}
    for a in found:
        kinds.setdefault(actuator_kind(m, a), []).append(actuator_name(m, a))
    which = "; ".join(f"{k}: {', '.join(v)}" for k, v in kinds.items())
    raise ModelError(
        f"robot {model!r} ({path}) drives joints with servos ({which}), not torque motors: set "
        "`actuators: torque` under `robot:` to convert them to torque motors limited by their forcerange "
        "(or robot.torque_limits)",
        field="robot.actuators",
    )


def _refuse_what_cannot_run(m: mujoco.MjModel, controlled: list[int], joints: list[int], where: str) -> None:
    """A :class:`ModelError` for what robotctl cannot run as a fixed-base arm, or would silently ignore:

    - a free or ball joint in the arm (the tree of bodies that holds the controlled joints: a floating base,
      a ball wrist); the dynamics, kinematics and IK of robotctl are those of hinge and slide joints. Free
      bodies elsewhere in the scene (an object on a table) are simulated as MuJoCo simulates them;
    - an actuator without a joint transmission (a tendon, a site, a slider-crank, a body): robotctl
      commands joints only;
    - an actuator on a joint robotctl does not control whose force at control 0 is zero (a motor on a
      slide joint, a second motor on a controlled joint): it would never act. A servo that holds its
      joint at control 0 (a position or velocity feedback: a gripper's position servo, a servo beside
      the motors with ``robot.actuators: as_is``) is part of the plant and stays.
    """
    arm = {int(m.body_rootid[m.jnt_bodyid[j]]) for j in joints}
    free, ball = int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL)
    for j in range(m.njnt):
        kind = int(m.jnt_type[j])
        if kind in (free, ball) and m.body_rootid[m.jnt_bodyid[j]] in arm:
            word = "free joint (a floating base)" if kind == free else "ball joint"
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
            raise ModelError(
                f"{where}: joint {name!r} is a {word}; robotctl runs fixed-base arms of hinge and slide joints"
            )
    owner = {j: a for a, j in zip(controlled, joints, strict=True)}
    for a in range(m.nu):
        if a in controlled:
            continue
        name = actuator_name(m, a)
        trn = mujoco.mjtTrn(int(m.actuator_trntype[a]))
        if trn != mujoco.mjtTrn.mjTRN_JOINT:
            kind = trn.name.removeprefix("mjTRN_").lower().replace("jointinparent", "joint-in-parent")
            raise ModelError(
                f"{where}: actuator {name!r} has a {kind} transmission; robotctl commands joint actuators only"
            )
        biased = int(m.actuator_biastype[a]) != int(mujoco.mjtBias.mjBIAS_NONE)
        holds = biased and np.any(m.actuator_biasprm[a, 1:3] != 0)
        if not holds:
            j = int(m.actuator_trnid[a, 0])
            joint = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
            why = (
                f"which actuator {actuator_name(m, owner[j])!r} controls" if j in owner
                else "which robotctl does not control (it drives hinge joints by torque motors)"
            )  # fmt: skip
            raise ModelError(
                f"{where}: actuator {name!r} drives joint {joint!r}, {why}: it would never be commanded "
                "(a servo that holds its joint stays)"
            )


def _given_limits(
    limits: Sequence[float] | np.ndarray | None, robot: str, joints: tuple[str, ...]
) -> np.ndarray | None:
    """``torque_limits`` as ``(n,)`` Nm (one value broadcast), checked: positive, one per joint."""
    if limits is None:
        return None
    arr = np.asarray(limits, dtype=float).reshape(-1)
    if arr.size == 1:
        arr = np.full(len(joints), float(arr[0]))
    if arr.size != len(joints):
        raise ModelError(
            f"expected {len(joints)} values (one per joint of {robot}: {', '.join(joints)}) or one for all, "
            f"got {arr.size}",
            field="robot.torque_limits",
        )
    if not (np.isfinite(arr).all() and (arr > 0).all()):
        raise ModelError(f"expected finite numbers > 0 (Nm), got {arr.tolist()}", field="robot.torque_limits")
    return arr


def as_slice(index: np.ndarray) -> slice | np.ndarray:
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
