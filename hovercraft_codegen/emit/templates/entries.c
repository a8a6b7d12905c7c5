{# The wrapper's entry points: control_law, init, step and reference for one vehicle or a batch.
   Exact Python floats, tuples and lists of them, and C-contiguous arrays of the variant's
   type are read in place (their data pointer); single vehicle or batch is decided here.
   Anything else goes, unchanged, to the fallback, the wrapper's Python method, which
   validates, converts and raises the errors: this code formats none. `entry(name, fallback,
   *bound)` makes each entry a builtin whose self is (fallback, *bound), so a call costs no
   more than a call of the function itself. #}
{% set nx, nr = layout.observer.size, layout.reference.size %}
{% set ns = namespace(width=1, psi=0, measurement=[], reference=[]) %}
{% for s in layout.structs %}{% for f in s.fields %}{% if f.width > ns.width %}{% set ns.width = f.width %}{% endif %}{% endfor %}{% endfor %}
{% for s, f in columns %}{% if f.name == "psi" %}{% set ns.psi = loop.index0 %}{% endif %}{% endfor %}
{% for f in layout.measurement.fields %}{% set ns.measurement = ns.measurement + [(layout.measurement, f)] %}{% endfor %}
{% for f in layout.reference.fields %}{% set ns.reference = ns.reference + [(layout.reference, f)] %}{% endfor %}
{% set measurement_columns, reference_columns = ns.measurement, ns.reference %}
/* ---- entries: single or batch, read in place, anything else to the fallback ---- */
#define REAL_TYPE {{ "NPY_FLOAT" if single else "NPY_DOUBLE" }}
#define WIDTH_MAX {{ ns.width }}

/* One argument: a row (stride 0) or rows of `stride` reals from `data`. */
typedef struct {
    const real *data;
    Py_ssize_t stride;
    real row[WIDTH_MAX];
} view;

static int is_real_array(PyObject *obj) {
    PyArrayObject *a = (PyArrayObject *)obj;
    return PyArray_CheckExact(obj) && PyArray_TYPE(a) == REAL_TYPE && PyArray_ISCARRAY_RO(a) &&
           PyArray_ISNOTSWAPPED(a);
}

/* Rows of a batch given by `obj` (a 1-d array of reals), 0 for a single value (an exact
 * float or a 0-d array), -1 for anything else. */
static Py_ssize_t batch_rows(PyObject *obj) {
    if (PyFloat_Check(obj)) {
        return 0;
    }
    if (!is_real_array(obj) || PyArray_NDIM((PyArrayObject *)obj) > 1) {
        return -1;
    }
    return PyArray_NDIM((PyArrayObject *)obj) == 0 ? 0 : PyArray_DIM((PyArrayObject *)obj, 0);
}

/* Like batch_rows for times, which are double in both variants. */
static Py_ssize_t time_rows(PyObject *obj) {
    PyArrayObject *a = (PyArrayObject *)obj;
    if (PyFloat_Check(obj)) {
        return 0;
    }
    if (!PyArray_CheckExact(obj) || PyArray_TYPE(a) != NPY_DOUBLE || !PyArray_ISCARRAY_RO(a) ||
        !PyArray_ISNOTSWAPPED(a) || PyArray_NDIM(a) > 1) {
        return -1;
    }
    return PyArray_NDIM(a) == 0 ? 0 : PyArray_DIM(a, 0);
}

/* 1 if `obj` is one row of `width` reals (a float, a tuple or list of floats, an array of
 * shape () or (width,)) or, for rows > 0, rows of them (shape (rows,) or (rows, width)). */
static int read_view(PyObject *obj, Py_ssize_t width, Py_ssize_t rows, view *v) {
    v->stride = 0;
    v->data = v->row;
    if (width == 1 && PyFloat_Check(obj)) {
        v->row[0] = (real)PyFloat_AS_DOUBLE(obj);
        return 1;
    }
    if ((PyTuple_CheckExact(obj) || PyList_CheckExact(obj)) && width > 1 &&
        Py_SIZE(obj) == width) {
        PyObject **items = PySequence_Fast_ITEMS(obj);
        Py_ssize_t j;
        for (j = 0; j < width; ++j) {
            if (!PyFloat_Check(items[j])) {
                return 0;
            }
            v->row[j] = (real)PyFloat_AS_DOUBLE(items[j]);
        }
        return 1;
    }
    if (is_real_array(obj)) {
        PyArrayObject *a = (PyArrayObject *)obj;
        const int nd = PyArray_NDIM(a);
        const npy_intp *dims = PyArray_DIMS(a);
        v->data = PyArray_DATA(a);
        if (width == 1 ? nd == 0 : nd == 1 && dims[0] == width) {
            return 1;
        }
        v->stride = width;
        return rows > 0 && (width == 1 ? nd == 1 && dims[0] == rows
                                       : nd == 2 && dims[0] == rows && dims[1] == width);
    }
    return 0;
}

/* The arguments in the order of `names`, from positions and keywords; 0 if they are not
 * exactly these (the fallback then says what is wrong). */
static int arguments(PyObject *const *args, Py_ssize_t nargs, PyObject *kwnames,
                     const char *const *names, Py_ssize_t count, PyObject **out) {
    Py_ssize_t i, k, keywords = kwnames ? PyTuple_GET_SIZE(kwnames) : 0;
    if (nargs + keywords != count) {
        return 0;
    }
    for (i = 0; i < count; ++i) {
        out[i] = i < nargs ? args[i] : NULL;
    }
    for (k = 0; k < keywords; ++k) {
        PyObject *key = PyTuple_GET_ITEM(kwnames, k);
        for (i = nargs; i < count && PyUnicode_CompareWithASCIIString(key, names[i]) != 0; ++i) {
        }
        if (i == count || out[i] != NULL) {
            return 0;
        }
        out[i] = args[nargs + k];
    }
    return 1;
}

/* The call as the caller made it, to the fallback (the first item of the entry's self). */
static PyObject *to_fallback(PyObject *self, PyObject *const *args, Py_ssize_t nargs,
                             PyObject *kwnames) {
    return PyObject_Vectorcall(PyTuple_GET_ITEM(self, 0), args, (size_t)nargs, kwnames);
}

static PyObject *new_reals(Py_ssize_t rows, Py_ssize_t width) {
    npy_intp dims[2];
    dims[0] = rows;
    dims[1] = width;
    return rows == 0 ? PyArray_SimpleNew(1, &dims[1], REAL_TYPE)
                     : PyArray_SimpleNew(width == 1 ? 1 : 2, dims, REAL_TYPE);
}

/* A tuple of `count` new references (stolen), NULL if one of them is. */
static PyObject *tuple_of(PyObject **items, Py_ssize_t count) {
    PyObject *tuple = NULL;
    Py_ssize_t i;
    for (i = 0; i < count; ++i) {
        if (items[i] == NULL) {
            goto done;
        }
    }
    tuple = PyTuple_New(count);
  done:
    for (i = 0; i < count; ++i) {
        if (tuple != NULL) {
            PyTuple_SET_ITEM(tuple, i, items[i]);
        } else {
            Py_XDECREF(items[i]);
        }
    }
    return tuple;
}

{% macro copy_in(cols, first) %}
{% for s, f in cols %}
{% set k = first + loop.index0 %}
{% for j in range(f.width) %}
            {{ local[s.name] }}.{{ f.name }}{{ "[%d]"|format(j) if f.width > 1 else "" }} = v[{{ k }}].data[i * v[{{ k }}].stride{{ " + %d"|format(j) if j else "" }}];
{% endfor %}
{% endfor %}
{% endmacro %}
static const char *const law_names[] = {{ "{" }}{% for s, f in columns %}"{{ f.name }}"{{ ", " if not loop.last else "" }}{% endfor %}};
static const Py_ssize_t law_widths[] = {{ "{" }}{{ columns|map(attribute="1.width")|join(", ") }}};

/* control_law({{ columns|map(attribute="1.name")|join(", ") }}) */
static PyObject *py_control_law_any(PyObject *self, PyObject *const *args, Py_ssize_t nargs,
                                    PyObject *kwnames) {
    PyObject *in[{{ columns|length }}], *out[2];
    view v[{{ columns|length }}];
    Py_ssize_t rows, i;
    real *thrust, *torque;
    if (!arguments(args, nargs, kwnames, law_names, {{ columns|length }}, in) ||
        (rows = batch_rows(in[{{ ns.psi }}])) < 0) {
        return to_fallback(self, args, nargs, kwnames);
    }
    for (i = 0; i < {{ columns|length }}; ++i) {
        if (!read_view(in[i], law_widths[i], rows, &v[i])) {
            return to_fallback(self, args, nargs, kwnames);
        }
    }
    if (rows == 0) {
        {{ prefix }}_measurement y;
        {{ prefix }}_observer obs = {{ macros.zeros(layout.observer, true) }};
        {{ prefix }}_reference ref;
        {{ prefix }}_command cmd;
        i = 0;
{{ copy_in(columns, 0) }}
        {{ prefix }}_control_law(&y, &obs, &ref, &cmd);
        out[0] = PyFloat_FromDouble((double)cmd.thrust);
        out[1] = PyFloat_FromDouble((double)cmd.torque);
        return tuple_of(out, 2);
    }
    out[0] = new_reals(rows, 1);
    out[1] = new_reals(rows, 1);
    if (out[0] == NULL || out[1] == NULL) {
        return tuple_of(out, 2);
    }
    thrust = PyArray_DATA((PyArrayObject *)out[0]);
    torque = PyArray_DATA((PyArrayObject *)out[1]);
    Py_BEGIN_ALLOW_THREADS  /* the arrays stay referenced by the call */
    for (i = 0; i < rows; ++i) {
        {{ prefix }}_measurement y;
        {{ prefix }}_observer obs = {{ macros.zeros(layout.observer, true) }};
        {{ prefix }}_reference ref;
        {{ prefix }}_command cmd;
{{ copy_in(columns, 0) }}
        {{ prefix }}_control_law(&y, &obs, &ref, &cmd);
        thrust[i] = cmd.thrust;
        torque[i] = cmd.torque;
    }
    Py_END_ALLOW_THREADS
    return tuple_of(out, 2);
}

static const char *const init_names[] = {{ "{" }}{% for n in layout.measurement.names %}"{{ n }}"{{ ", " if not loop.last else "" }}{% endfor %}};
static const Py_ssize_t init_widths[] = {{ "{" }}{{ layout.measurement.widths|join(", ") }}};

/* init({{ layout.measurement.names|join(", ") }}) -> state (the fallback raises
 * for a non-finite measurement) */
static PyObject *py_init_any(PyObject *self, PyObject *const *args, Py_ssize_t nargs,
                             PyObject *kwnames) {
    PyObject *in[{{ layout.measurement.fields|length }}], *state;
    view v[{{ layout.measurement.fields|length }}];
    Py_ssize_t rows, i;
    {{ prefix }}_observer *obs;
    if (!arguments(args, nargs, kwnames, init_names, {{ layout.measurement.fields|length }}, in) ||
        (rows = batch_rows(in[{{ layout.measurement.names.index("psi") }}])) < 0) {
        return to_fallback(self, args, nargs, kwnames);
    }
    for (i = 0; i < {{ layout.measurement.fields|length }}; ++i) {
        if (!read_view(in[i], init_widths[i], rows, &v[i])) {
            return to_fallback(self, args, nargs, kwnames);
        }
    }
    if ((state = new_reals(rows, {{ nx }})) == NULL) {
        return NULL;
    }
    obs = PyArray_DATA((PyArrayObject *)state);
    for (i = 0; i < (rows == 0 ? 1 : rows); ++i) {
        {{ prefix }}_measurement y;
{{ copy_in(measurement_columns, 0) }}
        if ({{ prefix }}_init(&obs[i], &y) != {{ PREFIX }}_OK) {
            Py_DECREF(state);
            return to_fallback(self, args, nargs, kwnames);
        }
    }
    return state;
}

static const char *const step_names[] = {{ "{" }}"state"{% for n in layout.measurement.names + layout.reference.names %}, "{{ n }}"{% endfor %}};
static const Py_ssize_t step_widths[] = {{ "{" }}{{ nx }}, {{ (layout.measurement.widths + layout.reference.widths)|join(", ") }}};
#define STEP_ARGS {{ 1 + layout.measurement.fields|length + layout.reference.fields|length }}

/* step(state, {{ (layout.measurement.names + layout.reference.names)|join(", ") }})
 * -> (T, tau, status); the state, ({{ nx }},) or (N, {{ nx }}), is updated in place. */
static PyObject *py_step_any(PyObject *self, PyObject *const *args, Py_ssize_t nargs,
                             PyObject *kwnames) {
    PyObject *in[STEP_ARGS], *out[3];
    PyArrayObject *state;
    view v[STEP_ARGS];
    Py_ssize_t rows, i;
    real *thrust, *torque;
    npy_int32 *flags;
    npy_intp count;
    if (!arguments(args, nargs, kwnames, step_names, STEP_ARGS, in) ||
        !is_real_array(in[0]) || !PyArray_ISWRITEABLE((PyArrayObject *)in[0])) {
        return to_fallback(self, args, nargs, kwnames);
    }
    state = (PyArrayObject *)in[0];
    if (PyArray_NDIM(state) == 1 && PyArray_DIM(state, 0) == {{ nx }}) {
        rows = 0;
    } else if (PyArray_NDIM(state) == 2 && PyArray_DIM(state, 1) == {{ nx }}) {
        rows = PyArray_DIM(state, 0);
    } else {
        return to_fallback(self, args, nargs, kwnames);
    }
    for (i = 1; i < STEP_ARGS; ++i) {
        if (!read_view(in[i], step_widths[i], rows, &v[i])) {
            return to_fallback(self, args, nargs, kwnames);
        }
    }
    if (rows == 0) {
        {{ prefix }}_measurement y;
        {{ prefix }}_reference ref;
        {{ prefix }}_command cmd;
        {{ prefix }}_status status;
        i = 0;
{{ copy_in(measurement_columns, 1) }}
{{ copy_in(reference_columns, 1 + layout.measurement.fields|length) }}
        status = {{ prefix }}_step(PyArray_DATA(state), &y, &ref, &cmd);
        out[0] = PyFloat_FromDouble((double)cmd.thrust);
        out[1] = PyFloat_FromDouble((double)cmd.torque);
        out[2] = PyLong_FromLong(status);
        return tuple_of(out, 3);
    }
    count = rows;
    out[0] = new_reals(rows, 1);
    out[1] = new_reals(rows, 1);
    out[2] = PyArray_SimpleNew(1, &count, NPY_INT32);
    if (out[0] == NULL || out[1] == NULL || out[2] == NULL) {
        return tuple_of(out, 3);
    }
    thrust = PyArray_DATA((PyArrayObject *)out[0]);
    torque = PyArray_DATA((PyArrayObject *)out[1]);
    flags = PyArray_DATA((PyArrayObject *)out[2]);
    Py_BEGIN_ALLOW_THREADS  /* the arrays stay referenced by the call */
    for (i = 0; i < rows; ++i) {
        {{ prefix }}_measurement y;
        {{ prefix }}_reference ref;
        {{ prefix }}_command cmd;
{{ copy_in(measurement_columns, 1) }}
{{ copy_in(reference_columns, 1 + layout.measurement.fields|length) }}
        flags[i] = {{ prefix }}_step(({{ prefix }}_observer *)PyArray_DATA(state) + i, &y, &ref, &cmd);
        thrust[i] = cmd.thrust;
        torque[i] = cmd.torque;
    }
    Py_END_ALLOW_THREADS
    return tuple_of(out, 3);
}

/* reference(t) -> kind(p_d, ..., p_d''''), each (2,) or (N, 2), t (s) a float or a float64 array
 * in both variants, passed to C as (ticks, offset) like reference_seconds_batch; kind, the
 * second item of self, is the wrapper's Reference; the fallback raises for non-finite t. */
static PyObject *py_reference_any(PyObject *self, PyObject *const *args, Py_ssize_t nargs,
                                  PyObject *kwnames) {
    static const char *const names[] = {"t"};
    PyObject *t, *parts[{{ layout.reference.fields|length + 1 }}], *items, *packed, *result;
    const double *times;
    real *data[{{ layout.reference.fields|length + 1 }}];
    double scalar;
    Py_ssize_t rows, i, k;
    if (!arguments(args, nargs, kwnames, names, 1, &t) || (rows = time_rows(t)) < 0) {
        return to_fallback(self, args, nargs, kwnames);
    }
    if (PyFloat_Check(t)) {
        scalar = PyFloat_AS_DOUBLE(t);
        times = &scalar;
    } else {
        times = PyArray_DATA((PyArrayObject *)t);
    }
    for (i = 0; i < (rows == 0 ? 1 : rows); ++i) {
        if (!isfinite(times[i])) {
            return to_fallback(self, args, nargs, kwnames);
        }
    }
    for (k = 0; k < {{ layout.reference.fields|length + 1 }}; ++k) {
        parts[k] = new_reals(rows, 2);
        data[k] = parts[k] != NULL ? PyArray_DATA((PyArrayObject *)parts[k]) : NULL;
    }
    if ((items = tuple_of(parts, {{ layout.reference.fields|length + 1 }})) == NULL) {
        return NULL;
    }
    for (i = 0; i < (rows == 0 ? 1 : rows); ++i) {
        {{ prefix }}_reference ref;
        {{ prefix }}_time time = time_of(times[i]);
        {{ prefix }}_reference_at_time(&time, &ref, data[{{ layout.reference.fields|length }}] + {{ extra }} * i);
{% for f in layout.reference.fields %}
{% for j in range(f.width) %}
        data[{{ layout.reference.names.index(f.name) }}][{{ f.width }} * i + {{ j }}] = ref.{{ f.name }}[{{ j }}];
{% endfor %}
{% endfor %}
    }
    /* kind(items), as the namedtuple's own __new__ does: tuple.__new__(kind, items) */
    packed = PyTuple_Pack(1, items);
    Py_DECREF(items);
    if (packed == NULL) {
        return NULL;
    }
    result = PyTuple_Type.tp_new((PyTypeObject *)PyTuple_GET_ITEM(self, 1), packed, NULL);
    Py_DECREF(packed);
    return result;
}

static PyMethodDef entries[] = {
{% for name, doc in [("control_law", "The continuous-time law, one vehicle or a batch: (T, tau)."),
                     ("init", "The observer state from a first measurement, one vehicle or a batch."),
                     ("step", "One tick, one vehicle or a batch; the state in place: (T, tau, status)."),
                     ("reference", "The reference and its derivatives at t (a number or an array).")] %}
    {"{{ name }}", (PyCFunction)(void (*)(void))py_{{ name }}_any, METH_FASTCALL | METH_KEYWORDS,
     "{{ doc }}"},
{% endfor %}
};

/* entry(name, fallback, *bound): the entry `name`, its self (fallback, *bound). */
static PyObject *py_entry(PyObject *module, PyObject *const *args, Py_ssize_t nargs) {
    size_t i;
    Py_ssize_t k;
    PyObject *self, *entry;
    if (nargs < 2 || !PyUnicode_Check(args[0])) {
        PyErr_SetString(PyExc_TypeError, "entry(name, fallback, *bound)");
        return NULL;
    }
    for (i = 0; i < sizeof entries / sizeof entries[0]; ++i) {
        if (PyUnicode_CompareWithASCIIString(args[0], entries[i].ml_name) == 0) {
            if ((self = PyTuple_New(nargs - 1)) == NULL) {
                return NULL;
            }
            for (k = 1; k < nargs; ++k) {
                Py_INCREF(args[k]);
                PyTuple_SET_ITEM(self, k - 1, args[k]);
            }
            entry = PyCFunction_NewEx(&entries[i], self, PyModule_GetNameObject(module));
            Py_DECREF(self);
            return entry;
        }
    }
    PyErr_Format(PyExc_ValueError, "entry: no entry %R", args[0]);
    return NULL;
}
