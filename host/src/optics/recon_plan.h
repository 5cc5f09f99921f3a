/* Internal: per-axis reconstruction plans (which heads and sensor taps feed each output position) and the
 * sensor-plane deconvolution (pixel averages → coefficients of a non-box sensor basis).
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_OPTICS_RECON_PLAN_H
#define FILTERCAM_OPTICS_RECON_PLAN_H

#include <stdint.h>

#include "filtercam/basis.h"

#define RECON_MAX_TERMS 8 /* heads contributing to one output position along one axis (basis support ≤ 7) */
#define RECON_MAX_TAPS  8 /* sensor-basis taps along one axis (sensor basis support ≤ 7) */

/** One head's contribution to an output position along one axis: weight Φ(u − m) and the sensor taps
 *  Ê(s_j + δ) = Σ_t tap_w[t]·C[j + tap_off[t]] (δ = x_P − x_m). */
typedef struct recon_term {
    int32_t head;
    int32_t ntaps;
    double w;
    int32_t tap_off[RECON_MAX_TAPS];
    double tap_w[RECON_MAX_TAPS];
} recon_term;

/** The plan of one axis: for output position P, terms[P·RECON_MAX_TERMS + k], k < nterms[P]; missing[P] = 1 if a
 *  head outside the grid has non-zero weight (only with the NaN edge policy; with zeros such heads are dropped). */
typedef struct recon_axis {
    int32_t npos;
    int32_t *nterms;
    uint8_t *missing;
    recon_term *terms;
} recon_axis;

/** Build the plan for npos output positions out0 + P·step along an axis with heads x0 + m·h, m ∈ [0, nheads),
 *  pixel pitch `pitch`, bases phi (on S, unit spacing) and sensor (on pixels). drop_missing: 1 for zero edges.
 *  Returns 0, −1 on allocation failure, −2 if a support exceeds RECON_MAX_TERMS / RECON_MAX_TAPS. */
int recon_axis_build(recon_axis *ax, int32_t npos, double out0, double step, double x0, double h, int32_t nheads,
                     double pitch, const fc_filter1d *phi, const fc_filter1d *sensor, int drop_missing);

/** Free the plan's arrays (safe on a zeroed plan). */
void recon_axis_free(recon_axis *ax);

/** The banded Cholesky factor of the n×n Toeplitz matrix of pixel averages of a sensor basis. */
typedef struct recon_band {
    int32_t n, w; /* size, half bandwidth */
    double *l;    /* n × (w+1): l[i·(w+1) + k] = L[i][i − k] */
} recon_band;

/** Factor the matrix Q_jk = ∫_pixel j Φ^M(· − k) / p for an n-pixel axis. Returns 0, −1 (memory), −2 (not SPD). */
int recon_band_factor(recon_band *b, const fc_filter1d *sensor, int32_t n);

/** Solve Q·x = v in place for a contiguous v of length b->n. */
void recon_band_solve(const recon_band *b, double *v);

/** Free the factor (safe on a zeroed band). */
void recon_band_free(recon_band *b);

#endif
