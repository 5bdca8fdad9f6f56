/*
 * _ctree.c -- a port of scikit-learn 1.9's depth-first, best-split decision tree
 * builder, for the cases sadrl fits in its hot loop.
 *
 * Why: the per-episode surrogate trees are grown thousands of times on ~100 samples,
 * where scikit-learn's builder spends most of its time on Python objects, virtual
 * calls (Splitter -> Partitioner -> Criterion) and re-sorting every feature at every
 * node. This file grows exactly the tree scikit-learn grows: same feature draws (its
 * xorshift rand_r stream), same sample permutations, every floating-point sum
 * accumulated in the same order, the same tie-breaks and leaf tests. Same tree, same
 * node values, same predictions, bit for bit.
 *
 * Where it is faster, it is by doing the same arithmetic with less around it, never by
 * a different rounding:
 *   - criterion and n_outputs fixed at compile time, sums of the split search held in
 *     registers, one allocation per fit, no Python objects;
 *   - each feature is sorted once, at the root, and its sorted list split stably at
 *     every split. Where a node's values of a feature are pairwise distinct, the
 *     sorted permutation is unique, so this is the permutation scikit-learn's
 *     introsort leaves; where they hold an exact tie, scikit-learn's own sort
 *     (ported below, operation for operation) is run on the order its previous sort
 *     left (squared error only: a classifier's counts do not depend on that order;
 *     see the comment at the splitter);
 *   - weights are all 1.0, so weighted counts are exact integers and are used as such
 *     where that changes no bit (stated where it is done); entropy's per-class term,
 *     a function of two such integers, is memoised.
 *
 * Scope (anything else must go to scikit-learn itself):
 *   - dense float32, C-contiguous, finite X; finite float64 y; no sample weights;
 *   - splitter="best" (BestSplitter + DensePartitioner), DepthFirstTreeBuilder
 *     (max_leaf_nodes=None), no monotonic constraints, no missing values,
 *     min_weight_fraction_leaf = 0, ccp_alpha = 0;
 *   - criteria: squared_error (MSE, any n_outputs >= 1); entropy (= log_loss) and gini
 *     with one output.
 *
 * The functions below name the scikit-learn 1.9.1 code they mirror:
 *   sklearn/tree/_tree.pyx        DepthFirstTreeBuilder.build, Tree._add_node,
 *                                 Tree._apply_dense / predict
 *   sklearn/tree/_splitter.pyx    Splitter.init, node_reset, node_split_best
 *   sklearn/tree/_partitioner.pyx DensePartitioner.sort_samples_and_feature_values,
 *                                 next_p, partition_samples_final
 *   sklearn/tree/_criterion.pyx   RegressionCriterion / MSE, ClassificationCriterion /
 *                                 Entropy / Gini, Criterion.impurity_improvement and
 *                                 proxy_impurity_improvement
 *   sklearn/utils/_sorting.pyx    simultaneous_sort (use_three_way_partition=True)
 *   sklearn/tree/_utils.pyx, sklearn/utils/_random.pxd   rand_int, our_rand_r, log
 * scikit-learn is BSD-3-Clause licensed (c) the scikit-learn developers.
 *
 * Build: gcc -O2 -std=c99 -fPIC -shared -ffp-contract=off -o _ctree.so _ctree.c -lm
 * (never -ffast-math, never FMA contraction: they would change the sums).
 * No global state: safe to call from several threads at once.
 */

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "_ctree.h"

#if defined(__GNUC__)
#define SK_INLINE static inline __attribute__((always_inline))
#define SK_NOINLINE static __attribute__((noinline))
#else
#define SK_INLINE static inline
#define SK_NOINLINE static
#endif

/* _utils.pxd / _random.pxd: RAND_R_MAX */
#define RAND_R_MAX 2147483647u
/* _tree.pyx: EPSILON = np.finfo('double').eps */
#define TREE_EPSILON DBL_EPSILON
/* _tree.pyx: TREE_LEAF, TREE_UNDEFINED */
#define TREE_LEAF (-1)
#define TREE_UNDEFINED (-2)

enum { CRIT_MSE = 0, CRIT_ENTROPY = 1, CRIT_GINI = 2 };

/* Largest n_samples for which the entropy terms are memoised ((n+1)**2 doubles). */
#define XLOGX_MAX_N 256

/* _partitioner.pxd: cdef const float32_t FEATURE_THRESHOLD = 1e-7 (a float; the
 * comparisons that use it add it in float). */
static const float FEATURE_THRESHOLD = (float)1e-7;

/* ------------------------------------------------------------------------------------
 * Random numbers: utils/_random.pxd our_rand_r, tree/_utils.pyx rand_int
 * ---------------------------------------------------------------------------------- */

SK_INLINE uint32_t our_rand_r(uint32_t *seed)
{
    if (seed[0] == 0)
        seed[0] = 1; /* DEFAULT_SEED */
    seed[0] ^= (uint32_t)(seed[0] << 13);
    seed[0] ^= (uint32_t)(seed[0] >> 17);
    seed[0] ^= (uint32_t)(seed[0] << 5);
    return seed[0] % ((uint32_t)RAND_R_MAX + 1u);
}

/* rand_int: low + our_rand_r % (high - low), a random integer in [low, high) */
SK_INLINE int64_t rand_int(int64_t low, int64_t high, uint32_t *state)
{
    return low + (int64_t)our_rand_r(state) % (high - low);
}

/* tree/_utils.pyx log: the base-2 logarithm as ln(x) / ln(2.0) */
SK_INLINE double sk_log(double x)
{
    return log(x) / log(2.0);
}

/* ------------------------------------------------------------------------------------
 * utils/_sorting.pyx: simultaneous_sort with use_three_way_partition=True
 * (introsort, median-of-3 pivot, 3-way partition, heapsort fallback, insertion sort
 * for n <= 15). Ported operation for operation: the permutation of equal keys, which
 * decides the order of later sums, is the one scikit-learn leaves.
 * ---------------------------------------------------------------------------------- */

SK_INLINE void sort_swap(float *values, int32_t *indices, int64_t i, int64_t j)
{
    float v = values[i];
    int32_t t = indices[i];
    values[i] = values[j];
    values[j] = v;
    indices[i] = indices[j];
    indices[j] = t;
}

SK_INLINE void insertion_sort(float *values, int32_t *indices, int64_t n)
{
    int64_t i, j;
    int32_t temp_idx;
    float temp_val;
    for (i = 1; i < n; i++) {
        temp_val = values[i];
        temp_idx = indices[i];
        j = i;
        while (j > 0 && values[j - 1] > temp_val) {
            values[j] = values[j - 1];
            indices[j] = indices[j - 1];
            j--;
        }
        values[j] = temp_val;
        indices[j] = temp_idx;
    }
}

/* median3: median of three pivot selection, after Bentley and McIlroy (1993) */
SK_INLINE float median3(const float *v, int64_t n)
{
    float a = v[0], b = v[n / 2], c = v[n - 1];
    if (a < b) {
        if (b < c)
            return b;
        else if (a < c)
            return c;
        else
            return a;
    } else if (b < c) {
        if (a < c)
            return a;
        else
            return c;
    } else {
        return b;
    }
}

/* sift_down: restore heap order in values[start:end] */
SK_INLINE void sift_down(float *values, int32_t *indices, int64_t start, int64_t end)
{
    int64_t child, maxind, root = start;
    for (;;) {
        child = root * 2 + 1;
        maxind = root;
        if (child < end && values[maxind] < values[child])
            maxind = child;
        if (child + 1 < end && values[maxind] < values[child + 1])
            maxind = child + 1;
        if (maxind == root)
            break;
        sort_swap(values, indices, root, maxind);
        root = maxind;
    }
}

SK_NOINLINE void heapsort_(float *values, int32_t *indices, int64_t n)
{
    int64_t start = (n - 2) / 2, end = n;
    for (;;) {
        sift_down(values, indices, start, end);
        if (start == 0)
            break;
        start--;
    }
    end = n - 1;
    while (end > 0) {
        sort_swap(values, indices, 0, end);
        sift_down(values, indices, 0, end);
        end = end - 1;
    }
}

/* introsort_3way */
static void introsort_3way(float *values, int32_t *indices, int64_t n, int64_t maxd)
{
    float pivot;
    int64_t i, l, r;
    while (n > 15) {
        if (maxd <= 0) { /* max depth limit exceeded ("gone quadratic") */
            heapsort_(values, indices, n);
            return;
        }
        maxd--;
        pivot = median3(values, n);
        i = l = 0;
        r = n;
        while (i < r) {
            if (values[i] < pivot) {
                sort_swap(values, indices, i, l);
                i++;
                l++;
            } else if (values[i] > pivot) {
                r--;
                sort_swap(values, indices, i, r);
            } else {
                i++;
            }
        }
        /* values[:l] < pivot, values[l:r] == pivot, values[r:] > pivot */
        introsort_3way(values, indices, l, maxd);
        values += r;
        indices += r;
        n -= r;
    }
    insertion_sort(values, indices, n);
}

/* simultaneous_sort: maxd = 2 * <intp_t>log2(n). For n <= 15 maxd is never read; for
 * 16 <= n < 2**24 floor(log2(n)) is computed exactly in integers (log2 of a
 * non-power of two is at least 2**-25 away from an integer there, far more than
 * libm's error), otherwise libm's log2 is called as scikit-learn does. */
SK_INLINE void simultaneous_sort(float *values, int32_t *indices, int64_t n)
{
    int64_t maxd, lg;
    if (n == 0)
        return;
    if (n <= 15) {
        insertion_sort(values, indices, n);
        return;
    }
    if (n < ((int64_t)1 << 24)) {
        lg = 0;
        while (((int64_t)2 << lg) <= n)
            lg++;
    } else {
        lg = (int64_t)log2((double)n);
    }
    maxd = 2 * lg;
    introsort_3way(values, indices, n, maxd);
}

/* ------------------------------------------------------------------------------------
 * The root presort (see the splitter's comment): any correct sort will do there, so
 * an adaptive one is used. The features of the trees sadrl grows are mostly time
 * series, monotone or nearly so: runs are found (non-decreasing, or strictly
 * decreasing and reversed); a few runs are merged, many go to simultaneous_sort.
 * ---------------------------------------------------------------------------------- */

#define PRESORT_MAX_RUNS 8

/* Sort values[0:n] and ids[0:n] together by value; tv, ti: scratch of n each. */
static void presort(float *values, int32_t *ids, int64_t n, float *tv, int32_t *ti)
{
    int64_t bounds[PRESORT_MAX_RUNS + 1];
    int64_t n_runs = 0, i = 0, a, b;
    while (i < n) {
        int64_t j = i + 1;
        if (n_runs == PRESORT_MAX_RUNS) {
            simultaneous_sort(values, ids, n);
            return;
        }
        bounds[n_runs++] = i;
        if (j < n && values[j] < values[i]) {
            /* strictly decreasing run, reversed in place */
            while (j + 1 < n && values[j + 1] < values[j])
                j++;
            j++;
            for (a = i, b = j - 1; a < b; a++, b--) {
                float v = values[a];
                int32_t t = ids[a];
                values[a] = values[b];
                values[b] = v;
                ids[a] = ids[b];
                ids[b] = t;
            }
        } else {
            while (j < n && values[j] >= values[j - 1])
                j++;
        }
        i = j;
    }
    bounds[n_runs] = n;
    /* merge adjacent runs pairwise until one is left */
    while (n_runs > 1) {
        int64_t r, m = 0;
        for (r = 0; r + 1 < n_runs; r += 2) {
            int64_t lo = bounds[r], mid = bounds[r + 1], hi = bounds[r + 2];
            int64_t x = lo, y = mid, k = 0;
            while (x < mid && y < hi) {
                if (values[y] < values[x]) {
                    tv[k] = values[y];
                    ti[k++] = ids[y++];
                } else {
                    tv[k] = values[x];
                    ti[k++] = ids[x++];
                }
            }
            while (x < mid) {
                tv[k] = values[x];
                ti[k++] = ids[x++];
            }
            /* the rest of the right run is already in place */
            memcpy(values + lo, tv, sizeof(float) * (size_t)k);
            memcpy(ids + lo, ti, sizeof(int32_t) * (size_t)k);
            bounds[m++] = lo;
        }
        if (r < n_runs)
            bounds[m++] = bounds[r];
        bounds[m] = n;
        n_runs = m;
    }
}

/* ------------------------------------------------------------------------------------
 * Criteria (tree/_criterion.pyx), with every weight 1.0. Multiplications by w = 1.0
 * are exact identities and are left out; additions of w are kept as additions of 1.0.
 * ---------------------------------------------------------------------------------- */

typedef struct {
    const double *y;      /* regression targets, n_samples * n_outputs, row-major */
    const int32_t *yc;    /* classification: class index of each sample */
    const int32_t *samples;
    int64_t n_outputs;    /* regression outputs (1 for classification) */
    int64_t n_classes;    /* classification classes */
    int64_t start, end, pos;
    double weighted_n_samples;
    double weighted_n_node_samples;
    double weighted_n_left;
    double weighted_n_right;
    double sq_sum_total;  /* MSE */
    double *sum_total;    /* MSE: n_outputs; classification: n_classes */
    double *sum_left;
    double *sum_right;
    double *xlogx;        /* entropy: memo of the term below, or NULL */
    int64_t xlogx_stride;
} Criterion;

/* Entropy's term for a class count (count_k > 0) in a node of weight w, exactly as
 * Entropy.node_impurity / children_impurity compute it: count_k /= w, then
 * count_k * log(count_k). Counts and weights are sums of 1.0, so exact integers
 * 1 <= count_k <= w <= n; the term depends on them only and is memoised (NaN: not yet
 * computed; the term itself is finite). */
SK_INLINE double entropy_term_i(const Criterion *c, int64_t count, int64_t w)
{
    double *slot, t, count_k = (double)count;
    if (c->xlogx == NULL) {
        count_k /= (double)w;
        return count_k * sk_log(count_k);
    }
    slot = c->xlogx + w * c->xlogx_stride + count;
    t = *slot;
    if (t != t) {
        count_k /= (double)w;
        t = count_k * sk_log(count_k);
        *slot = t;
    }
    return t;
}

SK_INLINE double entropy_term(const Criterion *c, double count_k, double w)
{
    return entropy_term_i(c, (int64_t)count_k, (int64_t)w);
}

/* Width of the sums: n_outputs for MSE, n_classes for classification. `no` is a
 * compile-time constant (1 or 2) in the specialised builders, or 0 for "read it". */
SK_INLINE int64_t crit_width(const Criterion *c, int ck, int64_t no)
{
    if (ck == CRIT_MSE)
        return no > 0 ? no : c->n_outputs;
    return c->n_classes;
}

/* RegressionCriterion.reset / ClassificationCriterion.reset (_move_sums_*) */
SK_INLINE void crit_reset(Criterion *c, int ck, int64_t no)
{
    int64_t k, m = crit_width(c, ck, no);
    c->pos = c->start;
    for (k = 0; k < m; k++) {
        c->sum_left[k] = 0.0;
        c->sum_right[k] = c->sum_total[k];
    }
    c->weighted_n_left = 0.0;
    c->weighted_n_right = c->weighted_n_node_samples;
}

/* reverse_reset */
SK_INLINE void crit_reverse_reset(Criterion *c, int ck, int64_t no)
{
    int64_t k, m = crit_width(c, ck, no);
    c->pos = c->end;
    for (k = 0; k < m; k++) {
        c->sum_right[k] = 0.0;
        c->sum_left[k] = c->sum_total[k];
    }
    c->weighted_n_right = 0.0;
    c->weighted_n_left = c->weighted_n_node_samples;
}

/* RegressionCriterion.init / ClassificationCriterion.init (via Splitter.node_reset) */
SK_INLINE void crit_init(Criterion *c, int ck, int64_t no, int64_t start, int64_t end)
{
    int64_t p, i, k, m = crit_width(c, ck, no);
    const int32_t *samples = c->samples;
    double wn = 0.0;
    c->start = start;
    c->end = end;
    if (ck == CRIT_MSE) {
        double sq = 0.0;
        for (k = 0; k < m; k++)
            c->sum_total[k] = 0.0;
        for (p = start; p < end; p++) {
            const double *yi = c->y + samples[p] * m;
            for (k = 0; k < m; k++) {
                double y_ik = yi[k];
                c->sum_total[k] += y_ik;   /* w_y_ik = w * y_ik */
                sq += y_ik * y_ik;         /* sq_sum_total += w_y_ik * y_ik */
            }
            wn += 1.0;
        }
        c->sq_sum_total = sq;
    } else {
        for (k = 0; k < m; k++)
            c->sum_total[k] = 0.0;
        for (p = start; p < end; p++) {
            i = samples[p];
            c->sum_total[c->yc[i]] += 1.0;
            wn += 1.0;
        }
    }
    c->weighted_n_node_samples = wn;
    crit_reset(c, ck, no);
}

/* RegressionCriterion.update / ClassificationCriterion.update: move
 * samples[pos:new_pos] to the left child, from whichever end is nearer. */
SK_INLINE void crit_update(Criterion *c, int ck, int64_t no, int64_t new_pos)
{
    int64_t pos = c->pos, end = c->end, p, k, m = crit_width(c, ck, no);
    const int32_t *samples = c->samples;
    double *sl = c->sum_left, *sr = c->sum_right, *st = c->sum_total;
    if ((new_pos - pos) <= (end - new_pos)) {
        double wl = c->weighted_n_left;
        for (p = pos; p < new_pos; p++) {
            if (ck == CRIT_MSE) {
                const double *yi = c->y + samples[p] * m;
                for (k = 0; k < m; k++)
                    sl[k] += yi[k];
            } else {
                sl[c->yc[samples[p]]] += 1.0;
            }
            wl += 1.0;
        }
        c->weighted_n_left = wl;
    } else {
        double wl;
        crit_reverse_reset(c, ck, no);
        wl = c->weighted_n_left;
        for (p = end - 1; p > new_pos - 1; p--) {
            if (ck == CRIT_MSE) {
                const double *yi = c->y + samples[p] * m;
                for (k = 0; k < m; k++)
                    sl[k] -= yi[k];
            } else {
                sl[c->yc[samples[p]]] -= 1.0;
            }
            wl -= 1.0;
        }
        c->weighted_n_left = wl;
    }
    c->weighted_n_right = c->weighted_n_node_samples - c->weighted_n_left;
    for (k = 0; k < m; k++)
        sr[k] = st[k] - sl[k];
    c->pos = new_pos;
}

/* MSE.node_impurity, Entropy.node_impurity, Gini.node_impurity */
SK_INLINE double crit_node_impurity(const Criterion *c, int ck, int64_t no)
{
    int64_t k, m = crit_width(c, ck, no);
    double wn = c->weighted_n_node_samples;
    if (ck == CRIT_MSE) {
        double impurity = c->sq_sum_total / wn;
        for (k = 0; k < m; k++)
            impurity -= pow(c->sum_total[k] / wn, 2.0);
        return impurity / (double)m;
    } else if (ck == CRIT_ENTROPY) {
        double entropy = 0.0, count_k;
        for (k = 0; k < m; k++) {
            count_k = c->sum_total[k];
            if (count_k > 0.0)
                entropy -= entropy_term(c, count_k, wn);
        }
        return entropy / 1.0; /* / n_outputs */
    } else {
        double gini = 0.0, sq_count = 0.0, count_k;
        for (k = 0; k < m; k++) {
            count_k = c->sum_total[k];
            sq_count += count_k * count_k;
        }
        gini += 1.0 - sq_count / (wn * wn);
        return gini / 1.0; /* / n_outputs */
    }
}

/* MSE.children_impurity, Entropy.children_impurity, Gini.children_impurity */
SK_INLINE void crit_children_impurity(const Criterion *c, int ck, int64_t no,
                                      double *impurity_left, double *impurity_right)
{
    int64_t k, m = crit_width(c, ck, no);
    double wl = c->weighted_n_left, wr = c->weighted_n_right;
    if (ck == CRIT_MSE) {
        int64_t p;
        const int32_t *samples = c->samples;
        double sq_sum_left = 0.0, sq_sum_right, il, ir;
        for (p = c->start; p < c->pos; p++) {
            const double *yi = c->y + samples[p] * m;
            for (k = 0; k < m; k++) {
                double y_ik = yi[k];
                sq_sum_left += y_ik * y_ik; /* w * y_ik * y_ik */
            }
        }
        sq_sum_right = c->sq_sum_total - sq_sum_left;
        il = sq_sum_left / wl;
        ir = sq_sum_right / wr;
        for (k = 0; k < m; k++) {
            il -= pow(c->sum_left[k] / wl, 2.0);
            ir -= pow(c->sum_right[k] / wr, 2.0);
        }
        il /= (double)m;
        ir /= (double)m;
        *impurity_left = il;
        *impurity_right = ir;
    } else if (ck == CRIT_ENTROPY) {
        double el = 0.0, er = 0.0, count_k;
        for (k = 0; k < m; k++) {
            count_k = c->sum_left[k];
            if (count_k > 0.0)
                el -= entropy_term(c, count_k, wl);
            count_k = c->sum_right[k];
            if (count_k > 0.0)
                er -= entropy_term(c, count_k, wr);
        }
        *impurity_left = el / 1.0;
        *impurity_right = er / 1.0;
    } else {
        double gl = 0.0, gr = 0.0, sql = 0.0, sqr = 0.0, count_k;
        for (k = 0; k < m; k++) {
            count_k = c->sum_left[k];
            sql += count_k * count_k;
            count_k = c->sum_right[k];
            sqr += count_k * count_k;
        }
        gl += 1.0 - sql / (wl * wl);
        gr += 1.0 - sqr / (wr * wr);
        *impurity_left = gl / 1.0;
        *impurity_right = gr / 1.0;
    }
}

/* MSE.proxy_impurity_improvement (the classification criteria use
 * Criterion.proxy_impurity_improvement, which scan_clf computes) */
SK_INLINE double crit_proxy_impurity_improvement(const Criterion *c, int64_t no)
{
    int64_t k, m = crit_width(c, CRIT_MSE, no);
    double pl = 0.0, pr = 0.0;
    for (k = 0; k < m; k++) {
        pl += c->sum_left[k] * c->sum_left[k];
        pr += c->sum_right[k] * c->sum_right[k];
    }
    return pl / c->weighted_n_left + pr / c->weighted_n_right;
}

/* Criterion.impurity_improvement */
SK_INLINE double crit_impurity_improvement(const Criterion *c, double impurity_parent,
                                           double impurity_left, double impurity_right)
{
    double wn = c->weighted_n_node_samples;
    return ((wn / c->weighted_n_samples) *
            (impurity_parent - (c->weighted_n_right / wn * impurity_right)
                             - (c->weighted_n_left / wn * impurity_left)));
}

/* RegressionCriterion.node_value / ClassificationCriterion.node_value (1.9 stores the
 * class proportions, sum_total / weighted_n_node_samples) */
SK_INLINE void crit_node_value(const Criterion *c, int ck, int64_t no, double *dest)
{
    int64_t k, m = crit_width(c, ck, no);
    for (k = 0; k < m; k++)
        dest[k] = c->sum_total[k] / c->weighted_n_node_samples;
}

/* ------------------------------------------------------------------------------------
 * Splitter (tree/_splitter.pyx, BestSplitter with DensePartitioner)
 *
 * How the sorts are avoided without changing a bit: scikit-learn sorts the node's
 * samples by every feature it draws (DensePartitioner.sort_samples_and_feature_values),
 * and the permutation it leaves matters (sums are accumulated in that order, and the
 * node's final partition starts from the order of the last feature sorted). When a
 * node's values of a feature are pairwise distinct, though, the sorted permutation is
 * unique: any correct sort yields it. So each feature is sorted once, at the root, and
 * its sorted list is split stably with the samples at every split (the children's
 * segments stay sorted). A feature whose node values hold an exact tie (== in float,
 * so -0.0 ties +0.0) takes scikit-learn's path instead: the samples are laid out in
 * the order its last sort left them and sorted by simultaneous_sort itself. A feature
 * with all values equal is the one tie case where the sort provably leaves the order
 * as it is (3-way partition and insertion sort move nothing), so nothing is done.
 *
 * Classification needs none of this: with unit weights its sums are class counts,
 * exact integers whatever the order they are added in, and every impurity, split
 * position, threshold and node value is a function of the counts and the sorted
 * values alone. The order of tied samples therefore changes no bit of the tree, and
 * the sorted lists are used for every feature, tied or not.
 * ---------------------------------------------------------------------------------- */

/* _splitter.pxd SplitRecord (less the monotonic bounds) */
typedef struct {
    int64_t feature;
    int64_t pos;
    double threshold;
    double improvement;
    double impurity_left;
    double impurity_right;
    int missing_go_to_left;
} SplitRecord;

typedef struct {
    const float *XT;           /* X transposed: n_features * n_samples */
    int64_t n_samples;
    int64_t n_features;
    int64_t max_features;
    int64_t min_samples_leaf;
    uint32_t rand_r_state;
    int32_t *samples;          /* Splitter.samples, in scikit-learn's order */
    int32_t *lists;            /* n_features * n_samples: per feature, each node's
                                  segment of samples sorted by that feature */
    unsigned char *has_ties;   /* feature has an exact tie among all samples */
    unsigned char *side;       /* scratch: sample goes to the left child */
    int32_t *tmp;              /* scratch for the stable partition */
    int64_t *cl, *ct;          /* classification: integer class counts */
    int64_t *features;         /* Splitter.features (persists across nodes) */
    int64_t *constant_features;/* Splitter.constant_features */
    float *feature_values;     /* Splitter.feature_values */
    Criterion crit;
} Splitter;

/* _init_split */
SK_INLINE void init_split(SplitRecord *s, int64_t start_pos)
{
    s->impurity_left = INFINITY;
    s->impurity_right = INFINITY;
    s->pos = start_pos;
    s->feature = 0;
    s->threshold = 0.0;
    s->improvement = -INFINITY;
    s->missing_go_to_left = 0;
}

/* DensePartitioner.partition_samples_final (no missing values) */
SK_INLINE void partition_samples_final(Splitter *s, int64_t start, int64_t end,
                                       const SplitRecord *best)
{
    int64_t partition_start = start, partition_end = end;
    int32_t *samples = s->samples, t;
    double best_threshold = best->threshold;
    const float *Xf = s->XT + best->feature * s->n_samples;
    while (partition_start < partition_end) {
        float current_value = Xf[samples[partition_start]];
        if (current_value <= best_threshold) {
            partition_start++;
        } else {
            partition_end--;
            t = samples[partition_start];
            samples[partition_start] = samples[partition_end];
            samples[partition_end] = t;
        }
    }
}

/* DensePartitioner.next_p without missing values: the first position after p whose
 * value exceeds the one before it by more than FEATURE_THRESHOLD (end if none). */
SK_INLINE int64_t next_p(const float *fv, int64_t p, int64_t end)
{
    p++;
    while (p < end && fv[p] <= fv[p - 1] + FEATURE_THRESHOLD)
        p++;
    return p;
}

/* node_split_best's "current_proxy_improvement > best_proxy_improvement" branch: the
 * split at p becomes the best (threshold a sum of halves, to avoid an infinite value). */
SK_INLINE void take_split(double proxy, int64_t p, const float *fv, int64_t n_left,
                          int64_t n_right, double *best_proxy_improvement,
                          SplitRecord *current, SplitRecord *best)
{
    *best_proxy_improvement = proxy;
    current->pos = p;
    current->threshold = (double)fv[p - 1] / 2.0 + (double)fv[p] / 2.0;
    current->missing_go_to_left = n_left > n_right;
    *best = *current; /* copy */
}

/* The split search over one sorted feature, for MSE with a fixed number of outputs
 * (NO = 1 or 2): RegressionCriterion.reset, then for each candidate position p given
 * by DensePartitioner.next_p, RegressionCriterion.update(p) (forward from pos, or
 * reverse_reset and backward from end, whichever is shorter) and
 * MSE.proxy_impurity_improvement, with the sums held in registers. The same
 * operations in the same order as the criterion object; its state is not needed after
 * the search (node_split_best resets it before the final evaluation). */
SK_INLINE void scan_mse_fixed(const int32_t *ord, const float *fv, int64_t start,
                              int64_t end, const double *y, const int NO,
                              const double *st, int64_t min_samples_leaf,
                              double *best_proxy_improvement, SplitRecord *current,
                              SplitRecord *best)
{
    double sl0 = 0.0, sl1 = 0.0, wl, wr, sr0, sr1, pl, pr, proxy;
    const double st0 = st[0], st1 = NO == 2 ? st[1] : 0.0;
    int64_t pos = start, p = start, q, n_left, n_right;
    while (p < end) {
        p = next_p(fv, p, end);
        if (p == end)
            break;
        n_left = p - start;
        n_right = end - p;
        if (n_left < min_samples_leaf || n_right < min_samples_leaf)
            continue;
        /* update(p). weighted_n_left is a sum of 1.0s (forward from 0.0, or
         * backward from weighted_n_node_samples, itself a sum of 1.0s): exactly
         * the integer n_left, and weighted_n_right exactly n_right. */
        if ((p - pos) <= (end - p)) {
            for (q = pos; q < p; q++) {
                const double *yi = y + (int64_t)ord[q] * NO;
                sl0 += yi[0];
                if (NO == 2)
                    sl1 += yi[1];
            }
        } else {
            sl0 = st0;
            sl1 = st1;
            for (q = end - 1; q > p - 1; q--) {
                const double *yi = y + (int64_t)ord[q] * NO;
                sl0 -= yi[0];
                if (NO == 2)
                    sl1 -= yi[1];
            }
        }
        wl = (double)n_left;
        wr = (double)n_right;
        sr0 = st0 - sl0;
        sr1 = st1 - sl1;
        pos = p;
        /* proxy_impurity_improvement: proxy_impurity_left = 0.0, then += each
         * square; 0.0 + a == a for a square a >= +0 (or NaN), so it starts at the
         * first square. */
        pl = sl0 * sl0;
        pr = sr0 * sr0;
        if (NO == 2) {
            pl += sl1 * sl1;
            pr += sr1 * sr1;
        }
        proxy = pl / wl + pr / wr;
        if (proxy > *best_proxy_improvement)
            take_split(proxy, p, fv, n_left, n_right, best_proxy_improvement, current, best);
    }
}

/* The same search through the criterion object, for MSE with any n_outputs, as
 * node_split_best runs it. */
SK_INLINE void scan_generic(Criterion *crit, int64_t no, const int32_t *ord,
                            const float *fv, int64_t start, int64_t end,
                            int64_t min_samples_leaf, double *best_proxy_improvement,
                            SplitRecord *current, SplitRecord *best)
{
    int64_t p = start, n_left, n_right;
    double proxy;
    crit->samples = ord;
    crit_reset(crit, CRIT_MSE, no);
    while (p < end) {
        p = next_p(fv, p, end);
        if (p == end)
            break;
        n_left = p - start;
        n_right = end - p;
        if (n_left < min_samples_leaf || n_right < min_samples_leaf)
            continue;
        crit_update(crit, CRIT_MSE, no, p);
        proxy = crit_proxy_impurity_improvement(crit, no);
        if (proxy > *best_proxy_improvement)
            take_split(proxy, p, fv, n_left, n_right, best_proxy_improvement, current, best);
    }
}

/* The same search for classification (one output): ClassificationCriterion.reset /
 * update and Entropy / Gini children_impurity inside Criterion.proxy_impurity_
 * improvement. The class counts are sums of 1.0 in scikit-learn, i.e. exact integers,
 * and are kept as integers here (cl: left counts, ct: the node's); every impurity is
 * then computed from them with scikit-learn's operations, in its order. */
SK_INLINE void scan_clf(const Criterion *crit, int ck, const int32_t *ord, const float *fv,
                        int64_t start, int64_t end, int64_t min_samples_leaf,
                        int64_t *cl, const int64_t *ct, double *best_proxy_improvement,
                        SplitRecord *current, SplitRecord *best)
{
    const int32_t *yc = crit->yc;
    const int64_t K = crit->n_classes;
    int64_t pos = start, p = start, q, k, n_left, n_right;
    double wl, wr, il, ir, proxy;
    for (k = 0; k < K; k++)
        cl[k] = 0;
    while (p < end) {
        p = next_p(fv, p, end);
        if (p == end)
            break;
        n_left = p - start;
        n_right = end - p;
        if (n_left < min_samples_leaf || n_right < min_samples_leaf)
            continue;
        /* update(p) */
        if ((p - pos) <= (end - p)) {
            for (q = pos; q < p; q++)
                cl[yc[ord[q]]]++;
        } else {
            for (k = 0; k < K; k++)
                cl[k] = ct[k];
            for (q = end - 1; q > p - 1; q--)
                cl[yc[ord[q]]]--;
        }
        pos = p;
        wl = (double)n_left;
        wr = (double)n_right;
        /* children_impurity */
        if (ck == CRIT_ENTROPY) {
            double el = 0.0, er = 0.0;
            for (k = 0; k < K; k++) {
                int64_t a = cl[k], b = ct[k] - a;
                if (a > 0)
                    el -= entropy_term_i(crit, a, n_left);
                if (b > 0)
                    er -= entropy_term_i(crit, b, n_right);
            }
            il = el / 1.0;
            ir = er / 1.0;
        } else {
            double gl = 0.0, gr = 0.0, sql = 0.0, sqr = 0.0, count_k;
            for (k = 0; k < K; k++) {
                count_k = (double)cl[k];
                sql += count_k * count_k;
                count_k = (double)(ct[k] - cl[k]);
                sqr += count_k * count_k;
            }
            gl += 1.0 - sql / (wl * wl);
            gr += 1.0 - sqr / (wr * wr);
            il = gl / 1.0;
            ir = gr / 1.0;
        }
        proxy = (-(wr * ir) - wl * il);
        if (proxy > *best_proxy_improvement)
            take_split(proxy, p, fv, n_left, n_right, best_proxy_improvement, current, best);
    }
}

/* Lay samples[start:end] out in the order the last sort left them (the sorted list
 * of feature *cur, when that sort was done through the lists). */
SK_INLINE void materialize(Splitter *s, int64_t *cur, int64_t start, int64_t end)
{
    if (*cur >= 0) {
        memcpy(s->samples + start, s->lists + *cur * s->n_samples + start,
               sizeof(int32_t) * (size_t)(end - start));
        *cur = -1;
    }
}

/* node_split_best (Partitioner = DensePartitioner, no missing values: n_missing == 0,
 * one search pass, end_non_missing == end; no monotonic constraints; min_weight_leaf
 * == 0 so its test never rejects). `n_constant_features` is ParentInfo's. */
SK_INLINE void node_split_best(Splitter *s, int ck, int64_t no, int64_t start,
                               int64_t end, double impurity,
                               int64_t *n_constant_features, SplitRecord *split)
{
    Criterion *crit = &s->crit;
    int64_t *features = s->features;
    int64_t *constant_features = s->constant_features;
    float *fv = s->feature_values;
    const int64_t n = s->n_samples;
    const int64_t n_features = s->n_features;
    const int64_t max_features = s->max_features;
    const int64_t min_samples_leaf = s->min_samples_leaf;
    uint32_t *random_state = &s->rand_r_state;

    SplitRecord best_split, current_split;
    double best_proxy_improvement = -INFINITY;

    int64_t f_i = n_features, f_j, q, tmp, feature;
    int64_t n_visited_features = 0;
    int64_t n_found_constants = 0;
    int64_t n_drawn_constants = 0;
    int64_t n_known_constants = *n_constant_features;
    int64_t n_total_constants = n_known_constants;
    int64_t cur = -1; /* samples[start:end] is the current order */

    memset(&current_split, 0, sizeof current_split);
    init_split(&best_split, end);
    if (ck != CRIT_MSE) {
        for (q = 0; q < crit->n_classes; q++)
            s->ct[q] = (int64_t)crit->sum_total[q];
    }

    /* Fisher-Yates draw of up to max_features features without replacement,
     * skipping features known (or found) to be constant. */
    while (f_i > n_total_constants &&
           (n_visited_features < max_features ||
            n_visited_features <= n_found_constants + n_drawn_constants)) {
        const int32_t *ord;
        const float *Xf;
        const int32_t *lf;

        n_visited_features++;

        f_j = rand_int(n_drawn_constants, f_i - n_found_constants, random_state);

        if (f_j < n_known_constants) {
            /* f_j in [n_drawn_constants, n_known_constants[ */
            tmp = features[n_drawn_constants];
            features[n_drawn_constants] = features[f_j];
            features[f_j] = tmp;
            n_drawn_constants++;
            continue;
        }

        /* f_j in [n_known_constants, f_i - n_found_constants[ */
        f_j += n_found_constants;
        /* f_j in [n_total_constants, f_i[ */
        feature = features[f_j];
        current_split.feature = feature;

        /* sort_samples_and_feature_values(feature) */
        Xf = s->XT + feature * n;
        lf = s->lists + feature * n;
        for (q = start; q < end; q++)
            fv[q] = Xf[lf[q]];
        ord = lf;
        if (ck == CRIT_MSE && s->has_ties[feature]) {
            int tie = 0;
            if (fv[start] == fv[end - 1]) {
                /* all values equal: the sort leaves the order as it is; the
                 * feature is constant */
                tie = 2;
            } else {
                for (q = start + 1; q < end; q++)
                    if (fv[q] == fv[q - 1]) {
                        tie = 1;
                        break;
                    }
            }
            if (tie == 1) {
                /* scikit-learn's sort, from the order its last sort left */
                materialize(s, &cur, start, end);
                for (q = start; q < end; q++)
                    fv[q] = Xf[s->samples[q]];
                simultaneous_sort(fv + start, s->samples + start, end - start);
                ord = s->samples;
            } else if (tie == 0) {
                cur = feature;
            }
        } else {
            /* distinct values; or classification, where the order of tied samples
             * changes no bit (see the comment above the Splitter) */
            cur = feature;
        }

        if (fv[end - 1] <= fv[start] + FEATURE_THRESHOLD) {
            /* constant feature */
            tmp = features[f_j];
            features[f_j] = features[n_total_constants];
            features[n_total_constants] = tmp;
            n_found_constants++;
            n_total_constants++;
            continue;
        }

        f_i--;
        tmp = features[f_i];
        features[f_i] = features[f_j];
        features[f_j] = tmp;

        /* Evaluate all splits (one search: no missing values) */
        if (ck == CRIT_MSE && no == 1)
            scan_mse_fixed(ord, fv, start, end, crit->y, 1, crit->sum_total,
                           min_samples_leaf,
                           &best_proxy_improvement, &current_split, &best_split);
        else if (ck == CRIT_MSE && no == 2)
            scan_mse_fixed(ord, fv, start, end, crit->y, 2, crit->sum_total,
                           min_samples_leaf,
                           &best_proxy_improvement, &current_split, &best_split);
        else if (ck != CRIT_MSE)
            scan_clf(crit, ck, ord, fv, start, end, min_samples_leaf, s->cl, s->ct,
                     &best_proxy_improvement, &current_split, &best_split);
        else
            scan_generic(crit, no, ord, fv, start, end, min_samples_leaf,
                         &best_proxy_improvement, &current_split, &best_split);
    }

    /* Reorganize into samples[start:best_split.pos] + samples[best_split.pos:end] */
    if (best_split.pos < end) {
        materialize(s, &cur, start, end);
        partition_samples_final(s, start, end, &best_split);
        crit->samples = s->samples;
        crit_reset(crit, ck, no);
        crit_update(crit, ck, no, best_split.pos);
        crit_children_impurity(crit, ck, no, &best_split.impurity_left,
                               &best_split.impurity_right);
        best_split.improvement = crit_impurity_improvement(
            crit, impurity, best_split.impurity_left, best_split.impurity_right);
    }

    /* Respect invariant for constant features: the original order of element in
     * features[:n_known_constants] must be preserved for sibling and child nodes */
    if (n_known_constants > 0)
        memcpy(features, constant_features, sizeof(int64_t) * (size_t)n_known_constants);
    /* Copy newly found constant features */
    if (n_found_constants > 0)
        memcpy(constant_features + n_known_constants, features + n_known_constants,
               sizeof(int64_t) * (size_t)n_found_constants);

    *n_constant_features = n_total_constants;
    *split = best_split;
}

/* After a split: each sorted list that descendants may still read (features not
 * known to be constant, features[n_total_constants:]) is split stably into the
 * children's segments, which stay sorted. */
SK_INLINE void split_lists(Splitter *s, int64_t start, int64_t pos, int64_t end,
                           int64_t n_total_constants)
{
    int64_t q, j, l, r, n = s->n_samples;
    unsigned char *side = s->side;
    int32_t *tmp = s->tmp;
    const int32_t *samples = s->samples;
    for (q = start; q < pos; q++)
        side[samples[q]] = 1;
    for (q = pos; q < end; q++)
        side[samples[q]] = 0;
    for (j = n_total_constants; j < s->n_features; j++) {
        int32_t *lf = s->lists + s->features[j] * n;
        l = start;
        r = 0;
        for (q = start; q < end; q++) {
            int32_t v = lf[q];
            int g = side[v];
            lf[l] = v;   /* l <= q: lf[q] is read before it can be overwritten */
            tmp[r] = v;
            l += g;
            r += 1 - g;
        }
        memcpy(lf + pos, tmp, sizeof(int32_t) * (size_t)r);
    }
}

/* ------------------------------------------------------------------------------------
 * Tree and DepthFirstTreeBuilder.build (tree/_tree.pyx)
 * ---------------------------------------------------------------------------------- */

typedef struct {
    int64_t count;
    int64_t capacity;
    int64_t value_stride;  /* n_outputs * max_n_classes */
    int64_t *left;
    int64_t *right;
    int64_t *feature;
    double *threshold;
    unsigned char *missing_go_to_left;
    double *value;
} Tree;

/* _tree.pyx StackRecord (less the monotonic bounds) */
typedef struct {
    int64_t start;
    int64_t end;
    int64_t depth;
    int64_t parent;
    int is_left;
    double impurity;
    int64_t n_constant_features;
} StackRecord;

typedef struct {
    int64_t max_depth;
    int64_t min_samples_split;
    int64_t min_samples_leaf;
    double min_impurity_decrease;
} BuildParams;

/* Tree._add_node (capacity is allocated up front for the largest possible tree) */
SK_INLINE int64_t tree_add_node(Tree *t, int64_t parent, int is_left, int is_leaf,
                                int64_t feature, double threshold, int missing_go_to_left)
{
    int64_t node_id = t->count;
    if (parent != TREE_UNDEFINED) {
        if (is_left)
            t->left[parent] = node_id;
        else
            t->right[parent] = node_id;
    }
    if (is_leaf) {
        t->left[node_id] = TREE_LEAF;
        t->right[node_id] = TREE_LEAF;
        t->feature[node_id] = TREE_UNDEFINED;
        t->threshold[node_id] = (double)TREE_UNDEFINED;
        t->missing_go_to_left[node_id] = 0;
    } else {
        /* left_child and right_child are set when the children are added */
        t->feature[node_id] = feature;
        t->threshold[node_id] = threshold;
        t->missing_go_to_left[node_id] = (unsigned char)missing_go_to_left;
    }
    t->count++;
    return node_id;
}

/* Whether a node of n_node_samples at `depth` is a leaf whatever its impurity (the
 * first tests of DepthFirstTreeBuilder.build's is_leaf). */
SK_INLINE int surely_leaf(const BuildParams *bp, int64_t depth, int64_t n_node_samples)
{
    return (depth >= bp->max_depth || n_node_samples < bp->min_samples_split ||
            n_node_samples < 2 * bp->min_samples_leaf);
}

/* DepthFirstTreeBuilder.build: right child pushed before left, so the left subtree is
 * grown first; node ids are given in pop order. Returns 0, or -1 if the preallocated
 * node or stack space would overflow (it cannot, by construction). */
SK_INLINE int build_depth_first(Splitter *s, Tree *tree, StackRecord *stack,
                                int64_t stack_cap, int ck, int64_t no,
                                int64_t n_samples, const BuildParams *bp)
{
    Criterion *crit = &s->crit;
    int64_t start, end, depth, parent, n_node_samples, node_id, top = 0;
    int is_left, is_leaf, first = 1;
    double weighted_n_node_samples;
    double impurity;
    int64_t n_constant_features;
    SplitRecord split;

    init_split(&split, 0);

    /* push root node onto stack */
    stack[top].start = 0;
    stack[top].end = n_samples;
    stack[top].depth = 0;
    stack[top].parent = TREE_UNDEFINED;
    stack[top].is_left = 0;
    stack[top].impurity = INFINITY;
    stack[top].n_constant_features = 0;
    top++;

    while (top > 0) {
        top--;
        start = stack[top].start;
        end = stack[top].end;
        depth = stack[top].depth;
        parent = stack[top].parent;
        is_left = stack[top].is_left;
        impurity = stack[top].impurity;
        n_constant_features = stack[top].n_constant_features;

        n_node_samples = end - start;
        /* Splitter.node_reset -> criterion.init */
        crit->samples = s->samples;
        crit_init(crit, ck, no, start, end);
        weighted_n_node_samples = crit->weighted_n_node_samples;

        is_leaf = (surely_leaf(bp, depth, n_node_samples) ||
                   weighted_n_node_samples < 2 * 0.0 /* min_weight_leaf */);

        if (first) {
            impurity = crit_node_impurity(crit, ck, no);
            first = 0;
        }

        /* impurity == 0 with tolerance due to rounding errors */
        is_leaf = is_leaf || impurity <= TREE_EPSILON;

        if (!is_leaf) {
            node_split_best(s, ck, no, start, end, impurity, &n_constant_features, &split);
            is_leaf = (is_leaf || split.pos >= end ||
                       (split.improvement + TREE_EPSILON < bp->min_impurity_decrease));
        }

        if (tree->count >= tree->capacity)
            return -1;
        node_id = tree_add_node(tree, parent, is_left, is_leaf, split.feature,
                                split.threshold, split.missing_go_to_left);

        /* Store value for all nodes */
        crit_node_value(crit, ck, no, tree->value + node_id * tree->value_stride);

        if (!is_leaf) {
            if (top + 2 > stack_cap)
                return -1;
            if (!(surely_leaf(bp, depth + 1, split.pos - start) &&
                  surely_leaf(bp, depth + 1, end - split.pos)))
                split_lists(s, start, split.pos, end, n_constant_features);
            /* Push right child on stack */
            stack[top].start = split.pos;
            stack[top].end = end;
            stack[top].depth = depth + 1;
            stack[top].parent = node_id;
            stack[top].is_left = 0;
            stack[top].impurity = split.impurity_right;
            stack[top].n_constant_features = n_constant_features;
            top++;
            /* Push left child on stack */
            stack[top].start = start;
            stack[top].end = split.pos;
            stack[top].depth = depth + 1;
            stack[top].parent = node_id;
            stack[top].is_left = 1;
            stack[top].impurity = split.impurity_left;
            stack[top].n_constant_features = n_constant_features;
            top++;
        }
    }
    return 0;
}

/* The builder, specialised per criterion and (for MSE) per n_outputs. */
SK_NOINLINE int build_mse1(Splitter *s, Tree *t, StackRecord *st, int64_t sc, int64_t n,
                           const BuildParams *bp)
{
    return build_depth_first(s, t, st, sc, CRIT_MSE, 1, n, bp);
}
SK_NOINLINE int build_mse2(Splitter *s, Tree *t, StackRecord *st, int64_t sc, int64_t n,
                           const BuildParams *bp)
{
    return build_depth_first(s, t, st, sc, CRIT_MSE, 2, n, bp);
}
SK_NOINLINE int build_msen(Splitter *s, Tree *t, StackRecord *st, int64_t sc, int64_t n,
                           const BuildParams *bp)
{
    return build_depth_first(s, t, st, sc, CRIT_MSE, 0, n, bp);
}
SK_NOINLINE int build_entropy(Splitter *s, Tree *t, StackRecord *st, int64_t sc,
                              int64_t n, const BuildParams *bp)
{
    return build_depth_first(s, t, st, sc, CRIT_ENTROPY, 0, n, bp);
}
SK_NOINLINE int build_gini(Splitter *s, Tree *t, StackRecord *st, int64_t sc, int64_t n,
                           const BuildParams *bp)
{
    return build_depth_first(s, t, st, sc, CRIT_GINI, 0, n, bp);
}

/* Tree._apply_dense: X[i, feature] (float32) <= threshold (double); NaN follows
 * missing_go_to_left as in scikit-learn's predict. */
static int64_t tree_apply_one(const Tree *t, const float *xi)
{
    int64_t node = 0;
    while (t->left[node] != TREE_LEAF) {
        float v = xi[t->feature[node]];
        if (isnan(v))
            node = t->missing_go_to_left[node] ? t->left[node] : t->right[node];
        else if (v <= t->threshold[node])
            node = t->left[node];
        else
            node = t->right[node];
    }
    return node;
}

/* ------------------------------------------------------------------------------------
 * Entry point
 * ---------------------------------------------------------------------------------- */

/* A bump allocator over the one block a fit allocates. */
typedef struct {
    char *base;
    size_t off;
} Arena;

static void *arena_take(Arena *a, size_t bytes)
{
    void *p = a->base == NULL ? NULL : a->base + a->off;
    a->off += (bytes + 15u) & ~(size_t)15u;
    return p;
}

int64_t sadrl_tree_fit_predict(
    const float *X, int64_t n_samples, int64_t n_features,
    const double *y, int64_t n_outputs, int64_t n_classes,
    int criterion, int64_t max_depth, int64_t min_samples_split, int64_t min_samples_leaf,
    int64_t max_features, double min_impurity_decrease, uint32_t rand_r_state,
    const float *X_val, int64_t n_val, double *out,
    int64_t node_capacity, int64_t *node_feature, double *node_threshold,
    int64_t *children_left, int64_t *children_right, double *node_value)
{
    int64_t i, j, k, cap, stack_cap, width, rc;
    const int64_t limit = (int64_t)1 << 30;
    Arena arena;
    int pass;
    float *XT = NULL, *tv = NULL;
    int32_t *yc = NULL;
    Splitter s;
    Tree tree;
    StackRecord *stack = NULL;
    BuildParams bp;
    int want_nodes;

    /* ---- argument checks ---- */
    if (X == NULL || y == NULL || n_samples < 1 || n_features < 1 || n_samples > limit ||
        n_features > limit || n_outputs < 1 || n_outputs > limit || max_depth < 1 ||
        min_samples_split < 2 || min_samples_leaf < 1 || max_features < 1 ||
        max_features > n_features || n_val < 0 ||
        (n_val > 0 && (X_val == NULL || out == NULL)) ||
        !(min_impurity_decrease >= 0.0) || node_capacity < 0)
        return -2;
    if (criterion == CRIT_MSE) {
        if (n_classes != 0)
            return -2;
    } else if (criterion == CRIT_ENTROPY || criterion == CRIT_GINI) {
        if (n_outputs != 1 || n_classes < 1 || n_classes > limit)
            return -2;
    } else {
        return -2;
    }
    if (n_samples * n_features > limit || n_samples * n_outputs > limit)
        return -2;
    /* scikit-learn refuses non-finite training X and y */
    for (i = 0; i < n_samples * n_features; i++)
        if (!isfinite(X[i]))
            return -2;
    for (i = 0; i < n_samples * n_outputs; i++)
        if (!isfinite(y[i]))
            return -2;
    if (criterion != CRIT_MSE) {
        for (i = 0; i < n_samples; i++)
            if (!(y[i] >= 0.0 && y[i] < (double)n_classes && y[i] == floor(y[i])))
                return -2;
    }

    /* ---- sizes: at most 2n - 1 nodes (every leaf holds >= 1 sample), and at most
     * 2**(max_depth+1) - 1; the stack never holds more than one record per node. ---- */
    cap = 2 * n_samples - 1;
    if (max_depth < 40 && ((int64_t)2 << max_depth) - 1 < cap)
        cap = ((int64_t)2 << max_depth) - 1;
    /* depth first, right pushed before left: the stack holds the right siblings of the
     * popped node's ancestors and its two children, at most max_depth + 1 records */
    stack_cap = (max_depth < cap ? max_depth + 1 : cap) + 2;
    width = criterion == CRIT_MSE ? n_outputs : n_classes; /* n_outputs * max_n_classes */
    if (width > ((int64_t)1 << 36) / cap)
        return -2; /* node values would not be addressable */

    /* ---- one allocation: a sizing pass, then the carving pass ---- */
    arena.base = NULL;
    for (pass = 0; pass < 2; pass++) {
        arena.off = 0;
        XT = (float *)arena_take(&arena, sizeof(float) * (size_t)(n_samples * n_features));
        s.lists = (int32_t *)arena_take(&arena,
                                        sizeof(int32_t) * (size_t)(n_samples * n_features));
        s.samples = (int32_t *)arena_take(&arena, sizeof(int32_t) * (size_t)n_samples);
        s.tmp = (int32_t *)arena_take(&arena, sizeof(int32_t) * (size_t)n_samples);
        s.feature_values = (float *)arena_take(&arena, sizeof(float) * (size_t)n_samples);
        s.side = (unsigned char *)arena_take(&arena, (size_t)n_samples);
        tv = (float *)arena_take(&arena, sizeof(float) * (size_t)n_samples);
        s.has_ties = (unsigned char *)arena_take(&arena, (size_t)n_features);
        s.features = (int64_t *)arena_take(&arena, sizeof(int64_t) * (size_t)n_features);
        s.constant_features =
            (int64_t *)arena_take(&arena, sizeof(int64_t) * (size_t)n_features);
        s.crit.sum_total = (double *)arena_take(&arena, sizeof(double) * (size_t)width);
        s.crit.sum_left = (double *)arena_take(&arena, sizeof(double) * (size_t)width);
        s.crit.sum_right = (double *)arena_take(&arena, sizeof(double) * (size_t)width);
        s.cl = (int64_t *)arena_take(&arena, sizeof(int64_t) * (size_t)width);
        s.ct = (int64_t *)arena_take(&arena, sizeof(int64_t) * (size_t)width);
        yc = criterion == CRIT_MSE
                 ? NULL
                 : (int32_t *)arena_take(&arena, sizeof(int32_t) * (size_t)n_samples);
        s.crit.xlogx = criterion == CRIT_ENTROPY && n_samples <= XLOGX_MAX_N
                           ? (double *)arena_take(&arena, sizeof(double) *
                                                              (size_t)((n_samples + 1) *
                                                                       (n_samples + 1)))
                           : NULL;
        stack = (StackRecord *)arena_take(&arena, sizeof(StackRecord) * (size_t)stack_cap);
        tree.left = (int64_t *)arena_take(&arena, sizeof(int64_t) * (size_t)cap);
        tree.right = (int64_t *)arena_take(&arena, sizeof(int64_t) * (size_t)cap);
        tree.feature = (int64_t *)arena_take(&arena, sizeof(int64_t) * (size_t)cap);
        tree.threshold = (double *)arena_take(&arena, sizeof(double) * (size_t)cap);
        tree.missing_go_to_left = (unsigned char *)arena_take(&arena, (size_t)cap);
        tree.value = (double *)arena_take(&arena, sizeof(double) * (size_t)(cap * width));
        if (pass == 0) {
            arena.base = (char *)malloc(arena.off);
            if (arena.base == NULL)
                return -1;
        }
    }
    tree.count = 0;
    tree.capacity = cap;
    tree.value_stride = width;

    /* ---- Splitter.init: samples = arange(n) (every weight is 1), features =
     * arange(n_features), weighted_n_samples = n; rand_r_state is the caller's
     * random_state.randint(0, RAND_R_MAX). ---- */
    for (i = 0; i < n_samples; i++)
        s.samples[i] = (int32_t)i;
    for (j = 0; j < n_features; j++) {
        s.features[j] = j;
        s.constant_features[j] = 0;
    }
    for (i = 0; i < n_samples; i++)
        for (j = 0; j < n_features; j++)
            XT[j * n_samples + i] = X[i * n_features + j];
    /* each feature's samples, sorted once (any correct sort will do: the lists are
     * only trusted where the values are distinct) */
    for (j = 0; j < n_features; j++) {
        int32_t *lf = s.lists + j * n_samples;
        float *fv = s.feature_values;
        unsigned char ties = 0;
        const float *xj = XT + j * n_samples;
        for (i = 0; i < n_samples; i++)
            lf[i] = (int32_t)i;
        for (i = 0; i < n_samples; i++)
            fv[i] = xj[i];
        presort(fv, lf, n_samples, tv, s.tmp);
        for (i = 1; i < n_samples; i++)
            if (fv[i] == fv[i - 1]) {
                ties = 1;
                break;
            }
        s.has_ties[j] = ties;
    }
    s.XT = XT;
    s.n_samples = n_samples;
    s.n_features = n_features;
    s.max_features = max_features;
    s.min_samples_leaf = min_samples_leaf;
    s.rand_r_state = rand_r_state;

    s.crit.y = y;
    s.crit.yc = yc;
    s.crit.samples = s.samples;
    s.crit.n_outputs = n_outputs;
    s.crit.n_classes = n_classes;
    s.crit.start = s.crit.end = s.crit.pos = 0;
    {
        double wns = 0.0;
        for (i = 0; i < n_samples; i++)
            wns += 1.0;
        s.crit.weighted_n_samples = wns;
    }
    s.crit.weighted_n_node_samples = s.crit.weighted_n_left = s.crit.weighted_n_right = 0.0;
    s.crit.sq_sum_total = 0.0;
    s.crit.xlogx_stride = n_samples + 1;
    if (s.crit.xlogx != NULL) {
        for (i = 0; i < (n_samples + 1) * (n_samples + 1); i++)
            s.crit.xlogx[i] = NAN;
    }
    if (yc != NULL) {
        for (i = 0; i < n_samples; i++)
            yc[i] = (int32_t)(int64_t)y[i]; /* <intp_t> self.y[i, k] */
    }

    bp.max_depth = max_depth;
    bp.min_samples_split = min_samples_split;
    bp.min_samples_leaf = min_samples_leaf;
    bp.min_impurity_decrease = min_impurity_decrease;

    if (criterion == CRIT_MSE) {
        if (n_outputs == 1)
            rc = build_mse1(&s, &tree, stack, stack_cap, n_samples, &bp);
        else if (n_outputs == 2)
            rc = build_mse2(&s, &tree, stack, stack_cap, n_samples, &bp);
        else
            rc = build_msen(&s, &tree, stack, stack_cap, n_samples, &bp);
    } else if (criterion == CRIT_ENTROPY) {
        rc = build_entropy(&s, &tree, stack, stack_cap, n_samples, &bp);
    } else {
        rc = build_gini(&s, &tree, stack, stack_cap, n_samples, &bp);
    }
    if (rc != 0) {
        free(arena.base);
        return -1;
    }

    /* ---- predict X_val: Tree.predict (regression: the leaf's value per output;
     * classification: argmax of the leaf's class proportions, first maximum) ---- */
    for (i = 0; i < n_val; i++) {
        int64_t leaf = tree_apply_one(&tree, X_val + i * n_features);
        const double *v = tree.value + leaf * width;
        if (criterion == CRIT_MSE) {
            for (k = 0; k < n_outputs; k++)
                out[i * n_outputs + k] = v[k];
        } else {
            int64_t best = 0;
            for (k = 1; k < n_classes; k++)
                if (v[k] > v[best])
                    best = k;
            out[i] = (double)best;
        }
    }

    /* ---- node arrays, in scikit-learn's node order ---- */
    want_nodes = node_feature != NULL || node_threshold != NULL || children_left != NULL ||
                 children_right != NULL || node_value != NULL;
    rc = tree.count;
    if (want_nodes) {
        if (tree.count > node_capacity) {
            rc = -3;
        } else {
            size_t cnt = (size_t)tree.count;
            if (node_feature != NULL)
                memcpy(node_feature, tree.feature, sizeof(int64_t) * cnt);
            if (node_threshold != NULL)
                memcpy(node_threshold, tree.threshold, sizeof(double) * cnt);
            if (children_left != NULL)
                memcpy(children_left, tree.left, sizeof(int64_t) * cnt);
            if (children_right != NULL)
                memcpy(children_right, tree.right, sizeof(int64_t) * cnt);
            if (node_value != NULL)
                memcpy(node_value, tree.value, sizeof(double) * cnt * (size_t)width);
        }
    }
    free(arena.base);
    return rc;
}

/* ---- one episode's scoring in one call ----
 * sadrl.deception.score_episode's split, fit, predict and equation 2 for the plain tree
 * surrogates: the held-out pairs are perm[:n_val] and the training pairs the rest, both
 * in ascending order (np.sort of each part, as split_indices gives them); X (float64,
 * n x n_features) is cast to float32 as scikit-learn's input checks cast it; a
 * classifier's labels (int64) are encoded as np.unique encodes them; the tree is grown
 * with the splitter seed RandomState(random_state) draws; and the held-out pairs whose
 * action the tree predicts are counted: equal labels, or every output within epsilon
 * (|predicted - actual| <= epsilon, the infinity norm of equation 2). Where every
 * training target is the same and `constant_shortcut` is set (one-dimensional targets),
 * that target is the prediction, as sadrl.surrogates.fit_predict rules.
 * Returns the count (>= 0); -1 out of memory; -2 arguments refused (the checks of
 * sadrl_tree_fit_predict, a perm that is not a permutation of 0..n-1, non-finite
 * held-out inputs); -4 a splitter seed the C code does not follow (the caller then
 * takes its general path, which raises or computes whatever the case needs). */
static int cmp_int64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

int64_t sadrl_split_fit_score(
    const double *X, int64_t n, int64_t n_features,
    const int64_t *labels, const double *targets, int64_t n_outputs, int constant_shortcut,
    const int64_t *perm, int64_t n_val,
    int criterion, int64_t max_depth, int64_t min_samples_split, int64_t min_samples_leaf,
    int64_t max_features, double min_impurity_decrease, uint32_t random_state,
    double epsilon)
{
    const int64_t limit = (int64_t)1 << 30;
    const int classify = labels != NULL;
    int64_t i, k, n_train, nt, nv, n_classes = 0, hits = 0, seed, rc, width;
    unsigned char *side;
    int64_t *train, *val, *classes = NULL;
    float *xt, *xv;
    double *yt, *out;
    char *base;
    size_t off = 0, bytes;

    if (X == NULL || perm == NULL || n < 2 || n > limit || n_features < 1 ||
        n_features > limit || n * n_features > limit || n_val < 1 || n_val > n - 1 ||
        n_outputs < 1 || n_outputs > limit || n * n_outputs > limit ||
        classify == (targets != NULL) || (classify && n_outputs != 1) ||
        (classify != (criterion != CRIT_MSE)) || (!classify && !(epsilon >= 0.0)))
        return -2;
    n_train = n - n_val;
    width = classify ? 1 : n_outputs;

    /* one allocation: side, train, val, classes, xt, xv, yt, out */
#define TAKE(type, count) \
    (bytes = (sizeof(type) * (size_t)(count) + 15u) & ~(size_t)15u, off += bytes, off - bytes)
    {
        size_t o_side = TAKE(unsigned char, n), o_train = TAKE(int64_t, n_train),
               o_val = TAKE(int64_t, n_val), o_cls = TAKE(int64_t, classify ? n_train : 0),
               o_xt = TAKE(float, n_train * n_features), o_xv = TAKE(float, n_val * n_features),
               o_yt = TAKE(double, n_train * width), o_out = TAKE(double, n_val * width);
        base = (char *)malloc(off);
        if (base == NULL)
            return -1;
        side = (unsigned char *)(base + o_side);
        train = (int64_t *)(base + o_train);
        val = (int64_t *)(base + o_val);
        classes = (int64_t *)(base + o_cls);
        xt = (float *)(base + o_xt);
        xv = (float *)(base + o_xv);
        yt = (double *)(base + o_yt);
        out = (double *)(base + o_out);
    }
#undef TAKE

    /* the split: perm[:n_val] held out, the rest trained on, each in ascending order */
    memset(side, 0, (size_t)n);
    for (i = 0; i < n; i++) {
        int64_t j = perm[i];
        if (j < 0 || j >= n || side[j] != 0) {
            free(base);
            return -2;
        }
        side[j] = i < n_val ? 2 : 1;
    }
    for (i = 0, nt = 0, nv = 0; i < n; i++) {
        if (side[i] == 1)
            train[nt++] = i;
        else
            val[nv++] = i;
    }

    /* fit_predict's rule: training targets all the same -> that target is predicted */
    if (constant_shortcut && (classify || n_outputs == 1)) {
        int same = 1;
        if (classify) {
            int64_t first = labels[train[0]];
            for (i = 1; i < n_train && same; i++)
                same = labels[train[i]] == first;
            if (same) {
                for (i = 0; i < n_val; i++)
                    hits += labels[val[i]] == first;
            }
        } else {
            double first = targets[train[0]];
            same = first == first; /* np.all(y == y[0]) is False for a NaN */
            for (i = 1; i < n_train && same; i++)
                same = targets[train[i]] == first;
            if (same) {
                for (i = 0; i < n_val; i++)
                    hits += fabs(first - targets[val[i]]) <= epsilon;
            }
        }
        if (same) {
            free(base);
            return hits;
        }
    }

    /* the inputs as the estimator's checks make them: float32, C-ordered; a value
     * that is not finite as a float32 is refused (the general path raises for it):
     * NaN, and magnitudes from FLT_MAX + half an ulp up, which round to infinity */
    for (i = 0; i < n; i++)
        for (k = 0; k < n_features; k++)
            if (!(fabs(X[i * n_features + k]) < 0x1.ffffffp127)) {
                free(base);
                return -2;
            }
    for (i = 0; i < n_train; i++)
        for (k = 0; k < n_features; k++)
            xt[i * n_features + k] = (float)X[train[i] * n_features + k];
    for (i = 0; i < n_val; i++)
        for (k = 0; k < n_features; k++)
            xv[i * n_features + k] = (float)X[val[i] * n_features + k];
    if (classify) {
        /* np.unique(y_train, return_inverse=True): sorted classes, each label's index */
        for (i = 0; i < n_train; i++)
            classes[i] = labels[train[i]];
        qsort(classes, (size_t)n_train, sizeof(int64_t), cmp_int64);
        for (i = 1, n_classes = 1; i < n_train; i++)
            if (classes[i] != classes[n_classes - 1])
                classes[n_classes++] = classes[i];
        for (i = 0; i < n_train; i++) {
            int64_t lo = 0, hi = n_classes - 1, v = labels[train[i]];
            while (lo < hi) {
                int64_t mid = lo + (hi - lo) / 2;
                if (classes[mid] < v)
                    lo = mid + 1;
                else
                    hi = mid;
            }
            yt[i] = (double)lo;
        }
    } else {
        for (i = 0; i < n_train; i++)
            for (k = 0; k < n_outputs; k++)
                yt[i * n_outputs + k] = targets[train[i] * n_outputs + k];
    }

    seed = sadrl_splitter_seed(random_state);
    if (seed < 0) {
        free(base);
        return -4;
    }
    rc = sadrl_tree_fit_predict(xt, n_train, n_features, yt, width, n_classes, criterion,
                                max_depth, min_samples_split, min_samples_leaf, max_features,
                                min_impurity_decrease, (uint32_t)seed, xv, n_val, out, 0,
                                NULL, NULL, NULL, NULL, NULL);
    if (rc < 0) {
        free(base);
        return rc;
    }

    /* equation 2's numerator */
    for (i = 0; i < n_val; i++) {
        if (classify) {
            hits += classes[(int64_t)out[i]] == labels[val[i]];
        } else {
            int hit = 1;
            for (k = 0; k < n_outputs; k++)
                if (!(fabs(out[i * n_outputs + k] - targets[val[i] * n_outputs + k]) <= epsilon))
                    hit = 0;
            hits += hit;
        }
    }
    free(base);
    return hits;
}

/* ---- action_entropy's joint bin counts ----
 * sadrl.deception.action_entropy for continuous actions, up to the counts. A value's
 * bin is numpy's int64(((a - lo) / scale) * bins) with scale = hi - lo where hi > lo,
 * else 1 (the cast truncates toward zero and gives INT64_MIN, x86-64's "integer
 * indefinite", for NaN and values out of range), clipped to [0, bins - 1]; a row's
 * joint cell reads its bins as the digits of a base-`bins` number, dimension 0 most
 * significant. counts (n_cells = bins**dims entries) is zeroed and filled.
 * Returns 0, or -2 for arguments refused. */
int64_t sadrl_bin_counts(const double *a, int64_t n, int64_t dims, const double *lo,
                         const double *hi, int64_t bins, int64_t *counts, int64_t n_cells)
{
    int64_t i, k, cells = 1;
    if (a == NULL || lo == NULL || hi == NULL || counts == NULL || n < 0 || dims < 1 ||
        bins < 1 || n_cells < 1)
        return -2;
    for (k = 0; k < dims; k++) {
        if (cells > n_cells / bins)
            return -2;
        cells *= bins;
    }
    if (cells != n_cells)
        return -2;
    memset(counts, 0, sizeof(int64_t) * (size_t)n_cells);
    for (i = 0; i < n; i++) {
        int64_t code = 0;
        for (k = 0; k < dims; k++) {
            double scale = hi[k] > lo[k] ? hi[k] - lo[k] : 1.0;
            double v = (a[i * dims + k] - lo[k]) / scale * (double)bins;
            int64_t c = v >= -9223372036854775808.0 && v < 9223372036854775808.0
                            ? (int64_t)v
                            : INT64_MIN;
            if (c < 0)
                c = 0;
            if (c > bins - 1)
                c = bins - 1;
            code = code * bins + c;
        }
        counts[code]++;
    }
    return 0;
}

/* ---- the splitter's seed ----
 * Splitter.init draws its rand_r seed as RandomState(random_state).randint(0, RAND_R_MAX):
 * numpy's legacy MT19937 seeded with init_genrand(seed), and one masked rejection draw
 * (mask 0x7FFFFFFF; a value above RAND_R_MAX - 1 is redrawn) from its tempered 32-bit
 * outputs. Reseeding a RandomState and drawing costs ~5 us of Python per fit; this is
 * the same number. Outputs i < N - M of the first block depend only on the seeded state
 * (key[i], key[i + 1], key[i + M]), so they are twisted one at a time; a run of more
 * than N - M rejections (probability 2**-31 each) returns -1 and the caller asks numpy. */
#define MT_N 624
#define MT_M 397

int64_t sadrl_splitter_seed(uint32_t seed)
{
    uint32_t key[MT_N];
    int i;
    key[0] = seed;
    for (i = 1; i < MT_N; i++)
        key[i] = 1812433253u * (key[i - 1] ^ (key[i - 1] >> 30)) + (uint32_t)i;
    for (i = 0; i < MT_N - MT_M; i++) {
        uint32_t y = (key[i] & 0x80000000u) | (key[i + 1] & 0x7fffffffu);
        y = key[i + MT_M] ^ (y >> 1) ^ ((uint32_t)(-(int32_t)(y & 1u)) & 0x9908b0dfu);
        y ^= y >> 11;
        y ^= (y << 7) & 0x9d2c5680u;
        y ^= (y << 15) & 0xefc60000u;
        y ^= y >> 18;
        y &= 0x7fffffffu;
        if (y <= RAND_R_MAX - 1u)
            return (int64_t)y;
    }
    return -1;
}

/* The binding's version check: sadrl.compiled_tree refuses a library built from another
 * version of this file (an editable install not rebuilt after a change of the C API). */
#define SADRL_CTREE_ABI 4

int64_t sadrl_ctree_abi(void)
{
    return SADRL_CTREE_ABI;
}
