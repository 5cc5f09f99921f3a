/* The 1D factors of the separable forward model of disks and LEDs parallel to S (docs/forward-model.md §8).
 * SPDX-License-Identifier: MIT
 *
 * filtercam.optics.separable writes the image of a disk behind a tensor-product filter as
 *   E(Q) = Σ_r c_r Σ_k A_rk(Q_x) · C_rk(Q_y)
 * (r: the terms of the Gaussian expansion e^(−t_r s) of the angular factor, k: fixed nodes p_k across the disk).
 * These functions compute the two factors, averaged over each pixel by the given quadrature nodes:
 *   point  A[pix][r][k] = Σ_i qw_i · w_k · Φ′(x_ik) · e^(−t_r ((q_i − x_ik)/d)²),   x_ik = (p_k + (κ−1)·q_i)/κ
 *   chord  C[pix][r][k] = Σ_i qw_i · ∫ Φ′(x) · e^(−t_r ((q_i − x)/d)²) dx  over x ∈ [X_i(lo_k), X_i(hi_k)],
 *          X_i(p) = (p + (κ−1)·q_i)/κ  (the emitter interval's preimage on S through the sensor point q_i),
 * with Φ′(x) = profile((x − centre)/h) and the sum over the nodes i of that pixel. The chord integral is the
 * difference of the antiderivative at the interval's ends: its value at the table cell below (cumulative over
 * cells so narrow that the Gaussian's exponent changes by ≤ 0.05 across one) plus the partial cell, each by 4-point
 * Gauss–Legendre with the Gaussian as a Taylor series about the cell's start; the point factor carries the Gaussian
 * from anchors across the p_k the same way (docs/forward-model.md §8). Outputs are caller-owned, npix × nt × nk doubles, row-major.
 */
#ifndef FILTERCAM_SEPARABLE_H
#define FILTERCAM_SEPARABLE_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/basis.h"
#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Most terms t_r of the expansion. */
#define FC_SEP_MAX_TERMS 64

/** One sensor axis: a filter profile placed on S and the pixels' quadrature nodes. */
typedef struct fc_sep_axis {
    const fc_filter1d *profile; /**< Φ′ on unit spacing */
    double centre;              /**< the head's centre on this axis, mm */
    double h;                   /**< the head spacing (the profile's stretch), mm */
    const double *q;            /**< nq node positions on the sensor axis, mm (world), in pixel order */
    const double *qw;           /**< their weights (each pixel's sum to 1 for an average) */
    const int64_t *pix;         /**< the pixel of each node, non-decreasing, in [0, npix) */
    size_t nq;
    size_t npix;
} fc_sep_axis;

/** The geometry shared by both factors. */
typedef struct fc_sep_terms {
    double kappa;    /**< (z + d)/d of the emitter plane, > 1 */
    double d;        /**< sensor-to-filter distance, mm */
    const double *t; /**< nt ≤ FC_SEP_MAX_TERMS exponents t_r ≥ 0 */
    size_t nt;
    int32_t threads; /**< worker threads (≥ 1); the result does not depend on it */
} fc_sep_terms;

/** The point factor A (see above) at nk emitter positions p with weights w. FC_ERR_INVALID_ARGUMENT for a bad
 *  profile, null or inconsistent arrays, or out of size npix·nt·nk. */
FC_API fc_result fc_sep_point_factor(const fc_sep_axis *axis, const fc_sep_terms *terms, const double *p,
                                     const double *w, size_t nk, double *out, size_t out_len);

/** The chord factor C (see above) of the nk emitter intervals [lo_k, hi_k] (lo_k ≤ hi_k). Errors as above. */
FC_API fc_result fc_sep_chord_factor(const fc_sep_axis *axis, const fc_sep_terms *terms, const double *lo,
                                     const double *hi, size_t nk, double *out, size_t out_len);

/** Most Gauss nodes per panel, and most jumps, of the jump correction; its Gauss nodes on each side of a jump. */
#define FC_SEP_MAX_PANEL_NODES 8
#define FC_SEP_MAX_JUMPS       64
#define FC_SEP_JUMP_NODES      6

/** A disk's fixed θ rule (p_x = cx + radius·sin θ) and the jumps of the x profile. */
typedef struct fc_sep_disk {
    double cx, radius;   /**< the disk's centre on this axis and radius, mm */
    const double *edges; /**< npanels + 1 ascending panel edges in θ */
    size_t npanels;
    size_t nk;           /**< Gauss–Legendre nodes per panel, ≤ FC_SEP_MAX_PANEL_NODES */
    const double *w;     /**< the point factor's weights of the npanels·nk nodes */
    const double *jumps; /**< njumps ≤ FC_SEP_MAX_JUMPS positions on S where Φ′ jumps, mm */
    size_t njumps;
} fc_sep_disk;

/** Adds to the point factor `factor` (npix × nt × npanels·nk, computed at the rule's nodes with weights w) what it
 *  lacks where a jump's image falls inside a panel (docs/forward-model.md §8): for every node q_i and every panel P
 *  that holds one (sin θ_j = (κx_j − (κ−1)q_i − cx)/radius), qw_i·(∫_P F·ℓ_k dθ − w_k·F(θ_k)) at [pix_i][r][P·nk + k],
 *  with F the point factor's integrand in θ, ℓ_k P's Lagrange basis through its nodes and the integral by
 *  FC_SEP_JUMP_NODES Gauss nodes on each side of every jump in P. Errors as above (and for a bad rule). */
FC_API fc_result fc_sep_jump_correction(const fc_sep_axis *axis, const fc_sep_terms *terms, const fc_sep_disk *disk,
                                        double *factor, size_t len);

#ifdef __cplusplus
}
#endif

#endif
