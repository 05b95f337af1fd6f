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

/* Words of the plan: an int64 array of n_words, built by robotctl.sim.compiled.Plan. */
enum Word {
    W_N,          /* joints */
    W_SUBSTEPS,   /* physics steps per tick */
    W_EXACT,      /* 1: measured = true positions; 0: whole encoder counts */
    W_GRAVITY,    /* 1: add g(q_meas) */
    W_MODEL,      /* const mjModel* of the simulation */
    W_DATA,       /* mjData* of the simulation */
    W_GMODEL,     /* const mjModel* of g(q) (the nominal model) */
    W_GDATA0,     /* mjData* of g(q), even ticks */
    W_GDATA1,     /* odd ticks */
    W_BIAS0,      /* double[nv]: mj_rne's result, even ticks */
    W_BIAS1,
    W_G0,         /* double[n]: g(q) of the controlled joints (inside BIAS0) */
    W_G1,
    W_QM0,        /* double[n]: the measurement of even ticks (g's qpos where gravity is used) */
    W_QM1,
    W_QTRUE,      /* double[n]: the simulation's controlled joint positions (live) */
    W_VTRUE,      /* double[n]: their velocities (live) */
    W_TAU,        /* double[n]: the actuators' controls (the command buffer) */
    W_REF,        /* double[(K + 1) n]: the reference, a row a tick */
    W_QLOG,       /* double[(K + 1) n]: logs, a row a tick */
    W_VLOG,
    W_TAULOG,
    W_PER_RAD,    /* double[n]: encoder counts per rad (unused when exact) */
    W_PER_COUNT,  /* double[n]: rad per count */
    W_INV_DT,     /* double[n]: 1 / dt */
    W_PAIR,       /* double[2n]: the error then the velocity estimate (ControlContext.error_and_qdot) */
    W_GAINS,      /* the law's gains (W_LAW) */
    W_SHAPED,     /* double[2n]: f(pair), then the gains' products (LAW_SHAPED) */
    W_STEP,       /* mj_step */
    W_KINEMATICS, /* mj_kinematics */
    W_COMPOS,     /* mj_comPos */
    W_RNE,        /* mj_rne */
    W_KINETIC,    /* double[K + 1]: the kinetic energy's log, or 0: none */
    W_ENERGY,     /* double[2]: the simulation's mjData energy (potential, kinetic), after each mj_step that of the
                     state it started from */
    W_LAW,        /* LAW_SHAPED: ShapedPD.torque (W_GAINS: Kp, -Kv); LAW_PID: PID.torque (W_GAINS: Kp, Ki, Kd) */
    W_INTEGRAL,   /* double[n]: PID's integral of the error (its own array, carried between ticks) */
    W_DT,         /* double[1]: PID's integration step, s */
    W_SET_HANDLER, /* _mjPRIVATE_setTlsLogHandler: this thread's log handler, as the bindings set it */
    W_GET_HANDLER, /* _mjPRIVATE_getGlobalLogHandler */
    W_DONE,       /* written: the tick being run (what a Ctrl-C or a MuJoCo error keeps is the ticks before it) */
    N_WORDS
};

#define PTR(words, w) ((double *)(intptr_t)(words)[w])

enum Law { LAW_SHAPED, LAW_PID };

/* ticks(plan, start, stop, shape, pair, shaped, fatal_error) -> stop
 *
 * plan: the int64 words; shape: the law's f as a Python callable shape(pair, shaped), or None (the identity);
 * pair, shaped: the arrays whose memory W_PAIR and W_SHAPED point into (handed to shape); fatal_error: the
 * exception a MuJoCo error becomes (mujoco.FatalError). A pending signal is looked at before every tick: its
 * handler's exception (KeyboardInterrupt) is raised with W_DONE the tick not run; so is a MuJoCo error, or an
 * exception of shape, with W_DONE the tick it came in.
 */
static PyObject *ticks(PyObject *self, PyObject *args) {
    Py_buffer view;
    long long start, stop;
    PyObject *shape, *pair, *shaped, *fatal_error;
    (void)self;
    if (!PyArg_ParseTuple(args, "w*LLOOOO", &view, &start, &stop, &shape, &pair, &shaped, &fatal_error)) return NULL;
    if (view.len != (Py_ssize_t)(N_WORDS * sizeof(int64_t))) {
        PyBuffer_Release(&view);
        PyErr_Format(PyExc_ValueError, "plan: expected %d int64 words", (int)N_WORDS);
        return NULL;
    }
    int64_t *w = (int64_t *)view.buf;
    const int64_t n = w[W_N], substeps = w[W_SUBSTEPS];
    const int exact = (int)w[W_EXACT], gravity = (int)w[W_GRAVITY];
    const void *m = (const void *)(intptr_t)w[W_MODEL], *gm = (const void *)(intptr_t)w[W_GMODEL];
    void *d = (void *)(intptr_t)w[W_DATA];
    void *gdata[2] = {(void *)(intptr_t)w[W_GDATA0], (void *)(intptr_t)w[W_GDATA1]};
    double *bias[2] = {PTR(w, W_BIAS0), PTR(w, W_BIAS1)};
    double *g[2] = {PTR(w, W_G0), PTR(w, W_G1)};
    double *qms[2] = {PTR(w, W_QM0), PTR(w, W_QM1)};
    const double *qt = PTR(w, W_QTRUE), *vt = PTR(w, W_VTRUE), *ref = PTR(w, W_REF);
    double *tau = PTR(w, W_TAU), *q_log = PTR(w, W_QLOG), *v_log = PTR(w, W_VLOG), *tau_log = PTR(w, W_TAULOG);
    const double *per_rad = PTR(w, W_PER_RAD), *per_count = PTR(w, W_PER_COUNT), *inv_dt = PTR(w, W_INV_DT);
    double *pair_mem = PTR(w, W_PAIR), *error = pair_mem, *qdot = pair_mem + n;
    const double *gains = PTR(w, W_GAINS);
    double *shaped_out = PTR(w, W_SHAPED);
    mj_fn step = (mj_fn)(intptr_t)w[W_STEP], kinematics = (mj_fn)(intptr_t)w[W_KINEMATICS];
    mj_fn com_pos = (mj_fn)(intptr_t)w[W_COMPOS];
    mj_rne_fn rne = (mj_rne_fn)(intptr_t)w[W_RNE];
    double *kinetic = PTR(w, W_KINETIC);
    const double *energy = PTR(w, W_ENERGY);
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
        const double *rk = ref + k * n;
        memcpy(q_log + k * n, qt, row); /* the true positions: logged, and measured from the log */
        memcpy(v_log + k * n, vt, row);
        const double *q_row = q_log + k * n;
        for (int64_t j = 0; j < n; j++) {
            if (exact) {
                qm[j] = q_row[j];
            } else { /* multiply, rint, multiply: Encoders.measure */
                double counts = q_row[j] * per_rad[j];
                counts = rint(counts);
                qm[j] = counts * per_count[j];
            }
        }
        for (int64_t j = 0; j < n; j++) {
            double difference = qm[j] - prev[j];
            qdot[j] = difference * inv_dt[j];
        }
        for (int64_t j = 0; j < n; j++) error[j] = rk[j] - qm[j];
        if (gravity) { /* Gravity's three MuJoCo calls, at the measurement (g's qpos is qm) */
            kinematics(gm, gdata[k % 2]);
            com_pos(gm, gdata[k % 2]);
            rne(gm, gdata[k % 2], 0, bias[k % 2]);
        }
        if (law == LAW_PID) { /* PID.torque: integral += e dt; tau = (Kp e + Ki integral) - Kd qdot (+ g) */
            const double *kp = gains, *ki = gains + n, *kd = gains + 2 * n;
            for (int64_t j = 0; j < n; j++) {
                double step_e = error[j] * dt;
                integral[j] = integral[j] + step_e;
            }
            for (int64_t j = 0; j < n; j++) {
                double p = kp[j] * error[j], i = ki[j] * integral[j], dq = kd[j] * qdot[j];
                double pi = p + i;
                tau[j] = pi - dq;
            }
        } else { /* ShapedPD.torque: shaped = f(pair) * gains; tau = shaped[0] + shaped[1] (+ g) */
            if (identity) {
                for (int64_t i = 0; i < 2 * n; i++) shaped_out[i] = pair_mem[i] * gains[i];
            } else {
                PyObject *out = PyObject_CallFunctionObjArgs(shape, pair, shaped, NULL);
                if (out == NULL) goto fail;
                Py_DECREF(out);
                for (int64_t i = 0; i < 2 * n; i++) shaped_out[i] = shaped_out[i] * gains[i];
            }
            for (int64_t j = 0; j < n; j++) tau[j] = shaped_out[j] + shaped_out[n + j];
        }
        if (gravity) {
            const double *gk = g[k % 2];
            for (int64_t j = 0; j < n; j++) tau[j] = tau[j] + gk[j];
        }
        memcpy(tau_log + k * n, tau, row);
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
    {"ticks", ticks, METH_VARARGS, "ticks(plan, start, stop, shape, pair, shaped, fatal_error) -> stop: a chunk."},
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
