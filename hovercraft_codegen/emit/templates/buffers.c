/* Shared by the generated CPython bindings: argument and buffer parsing. */
static inline int read_pair(PyObject *obj, real out[2]) {
    PyObject *seq = PySequence_Fast(obj, "expected a sequence of 2 numbers");
    Py_ssize_t i;
    if (seq == NULL) {
        return -1;
    }
    if (PySequence_Fast_GET_SIZE(seq) != 2) {
        Py_DECREF(seq);
        PyErr_SetString(PyExc_ValueError, "expected a sequence of 2 numbers");
        return -1;
    }
    for (i = 0; i < 2; ++i) {
        double value = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, i));
        if (value == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return -1;
        }
        out[i] = (real)value;
    }
    Py_DECREF(seq);
    return 0;
}

static inline int read_number(PyObject *obj, real *out) {
    double value = PyFloat_AsDouble(obj);
    if (value == -1.0 && PyErr_Occurred()) {
        return -1;
    }
    *out = (real)value;
    return 0;
}

/* A C-contiguous buffer of `rows` x `width` reals; rows = -1 takes it from the buffer. */
static inline int open_buffer(PyObject *obj, Py_buffer *view, Py_ssize_t *rows, Py_ssize_t width,
                       int writable) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    Py_ssize_t count;
    if (PyObject_GetBuffer(obj, view, flags) != 0) {
        return -1;
    }
    if (view->itemsize != (Py_ssize_t)sizeof(real) || view->format == NULL ||
        view->format[0] != '{{ format }}' || view->format[1] != '\0') {
        PyBuffer_Release(view);
        PyErr_SetString(PyExc_TypeError, "expected a contiguous array of {{ real }}");
        return -1;
    }
    count = view->len / (Py_ssize_t)sizeof(real);
    if (*rows < 0 && count % width == 0) {
        *rows = count / width;
    }
    if (count != *rows * width) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "expected %zd x %zd values, found %zd", *rows, width, count);
        return -1;
    }
    return 0;
}

/* The batch calls: buffers of N rows; the outputs are written in place. */
static inline PyObject *run_batch(PyObject *const *args, Py_ssize_t nargs, const Py_ssize_t *widths,
                           const int *writable, Py_ssize_t count,
                           void (*body)(size_t, void **)) {
    Py_buffer views[6];
    void *bufs[6];
    Py_ssize_t rows = -1, i;
    if (nargs != count) {
        PyErr_Format(PyExc_TypeError, "expected %zd arguments, found %zd", count, nargs);
        return NULL;
    }
    for (i = 0; i < count; ++i) {
        if (open_buffer(args[i], &views[i], &rows, widths[i], writable[i])) {
            while (i-- > 0) {
                PyBuffer_Release(&views[i]);
            }
            return NULL;
        }
        bufs[i] = views[i].buf;
    }
    Py_BEGIN_ALLOW_THREADS
    body((size_t)rows, bufs);
    Py_END_ALLOW_THREADS
    for (i = 0; i < count; ++i) {
        PyBuffer_Release(&views[i]);
    }
    Py_RETURN_NONE;
}

