"""Forward kinematics of an MJCF arm's end-effector site, batched over many joint vectors (numpy).

The chain is read from the compiled :class:`mujoco.MjModel`: for every body from the world down to
the site's body, its ``body_pos`` / ``body_quat`` relative to the parent, then its joints in order
(a hinge turns about ``jnt_axis`` through ``jnt_pos``, a slide moves along ``jnt_axis``, both by
``qpos - qpos0`` as MuJoCo does), and finally ``site_pos`` in the site's body. Positions are in
the world frame, metres, and equal MuJoCo's ``site_xpos`` (``mj_kinematics``) to rounding.

Speed. IK evaluates a population of ~40 joint vectors per optimiser iteration, hundreds of
iterations per solve, so the per-call cost of numpy (about a microsecond per operation on 40
rows) is what matters, not the arithmetic. The chain is therefore compiled once into a small
straight-line numpy function:

- every joint frame is conjugated so that its axis is the local z; the constant transforms
  between joints (and joints held fixed, and joints at ``qpos0``) are merged into one rigid
  transform each;
- a point is carried as ``w = x + i y`` (complex) and ``z``, evaluated from the site back to the
  world; a hinge is then one complex multiplication by ``exp(i q)``, and a transform that keeps z
  (parallel axes, the usual case) is one complex multiply-add;
- constants are folded at compile time (a zero coordinate costs nothing, a pure translation is
  one addition, the target of an IK residual is folded into the last translation).

For the 5-DOF arm with the wrist fixed this is about 15 numpy operations per population.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from robotctl.errors import ModelError

if TYPE_CHECKING:
    from robotctl.robot import Robot
    from robotctl.tasks import Schedule

_SNAP = 1e-14
"""Transform entries within this of 0 or +-1 are taken as exactly that (error <= 1e-14 m per m)."""


# --------------------------------------------------------------------------------------------
# rigid transforms x -> R x + t


@dataclass(frozen=True)
class _Rigid:
    R: np.ndarray  # (3, 3)
    t: np.ndarray  # (3,)

    @staticmethod
    def identity() -> _Rigid:
        return _Rigid(np.eye(3), np.zeros(3))

    @staticmethod
    def translation(t: np.ndarray) -> _Rigid:
        return _Rigid(np.eye(3), np.asarray(t, float).copy())

    @staticmethod
    def rotation(R: np.ndarray) -> _Rigid:
        return _Rigid(np.asarray(R, float).copy(), np.zeros(3))

    def __matmul__(self, other: _Rigid) -> _Rigid:
        return _Rigid(self.R @ other.R, self.R @ other.t + self.t)

    def apply(self, p: np.ndarray) -> np.ndarray:
        return self.R @ p + self.t


def _quat_to_mat(quat: np.ndarray) -> np.ndarray:
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, float))
    return mat.reshape(3, 3)


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    quat = np.empty(4)
    mujoco.mju_axisAngle2Quat(quat, np.asarray(axis, float), float(angle))
    return _quat_to_mat(quat)


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation P with P e_z = axis (exact for axis = +-e_z, +-e_x, +-e_y)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    exact = {
        (0.0, 0.0, 1.0): np.eye(3),
        (0.0, 0.0, -1.0): np.diag([1.0, -1.0, -1.0]),
        (1.0, 0.0, 0.0): np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
        (-1.0, 0.0, 0.0): np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
        (0.0, 1.0, 0.0): np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
        (0.0, -1.0, 0.0): np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    }
    key = tuple(float(v) for v in a)
    if key in exact:
        return exact[key]
    # Rodrigues: rotate e_z onto a about e_z x a
    v = np.cross([0.0, 0.0, 1.0], a)
    s, c = np.linalg.norm(v), a[2]
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx * ((1.0 - c) / (s * s))


# --------------------------------------------------------------------------------------------
# the chain


@dataclass(frozen=True)
class ChainJoint:
    """One joint on the path from the world to the site."""

    joint: int  # MuJoCo joint id
    name: str
    kind: str  # "hinge" or "slide"
    anchor_body: np.ndarray  # (3,) jnt_pos in its body frame
    axis_body: np.ndarray  # (3,) unit jnt_axis in its body frame
    body: int


def site_chain(model: mujoco.MjModel, site: int) -> tuple[list[int], list[ChainJoint]]:
    """Bodies from the world's first child down to the site's body, and their joints in order."""
    if not 0 <= site < model.nsite:
        raise ModelError(f"site id {site} is not in the model (it has {model.nsite} sites)")
    bodies = []
    b = int(model.site_bodyid[site])
    while b != 0:
        bodies.append(b)
        b = int(model.body_parentid[b])
    bodies.reverse()
    joints: list[ChainJoint] = []
    for b in bodies:
        if model.body_mocapid[b] >= 0:
            raise ModelError(f"body {_name(model, mujoco.mjtObj.mjOBJ_BODY, b)!r} is a mocap body; not an arm chain")
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
            jtype = model.jnt_type[j]
            jname = _name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
            if jtype == mujoco.mjtJoint.mjJNT_HINGE:
                kind = "hinge"
            elif jtype == mujoco.mjtJoint.mjJNT_SLIDE:
                kind = "slide"
            else:
                raise ModelError(
                    f"joint {jname!r} is a {mujoco.mjtJoint(jtype).name} joint; forward kinematics handles "
                    "hinge and slide joints only"
                )
            joints.append(
                ChainJoint(
                    joint=j,
                    name=jname,
                    kind=kind,
                    anchor_body=np.array(model.jnt_pos[j], float),
                    axis_body=np.array(model.jnt_axis[j], float) / np.linalg.norm(model.jnt_axis[j]),
                    body=b,
                )
            )
    return bodies, joints


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(model, obj, i) or f"{obj.name.removeprefix('mjOBJ_').lower()}{i}"


# --------------------------------------------------------------------------------------------
# compiler: straight-line numpy code with constants folded


@dataclass
class _Sym:
    """A (B,) array expression ``arr + const``; ``arr`` is None for a pure constant."""

    arr: str | None
    const: complex
    real: bool  # the array part is real-valued (its imaginary part is exactly zero)


class _Emitter:
    def __init__(self) -> None:
        self.lines: list[str] = []
        self.consts: dict[str, complex | float] = {}
        self._n = 0

    def tmp(self) -> str:
        self._n += 1
        return f"t{self._n}"

    def const(self, value: complex) -> str:
        v = complex(value)
        v = complex(_snap(v.real), _snap(v.imag))
        name = f"k{len(self.consts)}"
        self.consts[name] = v.real if v.imag == 0.0 else v
        return name

    def emit(self, expr: str, *, real: bool) -> _Sym:
        name = self.tmp()
        self.lines.append(f"    {name} = {expr}")
        return _Sym(name, 0.0, real)

    def materialise(self, s: _Sym) -> str:
        """An expression string of the array ``arr + const`` (s.arr must be set)."""
        assert s.arr is not None
        if s.const == 0:
            return s.arr
        return f"({s.arr} + {self.const(s.const)})"

    def mul_array(self, s: _Sym, factor: str, *, factor_real: bool) -> _Sym:
        """``s * factor`` where factor is an array name."""
        if s.arr is None:
            c = complex(_snap(s.const.real), _snap(s.const.imag))
            if c == 0:
                return _Sym(None, 0.0, True)
            if c == 1:
                return _Sym(factor, 0.0, factor_real)
            return self.emit(f"{self.const(c)} * {factor}", real=factor_real and c.imag == 0)
        return self.emit(f"{self.materialise(s)} * {factor}", real=factor_real and s.real and s.const.imag == 0)

    def re(self, s: _Sym) -> _Sym:
        if s.arr is None or s.real:
            return _Sym(s.arr, s.const.real, True)
        return _Sym(f"{s.arr}.real", s.const.real, True)

    def im(self, s: _Sym) -> _Sym:
        if s.arr is None or s.real:
            return _Sym(None, s.const.imag, True)
        return _Sym(f"{s.arr}.imag", s.const.imag, True)

    def lincomb(self, terms: Sequence[tuple[complex, _Sym]], offset: complex) -> _Sym:
        """sum(coef * sym) + offset with coefficients snapped, zero terms dropped, constants folded."""
        const = complex(offset)
        parts: list[str] = []
        real = True
        for coef, sym in terms:
            c = complex(_snap(complex(coef).real), _snap(complex(coef).imag))
            if c == 0:
                continue
            const += c * sym.const
            if sym.arr is None:
                continue
            real = real and sym.real and c.imag == 0
            if c == 1:
                parts.append(f"+ {sym.arr}")
            elif c == -1:
                parts.append(f"- {sym.arr}")
            else:
                parts.append(f"+ {self.const(c)} * {sym.arr}")
        if not parts:
            return _Sym(None, const, True)
        if len(parts) == 1 and parts[0].startswith("+ ") and " * " not in parts[0]:
            return _Sym(parts[0][2:], const, real)
        expr = " ".join(parts)
        expr = expr[2:] if expr.startswith("+ ") else "-" + expr[2:]
        out = self.emit(expr, real=real)
        return _Sym(out.arr, const, real)


def _snap(v: float) -> float:
    if abs(v) < _SNAP:
        return 0.0
    if abs(v - 1.0) < _SNAP:
        return 1.0
    if abs(v + 1.0) < _SNAP:
        return -1.0
    return float(v)


def _keeps_z(R: np.ndarray) -> bool:
    return bool(
        abs(R[2, 2] - 1.0) < _SNAP
        and abs(R[0, 2]) < _SNAP
        and abs(R[1, 2]) < _SNAP
        and abs(R[2, 0]) < _SNAP
        and abs(R[2, 1]) < _SNAP
    )


def _apply_rigid(e: _Emitter, T: _Rigid, w: _Sym, z: _Sym) -> tuple[_Sym, _Sym]:
    R, t = T.R, T.t
    if _keeps_z(R):  # a rotation about z and a translation: w' = e^{i phi} w + (t0 + i t1)
        rot = complex(R[0, 0], R[1, 0])
        w2 = e.lincomb([(rot, w)], complex(t[0], t[1]))
        z2 = e.lincomb([(1.0, z)], t[2])
        return w2, z2
    x, y = e.re(w), e.im(w)
    w2 = e.lincomb(
        [(complex(R[0, 0], R[1, 0]), x), (complex(R[0, 1], R[1, 1]), y), (complex(R[0, 2], R[1, 2]), z)],
        complex(t[0], t[1]),
    )
    z2 = e.lincomb([(R[2, 0], x), (R[2, 1], y), (R[2, 2], z)], t[2])
    return w2, z2


# --------------------------------------------------------------------------------------------
# public API


@dataclass(eq=False)
class Kinematics:
    """Forward kinematics of one site as a function of some of the arm's joints.

    ``variables`` are the joint ids that are inputs (in input order); ``fixed`` maps other joint
    ids to held values (rad or m); every other joint of the chain sits at its ``qpos0``. Joints in
    ``variables`` that are not on the chain are accepted and have no effect.
    """

    model: mujoco.MjModel = field(repr=False)
    site: int
    variables: tuple[int, ...]
    fixed: Mapping[int, float]
    joints: tuple[ChainJoint, ...] = field(init=False)
    _fn: Callable[..., tuple[np.ndarray, np.ndarray]] = field(init=False, repr=False)
    _final: tuple[complex, float] = field(init=False, repr=False)
    _hinge_cols: np.ndarray | slice | None = field(init=False, repr=False)
    source: str = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.variables = tuple(int(j) for j in self.variables)
        self.fixed = {int(k): float(v) for k, v in dict(self.fixed).items()}
        if set(self.variables) & set(self.fixed):
            raise ModelError("a joint cannot be both a variable and fixed")
        _, chain = site_chain(self.model, self.site)
        self.joints = tuple(chain)
        self._compile()

    # ---- compile ----------------------------------------------------------------------------

    def _compile(self) -> None:
        m = self.model
        col = {j: i for i, j in enumerate(self.variables)}
        # The chain as [F0, V1, F1, V2, ..., Vk, Fk] applied to the site point, V = variable joints.
        frames: list[_Rigid] = [_Rigid.identity()]
        var_steps: list[tuple[str, int]] = []
        site_body = int(m.site_bodyid[self.site])
        bodies, _ = site_chain(m, self.site)
        by_body: dict[int, list[ChainJoint]] = {}
        for cj in self.joints:
            by_body.setdefault(cj.body, []).append(cj)
        for b in bodies:
            frames[-1] = frames[-1] @ _Rigid(_quat_to_mat(m.body_quat[b]), np.array(m.body_pos[b], float))
            for cj in by_body.get(b, []):
                q0 = float(m.qpos0[m.jnt_qposadr[cj.joint]])
                c, a = cj.anchor_body, cj.axis_body
                if cj.joint in col:
                    P = _z_to(a)
                    if cj.kind == "hinge":
                        frames[-1] = frames[-1] @ _Rigid.translation(c) @ _Rigid.rotation(P)
                        after = _Rigid.rotation(_rot_z(-q0) @ P.T) @ _Rigid.translation(-c)
                    else:
                        frames[-1] = frames[-1] @ _Rigid.rotation(P)
                        after = _Rigid.translation(np.array([0.0, 0.0, -q0])) @ _Rigid.rotation(P.T)
                    var_steps.append((cj.kind, col[cj.joint]))
                    frames.append(after)
                else:
                    value = self.fixed.get(cj.joint, q0)
                    if cj.kind == "hinge":
                        J = _Rigid.translation(c) @ _Rigid.rotation(_axis_angle(a, value - q0)) @ _Rigid.translation(-c)
                    else:
                        J = _Rigid.translation(a * (value - q0))
                    frames[-1] = frames[-1] @ J
        assert bodies[-1] == site_body
        point = np.array(m.site_pos[self.site], float)

        e = _Emitter()
        p = frames[-1].apply(point)
        w = _Sym(None, complex(p[0], p[1]), True)
        z = _Sym(None, complex(p[2]), True)
        for i in range(len(var_steps) - 1, -1, -1):
            kind, c = var_steps[i]
            if kind == "hinge":
                w = e.mul_array(w, f"E{c}", factor_real=False)
            else:
                z = e.lincomb([(1.0, z), (1.0, _Sym(f"Q{c}", 0.0, True))], 0.0)
            w, z = _apply_rigid(e, frames[i], w, z)
        # the function returns the array parts; the constant parts are added by the callers
        self._final = (w.const, float(z.const.real))
        hinge_cols = sorted({c for kind, c in var_steps if kind == "hinge"})
        slide_cols = sorted({c for kind, c in var_steps if kind == "slide"})
        head = ["def _fk(Q, B):"]
        if hinge_cols:
            if hinge_cols == list(range(len(self.variables))):
                head.append("    E = exp(J * Q)")
                self._hinge_cols = None
                for c in hinge_cols:
                    head.append(f"    E{c} = E[:, {c}]")
            else:
                head.append(f"    E = exp(J * Q[:, {hinge_cols!r}])")
                for k, c in enumerate(hinge_cols):
                    head.append(f"    E{c} = E[:, {k}]")
        for c in slide_cols:
            head.append(f"    Q{c} = Q[:, {c}]")
        tail = [
            f"    w = {w.arr if w.arr is not None else 'zeros(B)'}",
            f"    z = {z.arr if z.arr is not None else 'zeros(B)'}",
            "    return w, z",
        ]
        self.source = "\n".join(head + e.lines + tail)
        # constants as 0-d arrays: the same arithmetic as Python numbers, without numpy converting them each call
        consts = {name: np.array(v) for name, v in {"J": 1j, **e.consts}.items()}
        namespace: dict[str, object] = {"exp": np.exp, "zeros": np.zeros, **consts}
        exec(compile(self.source, f"<robotctl.kinematics site {self.site}>", "exec"), namespace)  # noqa: S102
        self._fn = namespace["_fk"]  # type: ignore[assignment]

    # ---- evaluate ---------------------------------------------------------------------------

    @property
    def n_variables(self) -> int:
        """Number of input joints."""
        return len(self.variables)

    def position(self, q: np.ndarray) -> np.ndarray:
        """Site position in the world frame, m: ``q`` (n,) -> (3,), or (B, n) -> (B, 3)."""
        Q = np.asarray(q, dtype=float)
        single = Q.ndim == 1
        Q2 = Q[None, :] if single else Q
        if Q2.ndim != 2 or Q2.shape[1] != self.n_variables:
            raise ValueError(f"expected joint vectors of length {self.n_variables}, got shape {Q.shape}")
        w, z = self._fn(Q2, Q2.shape[0])
        cw, cz = self._final
        out = np.empty((Q2.shape[0], 3))
        w = np.asarray(w)
        if np.iscomplexobj(w):
            out[:, 0] = w.real + cw.real
            out[:, 1] = w.imag + cw.imag
        else:
            out[:, 0] = w + cw.real
            out[:, 1] = cw.imag
        out[:, 2] = np.asarray(z).real + cz
        return out[0] if single else out

    def distance_function(self, target: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        """``f(Q) -> ||position(Q) - target||`` (m), (B, n) -> (B,): the IK objective (eq. 17).

        The target is folded into the compiled chain's last translation; this is the fast path.
        """
        tx, ty, tz = (float(v) for v in np.asarray(target, float).reshape(3))
        cw, cz = self._final
        kw = np.array(cw - complex(tx, ty))  # 0-d: see _compile
        kz = np.array(cz - tz)
        fn = self._fn
        hypot, absolute = np.hypot, np.abs

        def distance(Q: np.ndarray) -> np.ndarray:
            w, z = fn(Q, Q.shape[0])
            return hypot(absolute(w + kw), z + kz)

        return distance


def kinematics_for(
    model: mujoco.MjModel,
    site: int,
    joint_ids: Sequence[int],
    *,
    fixed: Mapping[int, float] | None = None,
) -> Kinematics:
    """:class:`Kinematics` of ``site`` with ``joint_ids`` as inputs and ``fixed`` joints held."""
    return Kinematics(model, int(site), tuple(int(j) for j in joint_ids), dict(fixed or {}))


def reach_sphere(
    model: mujoco.MjModel, site: int, *, fixed: Mapping[int, float] | None = None
) -> tuple[np.ndarray, float]:
    """Centre (world, m) and radius (m) of a sphere that contains every reachable site position.

    The centre is the anchor of the deepest chain joint that no earlier joint can move (its anchor
    lies on the axes of all earlier hinges and there is no slide before it): for an arm on a
    column, the shoulder. The radius is the sum of the distances between successive joint anchors
    after it and from the last anchor to the site (constant, whatever the joints do; the triangle
    inequality makes the sphere an upper bound), plus the travel of any slide joint after it.
    """
    fixed = dict(fixed or {})
    _, chain = site_chain(model, site)
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    anchors = [np.array(d.xanchor[cj.joint]) for cj in chain]
    axes = [np.array(d.xaxis[cj.joint]) for cj in chain]
    site_pos = np.array(d.site_xpos[site])
    centre_index = None
    for k in range(len(chain)):
        invariant = True
        for i in range(k):
            prev = chain[i]
            if prev.joint in fixed:
                continue
            if prev.kind == "slide":
                invariant = False
                break
            off = anchors[k] - anchors[i]
            if np.linalg.norm(off - axes[i] * (off @ axes[i])) > 1e-9:
                invariant = False
                break
        if not invariant:
            break
        centre_index = k
    if centre_index is None:  # no joints at all: the site cannot move
        return site_pos, 0.0
    centre = anchors[centre_index]
    points = anchors[centre_index:] + [site_pos]
    radius = float(sum(np.linalg.norm(b - a) for a, b in zip(points[:-1], points[1:], strict=True)))
    for cj in chain[centre_index:]:
        if cj.kind == "slide" and cj.joint not in fixed:
            lo, hi = model.jnt_range[cj.joint] if model.jnt_limited[cj.joint] else (-np.inf, np.inf)
            radius += float(max(abs(lo), abs(hi)))
    return centre, radius


def ee_position_function(robot: Robot, schedules: Sequence[Schedule]) -> Callable[[np.ndarray], np.ndarray] | None:
    """End-effector position (m, world) of a joint vector, for the Cartesian metrics; None when no segment of
    ``schedules`` has a Cartesian target."""
    if all(seg.target is None for s in schedules for seg in s.segments):
        return None
    return kinematics_for(robot.model, robot.end_effector.site, robot.joint_ids).position
