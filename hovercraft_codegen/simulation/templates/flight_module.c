/* CPython binding of the C flight loop (flight.c): fly(...) on numpy arrays, in place. */
#include <Python.h>

#include "flight.h"

/* A C-contiguous float64 buffer of exactly `count` values (count < 0: any, returned). */
static int open_doubles(PyObject *obj, Py_buffer *view, Py_ssize_t *count, int writable,
                        const char *name) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    Py_ssize_t found;
    if (PyObject_GetBuffer(obj, view, flags) != 0) {
        return -1;
    }
    found = view->len / (Py_ssize_t)sizeof(double);
    if (view->itemsize != (Py_ssize_t)sizeof(double) || view->format == NULL ||
        strcmp(view->format, "d") != 0) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_TypeError, "fly: %s must be a contiguous float64 array", name);
        return -1;
    }
    if (*count >= 0 && found != *count) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "fly: %s holds %zd values, expected %zd", name, found,
                     *count);
        return -1;
    }
    *count = found;
    return 0;
}

#define ARRAYS 17
static const char *const names[ARRAYS] = {
    "states", "estimates", "commands", "statuses", "reference", "theta", "params", "noise",
    "bias", "amplitude", "scale", "phase", "freq", "late", "lag", "actuators", "measured"};
static const int writable[ARRAYS] = {1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1};

/* The expected size of every array, from the run count, the tick count and the others. */
static int check_sizes(const Py_ssize_t *size, Py_ssize_t runs, Py_ssize_t ticks,
                       Py_ssize_t span, Py_ssize_t components, Py_ssize_t *noise_runs,
                       Py_ssize_t *draws) {
    const Py_ssize_t expected[7] = {
        (ticks + 1) * runs * FLIGHT_PLANT, (ticks + 1) * runs * FLIGHT_OBSERVER,
        ticks * runs * FLIGHT_COMMAND, ticks * runs, (ticks + 1) * FLIGHT_REFERENCE, runs * 2,
        runs * FLIGHT_PARAMS};
    int i;
    for (i = 0; i < 7; ++i) {
        if (size[i] != expected[i]) {
            PyErr_Format(PyExc_ValueError, "fly: %s holds %zd values, expected %zd for %zd "
                         "runs of %zd ticks", names[i], size[i], expected[i], runs, ticks);
            return -1;
        }
    }
    *noise_runs = span > 0 ? size[7] / (span * FLIGHT_MEASUREMENT) : 1;
    *draws = size[10];
    if ((*noise_runs != 1 && *noise_runs != runs) ||
        size[7] != span * *noise_runs * FLIGHT_MEASUREMENT) {
        PyErr_Format(PyExc_ValueError, "fly: noise holds %zd values, expected %zd x (1 or %zd) "
                     "x %d", size[7], span, runs, FLIGHT_MEASUREMENT);
        return -1;
    }
    if (size[8] != 3 || size[9] != 3 || (*draws != 1 && *draws != runs) ||
        size[11] != *draws * 3 * components || size[12] != size[11]) {
        PyErr_SetString(PyExc_ValueError, "fly: the disturbance's arrays do not match: bias "
                        "and amplitude (3,), scale (1 or runs,), phase and freq (scale, 3, "
                        "components)");
        return -1;
    }
    if ((size[13] != 0 && size[13] != span * *noise_runs) ||
        (size[14] != 0 && size[14] != FLIGHT_COMMAND) || size[15] != runs * FLIGHT_COMMAND ||
        (size[16] != 0 && size[16] != ticks * runs * FLIGHT_MEASUREMENT)) {
        PyErr_Format(PyExc_ValueError, "fly: late holds %zd values (0 or %zd), lag %zd (0 or %d), "
                     "actuators %zd (%zd), measured %zd (0 or %zd)", size[13],
                     span * *noise_runs, size[14], FLIGHT_COMMAND, size[15],
                     runs * FLIGHT_COMMAND, size[16], ticks * runs * FLIGHT_MEASUREMENT);
        return -1;
    }
    return 0;
}

/* fly(states, estimates, commands, statuses, reference, theta, params, noise, bias,
 *     amplitude, scale, phase, freq, late, lag, actuators, measured, kind, components, period, delay, wrap, start, stop,
 *     threads) */
static PyObject *py_fly(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Py_buffer views[ARRAYS];
    Py_ssize_t size[ARRAYS], runs, ticks, start, stop, delay, components, noise_runs, draws;
    int i, kind, wrap, threads, failed = 0;
    double period;
    flight_batch b;
    (void)self;
    if (nargs != ARRAYS + 8) {
        PyErr_Format(PyExc_TypeError, "fly takes %d arguments, found %zd", ARRAYS + 8, nargs);
        return NULL;
    }
    kind = PyLong_AsLong(args[ARRAYS]);
    components = PyLong_AsSsize_t(args[ARRAYS + 1]);
    period = PyFloat_AsDouble(args[ARRAYS + 2]);
    delay = PyLong_AsSsize_t(args[ARRAYS + 3]);
    wrap = PyObject_IsTrue(args[ARRAYS + 4]);
    start = PyLong_AsSsize_t(args[ARRAYS + 5]);
    stop = PyLong_AsSsize_t(args[ARRAYS + 6]);
    threads = (int)PyLong_AsLong(args[ARRAYS + 7]);
    if (PyErr_Occurred()) {
        return NULL;
    }
    if (kind < FLIGHT_NONE || kind > FLIGHT_WAVES || components < 1 || delay < 0 ||
        !(period > 0) || threads < 1) {
        PyErr_SetString(PyExc_ValueError,
                        "fly: kind, components, period, delay or threads out of range");
        return NULL;
    }
    for (i = 0; i < ARRAYS; ++i) {
        size[i] = -1;
        if (open_doubles(args[i], &views[i], &size[i], writable[i], names[i])) {
            while (i-- > 0) {
                PyBuffer_Release(&views[i]);
            }
            return NULL;
        }
    }
    runs = size[5] / 2;
    ticks = runs > 0 ? size[2] / (runs * FLIGHT_COMMAND) : 0;
    if (runs < 1 || start < 0 || stop < start || stop > ticks) {
        PyErr_Format(PyExc_ValueError, "fly: ticks %zd..%zd of %zd, %zd runs", start, stop, ticks,
                     runs);
        failed = 1;
    } else if (check_sizes(size, runs, ticks, stop - start, components, &noise_runs, &draws)) {
        failed = 1;
    }
    if (!failed) {
        b.runs = (size_t)runs;
        b.threads = threads;
        b.period = period;
        b.delay = (size_t)delay;
        b.wrap_heading = wrap;
        b.states = views[0].buf;
        b.estimates = views[1].buf;
        b.commands = views[2].buf;
        b.statuses = views[3].buf;
        b.reference = views[4].buf;
        b.theta = views[5].buf;
        b.params = views[6].buf;
        b.noise = views[7].buf;
        b.noise_runs = (size_t)noise_runs;
        b.disturbance.kind = kind;
        b.disturbance.components = (int)components;
        b.disturbance.draws = (size_t)draws;
        b.disturbance.bias = views[8].buf;
        b.disturbance.amplitude = views[9].buf;
        b.disturbance.scale = views[10].buf;
        b.disturbance.phase = views[11].buf;
        b.disturbance.freq = views[12].buf;
        b.late = size[13] > 0 ? views[13].buf : NULL;
        b.lag = size[14] > 0 ? views[14].buf : NULL;
        b.actuators = views[15].buf;
        b.measured = size[16] > 0 ? views[16].buf : NULL;
        Py_BEGIN_ALLOW_THREADS
        failed = flight_fly(&b, (size_t)start, (size_t)stop) != 0;
        Py_END_ALLOW_THREADS
        if (failed) {
            PyErr_NoMemory();
        }
    }
    for (i = 0; i < ARRAYS; ++i) {
        PyBuffer_Release(&views[i]);
    }
    if (failed) {
        return NULL;
    }
    Py_RETURN_NONE;
}

/* errors(states[R,N,PLANT], estimates[R,N,OBSERVER], reference[R,REFERENCE], gains[1|N,4],
 *        out[4,R,N], threads) */
static PyObject *py_errors(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    static const char *const labels[5] = {"states", "estimates", "reference", "gains", "out"};
    Py_buffer views[5];
    Py_ssize_t size[5], rows, runs, gain_runs;
    int i, threads, failed = 0;
    (void)self;
    if (nargs != 6) {
        PyErr_SetString(PyExc_TypeError,
                        "errors(states, estimates, reference, gains, out, threads)");
        return NULL;
    }
    threads = (int)PyLong_AsLong(args[5]);
    if (threads < 1) {
        if (!PyErr_Occurred()) {
            PyErr_SetString(PyExc_ValueError, "errors: threads must be at least 1");
        }
        return NULL;
    }
    for (i = 0; i < 5; ++i) {
        size[i] = -1;
        if (open_doubles(args[i], &views[i], &size[i], i == 4, labels[i])) {
            while (i-- > 0) {
                PyBuffer_Release(&views[i]);
            }
            return NULL;
        }
    }
    rows = size[2] / FLIGHT_REFERENCE;
    runs = rows > 0 ? size[0] / (rows * FLIGHT_PLANT) : 0;
    gain_runs = size[3] / 4;
    if (rows < 1 || runs < 1 || size[2] != rows * FLIGHT_REFERENCE ||
        size[0] != rows * runs * FLIGHT_PLANT || size[1] != rows * runs * FLIGHT_OBSERVER ||
        (gain_runs != 1 && gain_runs != runs) || size[3] != gain_runs * 4 ||
        size[4] != 4 * rows * runs) {
        PyErr_SetString(PyExc_ValueError, "errors: the arrays' sizes do not match");
        failed = 1;
    } else {
        Py_BEGIN_ALLOW_THREADS
        flight_errors((size_t)rows, (size_t)runs, views[0].buf, views[1].buf, views[2].buf,
                      views[3].buf, (size_t)gain_runs, views[4].buf, threads);
        Py_END_ALLOW_THREADS
    }
    for (i = 0; i < 5; ++i) {
        PyBuffer_Release(&views[i]);
    }
    if (failed) {
        return NULL;
    }
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"errors", (PyCFunction)(void (*)(void))py_errors, METH_FASTCALL,
     "The tracking errors |z1|, |z2|, |z3|, |v~| of recorded flights, into out[4,R,N]."},
    {"fly", (PyCFunction)(void (*)(void))py_fly, METH_FASTCALL,
     "Fly ticks start..stop-1 of a batch of runs, recording in place."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_flight", "The simulation's closed loop in C.", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__flight(void) {
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) {
        return NULL;
    }
    if (PyModule_AddIntConstant(m, "PARAMS", FLIGHT_PARAMS) ||
        PyModule_AddIntConstant(m, "SUBSTEPS", FLIGHT_SUBSTEPS)) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
