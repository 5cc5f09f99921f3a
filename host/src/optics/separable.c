/* The 1D factors of the separable forward model of disks and LEDs parallel to S (filtercam/separable.h).
 * SPDX-License-Identifier: MIT
 *
 * One work item per pixel: its nodes' contributions are summed into its own output row, so the result does not
 * depend on the thread count. The filter's Gauss nodes on whole pieces and their weights are shared.
 */
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "filtercam/separable.h"
#include "optics/parallel.h"

#define SEP_ORDER     4         /* Gauss–Legendre nodes per (partial) table cell, as X_ORDER in separable.py */
#define SEP_VARIATION 0.05      /* largest change of the Gaussian's exponent across a table cell */
#define SEP_MAX_CELLS (1 << 22) /* most cells of the antiderivative's table (memory: nt × 2 doubles each) */
#define SEP_TAYLOR    8         /* terms of e^(t·u) on a cell, |t·u| ≤ SEP_VARIATION */

enum sep_kind { SEP_POINT, SEP_CHORD, SEP_JUMP };

/* The point and chord kernels work on SEP_LANES emitter positions (interval ends) at once, in GCC's generic
 * vectors; on x86-64 they are compiled for AVX2 and for the baseline and picked at load time (target_clones),
 * elsewhere (a Raspberry Pi's AArch64) for the target alone: "avx2" is no target there. */
#define SEP_LANES 4
typedef double sep_vec __attribute__((vector_size(SEP_LANES * sizeof(double))));
#if defined(__x86_64__)
#define SEP_KERNEL __attribute__((target_clones("avx2", "default")))
#else
#define SEP_KERNEL
#endif

typedef struct sep_job {
    const fc_sep_axis *axis;
    const fc_sep_terms *terms;
    const fc_sep_disk *disk; /* jump correction only */
    const double *a, *b;     /* point: p, w; chord: lo, hi */
    size_t nk;
    size_t nk_pad;             /* nk rounded up to SEP_LANES: the point and chord kernels' lanes */
    double *a_pad, *b_pad;     /* a and b padded to nk_pad (the last position again, weight 0: adds nothing) */
    double *e_pad;             /* chord of contiguous intervals (b[k] = a[k + 1], a panel's texels): the nk + 1
                                * shared ends padded to nk_pad + SEP_LANES (the last end again); NULL otherwise */
    int32_t *cell_piece;       /* chord: the filter piece of each table cell */
    size_t *start;             /* first node of each pixel, npix + 1 */
    double x0, step;           /* the profile's first knot and knot spacing on S */
    double inv_step, inv_cell; /* 1/step, 1/cell: the vector kernels multiply */
    double gu[SEP_ORDER];      /* Gauss nodes on [0, 1] and weights (sum 1) */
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
    double *scratch; /* per worker: nt × (2·ncell + 2 + 2·nk_pad + SEP_LANES); jump correction: njumps + 1 */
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
    const double c = floor((x - job->tab_lo) * job->inv_cell); /* as cells_of, lane by lane */
    return c < 0.0 ? 0 : (c >= (double)job->ncell ? job->ncell - 1 : (size_t)c);
}

/* Each lane's polynomial piece (coefficients coef[l][0..degree]) at its u, by Horner, into *v. */
static inline __attribute__((always_inline)) void piece_lanes(int32_t degree, const double *const *coef,
                                                              const sep_vec *u, sep_vec *v)
{
    for (int l = 0; l < SEP_LANES; ++l) {
        (*v)[l] = coef[l][degree];
    }
    for (int32_t k = degree - 1; k >= 0; --k) {
        sep_vec c = {0.0};
        for (int l = 0; l < SEP_LANES; ++l) {
            c[l] = coef[l][k];
        }
        *v = *v * *u + c;
    }
}

/* Φ′ at the lanes' x on S (zero outside the support): the piece by floor, its polynomial by Horner. */
static inline __attribute__((always_inline)) void weight_at_lanes(const sep_job *job, const sep_vec *x, sep_vec *out)
{
    const fc_filter1d *prof = job->axis->profile;
    const sep_vec f = (*x - job->x0) * job->inv_step;
    int32_t j[SEP_LANES];
    sep_vec u = {0.0}, inside = {0.0};
    for (int l = 0; l < SEP_LANES; ++l) {
        const double jf = floor(f[l]);
        const int ok = jf >= 0.0 && jf < prof->npieces;
        j[l] = ok ? (int32_t)jf : 0;
        u[l] = f[l] - jf;
        inside[l] = ok ? 1.0 : 0.0;
    }
    const double *coef[SEP_LANES];
    for (int l = 0; l < SEP_LANES; ++l) {
        coef[l] = prof->coef[j[l]];
    }
    sep_vec v;
    piece_lanes(prof->degree, coef, &u, &v);
    *out = v * inside;
}

/* e^(t_r u) for |t_r u| ≤ SEP_VARIATION: the Taylor polynomial of SEP_TAYLOR terms in u (Horner). */
static inline __attribute__((always_inline)) void exp_small(const sep_job *job, size_t r, const sep_vec *u, sep_vec *e)
{
    *e = (sep_vec){0.0} + job->taylor[SEP_TAYLOR - 1][r];
    for (int n = SEP_TAYLOR - 2; n >= 0; --n) {
        *e = *e * *u + job->taylor[n][r];
    }
}

/* The table cell of each lane's x (clamped to the table). */
static inline __attribute__((always_inline)) void cells_of(const sep_job *job, const sep_vec *x, size_t *c)
{
    const sep_vec f = (*x - job->tab_lo) * job->inv_cell;
    for (int l = 0; l < SEP_LANES; ++l) {
        const double fl = floor(f[l]);
        c[l] = fl < 0.0 ? 0 : (fl >= (double)job->ncell ? job->ncell - 1 : (size_t)fl);
    }
}

/* The point factor. q − x = (q − p)/κ, so the Gaussian is e^(−t_r (q − p)²/(κd)²); it is evaluated at anchors
 * p_a spaced so that |t_r u| ≤ SEP_VARIATION below and carried to each p_k = p_a + δ by
 * e^(−t_r (q − p)²/D²) = e^(−t_r (q − p_a)²/D²) · e^(t_r u), u = (2(q − p_a) − δ)δ/D², D = κd. */
SEP_KERNEL static void point_pixel(void *ctx, int64_t pix, int32_t worker)
{
    const sep_job *job = ctx;
    const fc_sep_axis *ax = job->axis;
    const fc_sep_terms *tm = job->terms;
    const size_t nt = tm->nt, nk = job->nk, nkp = job->nk_pad;
    const double kappa = tm->kappa, inv_D2 = 1.0 / (kappa * kappa * tm->d * tm->d);
    double *gauss = job->scratch + (size_t)worker * job->per_worker; /* at the anchors, per node */
    double *acc = gauss + nt * (job->ncell + 1);                     /* nt × nk_pad */
    memset(acc, 0, nt * nkp * sizeof *acc);
    for (size_t i = job->start[pix]; i < job->start[pix + 1]; ++i) {
        const double q = ax->q[i], qw = ax->qw[i], shift = (kappa - 1.0) * q / kappa;
        for (size_t c = 0; c <= job->ncell; ++c) {
            const double d = q - (job->tab_lo + (double)c * job->cell), s = d * d * inv_D2;
            for (size_t r = 0; r < nt; ++r) {
                gauss[c * nt + r] = exp(-tm->t[r] * s);
            }
        }
        for (size_t k = 0; k < nkp; k += SEP_LANES) {
            sep_vec p, w;
            memcpy(&p, job->a_pad + k, sizeof p);
            memcpy(&w, job->b_pad + k, sizeof w);
            const sep_vec x = p * (1.0 / kappa) + shift;
            sep_vec phi;
            weight_at_lanes(job, &x, &phi);
            const sep_vec v = qw * w * phi;
            size_t c[SEP_LANES];
            cells_of(job, &p, c);
            sep_vec anchor = {0.0};
            for (int l = 0; l < SEP_LANES; ++l) {
                anchor[l] = job->tab_lo + (double)c[l] * job->cell;
            }
            const sep_vec delta = p - anchor, u = (2.0 * (q - anchor) - delta) * delta * inv_D2;
            for (size_t r = 0; r < nt; ++r) {
                sep_vec g = {0.0}, sum, carry;
                for (int l = 0; l < SEP_LANES; ++l) {
                    g[l] = gauss[c[l] * nt + r];
                }
                memcpy(&sum, acc + r * nkp + k, sizeof sum);
                exp_small(job, r, &u, &carry);
                sum += v * g * carry;
                memcpy(acc + r * nkp + k, &sum, sizeof sum);
            }
        }
    }
    double *row = job->out + (size_t)pix * nt * nk;
    for (size_t r = 0; r < nt; ++r) {
        memcpy(row + r * nk, acc + r * nkp, nk * sizeof *row);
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

/* ∫ Φ′(y)·e^(−t_r (q − y)²/d²) dy over [from, from + len] ⊂ one filter piece (len ≤ one table cell: the lane's cell
 * c starts at `from`), for every r, added to acc[r] (a lane each). With δ = y − from the Gaussian is
 * e^(−t_r (q − from)²/d²) · e^(t_r u(δ)), u = (2(q − from)δ − δ²)/d², and |t_r u| ≤ SEP_VARIATION on a cell, so
 * e^(t_r u) is its Taylor polynomial of SEP_TAYLOR terms (error ≤ 0.05⁸/8! ≈ 1e-15): the 4-node Gauss rule of the
 * whole integrand then needs the moments Σ_g w_g Φ′(y_g) u_g^n once for all r and one exponential per r — the one
 * at the cell's start, gauss[c·nt + r]. */
static inline __attribute__((always_inline)) void cell_integrals(const sep_job *job, const size_t *c, double q,
                                                                 const sep_vec *len, const double *gauss, sep_vec *acc)
{
    const fc_filter1d *prof = job->axis->profile;
    const double inv_d2 = 1.0 / (job->terms->d * job->terms->d);
    sep_vec from = {0.0}, knot = {0.0};
    const double *coef[SEP_LANES];
    for (int l = 0; l < SEP_LANES; ++l) {
        const int32_t j = job->cell_piece[c[l]];
        from[l] = job->tab_lo + (double)c[l] * job->cell;
        knot[l] = job->x0 + j * job->step;
        coef[l] = prof->coef[j];
    }
    sep_vec moment[SEP_TAYLOR] = {{0.0}};
    for (int g = 0; g < SEP_ORDER; ++g) {
        const sep_vec delta = *len * job->gu[g], y = from + delta;
        const sep_vec u = (2.0 * (q - from) - delta) * delta * inv_d2, pos = (y - knot) * job->inv_step;
        sep_vec phi;
        piece_lanes(prof->degree, coef, &pos, &phi);
        sep_vec m = *len * job->gw[g] * phi;
        for (int n = 0; n < SEP_TAYLOR; ++n) {
            moment[n] += m;
            m *= u;
        }
    }
    const size_t nt = job->terms->nt;
    for (size_t r = 0; r < nt; ++r) {
        sep_vec series = moment[0] * job->taylor[0][r], start = {0.0}; /* Σ_n moment[n]·t_rⁿ/n! */
        for (int n = 1; n < SEP_TAYLOR; ++n) {
            series += moment[n] * job->taylor[n][r];
        }
        for (int l = 0; l < SEP_LANES; ++l) {
            start[l] = gauss[c[l] * nt + r];
        }
        acc[r] += start * series;
    }
}

/* The antiderivative J_r(x) = ∫_{table's start}^x at each lane's x (clamped to the table), into j[r]: the
 * cumulative table at the cell below plus the partial cell. */
static inline __attribute__((always_inline)) void antiderivative(const sep_job *job, sep_vec *x, double q,
                                                                 const double *cum, const double *gauss, sep_vec *j)
{
    const size_t nt = job->terms->nt;
    const double tab_hi = job->tab_lo + (double)job->ncell * job->cell;
    size_t c[SEP_LANES];
    sep_vec len = {0.0};
    for (int l = 0; l < SEP_LANES; ++l) {
        (*x)[l] = (*x)[l] < job->tab_lo ? job->tab_lo : ((*x)[l] > tab_hi ? tab_hi : (*x)[l]);
    }
    cells_of(job, x, c);
    for (int l = 0; l < SEP_LANES; ++l) {
        len[l] = (*x)[l] - (job->tab_lo + (double)c[l] * job->cell);
    }
    for (size_t r = 0; r < nt; ++r) {
        for (int l = 0; l < SEP_LANES; ++l) {
            j[r][l] = cum[c[l] * nt + r];
        }
    }
    cell_integrals(job, c, q, &len, gauss, j);
}

SEP_KERNEL static void chord_pixel(void *ctx, int64_t pix, int32_t worker)
{
    const sep_job *job = ctx;
    const fc_sep_axis *ax = job->axis;
    const fc_sep_terms *tm = job->terms;
    const size_t nt = tm->nt, nk = job->nk, nkp = job->nk_pad, ncum = job->ncell + 1;
    const double kappa = tm->kappa, inv_d2 = 1.0 / (tm->d * tm->d);
    double *row = job->out + (size_t)pix * nt * nk;
    memset(row, 0, nt * nk * sizeof *row);
    if (job->ncell == 0) { /* no interval reaches the filter's support */
        return;
    }
    /* per worker: J_r at the cell edges (ncum × nt), the Gaussian at the cell starts (ncell × nt), the sums
     * (nt × nk_pad) */
    double *cum = job->scratch + (size_t)worker * job->per_worker;
    double *gauss = cum + nt * ncum, *acc = gauss + nt * job->ncell, *ends = acc + nt * nkp;
    memset(acc, 0, nt * nkp * sizeof *acc);
    sep_vec j_lo[FC_SEP_MAX_TERMS], j_hi[FC_SEP_MAX_TERMS];
    for (size_t i = job->start[pix]; i < job->start[pix + 1]; ++i) {
        const double q = ax->q[i], qw = ax->qw[i], shift = (kappa - 1.0) * q / kappa;
        /* this node's ends lie in the cells [c0, c1]: the table starts at c0 (J relative to there); c0 and c1 take
         * the arithmetic of the lanes' ends below, which is monotone in p, so no end falls outside */
        const size_t c0 = cell_of(job, job->p_min * (1.0 / kappa) + shift);
        const size_t c1 = cell_of(job, job->p_max * (1.0 / kappa) + shift);
        for (size_t c = c0; c <= c1; ++c) {
            const double from = job->tab_lo + (double)c * job->cell, s = (q - from) * (q - from) * inv_d2;
            for (size_t r = 0; r < nt; ++r) {
                gauss[c * nt + r] = exp(-tm->t[r] * s);
            }
        }
        for (size_t r = 0; r < nt; ++r) {
            cum[c0 * nt + r] = 0.0;
        }
        for (size_t c = c0; c < c1; c += SEP_LANES) { /* whole cells, SEP_LANES at once (the last lanes repeated) */
            size_t cl[SEP_LANES];
            for (int l = 0; l < SEP_LANES; ++l) {
                cl[l] = c + (size_t)l < c1 ? c + (size_t)l : c1 - 1;
            }
            for (size_t r = 0; r < nt; ++r) {
                j_lo[r] = (sep_vec){0.0};
            }
            const sep_vec whole = (sep_vec){0.0} + job->cell;
            cell_integrals(job, cl, q, &whole, gauss, j_lo);
            for (int l = 0; l < SEP_LANES && c + (size_t)l < c1; ++l) {
                for (size_t r = 0; r < nt; ++r) {
                    cum[(c + (size_t)l + 1) * nt + r] = cum[(c + (size_t)l) * nt + r] + j_lo[r][l];
                }
            }
        }
        if (job->e_pad) { /* contiguous intervals: J once at each shared end, then differences */
            for (size_t k = 0; k < nkp + SEP_LANES; k += SEP_LANES) {
                sep_vec e;
                memcpy(&e, job->e_pad + k, sizeof e);
                sep_vec x = e * (1.0 / kappa) + shift;
                antiderivative(job, &x, q, cum, gauss, j_lo);
                for (size_t r = 0; r < nt; ++r) {
                    memcpy(ends + r * (nkp + SEP_LANES) + k, &j_lo[r], sizeof j_lo[r]);
                }
            }
            for (size_t r = 0; r < nt; ++r) {
                const double *j_end = ends + r * (nkp + SEP_LANES);
                for (size_t k = 0; k < nkp; k += SEP_LANES) {
                    sep_vec sum, lo, hi;
                    memcpy(&sum, acc + r * nkp + k, sizeof sum);
                    memcpy(&lo, j_end + k, sizeof lo);
                    memcpy(&hi, j_end + k + 1, sizeof hi);
                    sum += qw * (hi - lo);
                    memcpy(acc + r * nkp + k, &sum, sizeof sum);
                }
            }
            continue;
        }
        for (size_t k = 0; k < nkp; k += SEP_LANES) {
            sep_vec lo, hi;
            memcpy(&lo, job->a_pad + k, sizeof lo);
            memcpy(&hi, job->b_pad + k, sizeof hi);
            sep_vec x_lo = lo * (1.0 / kappa) + shift, x_hi = hi * (1.0 / kappa) + shift;
            antiderivative(job, &x_lo, q, cum, gauss, j_lo);
            antiderivative(job, &x_hi, q, cum, gauss, j_hi);
            for (size_t r = 0; r < nt; ++r) {
                sep_vec sum;
                memcpy(&sum, acc + r * nkp + k, sizeof sum);
                sum += qw * (j_hi[r] - j_lo[r]);
                memcpy(acc + r * nkp + k, &sum, sizeof sum);
            }
        }
    }
    for (size_t r = 0; r < nt; ++r) {
        memcpy(row + r * nk, acc + r * nkp, nk * sizeof *row);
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

/* The point and chord kernels' inputs: a and b padded to whole lanes, and (chord) each table cell's filter piece. */
static fc_result pad_inputs(sep_job *job, enum sep_kind kind)
{
    job->a_pad = malloc((job->nk_pad ? job->nk_pad : 1) * sizeof *job->a_pad);
    job->b_pad = malloc((job->nk_pad ? job->nk_pad : 1) * sizeof *job->b_pad);
    job->cell_piece = malloc((job->ncell ? job->ncell : 1) * sizeof *job->cell_piece);
    if (!job->a_pad || !job->b_pad || !job->cell_piece) {
        return FC_ERR_NO_SPACE;
    }
    for (size_t k = 0; k < job->nk_pad; ++k) {
        const size_t from = k < job->nk ? k : job->nk - 1;
        job->a_pad[k] = job->a[from];
        job->b_pad[k] = k < job->nk ? job->b[from] : (kind == SEP_POINT ? 0.0 : job->a[from]);
    }
    for (size_t c = 0; c < job->ncell && kind == SEP_CHORD; ++c) {
        job->cell_piece[c] = (int32_t)((job->c_first + c) / (size_t)job->nsub);
    }
    bool contiguous = kind == SEP_CHORD && job->nk > 1;
    for (size_t k = 0; contiguous && k + 1 < job->nk; ++k) {
        contiguous = job->b[k] == job->a[k + 1];
    }
    if (contiguous) {
        job->e_pad = malloc((job->nk_pad + SEP_LANES) * sizeof *job->e_pad);
        if (!job->e_pad) {
            return FC_ERR_NO_SPACE;
        }
        for (size_t k = 0; k < job->nk_pad + SEP_LANES; ++k) {
            job->e_pad[k] = k < job->nk ? job->a[k] : job->b[job->nk - 1];
        }
    }
    return FC_OK;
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
    if (r == FC_OK) { /* chord: table, Gaussians at the cells' starts, sums; point: the anchors' Gaussians, sums */
        job.nk_pad = (nk + SEP_LANES - 1) / SEP_LANES * SEP_LANES;
        job.per_worker =
            kind == SEP_JUMP ? disk->njumps + 1 : tm->nt * (2 * job.ncell + 2 + 2 * job.nk_pad + SEP_LANES);
        job.scratch = malloc((size_t)tm->threads * job.per_worker * sizeof *job.scratch);
        r = job.scratch ? FC_OK : FC_ERR_NO_SPACE;
    }
    if (r == FC_OK && kind != SEP_JUMP) {
        job.inv_step = 1.0 / job.step;
        job.inv_cell = 1.0 / job.cell;
        r = pad_inputs(&job, kind);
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
    free(job.cell_piece);
    free(job.e_pad);
    free(job.b_pad);
    free(job.a_pad);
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
