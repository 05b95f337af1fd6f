/* The engine's plain tick of the shaped regulators (pd, atanh, asinh) and PID, compiled: a chunk of ticks a call.
 *
 * robotctl/sim/compiled.py is the Python side and says when this route runs and why its numbers are the Python
 * route's to the bit. Here: the operations of robotctl.sim.engine._Run._plain_ticks and of ShapedPD.torque or
 * PID.torque, in their order, on the run's own buffers, whose addresses the Python side packs into one int64 array
 * (the Word indices below). The law's shaping function (numpy's arcsinh, robotctl's clipped arctanh) is called back as the Python
 * callable it is, so its numbers are numpy's own; every other operation is one IEEE-754 double operation per
 * element (compiled without contraction into fused multiply-adds), as numpy's loops compute them. MuJoCo's
 * functions are the library the bindings loaded (their addresses, from ctypes).
 *
 * No MuJoCo or numpy header is needed: MuJoCo's models and data are opaque pointers here.
 */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#if defined(_MSC_VER)
#define THREAD_LOCAL __declspec(thread)
#else
#define THREAD_LOCAL _Thread_local
#endif

typedef void (*mj_fn)(const void *m, void *d);
typedef void (*mj_rne_fn)(const void *m, void *d, int flg_acc, double *result);

/* MuJoCo's errors, caught as its Python bindings catch them (python/mujoco/errors.h): a log handler of this thread
 * only, which passes every message but an error on to the handler it replaced and answers an error by a jump back
 * here, where it becomes the bindings' own exception (mujoco.FatalError) with the bindings' own text. */
typedef struct {   /* mjLogMessage (mjtype.h) */
    int level;     /* mjtLogLevel: mjLOG_ERROR = 3 */
    int topic;
    char subject[1024];
    const char *body;
    const char *func;
    const char *file;
    int line;
    int timestamp;
} log_message;
typedef void (*log_handler)(const log_message *msg);
typedef log_handler (*set_handler_fn)(log_handler handler);
typedef log_handler (*get_handler_fn)(void);

#define LOG_ERROR 3

static THREAD_LOCAL jmp_buf error_jump;
static THREAD_LOCAL char error_text[2048];
static THREAD_LOCAL log_handler forward_to;

static void on_message(const log_message *msg) {
    if (msg->level != LOG_ERROR) {
        if (forward_to != NULL) forward_to(msg);
        return;
    }
    if (msg->func != NULL) {
        snprintf(error_text, sizeof error_text, "%s: %s", msg->func, msg->subject);
    } else {
        snprintf(error_text, sizeof error_text, "%s", msg->subject);
    }
    longjmp(error_jump, 1);
}

/* Words of the plan: an int64 array of N_WORDS, built by robotctl.sim.compiled.CompiledTicks. B rollouts of n joints;
 * a "row" is one rollout's n values, and the arrays of B rows are contiguous unless a stride is given. */
enum Word {
    W_N,          /* joints, n */
    W_B,          /* rollouts, B */
    W_BATCH,      /* 0: one rollout on its MjData (stepped here); 1: B rollouts on a mujoco.batch (stepped by W_STEP's
                     Python callable, handed to ticks) */
    W_SUBSTEPS,   /* physics steps per tick */
    W_EXACT,      /* 1: measured = true positions; 0: whole encoder counts */
    W_GRAVITY,    /* 1: add g(q_meas) */
    W_MODEL,      /* const mjModel* of the simulation (one rollout) */
    W_DATA,       /* mjData* of the simulation (one rollout) */
    W_GMODEL,     /* const mjModel* of g(q) (the nominal model) */
    W_GDATA0,     /* one rollout: mjData* of g(q), even ticks (its qpos is W_QM0) */
    W_GDATA1,     /* odd ticks */
    W_BIAS0,      /* one rollout: double[nv], mj_rne's result, even ticks */
    W_BIAS1,
    W_G0,         /* one rollout: double[n], g(q) of the controlled joints (inside BIAS0) */
    W_G1,
    W_GROWS,      /* B rollouts: int64[4][B], each rollout's g(q) mjData*, its qpos (controlled joints), its mj_rne
                     result (double[nv]) and the controlled joints' g in it */
    W_GBUF,       /* B rollouts: double[B n], g(q) of this tick */
    W_ACTIVE,     /* B rollouts: bool[B], the rollouts still running (g(q) is computed for these) */
    W_QM0,        /* double[B n]: the measurement of even ticks */
    W_QM1,
    W_QTRUE,      /* double[B][stride]: the simulations' controlled joint positions (live) */
    W_VTRUE,      /* their velocities (live) */
    W_QSTRIDE,    /* doubles from one rollout's row of W_QTRUE and W_VTRUE to the next */
    W_TAU,        /* double[B n]: the command buffer (one rollout: the actuators' controls themselves) */
    W_CTRL,       /* double[B][stride]: the actuators' controls, where they are not W_TAU (a batch), else 0 */
    W_CSTRIDE,    /* doubles from one rollout's row of W_CTRL to the next */
    W_REF,        /* double[(K + 1) B n]: the reference, B rows a tick */
    W_QLOG,       /* double[(K + 1) B n]: logs, B rows a tick */
    W_VLOG,
    W_TAULOG,
    W_PER_RAD,    /* double[B n]: encoder counts per rad (unused when exact) */
    W_PER_COUNT,  /* double[B n]: rad per count */
    W_INV_DT,     /* double[B n]: 1 / dt */
    W_PAIR,       /* double[2 B n]: the error then the velocity estimate (ControlContext.error_and_qdot) */
    W_GAINS,      /* the law's gains (W_LAW) */
    W_SHAPED,     /* double[2 B n]: f(pair), then the gains' products (LAW_SHAPED) */
    W_STEP,       /* mj_step (one rollout) */
    W_KINEMATICS, /* mj_kinematics */
    W_COMPOS,     /* mj_comPos */
    W_RNE,        /* mj_rne */
    W_KINETIC,    /* double[(K + 1) B]: the kinetic energy's log, or 0: none */
    W_ENERGY,     /* one rollout: double[2], its mjData's energy (potential, kinetic), after each mj_step that of the
                     state it started from; B rollouts: double[B][stride], the batch's kinetic energy of each
                     rollout's current state */
    W_ESTRIDE,    /* B rollouts: doubles from one rollout's energy to the next */
    W_LAW,        /* LAW_SHAPED: ShapedPD.torque (W_GAINS: Kp, -Kv); LAW_PID: PID.torque (W_GAINS: Kp, Ki, Kd) */
    W_INTEGRAL,   /* double[B n]: PID's integral of the error (its own array, carried between ticks) */
    W_DT,         /* double[1]: PID's integration step, s */
    W_SET_HANDLER, /* _mjPRIVATE_setTlsLogHandler: this thread's log handler, as the bindings set it */
    W_GET_HANDLER, /* _mjPRIVATE_getGlobalLogHandler */
    W_DONE,       /* written: the tick being run (what a Ctrl-C or a MuJoCo error keeps is the ticks before it) */
    N_WORDS
};

#define PTR(words, w) ((double *)(intptr_t)(words)[w])

enum Law { LAW_SHAPED, LAW_PID };

/* ticks(plan, start, stop, shape, pair, shaped, fatal_error, step, step_args) -> stop
 *
 * plan: the int64 words; shape: the law's f as a Python callable shape(pair, shaped), or None (the identity);
 * pair, shaped: the arrays whose memory W_PAIR and W_SHAPED point into (handed to shape); fatal_error: the
 * exception a MuJoCo error becomes (mujoco.FatalError); step, step_args: with W_BATCH, the batch's step and its
 * arguments (called once a tick), else None. A pending signal is looked at before every tick: its handler's
 * exception (KeyboardInterrupt) is raised with W_DONE the tick not run; so is a MuJoCo error, or an exception of
 * shape or step (mujoco.batch.SimulationError), with W_DONE the tick it came in.
 */
static PyObject *ticks(PyObject *self, PyObject *args) {
    Py_buffer view;
    long long start, stop;
    PyObject *shape, *pair, *shaped, *fatal_error, *batch_step, *step_args;
    (void)self;
    if (!PyArg_ParseTuple(args, "w*LLOOOOOO", &view, &start, &stop, &shape, &pair, &shaped, &fatal_error,
                          &batch_step, &step_args))
        return NULL;
    if (view.len != (Py_ssize_t)(N_WORDS * sizeof(int64_t))) {
        PyBuffer_Release(&view);
        PyErr_Format(PyExc_ValueError, "plan: expected %d int64 words", (int)N_WORDS);
        return NULL;
    }
    int64_t *w = (int64_t *)view.buf;
    const int64_t n = w[W_N], B = w[W_B], size = B * n, substeps = w[W_SUBSTEPS];
    const int batch = (int)w[W_BATCH], exact = (int)w[W_EXACT], gravity = (int)w[W_GRAVITY];
    const void *m = (const void *)(intptr_t)w[W_MODEL], *gm = (const void *)(intptr_t)w[W_GMODEL];
    void *d = (void *)(intptr_t)w[W_DATA];
    void *gdata[2] = {(void *)(intptr_t)w[W_GDATA0], (void *)(intptr_t)w[W_GDATA1]};
    double *bias[2] = {PTR(w, W_BIAS0), PTR(w, W_BIAS1)};
    double *g[2] = {PTR(w, W_G0), PTR(w, W_G1)};
    const int64_t *grows = (const int64_t *)(intptr_t)w[W_GROWS]; /* [4][B] */
    double *gbuf = PTR(w, W_GBUF);
    const unsigned char *active = (const unsigned char *)(intptr_t)w[W_ACTIVE];
    double *qms[2] = {PTR(w, W_QM0), PTR(w, W_QM1)};
    const double *qt = PTR(w, W_QTRUE), *vt = PTR(w, W_VTRUE), *ref = PTR(w, W_REF);
    const int64_t qstride = w[W_QSTRIDE];
    double *ctrl = PTR(w, W_CTRL);
    const int64_t cstride = w[W_CSTRIDE];
    double *tau = PTR(w, W_TAU), *q_log = PTR(w, W_QLOG), *v_log = PTR(w, W_VLOG), *tau_log = PTR(w, W_TAULOG);
    const double *per_rad = PTR(w, W_PER_RAD), *per_count = PTR(w, W_PER_COUNT), *inv_dt = PTR(w, W_INV_DT);
    double *pair_mem = PTR(w, W_PAIR), *error = pair_mem, *qdot = pair_mem + size;
    const double *gains = PTR(w, W_GAINS);
    double *shaped_out = PTR(w, W_SHAPED);
    mj_fn step = (mj_fn)(intptr_t)w[W_STEP], kinematics = (mj_fn)(intptr_t)w[W_KINEMATICS];
    mj_fn com_pos = (mj_fn)(intptr_t)w[W_COMPOS];
    mj_rne_fn rne = (mj_rne_fn)(intptr_t)w[W_RNE];
    double *kinetic = PTR(w, W_KINETIC);
    const double *energy = PTR(w, W_ENERGY);
    const int64_t estride = w[W_ESTRIDE];
    const size_t row = (size_t)n * sizeof(double);
    const int identity = shape == Py_None, law = (int)w[W_LAW];
    double *integral = PTR(w, W_INTEGRAL);
    const double dt = law == LAW_PID ? *PTR(w, W_DT) : 0.0;
    set_handler_fn set_handler = (set_handler_fn)(intptr_t)w[W_SET_HANDLER];
    get_handler_fn get_handler = (get_handler_fn)(intptr_t)w[W_GET_HANDLER];
    PyThreadState *volatile released = NULL; /* the thread state while MuJoCo steps without the GIL */

    log_handler previous = set_handler(on_message);
    forward_to = previous != NULL ? previous : get_handler();
    if (setjmp(error_jump) != 0) { /* a MuJoCo error, in the tick W_DONE names */
        if (released != NULL) PyEval_RestoreThread(released);
        PyErr_SetString(fatal_error, error_text);
        goto fail;
    }
    for (long long k = start; k < stop; k++) {
        w[W_DONE] = k;
        if (PyErr_CheckSignals() < 0) goto fail;
        double *qm = qms[k % 2];
        const double *prev = qms[1 - k % 2];
        const double *rk = ref + k * size;
        double *q_rows = q_log + k * size, *v_rows = v_log + k * size;
        for (int64_t b = 0; b < B; b++) { /* the true state: logged, and measured from the log */
            memcpy(q_rows + b * n, qt + b * qstride, row);
            memcpy(v_rows + b * n, vt + b * qstride, row);
        }
        if (batch && kinetic != NULL) { /* the batch's energy of each rollout's current state */
            for (int64_t b = 0; b < B; b++) kinetic[k * B + b] = energy[b * estride];
        }
        for (int64_t e = 0; e < size; e++) {
            if (exact) {
                qm[e] = q_rows[e];
            } else { /* multiply, rint, multiply: Encoders.measure */
                double counts = q_rows[e] * per_rad[e];
                counts = rint(counts);
                qm[e] = counts * per_count[e];
            }
        }
        for (int64_t e = 0; e < size; e++) {
            double difference = qm[e] - prev[e];
            qdot[e] = difference * inv_dt[e];
        }
        for (int64_t e = 0; e < size; e++) error[e] = rk[e] - qm[e];
        const double *gk = NULL;
        if (gravity && !batch) { /* Gravity's three MuJoCo calls, at the measurement (g's qpos is qm) */
            kinematics(gm, gdata[k % 2]);
            com_pos(gm, gdata[k % 2]);
            rne(gm, gdata[k % 2], 0, bias[k % 2]);
            gk = g[k % 2];
        } else if (gravity) { /* the same calls for each running rollout, on an MjData of its own */
            for (int64_t b = 0; b < B; b++) {
                if (!active[b]) continue;
                void *gd = (void *)(intptr_t)grows[b];
                memcpy((double *)(intptr_t)grows[B + b], qm + b * n, row);
                kinematics(gm, gd);
                com_pos(gm, gd);
                rne(gm, gd, 0, (double *)(intptr_t)grows[2 * B + b]);
                memcpy(gbuf + b * n, (const double *)(intptr_t)grows[3 * B + b], row);
            }
            gk = gbuf;
        }
        if (law == LAW_PID) { /* PID.torque: integral += e dt; tau = (Kp e + Ki integral) - Kd qdot (+ g) */
            const double *kp = gains, *ki = gains + size, *kd = gains + 2 * size;
            for (int64_t e = 0; e < size; e++) {
                double step_e = error[e] * dt;
                integral[e] = integral[e] + step_e;
            }
            for (int64_t e = 0; e < size; e++) {
                double p = kp[e] * error[e], i = ki[e] * integral[e], dq = kd[e] * qdot[e];
                double pi = p + i;
                tau[e] = pi - dq;
            }
        } else { /* ShapedPD.torque: shaped = f(pair) * gains; tau = shaped[0] + shaped[1] (+ g) */
            if (identity) {
                for (int64_t e = 0; e < 2 * size; e++) shaped_out[e] = pair_mem[e] * gains[e];
            } else {
                PyObject *out = PyObject_CallFunctionObjArgs(shape, pair, shaped, NULL);
                if (out == NULL) goto fail;
                Py_DECREF(out);
                for (int64_t e = 0; e < 2 * size; e++) shaped_out[e] = shaped_out[e] * gains[e];
            }
            for (int64_t e = 0; e < size; e++) tau[e] = shaped_out[e] + shaped_out[size + e];
        }
        if (gk != NULL) {
            for (int64_t e = 0; e < size; e++) tau[e] = tau[e] + gk[e];
        }
        memcpy(tau_log + k * size, tau, (size_t)size * sizeof(double));
        if (ctrl != NULL) { /* Physics.actuate */
            for (int64_t b = 0; b < B; b++) memcpy(ctrl + b * cstride, tau + b * n, row);
        }
        if (batch) { /* the batch's step, as the Python route calls it, with its own handling of MuJoCo's errors */
            set_handler(previous);
            PyObject *out = PyObject_Call(batch_step, step_args, NULL);
            set_handler(on_message);
            if (out == NULL) goto fail;
            Py_DECREF(out);
            continue;
        }
        released = PyEval_SaveThread(); /* as the bindings' mj_step */
        step(m, d);
        if (kinetic != NULL) kinetic[k] = energy[1]; /* the first step's forward: tick k's state */
        for (int64_t s = 1; s < substeps; s++) step(m, d);
        PyEval_RestoreThread(released);
        released = NULL;
    }
    w[W_DONE] = stop;
    set_handler(previous);
    PyBuffer_Release(&view);
    return PyLong_FromLongLong(stop);
fail:
    set_handler(previous);
    PyBuffer_Release(&view);
    return NULL;
}

static PyMethodDef methods[] = {
    {"ticks", ticks, METH_VARARGS, "ticks(plan, start, stop, ...) -> stop: a chunk of ticks (see the source)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "robotctl.sim._tick", "The plain tick of the shaped regulators, compiled.", -1, methods,
};

PyMODINIT_FUNC PyInit__tick(void) {
    PyObject *mod = PyModule_Create(&module);
    if (mod != NULL && PyModule_AddIntConstant(mod, "N_WORDS", N_WORDS) < 0) {
        Py_DECREF(mod);
        return NULL;
    }
    return mod;
}
