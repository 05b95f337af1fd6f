"""The tick of pd, atanh, asinh and pid, one compiled call per chunk of ticks (the C extension ``robotctl.sim._tick``).

A run without the tick's seams (:meth:`robotctl.sim.engine._Run._seamless`: no noise, delay, moving reference,
dynamics or task-space context) of ``pd``, ``atanh``, ``asinh`` (any law whose torque is :meth:`ShapedPD.torque
<robotctl.control.regulators.ShapedPD.torque>`) or ``pid`` (:meth:`PID.torque <robotctl.control.pid.PID.torque>`)
runs its ticks in ``_tick.c``: the logs, the encoders, the backward difference, the error, g(q) by the three MuJoCo
calls of one rollout's evaluator, the law's arithmetic, the command's log and the physics step, on the run's own
buffers, with no Python in between but a shaped law's shaping function (numpy's ``arcsinh``, robotctl's clipped
``arctanh``), called back as it is, and a batch's own step. One rollout (B = 1) is stepped by ``mj_step`` from C;
B rollouts by their :class:`mujoco.batch.Batch` on one thread, called once a tick (a batch on several threads keeps
the Python route). The numbers are the Python route's to the bit: every other operation is one IEEE-754 double
operation per element in the Python route's order (compiled without fused multiply-adds), MuJoCo's functions are
the ones the bindings call, and a rollout's g(q) by the three calls is the batch evaluator's to the bit. Tests
compare every logged array of both routes for each law, with and without encoders and gravity compensation, for
one rollout and for a batch with gains and models of their own, diverging, interrupted and stopped by MuJoCo. On an
engine made with ``kinetic_energy`` the route also logs the arm's kinetic energy at each tick, which MuJoCo
computes in the tick's first physics step (one rollout) or the batch computes as it steps (the Lyapunov
function's, :mod:`robotctl.analysis.lyapunov`, the same numbers).

The extension is built when robotctl is installed (``setup.py``; optional: without a C compiler the install
succeeds and every run takes the Python route, with the same numbers, about 1.25 times slower). The
environment variable ``ROBOTCTL_COMPILED_TICK=0`` turns the route off (to compare, or to profile the Python
route).

A MuJoCo *error* (not a warning: its memory arena exhausted, say) is caught as the bindings catch it, by a log
handler of the calling thread only (MuJoCo's ``_mjPRIVATE_setTlsLogHandler``, which the bindings use), and raised
as the bindings' ``mujoco.FatalError`` with their text; the engine then stops the rollout at that tick as on the
Python route (``diverged``, with MuJoCo's message; in a batch's step, the batch's own
``mujoco.batch.SimulationError`` names the rollouts). Where the MuJoCo library lacks that function, runs take the
Python route.
"""

from __future__ import annotations

import ctypes
import functools
import os
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from mujoco.batch import SimulationError

from robotctl.control.pid import PID
from robotctl.control.regulators import ShapedPD
from robotctl.sim.physics import BatchPhysics

if TYPE_CHECKING:
    from robotctl.sim.engine import _Run

try:
    from robotctl.sim import _tick
except ImportError:  # built without a C compiler: the Python route
    _tick = None

SWITCH = "ROBOTCTL_COMPILED_TICK"
"""Environment variable: ``0`` turns the compiled route off."""

_LIBRARIES = ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll")

LAW_SHAPED, LAW_PID = 0, 1
"""The laws the compiled tick computes (``_tick.c``'s ``enum Law``): :meth:`ShapedPD.torque
<robotctl.control.regulators.ShapedPD.torque>` and :meth:`PID.torque <robotctl.control.pid.PID.torque>`."""


FUNCTIONS = ("mj_step", "mj_kinematics", "mj_comPos", "mj_rne")
"""The MuJoCo functions the compiled tick calls, in the order of its plan's words."""

LOG_HANDLERS = ("_mjPRIVATE_setTlsLogHandler", "_mjPRIVATE_getGlobalLogHandler")
"""MuJoCo's functions by which the compiled tick catches MuJoCo's errors, as the bindings do (``errors.h``)."""


@functools.cache
def mujoco_functions() -> tuple[int, ...] | None:
    """Addresses of :data:`FUNCTIONS` and :data:`LOG_HANDLERS` in the MuJoCo library the bindings loaded; None when
    the library is not found beside them or lacks one of them."""
    folder = Path(mujoco.__file__).parent
    found = next((p for pattern in _LIBRARIES for p in sorted(folder.glob(pattern))), None)
    if found is None:
        return None
    library = ctypes.CDLL(str(found))
    try:
        return tuple(ctypes.cast(getattr(library, name), ctypes.c_void_p).value for name in FUNCTIONS + LOG_HANDLERS)
    except AttributeError:  # a MuJoCo without one of them
        return None


def available() -> bool:
    """Whether runs may take the compiled route: the extension is built, MuJoCo's library is found, and
    :data:`SWITCH` does not turn it off."""
    return _tick is not None and os.environ.get(SWITCH, "1") != "0" and mujoco_functions() is not None


def _address(a: np.ndarray | None) -> int:
    """The address of a contiguous array's first element (0 for None)."""
    if a is None:
        return 0
    if not a.flags.c_contiguous:
        raise ValueError("a compiled tick's buffer must be contiguous")
    return int(a.__array_interface__["data"][0])


def _rows(a: np.ndarray) -> tuple[int, int]:
    """(address, doubles from one row to the next) of a ``(B, ...)`` float64 array whose rows are contiguous."""
    if a.dtype != np.float64 or (a.ndim > 1 and a.strides[-1] != 8) or a.strides[0] % 8:
        raise ValueError("a compiled tick's rows must be contiguous doubles")
    return int(a.__array_interface__["data"][0]), a.strides[0] // 8


class CompiledTicks:
    """The ticks of one run on the compiled route: :meth:`of` makes one where the route applies.

    One rollout (:class:`~robotctl.sim.physics.DataPhysics`) is stepped by MuJoCo's ``mj_step`` in the C loop and
    its g(q) evaluated on the run's two alternating :class:`~robotctl.sim.physics.Gravity` slots, as on the Python
    plain route; B rollouts (:class:`~robotctl.sim.physics.BatchPhysics`) are stepped by the batch's own ``step``,
    called from the C loop once a tick as the Python route calls it, and each rollout's g(q) evaluated by the same
    three MuJoCo calls on an ``MjData`` of its own (:meth:`Engine.gravity_rows
    <robotctl.sim.engine.Engine.gravity_rows>`), which give the batch evaluator's numbers to the bit.
    """

    def __init__(self, run: _Run) -> None:
        controller, physics, engine = run.controller, run.physics, run.engine
        B, n = run.shape
        self.batch = B > 1
        if isinstance(controller, PID):
            gains, integral, dt = controller.tick_operands()
            law, pair, shaped, self._shape, dt_buffer = LAW_PID, run.ctx.error_and_qdot, None, None, np.array([dt])
        else:
            pair, gains, shaped, self._shape = controller.tick_operands()
            law, integral, dt_buffer = LAW_SHAPED, None, None
        self._pair, self._shaped = pair, pair if shaped is None else shaped
        gravity = run.slots is not None
        quantum = run.quantum
        per_rad, per_count = quantum if quantum is not None else (None, None)
        q_rows, q_stride = _rows(physics.q)
        v_rows, v_stride = _rows(physics.v)
        if self.batch and v_stride != q_stride:
            raise ValueError("positions and velocities of other strides")
        self.kinetic: np.ndarray | None = None
        """One rollout: the kinetic energy of the true state at every tick, ``(K + 1, 1)`` J, when the physics computes
        it (:attr:`DataPhysics.step_energy <robotctl.sim.physics.DataPhysics.step_energy>`): logged after each tick's
        first physics step, whose forward pass is at the tick's state; the last row is the engine's. (B rollouts log
        theirs into the run's own log, from :attr:`Physics.energy <robotctl.sim.physics.Physics.energy>`.)"""
        grows = gbuf = None
        energy, e_stride = 0, 0
        if self.batch:
            m = d = None
            self._step, self._substeps = physics.step, engine.substeps
            if gravity:
                rows = engine.gravity_rows()
                if any(r.data is None for r in rows):
                    raise ValueError("g(q) without an MjData")
                grows = np.array(
                    [[r.data._address for r in rows], [_address(r.q) for r in rows],
                     [_address(r.bias) for r in rows], [_address(r.g) for r in rows]], dtype=np.int64,
                )  # fmt: skip
                gbuf = np.zeros(run.shape)
            gm = engine.robot.model
            if physics.energy is not None:
                energy, e_stride = _rows(physics.energy)
        else:
            self._step = self._substeps = None
            m, d = physics.step_args(None, engine.substeps)[:2]
            gm = run.slots[0].model if gravity else m
            if physics.step_energy is not None:
                energy = _address(physics.step_energy)
                self.kinetic = np.full((run.K + 1, 1), np.nan)
        kinetic = self.kinetic if not self.batch else run.kinetic
        slots = run.slots if gravity and not self.batch else None
        words = [
            n, B, self.batch, engine.substeps, quantum is None, gravity,
            0 if m is None else m._address, 0 if d is None else d._address, gm._address,
            slots[0].data._address if slots else 0, slots[1].data._address if slots else 0,
            _address(slots[0].bias) if slots else 0, _address(slots[1].bias) if slots else 0,
            _address(slots[0].g) if slots else 0, _address(slots[1].g) if slots else 0,
            _address(grows), _address(gbuf), int(run.active.__array_interface__["data"][0]),
            _address(run.measured[0]), _address(run.measured[1]), q_rows, v_rows, q_stride,
            _address(run.ctx.tau), *((0, 0) if run.direct_ctrl else _rows(physics.ctrl)),
            _address(run.ref), _address(run.q_true), _address(run.qdot_true), _address(run.tau_cmd),
            _address(per_rad), _address(per_count), _address(run.inv_dt),
            _address(pair), _address(gains), _address(shaped), *mujoco_functions()[: len(FUNCTIONS)],
            _address(kinetic), energy, e_stride, law, _address(integral), _address(dt_buffer),
            *mujoco_functions()[len(FUNCTIONS) :], 0,
        ]  # fmt: skip
        self.plan = np.array(words, dtype=np.int64)
        """The C side's words (``_tick.c``'s ``enum Word``); the run holds every buffer they point into."""
        self._arrays = (gains, integral, dt_buffer, grows, gbuf)  # alive as long as the plan points into them
        self._run = run

    @classmethod
    def of(cls, run: _Run) -> CompiledTicks | None:
        """The compiled ticks of ``run`` (on a route without seams, :meth:`~robotctl.sim.engine._Run._seamless`), or
        None where the compiled route does not apply."""
        controller, physics = run.controller, run.physics
        if not available() or type(controller).torque not in (ShapedPD.torque, PID.torque):
            return None
        if controller.gravity_compensation != (run.slots is not None):
            return None
        if run.shape[0] == 1 and not run.plain:
            return None
        if run.shape[0] > 1 and not (isinstance(physics, BatchPhysics) and physics.batch.nthread == 1):
            return None  # a batch stepped on several threads keeps them
        try:
            return cls(run)
        except ValueError:  # a buffer that is not contiguous: the Python route
            return None

    def __call__(self, start: int, stop: int) -> int:
        """Ticks ``[start, stop)``; returns the first tick not finished (``stop`` unless Ctrl-C came). A MuJoCo
        error stops the rollouts it hit in its tick (:meth:`~robotctl.sim.engine._Run.mujoco_failed`); the others
        go on."""
        run, k = self._run, start
        while True:
            step_args = None if self._step is None else run.physics.step_args(run.ids, self._substeps)
            try:
                return _tick.ticks(
                    self.plan, k, stop, self._shape, self._pair, self._shaped, mujoco.FatalError, self._step, step_args
                )
            except KeyboardInterrupt:
                return int(self.plan[-1])
            except mujoco.FatalError as error:  # in the tick's own MuJoCo calls: every running rollout stops
                run.mujoco_failed(start, int(self.plan[-1]), run.failing(error))
                return stop
            except SimulationError as error:  # in the batch's step: the rollouts it names stop, the others ran it
                k = int(self.plan[-1])
                run.mujoco_failed(start, k, run.failing(error, stepping=True))
                if not run.active.any():
                    return stop
                k += 1
