"""The MuJoCo side of the engine: B integration states of the arm, and g(q) of the nominal model.

:class:`Physics` holds B >= 1 simulations on :class:`mujoco.batch.Batch` (MuJoCo >= 4.0), one
integration-state row each, stepped with the GIL released and bit-identical to one ``MjData`` per
simulation at any thread count. Every simulation may run on a model of its own (``models``, as
compiled from one ``mujoco.MjSpec`` with different parameters: payloads, friction, masses), while
the controller's gravity compensation keeps the nominal model (:class:`Gravity`), so that model
error is real.

:class:`Gravity` computes g(q) at the measured positions: the model's generalised gravity force
at zero velocity (recursive Newton-Euler without inertial terms, not ``qfrc_bias`` at the true
velocity, which also holds Coriolis terms). One rollout uses an ``MjData`` and three MuJoCo calls
(``mj_kinematics``, ``mj_comPos``, ``mj_rne``: 1.1 us on the 3-DOF arm); a batch uses a second
:class:`~mujoco.batch.Batch` of the model with constraints, passive forces, actuation and sensors
disabled (they do not enter g), forwarded to the velocity stage, where ``qfrc_bias`` at zero
velocity is exactly g. Both give the same numbers to the bit.

:class:`Dynamics` computes, for controllers that ask (:attr:`~robotctl.control.Controller.needs`),
the nominal model's mass matrix M(q) and bias forces C(q, qdot) qdot + g(q) at the measured
positions and estimated velocities, on the same reduced model: one ``MjData`` forwarded by
``mj_fwdPosition`` (and ``mj_fwdVelocity`` for the bias) for one rollout, a batch forwarded to
the position (velocity) stage for more. M comes out of MuJoCo's sparse ``M`` by the index map
``mj_fullM`` itself makes of it (:func:`dense_index`), so both paths give the same numbers.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from robotctl.robot import Robot

NWARN = int(mujoco.mjtWarning.mjNWARNING)
_STAGE_NONE = int(mujoco.mjtStage.mjSTAGE_NONE)
_STAGE_VEL = int(mujoco.mjtStage.mjSTAGE_VEL)
_INTEGRATION = int(mujoco.mjtState.mjSTATE_INTEGRATION)
_NOT_IN_GRAVITY = (
    mujoco.mjtDisableBit.mjDSBL_CONSTRAINT,
    mujoco.mjtDisableBit.mjDSBL_SPRING,
    mujoco.mjtDisableBit.mjDSBL_DAMPER,
    mujoco.mjtDisableBit.mjDSBL_ACTUATION,
    mujoco.mjtDisableBit.mjDSBL_SENSOR,
)
"""Pipeline parts that do not enter g(q), M(q) or the bias forces: their evaluators skip them."""
_STAGE_POS = int(mujoco.mjtStage.mjSTAGE_POS)


def reduced_model(m: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``m`` with the pipeline parts of :data:`_NOT_IN_GRAVITY` disabled."""
    reduced = copy.deepcopy(m)
    for bit in _NOT_IN_GRAVITY:
        reduced.opt.disableflags |= int(bit)
    return reduced


def energy_model(m: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``m`` with MuJoCo's energy computation enabled (``mjENBL_ENERGY``: no other number changes)."""
    energy = copy.deepcopy(m)
    energy.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    return energy


def warning_names(raised: np.ndarray) -> list[str]:
    """Names of the MuJoCo warnings whose counter is positive in ``raised`` (``(NWARN,)``)."""
    return [mujoco.mjtWarning(w).name for w in range(NWARN) if raised[w] > 0]


class Physics:
    """B simulations of the robot, seen through live ``(B, n)`` arrays of its joints and actuators.

    ``q``, ``v`` and ``ctrl`` are live views of the controlled joints' positions and velocities and
    the actuators' controls when the joints (actuators) are contiguous in ``qpos`` and ``qvel``
    (``ctrl``), as in every model robotctl ships; otherwise they are None, :meth:`positions` and
    :meth:`velocities` gather and :meth:`actuate` scatters.
    ``step(*step_args(ids, substeps))`` advances the rollouts ``ids`` (None: all) by ``substeps``
    physics steps: one call with no Python in between, whichever backend.
    """

    step: Callable[..., object]
    energy: np.ndarray | None = None
    """The kinetic energy of every simulation at its current state, ``(B,)`` J (a live view), when the physics
    computes it as it steps (:class:`BatchPhysics` with ``kinetic_energy``); None otherwise."""
    step_energy: np.ndarray | None = None
    """The energy of the state the last physics step started from (:class:`DataPhysics` with ``kinetic_energy``)."""

    def __init__(self, robot: Robot, size: int, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray) -> None:
        self.robot, self.size = robot, size
        qi, di, ai = robot.qpos_index, robot.dof_index, robot.actuator_index
        self._qpos, self._qvel, self._ctrl_all = qpos, qvel, ctrl
        self.q = qpos[:, qi] if isinstance(qi, slice) else None
        self.v = qvel[:, di] if isinstance(di, slice) else None
        self.ctrl = ctrl[:, ai] if isinstance(ai, slice) else None

    def model(self, i: int) -> mujoco.MjModel:
        """The model simulation ``i`` runs on."""
        return self.robot.model

    def start(self, q0: np.ndarray) -> None:
        """Reset every simulation to the model's defaults with the controlled joints at ``q0``.

        ``q0`` is ``(n,)`` or ``(B, n)``, rad. Forwarded once (as ``mj_forward`` before a loop), so
        warnings raised here are the baseline of :meth:`warnings`.
        """
        raise NotImplementedError

    def step_args(self, ids: np.ndarray | None, substeps: int) -> tuple[object, ...]:
        """The arguments of :attr:`step` that advance the rollouts ``ids`` by ``substeps`` physics steps."""
        raise NotImplementedError

    def warnings(self) -> np.ndarray:
        """Warning counters so far, ``(B, NWARN)`` int (a copy)."""
        raise NotImplementedError

    def state(self) -> np.ndarray:
        """Integration states, ``(B, nstate)`` (a copy): what :meth:`replay` starts from."""
        raise NotImplementedError

    def positions(self) -> np.ndarray:
        """Controlled joints' positions, ``(B, n)`` rad: the live view, or a gathered copy."""
        return self.q if self.q is not None else self._qpos[:, self.robot.qpos_index]

    def velocities(self) -> np.ndarray:
        """Controlled joints' velocities, ``(B, n)`` rad/s: the live view, or a gathered copy."""
        return self.v if self.v is not None else self._qvel[:, self.robot.dof_index]

    def actuate(self, tau: np.ndarray) -> None:
        """Write ``tau`` (``(B, n)``) to the controls of the robot's actuators."""
        self._ctrl_all[:, self.robot.actuator_index] = tau

    def replay(self, i: int, state: np.ndarray, controls: np.ndarray, substeps: int) -> tuple[int, np.ndarray] | None:
        """Re-run simulation ``i`` from ``state`` under ``controls`` (``(ticks, n)`` Nm, one row a tick,
        clamped by MuJoCo as in the run).

        Returns the first tick after whose physics steps a MuJoCo warning had been raised, with the
        warning counters then (``(NWARN,)``), or None. The physics is bit-identical to the run's, so
        the tick is exactly where the run failed.
        """
        m = self.model(i)
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, state, _INTEGRATION)
        ai = self.robot.actuator_index
        for tick, tau in enumerate(controls):
            d.ctrl[ai] = tau
            mujoco.mj_step(m, d, substeps)
            if d.warning.number.any():
                return tick, d.warning.number.copy()
        return None


class DataPhysics(Physics):
    """One simulation on one ``MjData`` (B = 1): ``mj_step(m, d, substeps)``, no batch overhead.

    ``kinetic_energy``: the simulation runs on a copy of the model with MuJoCo's energy enabled (which changes no
    other number), so that each ``mj_step`` leaves in :attr:`step_energy` the energy of the state it started
    from: the engine's compiled tick logs it after a tick's first physics step (:mod:`robotctl.sim.compiled`), and
    :meth:`kinetic_energy_now` gives the current state's.
    """

    def __init__(self, robot: Robot, model: mujoco.MjModel | None = None, *, kinetic_energy: bool = False) -> None:
        self._m = robot.model if model is None else model
        if kinetic_energy:
            self._m = energy_model(self._m)
        self._d = mujoco.MjData(self._m)
        super().__init__(robot, 1, self._d.qpos[None, :], self._d.qvel[None, :], self._d.ctrl[None, :])
        self.step = mujoco.mj_step
        self._state = np.empty((1, mujoco.mj_stateSize(self._m, _INTEGRATION)))
        self.step_energy = self._d.energy if kinetic_energy else None
        """``(2,)`` J, potential then kinetic, of the state the last ``mj_step`` started from (a live view of the
        ``MjData``'s); None without ``kinetic_energy``."""

    def kinetic_energy_now(self) -> float:
        """The kinetic energy (J) of the current state, as the next ``mj_step`` will compute it (``mj_fwdPosition``
        and ``mj_energyVel`` on a scratch ``MjData`` holding the state)."""
        scratch = mujoco.MjData(self._m)
        mujoco.mj_getState(self._m, self._d, self._state[0], _INTEGRATION)
        mujoco.mj_setState(self._m, scratch, self._state[0], _INTEGRATION)
        mujoco.mj_fwdPosition(self._m, scratch)
        mujoco.mj_energyVel(self._m, scratch)
        return float(scratch.energy[1])

    def model(self, i: int) -> mujoco.MjModel:
        return self._m

    def start(self, q0: np.ndarray) -> None:
        mujoco.mj_resetData(self._m, self._d)
        self._qpos[:, self.robot.qpos_index] = q0
        mujoco.mj_forward(self._m, self._d)

    def step_args(self, ids: np.ndarray | None, substeps: int) -> tuple[object, ...]:
        return self._m, self._d, substeps

    def warnings(self) -> np.ndarray:
        return self._d.warning.number[None, :].copy()

    def state(self) -> np.ndarray:
        mujoco.mj_getState(self._m, self._d, self._state[0], _INTEGRATION)
        return self._state.copy()


class BatchPhysics(Physics):
    """B simulations on :class:`mujoco.batch.Batch`, ``threads`` stepping them, each on ``models[i]`` if given.

    ``kinetic_energy``: MuJoCo's ``mj_energyVel`` of every simulation at each new state, read from
    :attr:`~Physics.energy`. The batch then runs on copies of the models with energy enabled (which
    changes no other number), keeps one ``MjData`` per simulation and computes the position and
    velocity stages at the state each step ends in, which the next step starts from instead of
    computing them again: the energy costs the one ``mj_energyVel`` call, against a batch forward of
    its own per tick (:func:`robotctl.analysis.lyapunov.rollout_kinetic_energy`, the same numbers).
    """

    def __init__(
        self,
        robot: Robot,
        size: int,
        *,
        threads: int = 1,
        models: Sequence[mujoco.MjModel] | None = None,
        kinetic_energy: bool = False,
    ) -> None:
        self._models = list(models) if models is not None else None
        simulated = self._models or [robot.model]
        if kinetic_energy:
            simulated = [energy_model(m) for m in simulated]
        self.batch = mjbatch.Batch(simulated[0], size, max(1, min(threads, size)), kinetic_energy)
        if self._models is not None:
            self.batch.set_models(simulated)
        super().__init__(robot, size, self.batch.bind("qpos"), self.batch.bind("qvel"), self.batch.bind("ctrl"))
        self.step = self.batch.step
        self._stage = _STAGE_VEL if kinetic_energy else _STAGE_NONE
        self.energy = self.batch.bind("energy")[:, 1] if kinetic_energy else None
        self._warning = self.batch.warning  # (B, NWARN, 2): lastinfo, number

    def model(self, i: int) -> mujoco.MjModel:
        return self.robot.model if self._models is None else self._models[i]

    def start(self, q0: np.ndarray) -> None:
        self.batch.reset(stage=_STAGE_NONE)
        self._qpos[:, self.robot.qpos_index] = q0
        self.batch.forward()

    def step_args(self, ids: np.ndarray | None, substeps: int) -> tuple[object, ...]:
        return ids, substeps, self._stage

    def warnings(self) -> np.ndarray:
        return self._warning[:, :, 1].copy()

    def error(self, i: int) -> str:
        """MuJoCo's message of the error simulation ``i`` raised in the last call (``mujoco.batch.SimulationError``)."""
        return str(self.batch.error(i))

    def state(self) -> np.ndarray:
        return self.batch.state.copy()


def make_physics(
    robot: Robot,
    size: int,
    *,
    threads: int = 1,
    models: Sequence[mujoco.MjModel] | None = None,
    kinetic_energy: bool = False,
) -> Physics:
    """One ``MjData`` for a single rollout, a :class:`~mujoco.batch.Batch` for more (bit-identical numbers).

    ``kinetic_energy`` asks a batch to compute :attr:`Physics.energy` as it steps, and a single rollout to compute
    :attr:`DataPhysics.step_energy`, when the controlled joints are the whole of ``qpos`` and ``qvel``: only then is
    the energy of the state the controlled joints' (what :mod:`robotctl.analysis.lyapunov` computes from their logs),
    so that a rollout's numbers do not depend on the size of its batch.
    """
    kinetic_energy = kinetic_energy and robot.model.nq == robot.model.nv == robot.n_joints
    if size == 1:
        return DataPhysics(robot, None if models is None else models[0], kinetic_energy=kinetic_energy)
    return BatchPhysics(robot, size, threads=threads, models=models, kinetic_energy=kinetic_energy)


class Gravity:
    """g(q) of the robot's (nominal) model for B rollouts, at positions written into :attr:`q`.

    Write measured positions into ``q`` (``(B, n)``, rad), call ``compute(ids)`` (``ids``: the
    rollouts to update, None for all), read ``g`` (``(B, n)``, Nm). ``q`` and ``g`` are live arrays
    of MuJoCo's own memory where the joints are contiguous, so nothing is copied in between.
    """

    def __init__(self, robot: Robot, size: int) -> None:
        m, qi, di = robot.model, robot.qpos_index, robot.dof_index
        self.model, self.data, self.bias = m, None, None
        """The one ``MjData`` and its bias buffer (``(nv,)``) of the three-call route, for a caller that makes those
        calls itself (``mj_kinematics``, ``mj_comPos``, ``mj_rne(model, data, 0, bias)``); None otherwise."""
        if not (isinstance(qi, slice) and isinstance(di, slice)):
            self.q, self.g = np.zeros((size, robot.n_joints)), np.zeros((size, robot.n_joints))

            def compute(ids: np.ndarray | None) -> None:
                self.g[...] = robot.gravity_torque(self.q)

        elif size == 1:  # one MjData, three MuJoCo calls: 1.1 us on the 3-DOF arm
            d, bias = mujoco.MjData(m), np.zeros(m.nv)
            self.q, self.g, self.data, self.bias = d.qpos[None, qi], bias[None, di], d, bias
            kinematics, com_pos, rne = mujoco.mj_kinematics, mujoco.mj_comPos, mujoco.mj_rne

            def compute(ids: np.ndarray | None) -> None:
                kinematics(m, d)
                com_pos(m, d)
                rne(m, d, 0, bias)

        else:
            gm = reduced_model(m)
            # on the calling thread only: a thread pool beside the physics one costs more than g(q)
            batch = mjbatch.Batch(gm, size, 1)
            batch.reset(stage=_STAGE_NONE)
            self.q, self.g = batch.bind("qpos")[:, qi], batch.bind("qfrc_bias")[:, di]
            forward = batch.forward

            def compute(ids: np.ndarray | None) -> None:
                forward(ids, _STAGE_VEL)

        self.compute = compute


def dense_index(m: mujoco.MjModel, dofs: np.ndarray) -> np.ndarray:
    """Where each entry of the dense mass matrix of ``dofs`` lies in MuJoCo's sparse ``M``, ``(n, n)`` int.

    ``mj_fullM`` itself writes the map: run on a sparse matrix holding 1..nM, the dense matrix holds
    each entry's position plus one (0 where the matrix is structurally zero: index 0 of
    ``[0, *M]``). Gathering ``[0, *M]`` at the map is then ``mj_fullM`` restricted to ``dofs``.
    """
    d = mujoco.MjData(m)
    d.M[:] = np.arange(1, m.nM + 1)
    dense = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, dense)
    return dense[np.ix_(dofs, dofs)].astype(int)


class Dynamics:
    """M(q) and the bias forces b(q, qdot) of the robot's nominal model for B rollouts.

    Write measured positions into :attr:`q` and velocities into :attr:`v` (``(B, n)``), call
    ``compute(ids)`` (None: every rollout), read :attr:`mass_matrix` (``(B, n, n)``, kg m^2,
    armature included) and :attr:`bias` (``(B, n)``, Nm, MuJoCo's ``qfrc_bias``: Coriolis,
    centrifugal and gravity). ``bias=False`` skips the velocity stage (:attr:`bias` then stays zero).
    """

    def __init__(self, robot: Robot, size: int, *, bias: bool = True) -> None:
        m, n = reduced_model(robot.model), robot.n_joints
        dofs = np.asarray(robot.dof_adr)
        index = dense_index(m, dofs)
        self.q, self.v = np.zeros((size, n)), np.zeros((size, n))
        self.mass_matrix, self.bias = np.zeros((size, n, n)), np.zeros((size, n))
        padded = np.zeros((size, m.nM + 1))  # [0, *M] per rollout
        qi, di = robot.qpos_index, robot.dof_index  # slices where contiguous (cheaper to index with)
        if size == 1:
            d = mujoco.MjData(m)
            qpos, qvel, sparse, qfrc_bias = d.qpos[None], d.qvel[None], d.M[None], d.qfrc_bias[None]
            position, velocity = mujoco.mj_fwdPosition, mujoco.mj_fwdVelocity

            def forward(ids: np.ndarray | None) -> None:
                position(m, d)
                if bias:
                    velocity(m, d)

        else:
            batch = mjbatch.Batch(m, size, 1)  # the calling thread, as g(q)'s batch
            batch.reset(stage=_STAGE_NONE)
            qpos, qvel, sparse, qfrc_bias = (batch.bind(f) for f in ("qpos", "qvel", "M", "qfrc_bias"))
            stage, batch_forward = (_STAGE_VEL if bias else _STAGE_POS), batch.forward

            def forward(ids: np.ndarray | None) -> None:
                batch_forward(ids, stage)

        def compute(ids: np.ndarray | None) -> None:
            qpos[:, qi] = self.q
            qvel[:, di] = self.v
            forward(ids)
            padded[:, 1:] = sparse
            np.take(padded, index, axis=1, out=self.mass_matrix)
            if bias:
                self.bias[...] = qfrc_bias[:, di]

        self.compute = compute
