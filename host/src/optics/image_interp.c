/* Adaptive interpolation of images between exactly computed pixels (docs/forward-model.md §8).
 * SPDX-License-Identifier: MIT
 *
 * A cell is a pixel rectangle with lattice ranges [i0, i1] × [j0, j1] (inclusive; neighbouring cells share their
 * edge lattice lines) and owns the pixels [i0, ie) × [j0, je). Its NODES × NODES lattice pixels sit at rounded
 * Chebyshev–Lobatto positions; the tensor Lagrange interpolant through them is accepted when it matches the exact
 * value at CHECKS pixels halfway between lattice lines, else the cell is split across the axes that failed.
 * With a density (pixel averages), lattice and checks are its point values at pixel centres and each pixel of an
 * accepted cell gets the interpolant's exact average over the pixel; fallbacks compute fn itself.
 */
#include "optics/image_interp.h"

#include <math.h>
#include <stdlib.h>

#include "optics/parallel.h"

#define NODES      7                     /* lattice pixels per axis of a cell: degree-6 interpolation */
#define CHECKS     (2 * (NODES - 1) + 4) /* exact pixels compared with the interpolant per cell */
#define MIN_EXTENT (3 * (NODES - 1))     /* cells narrower than this (in pixels) are computed pixel by pixel */
#define TOP_EXTENT 192                   /* extent of the top-level cells, before the max_span limit */

typedef struct cell {
    int32_t i0, i1, ie, j0, j1, je;
} cell;

typedef struct interp_job {
    int32_t w, h;
    pixel_value_fn fn;
    pixel_value_fn point; /* what the lattice and the checks evaluate: the density, or fn itself */
    int average;          /* the interpolant is averaged over each pixel (a density was given) */
    const void *ctx;
    double tol_abs;
    int32_t top, ncx, ncy;
    int32_t *bx, *by; /* top-level lattice boundaries: cell k spans [b[k], b[k + 1]] */
    int32_t gw, gh;   /* the top-level grid: (NODES − 1)·ncx + 1 columns × (NODES − 1)·ncy + 1 rows */
    double *grid;     /* its values from the first pass (0 where no top-level cell uses them) */
    double *out;
} interp_job;

/* Lattice pixel k of [a0, a1] (Chebyshev–Lobatto, rounded; distinct for a1 − a0 ≥ MIN_EXTENT). */
static int32_t node_pos(int32_t a0, int32_t a1, int k)
{
    const double pi = 3.14159265358979323846;
    const double c = 0.5 * (1.0 - cos(pi * k / (NODES - 1)));
    return a0 + (int32_t)lround(c * (a1 - a0));
}

static void cell_nodes(const cell *c, int32_t nx[NODES], int32_t ny[NODES])
{
    for (int k = 0; k < NODES; ++k) {
        nx[k] = node_pos(c->i0, c->i1, k), ny[k] = node_pos(c->j0, c->j1, k);
    }
}

static void eval_lattice(const interp_job *job, const cell *c, double f[NODES][NODES])
{
    int32_t nx[NODES], ny[NODES];
    cell_nodes(c, nx, ny);
    for (int b = 0; b < NODES; ++b) {
        for (int a = 0; a < NODES; ++a) {
            f[b][a] = job->point(job->ctx, nx[a], ny[b]);
        }
    }
}

/* Lagrange weights l_k(x) of the nodes at x (exactly δ at a node): the products of x − nodes[m] over m ≠ k from
 * prefix and suffix products, each divided by its denominator, an integer product below 2^53 and so exact. */
static void lagrange(const int32_t nodes[NODES], double x, double l[NODES])
{
    double before[NODES], after = 1.0;
    before[0] = 1.0;
    for (int k = 1; k < NODES; ++k) {
        before[k] = before[k - 1] * (x - nodes[k - 1]);
    }
    for (int k = NODES - 1; k >= 0; --k) {
        double den = 1.0;
        for (int m = 0; m < NODES; ++m) {
            if (m != k) {
                den *= (double)(nodes[k] - nodes[m]);
            }
        }
        l[k] = before[k] * after / den;
        after *= x - nodes[k];
    }
}

/* The average of each l_k over the pixel [x − ½, x + ½]: 4-point Gauss–Legendre, exact for degree NODES − 1. */
static void lagrange_average(const int32_t nodes[NODES], double x, double l[NODES])
{
    static const double gx[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563, 0.8611363115940526};
    static const double gw[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461, 0.3478548451374538};
    for (int k = 0; k < NODES; ++k) {
        l[k] = 0.0;
    }
    for (int g = 0; g < 4; ++g) {
        double lg[NODES];
        lagrange(nodes, x + 0.5 * gx[g], lg);
        for (int k = 0; k < NODES; ++k) {
            l[k] += 0.5 * gw[g] * lg[k];
        }
    }
}

/* The weights that give pixel x's output from the lattice values: point values, or pixel averages. */
static void output_weights(const interp_job *job, const int32_t nodes[NODES], double x, double l[NODES])
{
    if (job->average) {
        lagrange_average(nodes, x, l);
    } else {
        lagrange(nodes, x, l);
    }
}

static double interp_at(const int32_t nx[NODES], const int32_t ny[NODES], const double f[NODES][NODES], int32_t i,
                        int32_t j)
{
    double lx[NODES], ly[NODES], v = 0.0;
    lagrange(nx, i, lx);
    lagrange(ny, j, ly);
    for (int b = 0; b < NODES; ++b) {
        double row = 0.0;
        for (int a = 0; a < NODES; ++a) {
            row += lx[a] * f[b][a];
        }
        v += ly[b] * row;
    }
    return v;
}

static void exact_cell(const interp_job *job, const cell *c)
{
    for (int32_t j = c->j0; j < c->je; ++j) {
        for (int32_t i = c->i0; i < c->ie; ++i) {
            job->out[(int64_t)j * job->w + i] = job->fn(job->ctx, i, j);
        }
    }
}

/* The checks, by what they probe. Along x: pixel halfway between lattice columns k and k+1, on a lattice row
 * (there the interpolant is exact in y, so a miss is an x error); along y likewise; across: halfway in both. */
typedef enum check_kind { CHECK_X, CHECK_Y, CHECK_XY } check_kind;

static check_kind check_pixel(const int32_t nx[NODES], const int32_t ny[NODES], int k, int32_t *i, int32_t *j)
{
    const int n = NODES - 1;
    if (k < n) { /* along x */
        *i = (nx[k] + nx[k + 1]) / 2, *j = ny[(3 * k + 1) % NODES];
        return CHECK_X;
    }
    if (k < 2 * n) { /* along y */
        k -= n;
        *i = nx[(3 * k + 1) % NODES], *j = (ny[k] + ny[k + 1]) / 2;
        return CHECK_Y;
    }
    k -= 2 * n; /* across, four distinct gaps: three on the anti-diagonal and one off it */
    static const int gap_x[4] = {1, 3, 5, 2}, gap_y[4] = {4, 2, 0, 2};
    _Static_assert(NODES == 7, "the across checks are chosen for 6 gaps per axis");
    const int kx = gap_x[k], ky = gap_y[k];
    *i = (nx[kx] + nx[kx + 1]) / 2, *j = (ny[ky] + ny[ky + 1]) / 2;
    return CHECK_XY;
}

/* Line by line, when the cell is as narrow as allowed across the lines but smooth along them: 1D interpolation
 * through NODES pixels of each line (columns if along_y, else rows), checked at two pixels; a line that fails is
 * computed pixel by pixel. */
static double *line_pixel(const interp_job *job, int along_y, int32_t line, int32_t a)
{
    return job->out + (along_y ? (int64_t)a * job->w + line : (int64_t)line * job->w + a);
}

static double line_value(const interp_job *job, int along_y, int32_t line, int32_t a)
{
    return along_y ? job->fn(job->ctx, line, a) : job->fn(job->ctx, a, line);
}

static void fill_lines(const interp_job *job, const cell *c, int along_y)
{
    const int32_t a0 = along_y ? c->j0 : c->i0, a1 = along_y ? c->j1 : c->i1, ae = along_y ? c->je : c->ie;
    const int32_t b0 = along_y ? c->i0 : c->j0, be = along_y ? c->ie : c->je;
    int32_t nodes[NODES];
    for (int k = 0; k < NODES; ++k) {
        nodes[k] = node_pos(a0, a1, k);
    }
    double l[TOP_EXTENT + 1][NODES];
    for (int32_t a = a0; a < ae; ++a) {
        lagrange(nodes, a, l[a - a0]);
    }
    for (int32_t b = b0; b < be; ++b) {
        double f[NODES];
        for (int k = 0; k < NODES; ++k) {
            f[k] = line_value(job, along_y, b, nodes[k]);
        }
        int ok = 1;
        for (int k = 1; k < NODES - 1 && ok; k += 3) {
            const int32_t a = (nodes[k] + nodes[k + 1]) / 2;
            double v = 0.0;
            for (int n = 0; n < NODES; ++n) {
                v += l[a - a0][n] * f[n];
            }
            ok = fabs(line_value(job, along_y, b, a) - v) <= job->tol_abs;
        }
        for (int32_t a = a0; a < ae; ++a) {
            double v = 0.0;
            if (ok) {
                for (int n = 0; n < NODES; ++n) {
                    v += l[a - a0][n] * f[n];
                }
            } else {
                v = line_value(job, along_y, b, a);
            }
            *line_pixel(job, along_y, b, a) = v;
        }
        for (int k = 0; k < NODES && ok; ++k) {
            if (nodes[k] < ae) {
                *line_pixel(job, along_y, b, nodes[k]) = f[k];
            }
        }
    }
}

/* Write the accepted interpolant (or its pixel averages) over the owned pixels, then the exact lattice values
 * (unless they are densities). */
static void fill_cell(const interp_job *job, const cell *c, const int32_t nx[NODES], const int32_t ny[NODES],
                      const double f[NODES][NODES])
{
    double lx[TOP_EXTENT + 1][NODES];
    for (int32_t i = c->i0; i < c->ie; ++i) {
        output_weights(job, nx, i, lx[i - c->i0]);
    }
    for (int32_t j = c->j0; j < c->je; ++j) {
        double ly[NODES], g[NODES];
        output_weights(job, ny, j, ly);
        for (int a = 0; a < NODES; ++a) {
            g[a] = 0.0;
            for (int b = 0; b < NODES; ++b) {
                g[a] += ly[b] * f[b][a];
            }
        }
        double *row = job->out + (int64_t)j * job->w;
        for (int32_t i = c->i0; i < c->ie; ++i) {
            const double *l = lx[i - c->i0];
            double v = 0.0;
            for (int a = 0; a < NODES; ++a) {
                v += l[a] * g[a];
            }
            row[i] = v;
        }
    }
    if (job->average) {
        return;
    }
    for (int b = 0; b < NODES; ++b) {
        for (int a = 0; a < NODES; ++a) {
            if (nx[a] < c->ie && ny[b] < c->je) {
                job->out[(int64_t)ny[b] * job->w + nx[a]] = f[b][a];
            }
        }
    }
}

static void process(const interp_job *job, const cell *c, const double f[NODES][NODES]);

/* Evaluate a child cell's lattice and process it (or compute it pixel by pixel if it is too small). */
static void process_child(const interp_job *job, const cell *c)
{
    if (c->i1 - c->i0 < MIN_EXTENT || c->j1 - c->j0 < MIN_EXTENT) {
        exact_cell(job, c);
        return;
    }
    double f[NODES][NODES];
    eval_lattice(job, c, f);
    process(job, c, f);
}

/* Accept the interpolant, or split the cell along the axes whose checks failed (a shadow line of a filter knot
 * is parallel to an axis: splitting across it only keeps the cells long along it). */
static void process(const interp_job *job, const cell *c, const double f[NODES][NODES])
{
    int32_t nx[NODES], ny[NODES];
    cell_nodes(c, nx, ny);
    int bad[3] = {0, 0, 0};
    for (int k = 0; k < CHECKS; ++k) {
        int32_t i, j;
        const check_kind kind = check_pixel(nx, ny, k, &i, &j);
        if (bad[kind]) {
            continue;
        }
        bad[kind] = fabs(job->point(job->ctx, i, j) - interp_at(nx, ny, f, i, j)) > job->tol_abs;
    }
    if (!bad[CHECK_X] && !bad[CHECK_Y] && !bad[CHECK_XY]) {
        fill_cell(job, c, nx, ny, f);
        return;
    }
    const int split_x = bad[CHECK_X] || !bad[CHECK_Y], split_y = bad[CHECK_Y] || !bad[CHECK_X];
    const int can_x = c->i1 - c->i0 >= 2 * MIN_EXTENT, can_y = c->j1 - c->j0 >= 2 * MIN_EXTENT;
    const int32_t im = (c->i0 + c->i1) / 2, jm = (c->j0 + c->j1) / 2;
    if (split_x && split_y && can_x && can_y) {
        const cell q[4] = {{c->i0, im, im, c->j0, jm, jm},
                           {im, c->i1, c->ie, c->j0, jm, jm},
                           {c->i0, im, im, jm, c->j1, c->je},
                           {im, c->i1, c->ie, jm, c->j1, c->je}};
        for (int k = 0; k < 4; ++k) {
            process_child(job, &q[k]);
        }
    } else if (split_x && can_x) {
        const cell q[2] = {{c->i0, im, im, c->j0, c->j1, c->je}, {im, c->i1, c->ie, c->j0, c->j1, c->je}};
        for (int k = 0; k < 2; ++k) {
            process_child(job, &q[k]);
        }
    } else if (split_y && can_y) {
        const cell q[2] = {{c->i0, c->i1, c->ie, c->j0, jm, jm}, {c->i0, c->i1, c->ie, jm, c->j1, c->je}};
        for (int k = 0; k < 2; ++k) {
            process_child(job, &q[k]);
        }
    } else if (!split_y) {
        fill_lines(job, c, 1); /* narrow in x, smooth along y: columns */
    } else if (!split_x) {
        fill_lines(job, c, 0);
    } else {
        exact_cell(job, c);
    }
}

static cell top_cell(const interp_job *job, int64_t index)
{
    const int32_t cx = (int32_t)(index % job->ncx), cy = (int32_t)(index / job->ncx);
    cell c;
    c.i0 = job->bx[cx], c.i1 = job->bx[cx + 1], c.j0 = job->by[cy], c.j1 = job->by[cy + 1];
    c.ie = c.i1 == job->w - 1 ? job->w : c.i1;
    c.je = c.j1 == job->h - 1 ? job->h : c.j1;
    return c;
}

static int cmp_i32(const void *a, const void *b)
{
    const int32_t x = *(const int32_t *)a, y = *(const int32_t *)b;
    return (x > y) - (x < y);
}

/* The top-level boundaries of the lattice range [0, n − 1] into b (capacity ncuts + (n − 1)/top + 2): the cuts
 * (rounded; kept only at least MIN_EXTENT from the ends and from the previous one kept, so that every segment is a
 * cell the interpolation accepts), each segment between them split into equal cells of at most top pixels.
 * Returns the number of cells, −1 if scratch fails. */
static int32_t axis_bounds(int32_t n, int32_t top, const double *cuts, size_t ncuts, int32_t *b)
{
    int32_t *c = malloc(sizeof *c * (ncuts + 1));
    if (!c) {
        return -1;
    }
    size_t nc = 0;
    for (size_t k = 0; k < ncuts; ++k) {
        if (cuts[k] >= MIN_EXTENT && cuts[k] <= n - 1 - MIN_EXTENT) {
            c[nc++] = (int32_t)lround(cuts[k]);
        }
    }
    qsort(c, nc, sizeof *c, cmp_i32);
    c[nc++] = n - 1;
    int32_t cells = 0, start = 0;
    b[0] = 0;
    for (size_t k = 0; k < nc; ++k) {
        if (c[k] - start < MIN_EXTENT) {
            continue; /* never the last: the kept cuts lie at least MIN_EXTENT below n − 1 */
        }
        const int32_t parts = (c[k] - start + top - 1) / top;
        for (int32_t p = 1; p <= parts; ++p) {
            b[++cells] = start + (int32_t)((int64_t)p * (c[k] - start) / parts);
        }
        start = c[k];
    }
    free(c);
    return cells;
}

/* Whether top-level cell (cx, cy) is interpolated (else computed pixel by pixel). */
static int top_cell_interpolated(const interp_job *job, int32_t cx, int32_t cy)
{
    return cx >= 0 && cx < job->ncx && cy >= 0 && cy < job->ncy && job->bx[cx + 1] - job->bx[cx] >= MIN_EXTENT &&
           job->by[cy + 1] - job->by[cy] >= MIN_EXTENT;
}

/* Lattice pixel a of the top-level grid along one axis (boundaries b): node a mod (NODES − 1) of cell a/(NODES − 1),
 * which for a multiple of NODES − 1 is the boundary both neighbours share. */
static int32_t grid_pos(const int32_t *b, int32_t ncells, int32_t a)
{
    const int32_t k = a / (NODES - 1);
    return k >= ncells ? b[ncells] : node_pos(b[k], b[k + 1], a % (NODES - 1));
}

/* One value of the top-level grid: the lattices of neighbouring cells share their edge lines, so each of those
 * pixels is evaluated once. */
static void first_pass(void *ctx, int64_t index, int32_t worker)
{
    (void)worker;
    const interp_job *job = ctx;
    const int32_t a = (int32_t)(index % job->gw), b = (int32_t)(index / job->gw);
    const int32_t cx = a / (NODES - 1), cy = b / (NODES - 1); /* the cell right/above; the one before shares edges */
    int used = 0;
    for (int32_t dy = 0; dy < 2; ++dy) {
        for (int32_t dx = 0; dx < 2; ++dx) {
            const int on_edge_x = a % (NODES - 1) == 0, on_edge_y = b % (NODES - 1) == 0;
            if ((dx == 0 || on_edge_x) && (dy == 0 || on_edge_y)) {
                used |= top_cell_interpolated(job, cx - dx, cy - dy);
            }
        }
    }
    job->grid[index] =
        used ? job->point(job->ctx, grid_pos(job->bx, job->ncx, a), grid_pos(job->by, job->ncy, b)) : 0.0;
}

static void second_pass(void *ctx, int64_t index, int32_t worker)
{
    (void)worker;
    const interp_job *job = ctx;
    const cell c = top_cell(job, index);
    if (c.i1 - c.i0 < MIN_EXTENT || c.j1 - c.j0 < MIN_EXTENT) {
        exact_cell(job, &c);
        return;
    }
    const int64_t cx = index % job->ncx, cy = index / job->ncx;
    double f[NODES][NODES];
    for (int b = 0; b < NODES; ++b) {
        for (int a = 0; a < NODES; ++a) {
            f[b][a] = job->grid[((NODES - 1) * cy + b) * job->gw + (NODES - 1) * cx + a];
        }
    }
    process(job, &c, f);
}

static void exact_pixel(void *ctx, int64_t index, int32_t worker)
{
    (void)worker;
    const interp_job *job = ctx;
    job->out[index] = job->fn(job->ctx, (int32_t)(index % job->w), (int32_t)(index / job->w));
}

fc_result image_interpolated(int32_t width, int32_t height, pixel_value_fn fn, pixel_value_fn density, const void *ctx,
                             double tol_rel, int32_t max_span, int32_t threads, const interp_cuts *cuts, double *out)
{
    if (!fn || !out) {
        return FC_ERR_NULL_ARGUMENT;
    }
    if (width < 1 || height < 1 || !(tol_rel >= 0.0) || max_span < 1) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    interp_job job = {.w = width,
                      .h = height,
                      .fn = fn,
                      .point = density ? density : fn,
                      .average = density != NULL,
                      .ctx = ctx,
                      .out = out};
    /* the widest lattice gap of a cell is a quarter of its extent */
    job.top = max_span < TOP_EXTENT / 4 ? 4 * max_span : TOP_EXTENT;
    if (tol_rel == 0.0 || job.top < MIN_EXTENT || width - 1 < MIN_EXTENT || height - 1 < MIN_EXTENT) {
        (void)parallel_for(threads, (int64_t)width * height, exact_pixel, &job);
        return FC_OK;
    }
    const interp_cuts none = {NULL, NULL, 0, 0}, *cu = cuts ? cuts : &none;
    job.bx = malloc(sizeof *job.bx * (cu->nx + (size_t)(width - 1) / (size_t)job.top + 2));
    job.by = malloc(sizeof *job.by * (cu->ny + (size_t)(height - 1) / (size_t)job.top + 2));
    if (!job.bx || !job.by) {
        free(job.bx), free(job.by);
        return FC_ERR_NO_MEMORY;
    }
    job.ncx = axis_bounds(width, job.top, cu->x, cu->nx, job.bx);
    job.ncy = axis_bounds(height, job.top, cu->y, cu->ny, job.by);
    const int64_t ncells = (int64_t)job.ncx * job.ncy;
    job.gw = (NODES - 1) * job.ncx + 1, job.gh = (NODES - 1) * job.ncy + 1;
    const int64_t npoints = (int64_t)job.gw * job.gh;
    job.grid = job.ncx > 0 && job.ncy > 0 ? malloc((size_t)npoints * sizeof *job.grid) : NULL;
    if (!job.grid) {
        free(job.bx), free(job.by);
        return FC_ERR_NO_MEMORY;
    }
    (void)parallel_for(threads, npoints, first_pass, &job);
    double scale = 0.0;
    for (int64_t k = 0; k < npoints; ++k) {
        scale = fmax(scale, fabs(job.grid[k]));
    }
    job.tol_abs = tol_rel * scale;
    (void)parallel_for(threads, ncells, second_pass, &job);
    free(job.grid), free(job.bx), free(job.by);
    return FC_OK;
}
