/* The 1D factors of the separable forward model of disks and LEDs parallel to S (filtercam/separable.h).
 * SPDX-License-Identifier: MIT
 *
 * One work item per pixel: its nodes' contributions are summed into its own output row, so the result does not
 * depend on the thread count. The filter's Gauss nodes on whole pieces and their weights are shared.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "filtercam/separable.h"
#include "optics/parallel.h"

#define SEP_ORDER     4         /* Gauss–Legendre nodes per (partial) table cell, as X_ORDER in separable.py */
#define SEP_VARIATION 0.05      /* largest change of the Gaussian's exponent across a table cell */
#define SEP_MAX_CELLS (1 << 22) /* most cells of the antiderivative's table (memory: nt × 2 doubles each) */
#define SEP_TAYLOR    8         /* terms of e^(t·u) on a cell, |t·u| ≤ SEP_VARIATION */

enum sep_kind { SEP_POINT, SEP_CHORD, SEP_JUMP };

typedef struct sep_job {
    const fc_sep_axis *axis;
    const fc_sep_terms *terms;
    const fc_sep_disk *disk; /* jump correction only */
    const double *a, *b;     /* point: p, w; chord: lo, hi */
    size_t nk;
    size_t *start;        /* first node of each pixel, npix + 1 */
    double x0, step;      /* the profile's first knot and knot spacing on S */
    double gu[SEP_ORDER]; /* Gauss nodes on [0, 1] and weights (sum 1) */
    double gw[SEP_ORDER];
    /* jump correction: Gauss nodes and weights on [−1, 1] of each piece and of a panel's fixed rule */
    double jx[FC_SEP_JUMP_NODES], jw[FC_SEP_JUMP_NODES], px[FC_SEP_MAX_PANEL_NODES];
    /* t_r^n / n!: e^(t_r u) = Σ_n taylor[n][r]·uⁿ, a polynomial in u shared by all r (vectorised over r) */
    double taylor[SEP_TAYLOR][FC_SEP_MAX_TERMS];
    /* chord: the table of the antiderivative covers [tab_lo, tab_lo + ncell·cell] with cells of nsub per piece,
     * the first one cell c_first of the support */
    double tab_lo, cell;
    size_t ncell, c_first;
    double p_min, p_max; /* the emitter intervals' extent */
    int32_t nsub;
    double *scratch; /* per worker: nt × (2·ncell + 3); jump correction: njumps */
    size_t per_worker;
    double *out;
} sep_job;

/* Φ′ on piece j at its local coordinate u ∈ [0, 1] (one Horner chain). */
static double piece_value(const fc_filter1d *f, int32_t j, double u)
{
    double v = f->coef[j][f->degree];
    for (int32_t k = f->degree - 1; k >= 0; --k) {
        v = v * u + f->coef[j][k];
    }
    return v;
}

/* Φ′ at x on S, zero outside the support. */
static double weight_at(const sep_job *job, double x)
{
    const double f = (x - job->x0) / job->step;
    const double j = floor(f);
    if (!(j >= 0.0 && j < job->axis->profile->npieces)) {
        return 0.0;
    }
    return piece_value(job->axis->profile, (int32_t)j, f - j);
}

/* The table cell that holds x (clamped to the table). */
static size_t cell_of(const sep_job *job, double x)
{
    const double c = floor((x - job->tab_lo) / job->cell);
    return c < 0.0 ? 0 : (c >= (double)job->ncell ? job->ncell - 1 : (size_t)c);
}

/* e[r] = e^(t_r u) for |t_r u| ≤ SEP_VARIATION: the Taylor polynomial of SEP_TAYLOR terms in u (Horner), for
 * every r at once. */
static void exp_small(const sep_job *job, double u, double *e)
{
    const size_t nt = job->terms->nt;
    for (size_t r = 0; r < nt; ++r) {
        e[r] = job->taylor[SEP_TAYLOR - 1][r];
    }
    for (int n = SEP_TAYLOR - 2; n >= 0; --n) {
        for (size_t r = 0; r < nt; ++r) {
            e[r] = e[r] * u + job->taylor[n][r];
        }
    }
}

/* The point factor. q − x = (q − p)/κ, so the Gaussian is e^(−t_r (q − p)²/(κd)²); it is evaluated at anchors
 * p_a spaced so that |t_r u| ≤ SEP_VARIATION below and carried to each p_k = p_a + δ by
 * e^(−t_r (q − p)²/D²) = e^(−t_r (q − p_a)²/D²) · e^(t_r u), u = (2(q − p_a) − δ)δ/D², D = κd. */
static void point_pixel(void *ctx, int64_t pix, int32_t worker)
{
    const sep_job *job = ctx;
    const fc_sep_axis *ax = job->axis;
    const fc_sep_terms *tm = job->terms;
    const size_t nt = tm->nt, nk = job->nk;
    const double kappa = tm->kappa, inv_D2 = 1.0 / (kappa * kappa * tm->d * tm->d);
    double *row = job->out + (size_t)pix * nt * nk;
    memset(row, 0, nt * nk * sizeof *row);
    double *gauss = job->scratch + (size_t)worker * job->per_worker; /* at the anchors, per node */
    for (size_t i = job->start[pix]; i < job->start[pix + 1]; ++i) {
        const double q = ax->q[i], qw = ax->qw[i];
        for (size_t c = 0; c <= job->ncell; ++c) {
            const double d = q - (job->tab_lo + (double)c * job->cell), s = d * d * inv_D2;
            for (size_t r = 0; r < nt; ++r) {
                gauss[c * nt + r] = exp(-tm->t[r] * s);
            }
        }
        for (size_t k = 0; k < nk; ++k) {
            const double p = job->a[k], x = (p + (kappa - 1.0) * q) / kappa;
            const double v = qw * job->b[k] * weight_at(job, x);
            if (v == 0.0) {
                continue;
            }
            const size_t c = cell_of(job, p);
            const double anchor = job->tab_lo + (double)c * job->cell, delta = p - anchor;
            const double u = (2.0 * (q - anchor) - delta) * delta * inv_D2;
            double carry[FC_SEP_MAX_TERMS];
            exp_small(job, u, carry);
            for (size_t r = 0; r < nt; ++r) {
                row[r * nk + k] += v * gauss[c * nt + r] * carry[r];
            }
        }
    }
}

/* The smallest (largest) of v[0..n) and `from`. */
static double min_of(const double *v, size_t n, double from)
{
    for (size_t i = 0; i < n; ++i) {
        from = fmin(from, v[i]);
    }
    return from;
}

static double max_of(const double *v, size_t n, double from)
{
    for (size_t i = 0; i < n; ++i) {
        from = fmax(from, v[i]);
    }
    return from;
}

/* The anchors of the point factor: cells on [p_min, p_max] so narrow that t_max·c·(2R + c)/(κd)² ≤ SEP_VARIATION,
 * R the largest |q − p|. */
static fc_result point_table(sep_job *job)
{
    const fc_sep_axis *ax = job->axis;
    const fc_sep_terms *tm = job->terms;
    const double q_min = min_of(ax->q, ax->nq, INFINITY), q_max = max_of(ax->q, ax->nq, -INFINITY);
    const double p_min = min_of(job->a, job->nk, INFINITY), p_max = max_of(job->a, job->nk, -INFINITY);
    const double t_max = max_of(tm->t, tm->nt, 0.0);
    job->tab_lo = job->nk ? p_min : 0.0;
    job->ncell = 1;
    job->cell = job->nk && p_max > p_min ? p_max - p_min : 1.0;
    if (t_max > 0.0 && job->nk && ax->nq) {
        const double reach = fmax(fabs(q_max - p_min), fabs(p_max - q_min)), big_d = tm->kappa * tm->d;
        const double c_max = sqrt(reach * reach + SEP_VARIATION * big_d * big_d / t_max) - reach;
        const double n = ceil(job->cell / c_max);
        if (!(n < SEP_MAX_CELLS)) {
            return FC_ERR_UNSUPPORTED;
        }
        job->ncell = n > 1.0 ? (size_t)n : 1;
        job->cell /= (double)job->ncell;
    }
    return FC_OK;
}

/* ∫ Φ′(y)·e^(−t_r (q − y)²/d²) dy over [from, from + len] ⊂ one filter piece j (len ≤ one table cell), for every
 * r, added to acc[r]. With δ = y − from the Gaussian is e^(−t_r (q − from)²/d²) · e^(t_r u(δ)),
 * u = (2(q − from)δ − δ²)/d², and |t_r u| ≤ SEP_VARIATION on a cell, so e^(t_r u) is its Taylor polynomial of
 * SEP_TAYLOR terms (error ≤ 0.05⁸/8! ≈ 1e-15): the 4-node Gauss rule of the whole integrand then needs the moments
 * Σ_g w_g Φ′(y_g) u_g^n once for all r and one exponential per r — the one at `from`, given in start[r]. */
static void cell_integral(const sep_job *job, int32_t j, double q, double from, double len, const double *start,
                          double *acc)
{
    const double inv_d2 = 1.0 / (job->terms->d * job->terms->d), knot = job->x0 + j * job->step;
    double moment[SEP_TAYLOR] = {0.0};
    for (int g = 0; g < SEP_ORDER; ++g) {
        const double delta = len * job->gu[g], y = from + delta;
        const double u = (2.0 * (q - from) - delta) * delta * inv_d2;
        double m = len * job->gw[g] * piece_value(job->axis->profile, j, (y - knot) / job->step);
        for (int n = 0; n < SEP_TAYLOR; ++n) {
            moment[n] += m;
            m *= u;
        }
    }
    const size_t nt = job->terms->nt;
    double series[FC_SEP_MAX_TERMS] = {0.0}; /* Σ_n moment[n]·t_rⁿ/n! */
    for (int n = 0; n < SEP_TAYLOR; ++n) {
        for (size_t r = 0; r < nt; ++r) {
            series[r] += moment[n] * job->taylor[n][r];
        }
    }
    for (size_t r = 0; r < nt; ++r) {
        acc[r] += start[r] * series[r];
    }
}

static void chord_pixel(void *ctx, int64_t pix, int32_t worker)
{
    const sep_job *job = ctx;
    const fc_sep_axis *ax = job->axis;
    const fc_sep_terms *tm = job->terms;
    const size_t nt = tm->nt, nk = job->nk, ncum = job->ncell + 1;
    const double kappa = tm->kappa, inv_d2 = 1.0 / (tm->d * tm->d);
    const double tab_hi = job->tab_lo + (double)job->ncell * job->cell;
    double *row = job->out + (size_t)pix * nt * nk;
    memset(row, 0, nt * nk * sizeof *row);
    if (job->ncell == 0) { /* no interval reaches the filter's support */
        return;
    }
    /* per worker: J_r at the cell edges (ncum × nt), the Gaussian at the cell starts (ncell × nt), J_r at an
     * interval's lower end (nt) */
    double *cum = job->scratch + (size_t)worker * job->per_worker;
    double *gauss = cum + nt * ncum, *at_lo = gauss + nt * job->ncell;
    for (size_t i = job->start[pix]; i < job->start[pix + 1]; ++i) {
        const double q = ax->q[i], qw = ax->qw[i];
        /* this node's ends lie in the cells [c0, c1]: the table starts at c0 (J relative to there) */
        const size_t c0 = cell_of(job, (job->p_min + (kappa - 1.0) * q) / kappa);
        const size_t c1 = cell_of(job, (job->p_max + (kappa - 1.0) * q) / kappa);
        for (size_t c = c0; c <= c1; ++c) {
            const double from = job->tab_lo + (double)c * job->cell, s = (q - from) * (q - from) * inv_d2;
            for (size_t r = 0; r < nt; ++r) {
                gauss[c * nt + r] = exp(-tm->t[r] * s);
            }
        }
        for (size_t r = 0; r < nt; ++r) {
            cum[c0 * nt + r] = 0.0;
        }
        for (size_t c = c0; c < c1; ++c) {
            double *next = cum + (c + 1) * nt;
            memcpy(next, cum + c * nt, nt * sizeof *next);
            cell_integral(job, (int32_t)((job->c_first + c) / (size_t)job->nsub), q,
                          job->tab_lo + (double)c * job->cell, job->cell, gauss + c * nt, next);
        }
        for (size_t k = 0; k < nk; ++k) {
            for (int end = 0; end < 2; ++end) {
                const double p = end ? job->b[k] : job->a[k];
                double x = (p + (kappa - 1.0) * q) / kappa;
                x = x < job->tab_lo ? job->tab_lo : (x > tab_hi ? tab_hi : x);
                const size_t c = cell_of(job, x);
                const double from = job->tab_lo + (double)c * job->cell;
                double *acc = end ? row + k : at_lo; /* row: stride nk per r; at_lo: contiguous */
                double j_end[FC_SEP_MAX_TERMS];
                memcpy(j_end, cum + c * nt, nt * sizeof *j_end);
                cell_integral(job, (int32_t)((job->c_first + c) / (size_t)job->nsub), q, from, x - from, gauss + c * nt,
                              j_end);
                for (size_t r = 0; r < nt; ++r) {
                    if (end) {
                        acc[r * nk] += qw * (j_end[r] - at_lo[r]);
                    } else {
                        acc[r] = j_end[r];
                    }
                }
            }
        }
    }
}

/* The antiderivative's table for the chord factor: cells that cover the ends' range within the support, each so
 * narrow that the Gaussian's exponent varies by at most SEP_VARIATION across it (4 Gauss nodes then integrate a
 * polynomial times it to rounding). */
static fc_result chord_table(sep_job *job)
{
    const fc_sep_axis *ax = job->axis;
    const fc_sep_terms *tm = job->terms;
    const int32_t np = ax->profile->npieces;
    const double kappa = tm->kappa, x_end = job->x0 + np * job->step;
    const double q_min = min_of(ax->q, ax->nq, INFINITY), q_max = max_of(ax->q, ax->nq, -INFINITY);
    const double p_min = min_of(job->a, job->nk, INFINITY), p_max = max_of(job->b, job->nk, -INFINITY);
    const double t_max = max_of(tm->t, tm->nt, 0.0);
    job->p_min = p_min, job->p_max = p_max;
    /* the preimages X(p) = (p + (κ−1)q)/κ grow with q and p */
    const double lo = fmax(job->x0, (p_min + (kappa - 1.0) * q_min) / kappa);
    const double hi = fmin(x_end, (p_max + (kappa - 1.0) * q_max) / kappa);
    job->nsub = 1;
    job->ncell = 0;
    if (!(hi > lo)) {
        return FC_OK;
    }
    /* the widest cell c with t_max·c·(2·reach + c)/d² ≤ SEP_VARIATION, reach = the largest |q − y| */
    const double reach = fmax(fabs(q_max - lo), fabs(hi - q_min));
    if (t_max > 0.0) {
        const double c_max = sqrt(reach * reach + SEP_VARIATION * tm->d * tm->d / t_max) - reach;
        const double nsub = ceil(job->step / c_max);
        if (!(nsub * (hi - lo) / job->step < SEP_MAX_CELLS && nsub < INT32_MAX)) {
            return FC_ERR_UNSUPPORTED;
        }
        job->nsub = nsub > 1.0 ? (int32_t)nsub : 1;
    }
    job->cell = job->step / job->nsub;
    const double first = floor((lo - job->x0) / job->cell), last = ceil((hi - job->x0) / job->cell);
    job->c_first = (size_t)first;
    job->ncell = (size_t)(last - first);
    job->tab_lo = job->x0 + first * job->cell;
    return FC_OK;
}

/* Φ′(x)·e^(−t_r ((q − x)/d)²)·weight at the disk point p_x = c_x + r sin θ seen from q, added to acc[r·stride]
 * times basis[0..nb) (acc[r·stride + k] += value·basis[k]). */
static void jump_integrand(const sep_job *job, double q, double theta, double weight, const double *basis, size_t nb,
                           double *acc, size_t stride)
{
    const fc_sep_disk *disk = job->disk;
    const fc_sep_terms *tm = job->terms;
    const double x = (disk->cx + disk->radius * sin(theta) + (tm->kappa - 1.0) * q) / tm->kappa;
    const double v = weight * weight_at(job, x);
    if (v == 0.0) {
        return;
    }
    const double s = (q - x) * (q - x) / (tm->d * tm->d);
    for (size_t r = 0; r < tm->nt; ++r) {
        const double g = v * exp(-tm->t[r] * s);
        for (size_t k = 0; k < nb; ++k) {
            acc[r * stride + k] += g * basis[k];
        }
    }
}

/* The jump correction of one pixel (fc_sep_jump_correction): per node, each panel that holds a jump's image once. */
static void jump_pixel(void *ctx, int64_t pix, int32_t worker)
{
    const sep_job *job = ctx;
    const fc_sep_disk *disk = job->disk;
    const fc_sep_terms *tm = job->terms;
    const size_t nt = tm->nt, nk = disk->nk, nj = disk->njumps, stride = disk->npanels * nk;
    const double kappa = tm->kappa;
    double *theta = job->scratch + (size_t)worker * job->per_worker; /* per jump: θ, or NAN outside the disk */
    double *row = job->out + (size_t)pix * nt * stride;
    for (size_t i = job->start[pix]; i < job->start[pix + 1]; ++i) {
        const double q = job->axis->q[i], qw = job->axis->qw[i];
        for (size_t j = 0; j < nj; ++j) {
            const double sine = (kappa * disk->jumps[j] - (kappa - 1.0) * q - disk->cx) / disk->radius;
            theta[j] = fabs(sine) < 1.0 ? asin(sine) : NAN;
        }
        for (size_t j = 0; j < nj; ++j) {
            if (isnan(theta[j])) {
                continue;
            }
            size_t panel = 0; /* the last edge below θ (as numpy's searchsorted − 1), clamped */
            while (panel + 2 < disk->npanels + 1 && disk->edges[panel + 1] < theta[j]) {
                ++panel;
            }
            const double lo = disk->edges[panel], hi = disk->edges[panel + 1];
            int seen = 0; /* an earlier jump in the same panel has done it */
            for (size_t e = 0; e < j && !seen; ++e) {
                seen = !isnan(theta[e]) && theta[e] > lo && theta[e] <= hi;
            }
            if (seen) {
                continue;
            }
            /* the breaks of P: its ends and every jump of this node inside it, ascending */
            double br[FC_SEP_MAX_JUMPS + 2];
            size_t nbr = 0;
            br[nbr++] = lo;
            for (size_t e = 0; e < nj; ++e) {
                if (!isnan(theta[e]) && theta[e] > lo && theta[e] < hi) {
                    size_t at = nbr++;
                    for (; at > 1 && br[at - 1] > theta[e]; --at) {
                        br[at] = br[at - 1];
                    }
                    br[at] = theta[e];
                }
            }
            br[nbr++] = hi;
            const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
            double delta[FC_SEP_MAX_TERMS * FC_SEP_MAX_PANEL_NODES] = {0.0}; /* (r, k) */
            for (size_t m = 0; m + 1 < nbr; ++m) { /* ∫_P F·ℓ_k dθ, JUMP_NODES Gauss nodes per piece */
                for (int g = 0; g < FC_SEP_JUMP_NODES; ++g) {
                    const double th = 0.5 * (br[m] + br[m + 1]) + 0.5 * (br[m + 1] - br[m]) * job->jx[g];
                    const double w = 0.5 * (br[m + 1] - br[m]) * job->jw[g] * disk->radius * cos(th) / kappa;
                    const double tau = (th - mid) / half;
                    double basis[FC_SEP_MAX_PANEL_NODES];
                    for (size_t k = 0; k < nk; ++k) {
                        basis[k] = 1.0;
                        for (size_t o = 0; o < nk; ++o) {
                            basis[k] *= o == k ? 1.0 : (tau - job->px[o]) / (job->px[k] - job->px[o]);
                        }
                    }
                    jump_integrand(job, q, th, w, basis, nk, delta, nk);
                }
            }
            for (size_t k = 0; k < nk; ++k) { /* minus what the fixed rule holds */
                const double one = -1.0;
                jump_integrand(job, q, mid + half * job->px[k], disk->w[panel * nk + k], &one, 1, delta + k, nk);
            }
            for (size_t r = 0; r < nt; ++r) {
                for (size_t k = 0; k < nk; ++k) {
                    row[r * stride + panel * nk + k] += qw * delta[r * nk + k];
                }
            }
        }
    }
}

/* The jump correction's rule: its validation, the pieces' Gauss nodes and the panels' fixed nodes. */
static fc_result jump_rule(sep_job *job)
{
    const fc_sep_disk *disk = job->disk;
    if (!disk->edges || !disk->w || (disk->njumps && !disk->jumps) || disk->npanels == 0 || disk->nk == 0 ||
        disk->nk > FC_SEP_MAX_PANEL_NODES || disk->njumps > FC_SEP_MAX_JUMPS || !(disk->radius > 0.0)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    for (size_t p = 0; p < disk->npanels; ++p) {
        if (!(disk->edges[p] < disk->edges[p + 1])) {
            return FC_ERR_INVALID_ARGUMENT;
        }
    }
    double unused[FC_SEP_MAX_PANEL_NODES];
    fc_result r = fc_gauss_legendre(FC_SEP_JUMP_NODES, job->jx, job->jw);
    return r == FC_OK ? fc_gauss_legendre((int32_t)disk->nk, job->px, unused) : r;
}

static fc_result run(const fc_sep_axis *ax, const fc_sep_terms *tm, const fc_sep_disk *disk, const double *a,
                     const double *b, size_t nk, double *out, size_t out_len, enum sep_kind kind)
{
    if (!ax || !tm || !out || (nk && (!a || !b)) || !ax->q || !ax->qw || !ax->pix || !tm->t) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    fc_result r = fc_filter_validate(ax->profile);
    if (r != FC_OK) {
        return r;
    }
    if (!(ax->h > 0.0) || !(tm->kappa > 1.0) || !(tm->d > 0.0) || tm->threads < 1 || ax->npix == 0 ||
        out_len != ax->npix * tm->nt * nk) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    if (tm->nt > FC_SEP_MAX_TERMS) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    for (size_t k = 0; k < tm->nt; ++k) {
        if (!(tm->t[k] >= 0.0 && tm->t[k] < INFINITY)) {
            return FC_ERR_INVALID_ARGUMENT;
        }
    }
    for (size_t i = 0; i < ax->nq; ++i) {
        if (ax->pix[i] < 0 || (size_t)ax->pix[i] >= ax->npix || (i && ax->pix[i] < ax->pix[i - 1])) {
            return FC_ERR_INVALID_ARGUMENT;
        }
    }
    sep_job job = {.axis = ax, .terms = tm, .disk = disk, .a = a, .b = b, .nk = nk, .out = out};
    job.x0 = ax->centre + ax->h * ax->profile->x0;
    job.step = ax->h * ax->profile->step;
    double gx[SEP_ORDER], gw[SEP_ORDER];
    r = fc_gauss_legendre(SEP_ORDER, gx, gw);
    if (r != FC_OK) {
        return r;
    }
    for (int g = 0; g < SEP_ORDER; ++g) {
        job.gu[g] = 0.5 * (1.0 + gx[g]);
        job.gw[g] = 0.5 * gw[g];
    }
    for (size_t k = 0; k < tm->nt; ++k) {
        job.taylor[0][k] = 1.0;
        for (int n = 1; n < SEP_TAYLOR; ++n) {
            job.taylor[n][k] = job.taylor[n - 1][k] * tm->t[k] / n;
        }
    }
    job.start = calloc(ax->npix + 1, sizeof *job.start);
    r = !job.start ? FC_ERR_NO_SPACE
                   : (kind == SEP_CHORD   ? chord_table(&job)
                      : kind == SEP_POINT ? point_table(&job)
                                          : jump_rule(&job));
    if (r == FC_OK) { /* chord: table and Gaussians at the cells' starts; point: the anchors' Gaussians */
        job.per_worker = kind == SEP_JUMP ? disk->njumps + 1 : tm->nt * (2 * job.ncell + 3);
        job.scratch = malloc((size_t)tm->threads * job.per_worker * sizeof *job.scratch);
        r = job.scratch ? FC_OK : FC_ERR_NO_SPACE;
    }
    if (r == FC_OK) {
        for (size_t i = 0; i < ax->nq; ++i) {
            ++job.start[ax->pix[i] + 1];
        }
        for (size_t p = 0; p < ax->npix; ++p) {
            job.start[p + 1] += job.start[p];
        }
        (void)parallel_for(tm->threads, (int64_t)ax->npix,
                           kind == SEP_CHORD ? chord_pixel : (kind == SEP_POINT ? point_pixel : jump_pixel), &job);
    }
    free(job.scratch);
    free(job.start);
    return r;
}

fc_result fc_sep_point_factor(const fc_sep_axis *axis, const fc_sep_terms *terms, const double *p, const double *w,
                              size_t nk, double *out, size_t out_len)
{
    return run(axis, terms, NULL, p, w, nk, out, out_len, SEP_POINT);
}

fc_result fc_sep_chord_factor(const fc_sep_axis *axis, const fc_sep_terms *terms, const double *lo, const double *hi,
                              size_t nk, double *out, size_t out_len)
{
    for (size_t k = 0; k < nk && lo && hi; ++k) {
        if (!(lo[k] <= hi[k])) {
            return FC_ERR_INVALID_ARGUMENT;
        }
    }
    return run(axis, terms, NULL, lo, hi, nk, out, out_len, SEP_CHORD);
}

fc_result fc_sep_jump_correction(const fc_sep_axis *axis, const fc_sep_terms *terms, const fc_sep_disk *disk,
                                 double *factor, size_t len)
{
    if (!disk) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    return run(axis, terms, disk, disk->edges, disk->w, disk->npanels * disk->nk, factor, len, SEP_JUMP);
}
