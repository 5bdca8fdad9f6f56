/*
 * _ctree_module.c -- the Python entry points of the compiled tree builder (_ctree.c),
 * as the extension module sadrl._ctree.
 *
 * Why a module and not ctypes: a grid-world episode's fit takes ~20 us in C, and ctypes
 * spent ~6 us more converting its arguments (about 1 us per array pointer). Here each
 * array comes through the buffer protocol, checked for its type, dimensions and size,
 * in tens of nanoseconds. The computation runs without the GIL.
 *
 * sadrl.compiled_tree checks every argument before calling in and raises sadrl's named
 * errors; the checks here are a second line that keeps a wrong call from reading or
 * writing outside a buffer (ValueError).
 */

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>

int64_t sadrl_tree_fit_predict(
    const float *X, int64_t n_samples, int64_t n_features,
    const double *y, int64_t n_outputs, int64_t n_classes,
    int criterion, int64_t max_depth, int64_t min_samples_split, int64_t min_samples_leaf,
    int64_t max_features, double min_impurity_decrease, uint32_t rand_r_state,
    const float *X_val, int64_t n_val, double *out,
    int64_t node_capacity, int64_t *node_feature, double *node_threshold,
    int64_t *children_left, int64_t *children_right, double *node_value);
int64_t sadrl_split_fit_score(
    const double *X, int64_t n, int64_t n_features,
    const int64_t *labels, const double *targets, int64_t n_outputs, int constant_shortcut,
    const int64_t *perm, int64_t n_val,
    int criterion, int64_t max_depth, int64_t min_samples_split, int64_t min_samples_leaf,
    int64_t max_features, double min_impurity_decrease, uint32_t random_state,
    double epsilon);
int64_t sadrl_bin_counts(const double *a, int64_t n, int64_t dims, const double *lo,
                         const double *hi, int64_t bins, int64_t *counts, int64_t n_cells);
int64_t sadrl_splitter_seed(uint32_t seed);
int64_t sadrl_ctree_abi(void);

/* Buffers of these kinds: 'f' float32, 'd' float64, 'q' int64. */
static int take(PyObject *obj, Py_buffer *view, char kind, int min_ndim, int max_ndim,
                int writable, const char *name)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    const char *f;
    char c;
    int ok;
    if (PyObject_GetBuffer(obj, view, flags) != 0)
        return -1;
    f = view->format == NULL ? "B" : view->format;
    if (*f == '<' || *f == '=' || *f == '@')
        f++;
    c = f[0];
    ok = f[0] != '\0' && f[1] == '\0' && view->ndim >= min_ndim && view->ndim <= max_ndim;
    if (kind == 'q')
        ok = ok && (c == 'q' || c == 'l') && view->itemsize == 8;
    else
        ok = ok && c == kind && view->itemsize == (kind == 'f' ? 4 : 8);
    if (!ok) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "%s: not a C-ordered %s array of %d to %d dimensions",
                     name, kind == 'f' ? "float32" : kind == 'd' ? "float64" : "int64",
                     min_ndim, max_ndim);
        return -1;
    }
    return 0;
}

static void release(Py_buffer *views, int count)
{
    int i;
    for (i = 0; i < count; i++)
        PyBuffer_Release(&views[i]);
}

/* Integer and float arguments: -1 with an exception set if not convertible. */
static int i64(PyObject *o, int64_t *out)
{
    long long v = PyLong_AsLongLong(o);
    if (v == -1 && PyErr_Occurred())
        return -1;
    *out = (int64_t)v;
    return 0;
}

static int f64(PyObject *o, double *out)
{
    double v = PyFloat_AsDouble(o);
    if (v == -1.0 && PyErr_Occurred())
        return -1;
    *out = v;
    return 0;
}

static int u32(PyObject *o, uint32_t *out)
{
    int64_t v;
    if (i64(o, &v) != 0)
        return -1;
    if (v < 0 || v > (int64_t)UINT32_MAX) {
        PyErr_SetString(PyExc_ValueError, "a seed must lie in [0, 2**32)");
        return -1;
    }
    *out = (uint32_t)v;
    return 0;
}

static int nargs_is(Py_ssize_t nargs, Py_ssize_t want, const char *name)
{
    if (nargs == want)
        return 0;
    PyErr_Format(PyExc_TypeError, "%s takes %zd arguments (%zd given)", name, want, nargs);
    return -1;
}

static int too_small(const Py_buffer *v, int64_t items, const char *name)
{
    if (items < 0 || v->len / v->itemsize < items) {
        PyErr_Format(PyExc_ValueError, "%s holds fewer than %lld items", name, (long long)items);
        return 1;
    }
    return 0;
}

static PyObject *py_abi(PyObject *self, PyObject *unused)
{
    (void)self;
    (void)unused;
    return PyLong_FromLongLong(sadrl_ctree_abi());
}

static PyObject *py_splitter_seed(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    uint32_t seed;
    (void)self;
    if (nargs_is(nargs, 1, "splitter_seed") != 0 || u32(args[0], &seed) != 0)
        return NULL;
    return PyLong_FromLongLong(sadrl_splitter_seed(seed));
}

/* tree_fit_predict(x, y64, n_classes, criterion, max_depth, min_samples_split,
 *                  min_samples_leaf, max_features, min_impurity_decrease, rand_r_state,
 *                  x_val, out, nodes) -> node count or a negative code;
 * nodes: None or (feature, threshold, children_left, children_right, value). */
static PyObject *py_tree_fit_predict(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Py_buffer v[9];
    int held = 0, crit;
    int64_t n_classes, criterion, max_depth, mss, msl, mf, n, nf, no, n_val, width, cap = 0;
    int64_t rc;
    double mid;
    uint32_t seed;
    PyObject *nodes;
    (void)self;
    if (nargs_is(nargs, 13, "tree_fit_predict") != 0 || i64(args[2], &n_classes) != 0 ||
        i64(args[3], &criterion) != 0 || i64(args[4], &max_depth) != 0 ||
        i64(args[5], &mss) != 0 || i64(args[6], &msl) != 0 || i64(args[7], &mf) != 0 ||
        f64(args[8], &mid) != 0 || u32(args[9], &seed) != 0)
        return NULL;
    nodes = args[12];
    if (nodes != Py_None && !(PyTuple_Check(nodes) && PyTuple_GET_SIZE(nodes) == 5)) {
        PyErr_SetString(PyExc_TypeError, "nodes must be None or a tuple of five arrays");
        return NULL;
    }
    if (take(args[0], &v[held], 'f', 2, 2, 0, "x") != 0)
        goto fail;
    held++;
    if (take(args[1], &v[held], 'd', 2, 2, 0, "y64") != 0)
        goto fail;
    held++;
    if (take(args[10], &v[held], 'f', 2, 2, 0, "x_val") != 0)
        goto fail;
    held++;
    if (take(args[11], &v[held], 'd', 1, 2, 1, "out") != 0)
        goto fail;
    held++;
    n = v[0].shape[0];
    nf = v[0].shape[1];
    no = v[1].shape[1];
    n_val = v[2].shape[0];
    width = n_classes == 0 ? no : 1;
    if (v[1].shape[0] != n || v[2].shape[1] != nf) {
        PyErr_SetString(PyExc_ValueError, "shapes of x, y64 and x_val do not fit");
        goto fail;
    }
    if (n_classes < 0 || too_small(&v[3], n_val * width, "out"))
        goto fail;
    if (nodes != Py_None) {
        static const char kinds[5] = {'q', 'd', 'q', 'q', 'd'};
        int k;
        for (k = 0; k < 5; k++) {
            if (take(PyTuple_GET_ITEM(nodes, k), &v[held], kinds[k], 1, 3, 1, "nodes") != 0)
                goto fail;
            held++;
        }
        cap = v[4].shape[0];
        for (k = 0; k < 4; k++)
            if (too_small(&v[4 + k], cap, "nodes"))
                goto fail;
        if (too_small(&v[8], cap * (n_classes == 0 ? no : n_classes), "nodes"))
            goto fail;
    }
    crit = (int)criterion;
    Py_BEGIN_ALLOW_THREADS
    rc = sadrl_tree_fit_predict(
        (const float *)v[0].buf, n, nf, (const double *)v[1].buf, no, n_classes, crit,
        max_depth, mss, msl, mf, mid, seed, (const float *)v[2].buf, n_val, (double *)v[3].buf,
        cap, held > 4 ? (int64_t *)v[4].buf : NULL, held > 4 ? (double *)v[5].buf : NULL,
        held > 4 ? (int64_t *)v[6].buf : NULL, held > 4 ? (int64_t *)v[7].buf : NULL,
        held > 4 ? (double *)v[8].buf : NULL);
    Py_END_ALLOW_THREADS
    release(v, held);
    return PyLong_FromLongLong(rc);
fail:
    release(v, held);
    return NULL;
}

/* split_fit_score(x, y, perm, n_val, criterion, max_depth, min_samples_split,
 *                 min_samples_leaf, max_features, min_impurity_decrease, random_state,
 *                 epsilon) -> the held-out hits or a negative code; y: int64 labels
 * (classification criteria) or float64 targets of one or two dimensions. */
static PyObject *py_split_fit_score(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Py_buffer v[3];
    int held = 0, classify;
    int64_t n_val, criterion, max_depth, mss, msl, mf, n, nf, no, rc;
    double mid, eps;
    uint32_t seed;
    (void)self;
    if (nargs_is(nargs, 12, "split_fit_score") != 0 || i64(args[3], &n_val) != 0 ||
        i64(args[4], &criterion) != 0 || i64(args[5], &max_depth) != 0 ||
        i64(args[6], &mss) != 0 || i64(args[7], &msl) != 0 || i64(args[8], &mf) != 0 ||
        f64(args[9], &mid) != 0 || u32(args[10], &seed) != 0 || f64(args[11], &eps) != 0)
        return NULL;
    classify = criterion != 0;
    if (take(args[0], &v[held], 'd', 2, 2, 0, "x") != 0)
        goto fail;
    held++;
    if (take(args[1], &v[held], classify ? 'q' : 'd', 1, classify ? 1 : 2, 0, "y") != 0)
        goto fail;
    held++;
    if (take(args[2], &v[held], 'q', 1, 1, 0, "perm") != 0)
        goto fail;
    held++;
    n = v[0].shape[0];
    nf = v[0].shape[1];
    no = v[1].ndim == 1 ? 1 : v[1].shape[1];
    if (v[1].shape[0] != n || v[2].shape[0] != n) {
        PyErr_SetString(PyExc_ValueError, "shapes of x, y and perm do not fit");
        goto fail;
    }
    {
        const void *y = v[1].buf;
        int shortcut = v[1].ndim == 1;
        Py_BEGIN_ALLOW_THREADS
        rc = sadrl_split_fit_score(
            (const double *)v[0].buf, n, nf, classify ? (const int64_t *)y : NULL,
            classify ? NULL : (const double *)y, no, shortcut, (const int64_t *)v[2].buf,
            n_val, (int)criterion, max_depth, mss, msl, mf, mid, seed, eps);
        Py_END_ALLOW_THREADS
    }
    release(v, held);
    return PyLong_FromLongLong(rc);
fail:
    release(v, held);
    return NULL;
}

/* bin_counts(a, lo, hi, bins, counts) -> 0 or a negative code; a: float64 (n, dims),
 * lo and hi: float64 (dims,), counts: int64 (bins**dims,). */
static PyObject *py_bin_counts(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    Py_buffer v[4];
    int held = 0;
    int64_t bins, rc, dims;
    (void)self;
    if (nargs_is(nargs, 5, "bin_counts") != 0 || i64(args[3], &bins) != 0)
        return NULL;
    if (take(args[0], &v[held], 'd', 2, 2, 0, "a") != 0)
        goto fail;
    held++;
    if (take(args[1], &v[held], 'd', 1, 1, 0, "lo") != 0)
        goto fail;
    held++;
    if (take(args[2], &v[held], 'd', 1, 1, 0, "hi") != 0)
        goto fail;
    held++;
    if (take(args[4], &v[held], 'q', 1, 1, 1, "counts") != 0)
        goto fail;
    held++;
    dims = v[0].shape[1];
    if (v[1].shape[0] != dims || v[2].shape[0] != dims) {
        PyErr_SetString(PyExc_ValueError, "lo and hi must have one value per dimension");
        goto fail;
    }
    Py_BEGIN_ALLOW_THREADS
    rc = sadrl_bin_counts((const double *)v[0].buf, v[0].shape[0], dims,
                          (const double *)v[1].buf, (const double *)v[2].buf, bins,
                          (int64_t *)v[3].buf, v[3].shape[0]);
    Py_END_ALLOW_THREADS
    release(v, held);
    return PyLong_FromLongLong(rc);
fail:
    release(v, held);
    return NULL;
}

static PyMethodDef methods[] = {
    {"abi", py_abi, METH_NOARGS, "The C file's SADRL_CTREE_ABI."},
    {"splitter_seed", (PyCFunction)(void (*)(void))py_splitter_seed, METH_FASTCALL,
     "RandomState(seed).randint(0, 2**31 - 1), or -1."},
    {"tree_fit_predict", (PyCFunction)(void (*)(void))py_tree_fit_predict, METH_FASTCALL,
     "Grow a tree and predict (see sadrl.compiled_tree.fit_predict)."},
    {"split_fit_score", (PyCFunction)(void (*)(void))py_split_fit_score, METH_FASTCALL,
     "One episode's split, fit, predict and count (see sadrl.compiled_tree)."},
    {"bin_counts", (PyCFunction)(void (*)(void))py_bin_counts, METH_FASTCALL,
     "action_entropy's joint bin counts (see sadrl.compiled_tree)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_ctree", "sadrl's compiled tree builder (see sadrl.compiled_tree).",
    -1, methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__ctree(void)
{
    return PyModule_Create(&module);
}
