${stamp}
/* CPython binding of ${prefix}.h: scalar calls take Python numbers and 2-sequences;
 * batch calls take C-contiguous buffers of ${real} (numpy arrays) and loop in C. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "${prefix}.h"

typedef ${prefix}_real real;

${buffers}
static PyObject *py_control_law(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    ${prefix}_measurement y;
    ${prefix}_observer obs = {{0}, {0}, {0}, 0, 0, 0};
    ${prefix}_reference ref;
    ${prefix}_command cmd;
    (void)self;
    if (nargs != 10) {
        PyErr_SetString(PyExc_TypeError, "control_law(p, psi, omega, v_hat, fv_hat, fomega_hat, "
                                         "pd, pd1, pd2, pd3) takes 10 arguments");
        return NULL;
    }
    if (read_pair(args[0], y.p) || read_number(args[1], &y.psi) ||
        read_number(args[2], &y.omega) || read_pair(args[3], obs.v_hat) ||
        read_pair(args[4], obs.fv_hat) || read_number(args[5], &obs.fomega_hat) ||
        read_pair(args[6], ref.pd) || read_pair(args[7], ref.pd1) ||
        read_pair(args[8], ref.pd2) || read_pair(args[9], ref.pd3)) {
        return NULL;
    }
    ${prefix}_control_law(&y, &obs, &ref, &cmd);
    return Py_BuildValue("(dd)", (double)cmd.thrust, (double)cmd.torque);
}

/* step(state[9], y[4], r[8]) -> (T, tau, status); state is updated in place. */
static PyObject *py_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Py_buffer state, y, r;
    Py_ssize_t one = 1;
    ${prefix}_command cmd;
    ${prefix}_status status;
    (void)self;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "step(state, y, r) takes 3 arguments");
        return NULL;
    }
    if (open_buffer(args[0], &state, &one, 9, 1)) {
        return NULL;
    }
    if (open_buffer(args[1], &y, &one, 4, 0)) {
        PyBuffer_Release(&state);
        return NULL;
    }
    if (open_buffer(args[2], &r, &one, 8, 0)) {
        PyBuffer_Release(&state);
        PyBuffer_Release(&y);
        return NULL;
    }
    status = ${prefix}_step((${prefix}_observer *)state.buf, (const ${prefix}_measurement *)y.buf,
                         (const ${prefix}_reference *)r.buf, &cmd);
    PyBuffer_Release(&state);
    PyBuffer_Release(&y);
    PyBuffer_Release(&r);
    return Py_BuildValue("(ddi)", (double)cmd.thrust, (double)cmd.torque, status);
}

static void control_law_body(size_t n, void **b) {
    ${prefix}_control_law_batch(n, b[0], b[1], b[2], b[3]);
}

static void step_body(size_t n, void **b) {
    size_t i;
    real *status = b[4];
    ${prefix}_status s;
    for (i = 0; i < n; ++i) {
        s = ${prefix}_step((${prefix}_observer *)b[0] + i, (const ${prefix}_measurement *)b[1] + i,
                        (const ${prefix}_reference *)b[2] + i, (${prefix}_command *)b[3] + i);
        status[i] = (real)s;
    }
}

static void init_body(size_t n, void **b) {
    size_t i;
    real *status = b[2];
    for (i = 0; i < n; ++i) {
        status[i] = (real)${prefix}_init((${prefix}_observer *)b[0] + i,
                                       (const ${prefix}_measurement *)b[1] + i);
    }
}

static void reference_body(size_t n, void **b) {
    size_t i;
    real *t = b[0], *out = b[1];
    for (i = 0; i < n; ++i) {
        ${prefix}_reference_at(t[i], (${prefix}_reference *)(out + 10 * i), out + 10 * i + 8);
    }
}

/* control_law_batch(y[N,4], xhat[N,9], r[N,8], out[N,2]) */
static PyObject *py_control_law_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    static const Py_ssize_t widths[] = {4, 9, 8, 2};
    static const int writable[] = {0, 0, 0, 1};
    (void)self;
    return run_batch(args, nargs, widths, writable, 4, control_law_body);
}

/* step_batch(state[N,9], y[N,4], r[N,8], out[N,2], status[N]) */
static PyObject *py_step_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    static const Py_ssize_t widths[] = {9, 4, 8, 2, 1};
    static const int writable[] = {1, 0, 0, 1, 1};
    (void)self;
    return run_batch(args, nargs, widths, writable, 5, step_body);
}

/* init_batch(state[N,9], y[N,4], status[N]) */
static PyObject *py_init_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    static const Py_ssize_t widths[] = {9, 4, 1};
    static const int writable[] = {1, 0, 1};
    (void)self;
    return run_batch(args, nargs, widths, writable, 3, init_body);
}

/* reference_batch(t[N], out[N,10]) */
static PyObject *py_reference_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    static const Py_ssize_t widths[] = {1, 10};
    static const int writable[] = {0, 1};
    (void)self;
    return run_batch(args, nargs, widths, writable, 2, reference_body);
}

/* Columns: each argument holds one row (broadcast to all N) or N rows of its width. */
typedef struct {
    const real *data;
    Py_ssize_t stride;
} column;

static int open_column(PyObject *obj, Py_buffer *view, Py_ssize_t rows, Py_ssize_t width,
                       column *col) {
    Py_ssize_t count = -1;
    if (open_buffer(obj, view, &count, 1, 0)) {
        return -1;
    }
    if (count != width && count != rows * width) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "expected %zd or %zd x %zd values, found %zd", width,
                     rows, width, count);
        return -1;
    }
    col->data = view->buf;
    col->stride = count == width ? 0 : width;
    return 0;
}

static const Py_ssize_t column_widths[] = {2, 1, 1, 2, 2, 1, 2, 2, 2, 2};
#define COLUMNS 10

/* control_law_columns(out[N,2], p, psi, omega, v_hat, fv_hat, fomega_hat, pd, pd1, pd2, pd3) */
static PyObject *py_control_law_columns(PyObject *self, PyObject *const *args,
                                        Py_ssize_t nargs) {
    Py_buffer out, views[COLUMNS];
    column c[COLUMNS];
    Py_ssize_t rows = -1, i, k;
    (void)self;
    if (nargs != 1 + COLUMNS) {
        PyErr_SetString(PyExc_TypeError, "control_law_columns takes out and 10 columns");
        return NULL;
    }
    if (open_buffer(args[0], &out, &rows, 2, 1)) {
        return NULL;
    }
    for (k = 0; k < COLUMNS; ++k) {
        if (open_column(args[1 + k], &views[k], rows, column_widths[k], &c[k])) {
            while (k-- > 0) {
                PyBuffer_Release(&views[k]);
            }
            PyBuffer_Release(&out);
            return NULL;
        }
    }
    Py_BEGIN_ALLOW_THREADS
    for (i = 0; i < rows; ++i) {
        ${prefix}_measurement y;
        ${prefix}_observer obs = {{0, 0}, {0, 0}, {0, 0}, 0, 0, 0};
        ${prefix}_reference ref;
        ${prefix}_command cmd;
        const real *p = c[0].data + i * c[0].stride, *v = c[3].data + i * c[3].stride;
        const real *f = c[4].data + i * c[4].stride, *r0 = c[6].data + i * c[6].stride;
        const real *r1 = c[7].data + i * c[7].stride, *r2 = c[8].data + i * c[8].stride;
        const real *r3 = c[9].data + i * c[9].stride;
        y.p[0] = p[0];
        y.p[1] = p[1];
        y.psi = c[1].data[i * c[1].stride];
        y.omega = c[2].data[i * c[2].stride];
        obs.v_hat[0] = v[0];
        obs.v_hat[1] = v[1];
        obs.fv_hat[0] = f[0];
        obs.fv_hat[1] = f[1];
        obs.fomega_hat = c[5].data[i * c[5].stride];
        for (k = 0; k < 2; ++k) {
            ref.pd[k] = r0[k];
            ref.pd1[k] = r1[k];
            ref.pd2[k] = r2[k];
            ref.pd3[k] = r3[k];
        }
        ${prefix}_control_law(&y, &obs, &ref, &cmd);
        ((real *)out.buf)[2 * i] = cmd.thrust;
        ((real *)out.buf)[2 * i + 1] = cmd.torque;
    }
    Py_END_ALLOW_THREADS
    for (k = 0; k < COLUMNS; ++k) {
        PyBuffer_Release(&views[k]);
    }
    PyBuffer_Release(&out);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"control_law_columns", (PyCFunction)(void (*)(void))py_control_law_columns, METH_FASTCALL,
     "control_law over N rows given as separate (broadcastable) columns, into out[N,2]."},
    {"control_law", (PyCFunction)(void (*)(void))py_control_law, METH_FASTCALL,
     "The continuous-time control law, unsaturated: (T, tau)."},
    {"step", (PyCFunction)(void (*)(void))py_step, METH_FASTCALL,
     "One tick; updates the observer state in place: (T, tau, status)."},
    {"control_law_batch", (PyCFunction)(void (*)(void))py_control_law_batch, METH_FASTCALL,
     "control_law over N rows, into out[N,2]."},
    {"step_batch", (PyCFunction)(void (*)(void))py_step_batch, METH_FASTCALL,
     "step over N rows, in place."},
    {"init_batch", (PyCFunction)(void (*)(void))py_init_batch, METH_FASTCALL,
     "init over N rows, in place."},
    {"reference_batch", (PyCFunction)(void (*)(void))py_reference_batch, METH_FASTCALL,
     "The reference and its derivatives up to the fourth, into out[N,10]."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "${module}", "Generated hovercraft controller (${real}).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit_${module}(void) {
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) {
        return NULL;
    }
    if (PyModule_AddStringConstant(m, "design_digest", "${digest}") ||
        PyModule_AddIntConstant(m, "INVALID_INPUT", ${PREFIX}_INVALID_INPUT) ||
        PyModule_AddIntConstant(m, "THRUST_SATURATED", ${PREFIX}_THRUST_SATURATED) ||
        PyModule_AddIntConstant(m, "TORQUE_SATURATED", ${PREFIX}_TORQUE_SATURATED) ||
        PyModule_AddObject(m, "rate_hz", PyFloat_FromDouble((double)${PREFIX}_RATE_HZ))) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
