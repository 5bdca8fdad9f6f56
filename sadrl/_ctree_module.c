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

#include "_ctree.h"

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

/* One array argument: its position, kind, dimensions, whether it is written, name. */
typedef struct {
    int arg;
    char kind;
    int min_ndim, max_ndim, writable;
    const char *name;
} Spec;

/* Take the arrays of `specs` into views[*held...]; -1 (exception set) at the first
 * that is not what its spec says, the views taken so far counted in *held. */
static int take_all(PyObject *const *args, const Spec *specs, int count, Py_buffer *views,
                    int *held)
{
    int i;
    for (i = 0; i < count; i++) {
        const Spec *sp = &specs[i];
        if (take(args[sp->arg], &views[*held], sp->kind, sp->min_ndim, sp->max_ndim,
                 sp->writable, sp->name) != 0)
            return -1;
        (*held)++;
    }
    return 0;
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

/* The tree parameters, in the order both tree calls take them: criterion, max_depth,
 * min_samples_split, min_samples_leaf, max_features, min_impurity_decrease, seed. */
typedef struct {
    int64_t criterion, max_depth, min_samples_split, min_samples_leaf, max_features;
    double min_impurity_decrease;
    uint32_t seed;
} TreeArgs;

static int tree_args(PyObject *const *a, TreeArgs *t)
{
    if (i64(a[0], &t->criterion) != 0 || i64(a[1], &t->max_depth) != 0 ||
        i64(a[2], &t->min_samples_split) != 0 || i64(a[3], &t->min_samples_leaf) != 0 ||
        i64(a[4], &t->max_features) != 0 || f64(a[5], &t->min_impurity_decrease) != 0 ||
        u32(a[6], &t->seed) != 0)
        return -1;
    return 0;
}

/* The views released, the C call's result as a Python int. */
static PyObject *result(Py_buffer *views, int held, int64_t rc)
{
    release(views, held);
    return PyLong_FromLongLong(rc);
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
    static const Spec specs[] = {
        {0, 'f', 2, 2, 0, "x"},
        {1, 'd', 2, 2, 0, "y64"},
        {10, 'f', 2, 2, 0, "x_val"},
        {11, 'd', 1, 2, 1, "out"},
    };
    static const Spec arrays[] = { /* the node arrays, from the tuple */
        {0, 'q', 1, 1, 1, "nodes"}, {1, 'd', 1, 1, 1, "nodes"}, {2, 'q', 1, 1, 1, "nodes"},
        {3, 'q', 1, 1, 1, "nodes"}, {4, 'd', 3, 3, 1, "nodes"},
    };
    Py_buffer v[9];
    int held = 0;
    int64_t n_classes, n, nf, no, n_val, width, cap = 0, rc;
    TreeArgs t;
    PyObject *nodes;
    (void)self;
    if (nargs_is(nargs, 13, "tree_fit_predict") != 0 || i64(args[2], &n_classes) != 0 ||
        tree_args(args + 3, &t) != 0)
        return NULL;
    nodes = args[12];
    if (nodes != Py_None && !(PyTuple_Check(nodes) && PyTuple_GET_SIZE(nodes) == 5)) {
        PyErr_SetString(PyExc_TypeError, "nodes must be None or a tuple of five arrays");
        return NULL;
    }
    if (take_all(args, specs, 4, v, &held) != 0)
        goto fail;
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
        int k;
        if (take_all(PySequence_Fast_ITEMS(nodes), arrays, 5, v, &held) != 0)
            goto fail;
        cap = v[4].shape[0];
        for (k = 0; k < 4; k++)
            if (too_small(&v[4 + k], cap, "nodes"))
                goto fail;
        if (too_small(&v[8], cap * (n_classes == 0 ? no : n_classes), "nodes"))
            goto fail;
    }
    Py_BEGIN_ALLOW_THREADS
    rc = sadrl_tree_fit_predict(
        (const float *)v[0].buf, n, nf, (const double *)v[1].buf, no, n_classes,
        (int)t.criterion, t.max_depth, t.min_samples_split, t.min_samples_leaf,
        t.max_features, t.min_impurity_decrease, t.seed, (const float *)v[2].buf, n_val,
        (double *)v[3].buf, cap, held > 4 ? (int64_t *)v[4].buf : NULL,
        held > 4 ? (double *)v[5].buf : NULL, held > 4 ? (int64_t *)v[6].buf : NULL,
        held > 4 ? (int64_t *)v[7].buf : NULL, held > 4 ? (double *)v[8].buf : NULL);
    Py_END_ALLOW_THREADS
    return result(v, held, rc);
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
    static const Spec labels[] = { /* classification: int64 labels */
        {0, 'd', 2, 2, 0, "x"}, {1, 'q', 1, 1, 0, "y"}, {2, 'q', 1, 1, 0, "perm"},
    };
    static const Spec targets[] = { /* regression: float64 targets */
        {0, 'd', 2, 2, 0, "x"}, {1, 'd', 1, 2, 0, "y"}, {2, 'q', 1, 1, 0, "perm"},
    };
    Py_buffer v[3];
    int held = 0, classify;
    int64_t n_val, n, nf, no, rc;
    double eps;
    TreeArgs t;
    (void)self;
    if (nargs_is(nargs, 12, "split_fit_score") != 0 || i64(args[3], &n_val) != 0 ||
        tree_args(args + 4, &t) != 0 || f64(args[11], &eps) != 0)
        return NULL;
    classify = t.criterion != 0;
    if (take_all(args, classify ? labels : targets, 3, v, &held) != 0)
        goto fail;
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
            n_val, (int)t.criterion, t.max_depth, t.min_samples_split, t.min_samples_leaf,
            t.max_features, t.min_impurity_decrease, t.seed, eps);
        Py_END_ALLOW_THREADS
    }
    return result(v, held, rc);
fail:
    release(v, held);
    return NULL;
}

/* bin_counts(a, lo, hi, bins, counts) -> 0 or a negative code; a: float64 (n, dims),
 * lo and hi: float64 (dims,), counts: int64 (bins**dims,). */
static PyObject *py_bin_counts(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    static const Spec specs[] = {
        {0, 'd', 2, 2, 0, "a"},
        {1, 'd', 1, 1, 0, "lo"},
        {2, 'd', 1, 1, 0, "hi"},
        {4, 'q', 1, 1, 1, "counts"},
    };
    Py_buffer v[4];
    int held = 0;
    int64_t bins, rc, dims;
    (void)self;
    if (nargs_is(nargs, 5, "bin_counts") != 0 || i64(args[3], &bins) != 0)
        return NULL;
    if (take_all(args, specs, 4, v, &held) != 0)
        goto fail;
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
    return result(v, held, rc);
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
