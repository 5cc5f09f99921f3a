/* Internals of the light-source models: ray families, projective slicing of emitters, per-kind entry points.
 * SPDX-License-Identifier: MIT
 *
 * The forward model and the ground truth integrate over a 2D set of rays that all pass through one point C (a
 * sensor point, or a filter point) and through the points T = (u, v, zt) of a horizontal plane (S, or the sensor
 * plane): a "ray family". For such a family every planar emitter's local coordinates are rational-linear
 * (projective) in (u, v), so the set of T whose ray hits a convex emitter is convex and its slice at fixed u is one
 * interval in v, computed in closed form (docs/forward-model.md §4). A slicer answers, per family: the u-values
 * where the slice structure is not smooth (u-breaks), the v-interval at a given u, the v-values inside it where
 * the radiance is not smooth (texel or grid lines), and the radiance at (u, v).
 */
#ifndef FILTERCAM_OPTICS_SOURCE_INTERNAL_H
#define FILTERCAM_OPTICS_SOURCE_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/source.h"

/** 1 mm² in m²: flux (W) = ∫ L dω dA with dA in mm², times this. */
#define FC_MM2_TO_M2 1e-6

/** An affine form f(u, v) = u·fu + v·fv + c. */
typedef struct fc_aff {
    double u, v, c;
} fc_aff;

static inline double aff_eval(fc_aff f, double u, double v)
{
    return f.u * u + f.v * v + f.c;
}

/** The rays through the point c and the points T = (u, v, zt) (zt ≠ c[2]). As (x, y, a, b) the ray of T is
 *  x = xk·u + x0, a = ak·u + a0, y = xk·v + y0, b = ak·v + b0. */
typedef struct fc_fam {
    double c[3];
    double zt;
    double xk, x0, ak, a0, y0, b0;
} fc_fam;

/** Fill a family from its point c and plane height zt. */
void fam_init(fc_fam *fam, const double c[3], double zt);

/** Crossings of a monotone Möbius function g(w) = (pw·w + p0)/(qw·w + q0) with the levels g0 + k·dg, k = 0..kmax. */
typedef struct fc_lines {
    double pw, p0, qw, q0;
    double g0, dg;
    int32_t kmax;
} fc_lines;

/** The smallest crossing w' > w of the level set (or +INFINITY if none). */
double lines_next(const fc_lines *l, double w);

/** Most u-breaks a slicer reports for one integration range. */
#define SLICE_MAX_UBREAKS 96

/** Per-family state of one source (not a sum, not a point). */
typedef struct fc_slicer {
    const fc_source *src;
    fc_fam fam;
    int visible;  /**< 0: no ray of the family leaves the emitter's front (everything is 0) */
    int constant; /**< radiance is the constant `value` on the whole support */
    double value;
    fc_aff na, nb, den; /**< planar: α = na/den, β = nb/den */
    double sigma;       /**< planar: sign of den where rays hit the emitter */
    double q[6];        /**< disk, LED: conic quu, quv, qvv, qu, qv, q0 (≤ 0 inside) */
    fc_aff hp[4];       /**< rect, panel: half-planes hp ≤ 0 */
    double ulo, uhi;    /**< u-range outside of which the slice is empty */
    double vlo, vhi;    /**< v-range outside of which every slice is empty */
    int sqrt_ends;      /**< the chord vanishes like a square root at ulo and uhi (curved emitters) */
    fc_lines ulines[2]; /**< families of vertical lines (u-breaks) */
    int nulines;
} fc_slicer;

/** The slice of a slicer at one u. */
typedef struct fc_slice {
    double u;
    double vlo, vhi;    /**< support of the slice; empty when !(vlo < vhi) */
    fc_lines vlines[2]; /**< lines crossing the slice (v-breaks) */
    int nvlines;
} fc_slice;

/** Prepare a slicer of src (kind DISK, RECT, PANEL, LED, LIGHTFIELD) for the family. */
void slicer_init(fc_slicer *sl, const fc_source *src, const fc_fam *fam);

/** Boundary u-breaks in (u0, u1) — corners, and crossings of the boundary with the horizontal lines
 *  v = vk[0..nvk) — into u[0..cap); returns the count. (The extremes of curved emitters are ulo, uhi.) */
size_t slicer_ubreaks(const fc_slicer *sl, double u0, double u1, const double *vk, size_t nvk, double *u, size_t cap);

/** Slice at u: support in v and the v-line families inside it. */
void slicer_slice(const fc_slicer *sl, double u, fc_slice *out);

/** Radiance of the ray of T = (u, v) (must lie in the slice sl). */
double slicer_radiance(const fc_slicer *sl, const fc_slice *s, double v);

/* Per-kind helpers shared between the kind files (source_planar.c, source_disk.c, source_rect.c,
 * source_lightfield.c). */
fc_result frame_from_pose(const fc_pose *pose, fc_frame *f);
int frame_hit(const fc_frame *f, double x, double y, double a, double b, double *alpha, double *beta, double *cos_emit);
void planar_forms(fc_slicer *sl, const fc_frame *f);
void planar_corners(const fc_slicer *sl, const fc_frame *f, double hw, double hh, double u[4], double v[4]);
double lf_sample(const fc_source *s, double x, double y, double a, double b);
double panel_texture(const fc_source *s, double alpha, double beta);
/** Levels of a panel's texel lines along axis 0 (α) or 1 (β): boundaries (nearest) or centres (linear),
 *  g0 + k·dg for k = 0..kmax; returns 0 if there are none. */
int panel_levels(const fc_source *s, int axis, double *g0, double *dg, int32_t *kmax);
/** Number of texel lines of a panel along axis 0/1 including both edges (kmax + 3); line k at *level. */
int32_t panel_grid_count(const fc_source *s, int axis);
double panel_grid_level(const fc_source *s, int axis, int32_t k);
/** Most texel-grid vertices reported as breaks for a rotated or tilted panel (more: adaptive refinement only). */
#define PANEL_MAX_VERTICES 1024
/** Levels of a light field's grid lines along axis k (0..3) as in panel_levels; *edge_lo, *edge_hi: the box. */
void lf_levels(const fc_source *s, int k, double *g0, double *dg, int32_t *kmax, double *edge_lo, double *edge_hi);

/** What differs between the kinds of extended source, one table per family of kinds: disks and LEDs
 *  (source_disk.c), rectangles and panels (source_rect.c), light fields (source_lightfield.c). Points and sums have
 *  none: their callers handle them. */
typedef struct fc_source_ops {
    /** Radiance of the ray (x, y, a, b), 0 if it misses the emitter or leaves its back. */
    double (*radiance_ray)(const fc_source *s, double x, double y, double a, double b);
    /** The kind's part of slicer_init (sl->src and sl->fam set, defaults filled). */
    void (*slicer_init)(fc_slicer *sl);
    /** The kind's slicer_ubreaks. */
    size_t (*ubreaks)(const fc_slicer *sl, double u0, double u1, const double *vk, size_t nvk, double *u, size_t cap);
    /** The kind's slicer_slice (out->u set). */
    void (*slice)(const fc_slicer *sl, double u, fc_slice *out);
} fc_source_ops;

extern const fc_source_ops fc_source_disk_ops, fc_source_rect_ops, fc_source_lightfield_ops;

/** The table of an extended source's kind; NULL for a point or a sum. */
static inline const fc_source_ops *source_ops(const fc_source *s)
{
    switch (s->kind) {
    case FC_SOURCE_DISK:
    case FC_SOURCE_LED:
        return &fc_source_disk_ops;
    case FC_SOURCE_RECT:
    case FC_SOURCE_PANEL:
        return &fc_source_rect_ops;
    case FC_SOURCE_LIGHTFIELD:
        return &fc_source_lightfield_ops;
    case FC_SOURCE_POINT:
    case FC_SOURCE_SUM:
        break;
    }
    return NULL;
}
double disk_flux_through_s(const fc_source *s);
double lf_flux(const fc_source *s);
double led_through_fraction(const fc_source *s);
/** An LED's radiance L0·cos^(n−1)θ′ of a ray leaving it at cos θ′ = ce > 0. */
double led_radiance(const fc_source *s, double ce);
/** The same from cos²θ′ = ce2 > 0 (no square root when n − 1 is even). */
double led_radiance_sq(const fc_source *s, double ce2);

#endif
