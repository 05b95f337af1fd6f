"""What a compiled tick would give, and what stands in its way: numba (not a dependency of robotctl) against the engine.

The tick of a shaped regulator with gravity compensation (pd, asinh, atanh of configs/<law>.yaml, B = 1, on
reyes_3dof, whose controlled joints lead qpos and qvel) compiled whole with numba: the encoders, the backward
difference, the error, g(q) at the measured position (``mj_kinematics``, ``mj_comPos``, ``mj_rne``) and
``mj_step`` called as MuJoCo's C functions (ctypes), the law and the logs, one call per chunk of ticks. Printed:

- the cost of numba in a ``robotctl run`` process: its import, and the compilation of the tick on its
  first call;
- per law, whether the compiled run's logs are the engine's to the bit (numba's arcsinh and arctanh are the
  C library's; numpy's may be its own SIMD code), and how many of a million arguments the two functions
  give differently, by how many ulps;
- per law, the thread CPU time of the engine, the compiled tick and the replays of ``sim_speed.py``
  (interleaved; fastest and median ratios to ``replay``).

    pip install numba && python benchmarks/compiled_tick.py [--repeats 15]
"""

from __future__ import annotations

import argparse
import ctypes
import statistics
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
from sim_speed import replays

from robotctl.build import build
from robotctl.control.regulators import ATANH_LIMIT
from robotctl.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SHAPES = {"pd": 0, "asinh": 1, "atanh": 2}
"""The law of each config, as the compiled tick's switch: identity, arcsinh, clipped arctanh."""
CHUNK = 400


def mujoco_functions() -> tuple[object, ...]:
    """``mj_step``, ``mj_kinematics``, ``mj_comPos``, ``mj_rne`` of the MuJoCo library the bindings load."""
    library = next(Path(mujoco.__file__).parent.glob("libmujoco.so*"))
    lib, u64 = ctypes.CDLL(str(library)), ctypes.c_uint64
    signatures = {"mj_step": [u64, u64], "mj_kinematics": [u64, u64], "mj_comPos": [u64, u64]}
    signatures["mj_rne"] = [u64, u64, ctypes.c_int, u64]
    for name, args in signatures.items():
        getattr(lib, name).argtypes, getattr(lib, name).restype = args, None
    return tuple(getattr(lib, name) for name in signatures)


def compile_tick(numba: object) -> object:
    """The chunk of ticks ``[start, stop)`` as one numba function (the engine's operations, in its order)."""
    step, kinematics, com_pos, rne = mujoco_functions()

    @numba.njit(cache=False)  # type: ignore[attr-defined]
    def ticks(start, stop, shape, m, d, gd, gq, g, qpos, qvel, ctrl, ref, q_log, v_log, tau_log, measured,
              per_rad, per_count, inv_dt, kp, minus_kv, substeps, limit):  # fmt: skip
        n = ref.shape[1]
        pair = np.empty(2 * n)
        for k in range(start, stop):
            now = k % 2
            for j in range(n):
                q_log[k, j], v_log[k, j] = qpos[j], qvel[j]
                measured[now, j] = np.rint(qpos[j] * per_rad[j]) * per_count[j]
                pair[j] = ref[k, j] - measured[now, j]
                pair[n + j] = (measured[now, j] - measured[1 - now, j]) * inv_dt[j]
                gq[j] = measured[now, j]
            kinematics(m, gd)
            com_pos(m, gd)
            rne(m, gd, 0, g.ctypes.data)
            for i in range(2 * n):
                if shape == 1:
                    pair[i] = np.arcsinh(pair[i])
                elif shape == 2:
                    pair[i] = np.arctanh(min(max(pair[i], -limit), limit))
            for j in range(n):
                tau = kp[j] * pair[j] + minus_kv[j] * pair[n + j]
                tau = tau + g[j]
                ctrl[j], tau_log[k, j] = tau, tau
            for _ in range(substeps):
                step(m, d)
        return stop

    return ticks


def compiled_run(ticks: object, exp: object, controller: object, shape: int) -> tuple[np.ndarray, ...]:
    """One run through ``ticks``: the logged true positions, velocities and torques, ``(K, n)`` each."""
    robot, dt = exp.robot, exp.control_dt
    m, n = robot.model, robot.n_joints
    d, gd, g = mujoco.MjData(m), mujoco.MjData(m), np.zeros(m.nv)
    ref = np.ascontiguousarray(exp.schedule.reference(dt))
    K = ref.shape[0] - 1
    d.qpos[robot.qpos_index] = exp.schedule.q0
    mujoco.mj_forward(m, d)
    logs = [np.full((K + 1, n), np.nan) for _ in range(3)]
    per_rad = robot.encoder_counts / (2.0 * np.pi)
    per_count = 2.0 * np.pi / robot.encoder_counts
    measured = np.zeros((2, n))
    measured[1] = np.rint(d.qpos[:n] * per_rad) * per_count  # tick 0's previous measurement is its own
    gains = controller.gains["kp"].astype(float), -controller.gains["kv"].astype(float)
    substeps = round(dt / m.opt.timestep)
    for start in range(0, K, CHUNK):
        ticks(start, min(start + CHUNK, K), shape, m._address, d._address, gd._address, gd.qpos, g,  # type: ignore[operator]
              d.qpos, d.qvel, d.ctrl, ref, *logs, measured, per_rad, per_count, np.full(n, 1.0 / dt), *gains,
              substeps, ATANH_LIMIT)  # fmt: skip
    return tuple(log[:K] for log in logs)


def ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """How many representable doubles lie between ``a`` and ``b``, elementwise."""
    ia, ib = a.view(np.int64), b.view(np.int64)
    ia = np.where(ia < 0, np.iinfo(np.int64).min - ia, ia)
    ib = np.where(ib < 0, np.iinfo(np.int64).min - ib, ib)
    return np.abs(ia - ib)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    t0 = time.perf_counter()
    try:
        import numba
    except ImportError:
        sys.exit("numba is not installed (pip install numba): robotctl does not depend on it")
    print(f"numba {numba.__version__}: import {(time.perf_counter() - t0) * 1e3:.0f} ms")

    @numba.njit
    def elementwise(x, out, which):
        for i in range(x.size):
            out[i] = np.arcsinh(x[i]) if which == 1 else np.arctanh(x[i])

    rng = np.random.default_rng(0)
    arguments = {
        1: np.concatenate([rng.normal(0, s, 333_334) for s in (0.01, 1.0, 30.0)])[:1_000_000],
        2: np.clip(rng.normal(0, 0.5, 1_000_000), -ATANH_LIMIT, ATANH_LIMIT),
    }
    for which, (name, ufunc) in {1: ("arcsinh", np.arcsinh), 2: ("arctanh", np.arctanh)}.items():
        x = arguments[which]
        ours, theirs = np.empty_like(x), np.empty_like(x)
        elementwise(x, ours, which)
        for i in range(0, x.size, 6):  # six at a time, as the engine's tick calls it
            ufunc(x[i : i + 6], out=theirs[i : i + 6])
        u = ulps(ours, theirs)
        print(
            f"{name}: numba and numpy differ on {np.count_nonzero(u):,} of {x.size:,} arguments, "
            f"by at most {u.max()} ulp"
        )

    t0 = time.perf_counter()
    ticks = compile_tick(numba)
    for law, shape in SHAPES.items():
        exp = build(load_spec(ROOT / "configs" / f"{law}.yaml"))
        controller = next(iter(exp.controllers.values()))
        if shape == 0:
            compiled_run(ticks, exp, controller, shape)
            print(f"the compiled tick's first call (numba compiles it): {(time.perf_counter() - t0) * 1e3:.0f} ms")
        engine = exp.engine()
        traj = engine.run(controller, exp.schedule).trajectory(0)
        q, v, tau = compiled_run(ticks, exp, controller, shape)
        K = len(q)
        theirs = traj.q_true[:K], traj.qdot_true[:K], traj.tau_cmd[:K]
        if all(a.tobytes() == b.tobytes() for a, b in zip((q, v, tau), theirs, strict=True)):
            verdict = "the engine's logs to the bit"
        else:
            first = int(np.flatnonzero(np.any(tau != traj.tau_cmd[:K], axis=1))[0])
            drift = np.abs(q[-1] - traj.q_true[K - 1]).max()
            verdict = (f"differs from tick {first} ({ulps(tau[first], traj.tau_cmd[first]).max()} ulp in a torque); "
                       f"after {K} ticks |q - q_engine| <= {drift:.2g} rad")  # fmt: skip
        replay, replay_n = replays(exp.robot.model, exp.schedule.q0, exp.robot.qpos_index, traj.tau_applied[:-1], 5)
        runs = {
            "engine": lambda e=engine, c=controller, x=exp: e.run(c, x.schedule),
            "compiled": lambda x=exp, c=controller, s=shape: compiled_run(ticks, x, c, s),
            "replay": replay,
            "replay_n": replay_n,
        }
        times: dict[str, list[float]] = {k: [] for k in runs}
        for _ in range(args.repeats):
            for name, run in runs.items():
                t0 = time.thread_time()
                run()
                times[name].append(time.thread_time() - t0)
        fastest = {k: min(v) for k, v in times.items()}
        median = {k: statistics.median(v) for k, v in times.items()}
        print(f"{law}: {verdict}")
        for name in runs:
            print(f"   {name:9s} {fastest[name] * 1e3:6.1f} ms  / replay {fastest[name] / fastest['replay']:.3f} "
                  f"fastest, {median[name] / median['replay']:.3f} median (thread CPU time)")  # fmt: skip


if __name__ == "__main__":
    main()
