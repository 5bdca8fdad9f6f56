/*
 * _ctree.h -- the entry points of _ctree.c (see there), shared with _ctree_module.c.
 * All return a count (>= 0) or a negative code: -1 out of memory, -2 arguments refused.
 */
#ifndef SADRL_CTREE_H
#define SADRL_CTREE_H

#include <stdint.h>

/* Grow a tree on X (n_samples x n_features, float32) and y (n_samples x n_outputs,
 * float64; a classifier's encoded labels with n_classes > 0) and predict X_val into
 * out; with node arrays (node_capacity entries each), copy the tree's nodes too.
 * Returns the node count. */
int64_t sadrl_tree_fit_predict(
    const float *X, int64_t n_samples, int64_t n_features,
    const double *y, int64_t n_outputs, int64_t n_classes,
    int criterion, int64_t max_depth, int64_t min_samples_split, int64_t min_samples_leaf,
    int64_t max_features, double min_impurity_decrease, uint32_t rand_r_state,
    const float *X_val, int64_t n_val, double *out,
    int64_t node_capacity, int64_t *node_feature, double *node_threshold,
    int64_t *children_left, int64_t *children_right, double *node_value);

/* One episode's split, fit, predict and equation-2 count; returns the hits. */
int64_t sadrl_split_fit_score(
    const double *X, int64_t n, int64_t n_features,
    const int64_t *labels, const double *targets, int64_t n_outputs, int constant_shortcut,
    const int64_t *perm, int64_t n_val,
    int criterion, int64_t max_depth, int64_t min_samples_split, int64_t min_samples_leaf,
    int64_t max_features, double min_impurity_decrease, uint32_t random_state,
    double epsilon);

/* action_entropy's joint bin counts; returns 0. */
int64_t sadrl_bin_counts(const double *a, int64_t n, int64_t dims, const double *lo,
                         const double *hi, int64_t bins, int64_t *counts, int64_t n_cells);

/* RandomState(seed).randint(0, 2**31 - 1), or -1 (a run of rejections not followed). */
int64_t sadrl_splitter_seed(uint32_t seed);

/* SADRL_CTREE_ABI: the version of these entry points. */
int64_t sadrl_ctree_abi(void);

#endif
