{% import "macros.jinja" as macros %}
{% set nx, ny, nr = layout.observer.size, layout.measurement.size, layout.reference.size %}
{% set nu, nd = layout.command.size, layout.reference.size + extra %}
{% set names = columns|map(attribute="1.name")|list %}
{{ stamp }}
/* CPython binding of {{ prefix }}.h: the wrapper's entries (*_any) read floats, tuples and
 * arrays of {{ real }} in place, for one vehicle or a batch; the batch calls take C-contiguous
 * buffers of {{ real }} (numpy arrays) and loop in C. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

#include "{{ prefix }}.h"

typedef {{ prefix }}_real real;

{{ buffers }}
static PyObject *py_control_law(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    {{ prefix }}_measurement y;
    {{ prefix }}_observer obs = {{ macros.zeros(layout.observer, false) }};
    {{ prefix }}_reference ref;
    {{ prefix }}_command cmd;
    (void)self;
    if (nargs != {{ names|length }}) {
        PyErr_SetString(PyExc_TypeError, "control_law({% for line in names|batch(6) %}{{ line|join(", ") }}{{ ', "\n                                         "' if not loop.last else "" }}{% endfor %}) takes {{ names|length }} arguments");
        return NULL;
    }
{% for s, f in columns %}
{% set k = loop.index0 %}
{{ ("    if (" if loop.first else "        ") if k is even else " " }}{% if f.width > 1 %}read_pair(args[{{ k }}], {{ local[s.name] }}.{{ f.name }}){% else %}read_number(args[{{ k }}], &{{ local[s.name] }}.{{ f.name }}){% endif %}{{ ") {\n" if loop.last else (" ||\n" if k is odd else " ||") }}
{%- endfor %}
        return NULL;
    }
    {{ prefix }}_control_law(&y, &obs, &ref, &cmd);
    return Py_BuildValue("(dd)", (double)cmd.thrust, (double)cmd.torque);
}

/* step(state[{{ nx }}], y[{{ ny }}], r[{{ nr }}]) -> (T, tau, status); state is updated in place. */
static PyObject *py_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Py_buffer state, y, r;
    Py_ssize_t one = 1;
    {{ prefix }}_command cmd;
    {{ prefix }}_status status;
    (void)self;
    if (nargs != 3) {
        PyErr_SetString(PyExc_TypeError, "step(state, y, r) takes 3 arguments");
        return NULL;
    }
    if (open_buffer(args[0], &state, &one, {{ nx }}, 1)) {
        return NULL;
    }
    if (open_buffer(args[1], &y, &one, {{ ny }}, 0)) {
        PyBuffer_Release(&state);
        return NULL;
    }
    if (open_buffer(args[2], &r, &one, {{ nr }}, 0)) {
        PyBuffer_Release(&state);
        PyBuffer_Release(&y);
        return NULL;
    }
    status = {{ prefix }}_step(({{ prefix }}_observer *)state.buf, (const {{ prefix }}_measurement *)y.buf,
                         (const {{ prefix }}_reference *)r.buf, &cmd);
    PyBuffer_Release(&state);
    PyBuffer_Release(&y);
    PyBuffer_Release(&r);
    return Py_BuildValue("(ddi)", (double)cmd.thrust, (double)cmd.torque, status);
}

static void control_law_body(size_t n, void **b) {
    {{ prefix }}_control_law_batch(n, b[0], b[1], b[2], b[3]);
}

static void step_body(size_t n, void **b) {
    size_t i;
    real *status = b[4];
    {{ prefix }}_status s;
    for (i = 0; i < n; ++i) {
        s = {{ prefix }}_step(({{ prefix }}_observer *)b[0] + i, (const {{ prefix }}_measurement *)b[1] + i,
                        (const {{ prefix }}_reference *)b[2] + i, ({{ prefix }}_command *)b[3] + i);
        status[i] = (real)s;
    }
}

static void init_body(size_t n, void **b) {
    size_t i;
    real *status = b[2];
    for (i = 0; i < n; ++i) {
        status[i] = (real){{ prefix }}_init(({{ prefix }}_observer *)b[0] + i,
                                       (const {{ prefix }}_measurement *)b[1] + i);
    }
}

static void reference_body(size_t n, void **b) {
    size_t i;
    real *t = b[0], *out = b[1];
    for (i = 0; i < n; ++i) {
        {{ prefix }}_reference_at(t[i], ({{ prefix }}_reference *)(out + {{ nd }} * i), out + {{ nd }} * i + {{ nr }});
    }
}

/* t (s, double) as (ticks, offset), split in double. */
static {{ prefix }}_time time_of(double t) {
    double whole = floor(t * {{ rate_hz|float }});
    {{ prefix }}_time time;
    time.ticks = fabs(whole) < 2147483648.0 ? (long)whole : 0;
    time.offset = (real)(t - (double)time.ticks / {{ rate_hz|float }});
    return time;
}

/* reference_seconds_batch(t[N] of double, out[N,{{ nd }}]): each t split in double into
 * (ticks, offset), so that a float32 reference is as precise as its time struct allows. */
static PyObject *py_reference_seconds_batch(PyObject *self, PyObject *const *args,
                                            Py_ssize_t nargs) {
    Py_buffer times, out;
    Py_ssize_t rows, i;
    (void)self;
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "reference_seconds_batch(t, out) takes 2 arguments");
        return NULL;
    }
    if (PyObject_GetBuffer(args[0], &times, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) {
        return NULL;
    }
    if (times.itemsize != (Py_ssize_t)sizeof(double) || times.format == NULL ||
        times.format[0] != 'd' || times.format[1] != '\0') {
        PyBuffer_Release(&times);
        PyErr_SetString(PyExc_TypeError, "expected a contiguous array of double");
        return NULL;
    }
    rows = times.len / (Py_ssize_t)sizeof(double);
    if (open_buffer(args[1], &out, &rows, {{ nd }}, 1)) {
        PyBuffer_Release(&times);
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS
    for (i = 0; i < rows; ++i) {
        {{ prefix }}_time time = time_of(((const double *)times.buf)[i]);
        {{ prefix }}_reference_at_time(&time, ({{ prefix }}_reference *)((real *)out.buf + {{ nd }} * i),
                                 (real *)out.buf + {{ nd }} * i + {{ nr }});
    }
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&times);
    PyBuffer_Release(&out);
    Py_RETURN_NONE;
}

/* control_law_batch(y[N,{{ ny }}], xhat[N,{{ nx }}], r[N,{{ nr }}], out[N,{{ nu }}]) */
static PyObject *py_control_law_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    static const Py_ssize_t widths[] = {{ "{" }}{{ ny }}, {{ nx }}, {{ nr }}, {{ nu }}};
    static const int writable[] = {0, 0, 0, 1};
    (void)self;
    return run_batch(args, nargs, widths, writable, 4, control_law_body);
}

/* step_batch(state[N,{{ nx }}], y[N,{{ ny }}], r[N,{{ nr }}], out[N,{{ nu }}], status[N]) */
static PyObject *py_step_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    static const Py_ssize_t widths[] = {{ "{" }}{{ nx }}, {{ ny }}, {{ nr }}, {{ nu }}, 1};
    static const int writable[] = {1, 0, 0, 1, 1};
    (void)self;
    return run_batch(args, nargs, widths, writable, 5, step_body);
}

/* init_batch(state[N,{{ nx }}], y[N,{{ ny }}], status[N]) */
static PyObject *py_init_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    static const Py_ssize_t widths[] = {{ "{" }}{{ nx }}, {{ ny }}, 1};
    static const int writable[] = {1, 0, 1};
    (void)self;
    return run_batch(args, nargs, widths, writable, 3, init_body);
}

/* reference_batch(t[N], out[N,{{ nd }}]) */
static PyObject *py_reference_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    static const Py_ssize_t widths[] = {1, {{ nd }}};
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

static const Py_ssize_t column_widths[] = {{ "{" }}{{ columns|map(attribute="1.width")|join(", ") }}};
#define COLUMNS {{ names|length }}

/* control_law_columns(out[N,{{ nu }}], {{ names|join(", ") }}) */
static PyObject *py_control_law_columns(PyObject *self, PyObject *const *args,
                                        Py_ssize_t nargs) {
    Py_buffer out, views[COLUMNS];
    column c[COLUMNS];
    Py_ssize_t rows = -1, i, k;
    (void)self;
    if (nargs != 1 + COLUMNS) {
        PyErr_SetString(PyExc_TypeError, "control_law_columns takes out and {{ names|length }} columns");
        return NULL;
    }
    if (open_buffer(args[0], &out, &rows, {{ nu }}, 1)) {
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
        {{ prefix }}_measurement y;
        {{ prefix }}_observer obs = {{ macros.zeros(layout.observer, true) }};
        {{ prefix }}_reference ref;
        {{ prefix }}_command cmd;
{% for s, f in columns %}
{% set k = loop.index0 %}
{% for j in range(f.width) %}
        {{ local[s.name] }}.{{ f.name }}{{ "[%d]"|format(j) if f.width > 1 else "" }} = c[{{ k }}].data[i * c[{{ k }}].stride{{ " + %d"|format(j) if j else "" }}];
{% endfor %}
{% endfor %}
        {{ prefix }}_control_law(&y, &obs, &ref, &cmd);
{% for f in layout.command.fields %}
{% set o = layout.command.offset(f.name) %}
        ((real *)out.buf)[{{ nu }} * i{{ " + %d"|format(o) if o else "" }}] = cmd.{{ f.name }};
{% endfor %}
    }
    Py_END_ALLOW_THREADS
    for (k = 0; k < COLUMNS; ++k) {
        PyBuffer_Release(&views[k]);
    }
    PyBuffer_Release(&out);
    Py_RETURN_NONE;
}

{% include "entries.c" %}

static PyMethodDef methods[] = {
    {"entry", (PyCFunction)(void (*)(void))py_entry, METH_FASTCALL,
     "entry(name, fallback, *bound): control_law, init, step or reference, reading floats, "
     "tuples and arrays of {{ real }} in place, the rest to fallback."},
    {"control_law_columns", (PyCFunction)(void (*)(void))py_control_law_columns, METH_FASTCALL,
     "control_law over N rows given as separate (broadcastable) columns, into out[N,{{ nu }}]."},
    {"control_law", (PyCFunction)(void (*)(void))py_control_law, METH_FASTCALL,
     "The continuous-time control law, unsaturated: (T, tau)."},
    {"step", (PyCFunction)(void (*)(void))py_step, METH_FASTCALL,
     "One tick; updates the observer state in place: (T, tau, status)."},
    {"control_law_batch", (PyCFunction)(void (*)(void))py_control_law_batch, METH_FASTCALL,
     "control_law over N rows, into out[N,{{ nu }}]."},
    {"step_batch", (PyCFunction)(void (*)(void))py_step_batch, METH_FASTCALL,
     "step over N rows, in place."},
    {"init_batch", (PyCFunction)(void (*)(void))py_init_batch, METH_FASTCALL,
     "init over N rows, in place."},
    {"reference_batch", (PyCFunction)(void (*)(void))py_reference_batch, METH_FASTCALL,
     "The reference and its derivatives up to the fourth, into out[N,{{ nd }}]."},
    {"reference_seconds_batch", (PyCFunction)(void (*)(void))py_reference_seconds_batch,
     METH_FASTCALL, "The reference at times t[N] given in double, into out[N,{{ nd }}]."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "{{ module }}", "Generated hovercraft controller ({{ real }}).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit_{{ module }}(void) {
    PyObject *m;
    import_array();
    m = PyModule_Create(&module);
    if (m == NULL) {
        return NULL;
    }
    if (PyModule_AddStringConstant(m, "design_digest", "{{ digest }}") ||
{% for flag in (layout.flags|rejectattr("saturates")|list) + (layout.saturation_flags|list) %}
        PyModule_AddIntConstant(m, "{{ flag.name }}", {{ PREFIX }}_{{ flag.name }}) ||
{% endfor %}
        PyModule_AddObject(m, "rate_hz", PyFloat_FromDouble((double){{ PREFIX }}_RATE_HZ))) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
