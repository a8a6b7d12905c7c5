{{ stamp }}
/* CPython binding of the simulation plant: RK4 over one control period, for N vehicles. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <string.h>

#include "plant_kernels.h"

typedef double real;

{{ buffers }}

static void step_body(size_t n, void **b) {
    size_t i;
    real *x = b[0];
    const real *u = b[1], *theta = b[2], *d = b[3];
    for (i = 0; i < n; ++i) {
        real next[{{ nx }}];
        const real *arg[4];
        real *res[1];
        arg[0] = x + {{ nx }} * i;
        arg[1] = u + {{ nu }} * i;
        arg[2] = theta + 2 * i;
        arg[3] = d + {{ disturbance_width }} * i;
        res[0] = next;
        plant_step(arg, res, NULL, NULL, 0);
        memcpy(x + {{ nx }} * i, next, sizeof next);
    }
}

/* step_batch(x[N,{{ nx }}] in place, u[N,{{ nu }}], theta[N,2] = (m, J), d[N,{{ disturbance_width }}]) */
static PyObject *py_step_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    static const Py_ssize_t widths[] = {{ "{" }}{{ nx }}, {{ nu }}, 2, {{ disturbance_width }}};
    static const int writable[] = {1, 0, 0, 0};
    (void)self;
    return run_batch(args, nargs, widths, writable, 4, step_body);
}

static PyMethodDef methods[] = {
    {"step_batch", (PyCFunction)(void (*)(void))py_step_batch, METH_FASTCALL,
     "Advance N plants by one control period, in place."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "{{ module }}", "Simulation plant (RK4, {{ substeps }} substeps).", -1,
    methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit_{{ module }}(void) { return PyModule_Create(&module); }
