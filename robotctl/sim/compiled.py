"""The plain tick of pd, atanh, asinh and pid in one compiled call per chunk (the C extension ``robotctl.sim._tick``).

A single rollout on the plain route (:meth:`robotctl.sim.engine._Run._plain_route`) of ``pd``, ``atanh``,
``asinh`` (any law whose torque is :meth:`ShapedPD.torque <robotctl.control.regulators.ShapedPD.torque>`) or
``pid`` (:meth:`PID.torque <robotctl.control.pid.PID.torque>`) runs its ticks in ``_tick.c``: the logs, the
encoders, the backward difference, the error, g(q) by the same three MuJoCo calls, the law's arithmetic, the
command's log and ``mj_step``, on the run's own buffers, with no Python in between but a shaped law's shaping
function (numpy's ``arcsinh``, robotctl's clipped ``arctanh``), which is called back as it is. The numbers are
the Python route's to the bit: every other operation is one IEEE-754 double operation per element in the Python
route's order (compiled without fused multiply-adds), and MuJoCo's functions are the ones the bindings call. A
test compares every logged array of both routes for each law, with and without encoders and gravity
compensation. On an engine made with ``kinetic_energy`` the route also logs the arm's kinetic energy at each
tick, which MuJoCo computes in the tick's first physics step (the Lyapunov function's,
:mod:`robotctl.analysis.lyapunov`, the same numbers).

The extension is built when robotctl is installed (``setup.py``; optional: without a C compiler the install
succeeds and every run takes the Python route, with the same numbers, about 1.25 times slower). The
environment variable ``ROBOTCTL_COMPILED_TICK=0`` turns the route off (to compare, or to profile the Python
route).

A MuJoCo *error* (not a warning: its memory arena exhausted, say) is caught as the bindings catch it, by a log
handler of the calling thread only (MuJoCo's ``_mjPRIVATE_setTlsLogHandler``, which the bindings use), and raised
as the bindings' ``mujoco.FatalError`` with their text; the engine then stops the rollout at that tick as on the
Python route (``diverged``, with MuJoCo's message). Where the MuJoCo library lacks that function, runs take the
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

from robotctl.control.pid import PID
from robotctl.control.regulators import ShapedPD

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


def _address(a: np.ndarray) -> int:
    """The address of a contiguous array's first element."""
    if not a.flags.c_contiguous:
        raise ValueError("a compiled tick's buffer must be contiguous")
    return int(a.__array_interface__["data"][0])


class CompiledTicks:
    """The ticks of one run on the compiled route: :meth:`of` makes one where the route applies."""

    def __init__(self, run: _Run) -> None:
        controller, physics, engine = run.controller, run.physics, run.engine
        if isinstance(controller, PID):
            gains, integral, dt = controller.tick_operands()
            law, pair, shaped, self._shape, dt_buffer = LAW_PID, run.ctx.error_and_qdot, None, None, np.array([dt])
        else:
            pair, gains, shaped, self._shape = controller.tick_operands()
            law, integral, dt_buffer = LAW_SHAPED, None, None
        self._pair, self._shaped = pair, pair if shaped is None else shaped
        self._law_arrays = (gains, integral, dt_buffer)  # alive as long as the plan points into them
        m, d = physics.step_args(None, engine.substeps)[:2]
        gravity = run.slots is not None
        if gravity:
            gm, slots = run.slots[0].model, run.slots
        else:
            gm, slots = m, None
        quantum = run.quantum
        per_rad, per_count = quantum if quantum is not None else (run.inv_dt, run.inv_dt)  # (unused when exact)
        measured = run.measured
        energy = physics.step_energy
        self.kinetic = None if energy is None else np.full((run.K + 1, 1), np.nan)
        """The kinetic energy of the true state at every tick, ``(K + 1, 1)`` J, when the physics computes it
        (:attr:`DataPhysics.step_energy <robotctl.sim.physics.DataPhysics.step_energy>`): logged after each
        tick's first physics step, whose forward pass is at the tick's state; the last row is the engine's."""
        words = [
            run.shape[1], engine.substeps, quantum is None, gravity, m._address, d._address, gm._address,
            slots[0].data._address if gravity else 0, slots[1].data._address if gravity else 0,
            _address(slots[0].bias) if gravity else 0, _address(slots[1].bias) if gravity else 0,
            _address(slots[0].g) if gravity else 0, _address(slots[1].g) if gravity else 0,
            _address(measured[0]), _address(measured[1]), _address(physics.q), _address(physics.v),
            _address(run.ctx.tau), _address(run.ref), _address(run.q_true), _address(run.qdot_true),
            _address(run.tau_cmd), _address(per_rad), _address(per_count), _address(run.inv_dt),
            _address(pair), _address(gains), 0 if shaped is None else _address(shaped),
            *mujoco_functions()[: len(FUNCTIONS)],
            0 if self.kinetic is None else _address(self.kinetic), 0 if energy is None else _address(energy),
            law, 0 if integral is None else _address(integral), 0 if dt_buffer is None else _address(dt_buffer),
            *mujoco_functions()[len(FUNCTIONS) :], 0,
        ]  # fmt: skip
        self.plan = np.array(words, dtype=np.int64)
        """The C side's words (``_tick.c``'s ``enum Word``); the run holds every buffer they point into."""
        self._run = run  # keeps the buffers alive as long as the plan

    @classmethod
    def of(cls, run: _Run) -> CompiledTicks | None:
        """The compiled ticks of ``run`` (already on the plain route), or None where the route does not apply."""
        controller = run.controller
        if not available() or type(controller).torque not in (ShapedPD.torque, PID.torque):
            return None
        if controller.gravity_compensation != (run.slots is not None):
            return None
        try:
            return cls(run)
        except ValueError:  # a buffer that is not contiguous: the Python route
            return None

    def __call__(self, start: int, stop: int) -> int:
        """Ticks ``[start, stop)``; returns the first tick not finished (``stop`` unless Ctrl-C came). A MuJoCo
        error stops the rollout in its tick (:meth:`~robotctl.sim.engine._Run.mujoco_failed`)."""
        try:
            return _tick.ticks(self.plan, start, stop, self._shape, self._pair, self._shaped, mujoco.FatalError)
        except KeyboardInterrupt:
            return int(self.plan[-1])
        except mujoco.FatalError as error:
            self._run.mujoco_failed(start, int(self.plan[-1]), {0: str(error)})
            return stop
