{{ stamp }}
/* CPython binding of the analysed loops: n ticks of a loop per call, with the measurement
   delay's shift register, and optionally the frame P carried by the tick Jacobians
   (P <- J P), re-orthonormalised each tick by modified Gram-Schmidt. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "loop_kernels.h"

typedef double real;

#define CORE {{ core }}
#define MEASURED {{ measured }}
#define PARAMETERS {{ parameters }}
#define OUTPUTS {{ outputs }}

typedef int (*kernel)(const real **arg, real **res, int *iw, real *w, int mem);
typedef int (*sizes)(int *sz_arg, int *sz_res, int *sz_iw, int *sz_w);

typedef struct {
    kernel tick, jacobian;
    sizes tick_work, jacobian_work;
    Py_ssize_t reference; /* reals of r per tick */
} Loop;

static const Loop LOOPS[] = {
{% for analysed in loops %}
    {{ "{" }}{{ analysed.name }}_tick, {{ analysed.name }}_jacobian, {{ analysed.name }}_tick_work,
     {{ analysed.name }}_jacobian_work, {{ analysed.reference }}{{ "}" }},
{% endfor %}
};

/* The work memory of CasADi's calling convention: argument and result pointers beyond the
   function's own, integers and reals, as large as the larger kernel of a loop needs. */
typedef struct {
    const real **arg;
    real **res;
    int *iw;
    real *w;
} Work;

static void release(Work *work) {
    free(work->arg);
    free(work->res);
    free(work->iw);
    free(work->w);
}

static int reserve(Work *work, const Loop *loop) {
    int arg[2], res[2], iw[2], w[2], i, most[4] = {4, 4, 1, 1};
    loop->tick_work(&arg[0], &res[0], &iw[0], &w[0]);
    loop->jacobian_work(&arg[1], &res[1], &iw[1], &w[1]);
    for (i = 0; i < 2; ++i) {
        most[0] = arg[i] > most[0] ? arg[i] : most[0];
        most[1] = res[i] > most[1] ? res[i] : most[1];
        most[2] = iw[i] > most[2] ? iw[i] : most[2];
        most[3] = w[i] > most[3] ? w[i] : most[3];
    }
    work->arg = malloc(sizeof(real *) * (size_t)most[0]);
    work->res = malloc(sizeof(real *) * (size_t)most[1]);
    work->iw = malloc(sizeof(int) * (size_t)most[2]);
    work->w = malloc(sizeof(real) * (size_t)most[3]);
    return work->arg && work->res && work->iw && work->w ? 0 : -1;
}

/* new (rows x k) = a (rows x CORE, column-major) * p (CORE x k, row-major), added to new
   when `add` */
static void times(real *out, const real *a, Py_ssize_t rows, const real *p, Py_ssize_t k,
                  int add) {
    Py_ssize_t i, j, c;
    for (i = 0; i < rows; ++i) {
        for (c = 0; c < k; ++c) {
            real sum = add ? out[i * k + c] : 0;
            for (j = 0; j < CORE; ++j) {
                sum += a[i + rows * j] * p[j * k + c];
            }
            out[i * k + c] = sum;
        }
    }
}

/* The frame (n x k, row-major) after one tick: the core rows by the tick's Jacobians, the
   shift register's rows moved up by one measurement, the newest the measurement's rows. */
static void propagate(real *next, const real *frame, Py_ssize_t delay, Py_ssize_t k,
                      const real *jc, const real *jy, const real *dy, real *py) {
    const real *delayed = frame + CORE * k;
    if (delay == 0) {
        times(py, dy, MEASURED, frame, k, 0);
        delayed = py;
    }
    times(next, jc, CORE, frame, k, 0);
    {
        Py_ssize_t i, j, c;
        for (i = 0; i < CORE; ++i) {
            for (c = 0; c < k; ++c) {
                real sum = next[i * k + c];
                for (j = 0; j < MEASURED; ++j) {
                    sum += jy[i + CORE * j] * delayed[j * k + c];
                }
                next[i * k + c] = sum;
            }
        }
    }
    if (delay > 0) {
        memcpy(next + CORE * k, frame + (CORE + MEASURED) * k,
               sizeof(real) * (size_t)(MEASURED * (delay - 1) * k));
        times(next + (CORE + MEASURED * (delay - 1)) * k, dy, MEASURED, frame, k, 0);
    }
}

/* Modified Gram-Schmidt of the columns of frame (n x k): log of each stretch into logs. */
static void orthonormalise(real *frame, Py_ssize_t n, Py_ssize_t k, real *logs) {
    Py_ssize_t i, j, c;
    for (c = 0; c < k; ++c) {
        real norm = 0;
        for (j = 0; j < c; ++j) {
            real dot = 0;
            for (i = 0; i < n; ++i) {
                dot += frame[i * k + j] * frame[i * k + c];
            }
            for (i = 0; i < n; ++i) {
                frame[i * k + c] -= dot * frame[i * k + j];
            }
        }
        for (i = 0; i < n; ++i) {
            norm += frame[i * k + c] * frame[i * k + c];
        }
        norm = sqrt(norm);
        logs[c] = log(norm);
        for (i = 0; i < n; ++i) {
            frame[i * k + c] /= norm;
        }
    }
}

typedef struct {
    const Loop *loop;
    Py_ssize_t ticks, delay, k;
    int mode; /* 0 ticks, 1 frame by the Jacobians, 2 and re-orthonormalised */
    real *core, *shift, *frame, *out, *logs;
    const real *reference, *params;
} Flight;

static int fly(const Flight *f) {
    Py_ssize_t n = CORE + MEASURED * f->delay, t;
    real now[MEASURED], dy[MEASURED * CORE], next[CORE], jc[CORE * CORE], jy[CORE * MEASURED];
    real *carried = NULL, *py = NULL;
    Work work = {NULL, NULL, NULL, NULL};
    int failed = reserve(&work, f->loop);
    if (!failed && f->mode) {
        carried = malloc(sizeof(real) * (size_t)(n * f->k));
        py = malloc(sizeof(real) * (size_t)(MEASURED * f->k));
        failed = carried == NULL || py == NULL;
    }
    for (t = 0; !failed && t < f->ticks; ++t) {
        const real *measure_arg[1];
        real *measure_res[2];
        measure_arg[0] = f->core;
        measure_res[0] = now;
        measure_res[1] = dy;
        measure(measure_arg, measure_res, NULL, NULL, 0);
        work.arg[0] = f->core;
        work.arg[1] = f->delay ? f->shift : now;
        work.arg[2] = f->reference + f->loop->reference * t;
        work.arg[3] = f->params;
        work.res[0] = next;
        work.res[1] = f->out + OUTPUTS * t;
        if (f->mode) {
            work.res[2] = jc;
            work.res[3] = jy;
            f->loop->jacobian(work.arg, work.res, work.iw, work.w, 0);
            propagate(carried, f->frame, f->delay, f->k, jc, jy, dy, py);
            memcpy(f->frame, carried, sizeof(real) * (size_t)(n * f->k));
            if (f->mode == 2) {
                orthonormalise(f->frame, n, f->k, f->logs + f->k * t);
            }
        } else {
            f->loop->tick(work.arg, work.res, work.iw, work.w, 0);
        }
        if (f->delay) {
            memmove(f->shift, f->shift + MEASURED, sizeof(real) * (size_t)(MEASURED * (f->delay - 1)));
            memcpy(f->shift + MEASURED * (f->delay - 1), now, sizeof now);
        }
        memcpy(f->core, next, sizeof next);
    }
    release(&work);
    free(carried);
    free(py);
    return failed ? -1 : 0;
}

{{ buffers }}

static Py_ssize_t length(const Py_buffer *view) {
    return view->len / (Py_ssize_t)sizeof(real);
}

/* fly(loop, core[CORE], shift[MEASURED d], reference[n R], params[PARAMETERS], out[n OUTPUTS],
       frame[(CORE + MEASURED d) k], logs[n k], mode): core, shift, out, frame and logs in place. */
static PyObject *py_fly(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    static const int writable[7] = {1, 1, 0, 0, 1, 1, 1};
    Py_buffer views[7];
    Py_ssize_t i, rows, n;
    long loop, mode;
    Flight f;
    const char *problem = NULL;
    int failed = 0;
    (void)self;
    if (nargs != 9) {
        PyErr_Format(PyExc_TypeError, "expected 9 arguments, found %zd", nargs);
        return NULL;
    }
    loop = PyLong_AsLong(args[0]);
    mode = PyLong_AsLong(args[8]);
    if (PyErr_Occurred()) {
        return NULL;
    }
    if (loop < 0 || loop >= (long)(sizeof LOOPS / sizeof LOOPS[0]) || mode < 0 || mode > 2) {
        PyErr_SetString(PyExc_ValueError, "no such loop or mode");
        return NULL;
    }
    for (i = 0; i < 7; ++i) {
        rows = -1;
        if (open_buffer(args[i + 1], &views[i], &rows, 1, writable[i])) {
            while (i-- > 0) {
                PyBuffer_Release(&views[i]);
            }
            return NULL;
        }
    }
    f.loop = &LOOPS[loop];
    f.mode = (int)mode;
    f.core = views[0].buf;
    f.shift = views[1].buf;
    f.reference = views[2].buf;
    f.params = views[3].buf;
    f.out = views[4].buf;
    f.frame = views[5].buf;
    f.logs = views[6].buf;
    f.ticks = length(&views[4]) / OUTPUTS;
    f.delay = length(&views[1]) / MEASURED;
    n = CORE + MEASURED * f.delay;
    f.k = length(&views[5]) / n;
    if (length(&views[0]) != CORE || length(&views[1]) % MEASURED || length(&views[3]) != PARAMETERS ||
        length(&views[4]) % OUTPUTS || length(&views[2]) != f.ticks * f.loop->reference) {
        problem = "core, shift register, reference, params or outputs of the wrong size";
    } else if (f.mode && (f.k < 1 || length(&views[5]) != n * f.k)) {
        problem = "the frame is not (state size) x k";
    } else if (f.mode == 2 && length(&views[6]) != f.ticks * f.k) {
        problem = "the log stretches are not ticks x k";
    } else {
        Py_BEGIN_ALLOW_THREADS
        failed = fly(&f);
        Py_END_ALLOW_THREADS
    }
    for (i = 0; i < 7; ++i) {
        PyBuffer_Release(&views[i]);
    }
    if (failed) {
        return PyErr_NoMemory();
    }
    if (problem) {
        PyErr_SetString(PyExc_ValueError, problem);
        return NULL;
    }
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"fly", (PyCFunction)(void (*)(void))py_fly, METH_FASTCALL,
     "Fly n ticks of a loop, in place."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "{{ module }}", "The analysed loops, tick by tick.", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit_{{ module }}(void) { return PyModule_Create(&module); }
