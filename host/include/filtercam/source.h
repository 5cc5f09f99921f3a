/* Light-source models of the forward model: their radiance per ray, their flux, in the world frame of docs/theory.md.
 * SPDX-License-Identifier: MIT
 *
 * World frame: S is z = 0, every source lies in z > 0, light travels toward −z; lengths in mm, radiance L in
 * W·m⁻²·sr⁻¹, intensity in W/sr, exitance in W·m⁻², flux in W (1 mm² = 1e-6 m²). A ray (x, y, a, b) crosses S at
 * (x, y) and reaches z = −d at (x + a·d, y + b·d); it comes from the points (x − a·z, y − b·z, z), z > 0.
 *
 * Planar emitters (disk, rectangle, textured panel, LED) are placed by an fc_pose: a centre, the emitting normal n
 * (the side they radiate into; (0, 0, −1) faces S) and a rotation ψ of their local axes about n. The local axes are
 * e1 = (x̂ projected onto the plane, or ŷ if n ∥ x̂) rotated by ψ about n, and e2 = e1 × n — so an unrotated emitter
 * facing −z has e1 = +x, e2 = +y. Local coordinates (α, β) = (e1·(P − c), e2·(P − c)). A planar emitter radiates
 * only from its front (into n·(ray direction) > 0); the whole emitter must lie in z > 0.
 *
 * Sums are incoherent superpositions L = Σ wᵢ·Lᵢ (no mutual occlusion): the forward model is linear in them.
 * An fc_source is a plain value filled by one of the constructors below; the arrays it points to (textures,
 * light-field samples, the parts of a sum) are owned by the caller and must outlive it. Do not edit fields.
 * The mathematics (projections, flux formulas) is derived in docs/forward-model.md.
 */
#ifndef FILTERCAM_SOURCE_H
#define FILTERCAM_SOURCE_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Largest nesting depth of sums (a sum of sums of … ); deeper nesting is rejected as invalid. */
#define FC_SOURCE_MAX_DEPTH 8

/** The kinds of light source. */
typedef enum fc_source_kind {
    FC_SOURCE_POINT = 1,      /**< isotropic point source of intensity I (W/sr): radiance is a delta */
    FC_SOURCE_DISK = 2,       /**< Lambertian disk, exitance M: radiance M/π on its front */
    FC_SOURCE_RECT = 3,       /**< Lambertian rectangle, exitance M: radiance M/π on its front */
    FC_SOURCE_PANEL = 4,      /**< rectangle whose radiance is scale·texture(α, β), direction independent */
    FC_SOURCE_LED = 5,        /**< small disk with L = L0·cos^(n−1)θ′, so that intensity I(θ′) = I0·cosⁿθ′ */
    FC_SOURCE_LIGHTFIELD = 6, /**< radiance sampled on a 4D grid in (x, y, a, b) on S, interpolated */
    FC_SOURCE_SUM = 7         /**< weighted sum of other sources */
} fc_source_kind;

/** Interpolation of sampled data (textures, light fields). */
typedef enum fc_interp {
    FC_INTERP_NEAREST = 0, /**< box: each sample is constant over its cell */
    FC_INTERP_LINEAR = 1   /**< (bi/quadri)linear between cell centres, constant in the outer half cells */
} fc_interp;

/** Placement of a planar emitter. */
typedef struct fc_pose {
    double centre[3]; /**< centre of the emitter, mm (world frame, z > 0) */
    double normal[3]; /**< emitting direction (any length > 0); (0, 0, −1) faces S */
    double rotation;  /**< rotation ψ of the local axes about the normal, rad */
} fc_pose;

/** Orthonormal frame of a planar emitter (derived from its fc_pose by the constructors). */
typedef struct fc_frame {
    double c[3];  /**< centre, mm */
    double e1[3]; /**< local α axis (unit) */
    double e2[3]; /**< local β axis (unit), e1 × n */
    double n[3];  /**< emitting normal (unit) */
} fc_frame;

/** A light source. Fill with a constructor; treat the fields as read-only. */
typedef struct fc_source {
    fc_source_kind kind;
    union {
        struct {
            double p[3];
            double intensity;
        } point; /**< FC_SOURCE_POINT */
        struct {
            fc_frame f;
            double radius;
            double radiance;
        } disk; /**< FC_SOURCE_DISK */
        struct {
            fc_frame f;
            double half_w, half_h;
            double radiance;
        } rect; /**< FC_SOURCE_RECT */
        struct {
            fc_frame f;
            double half_w, half_h; /**< half extents along e1, e2, mm */
            double scale;          /**< radiance = scale·texture value, W·m⁻²·sr⁻¹ per unit texture value */
            const double *texels;  /**< rows × cols, row-major: texel (col i, row j) at [j·cols + i], i ∥ e1 */
            int32_t cols, rows;
            fc_interp interp;
        } panel; /**< FC_SOURCE_PANEL */
        struct {
            fc_frame f;
            double radius;
            double exponent;
            double l0;
        } led; /**< FC_SOURCE_LED, l0 = I0/(πr²) */
        struct {
            const double *data; /**< samples [((ix·ny + iy)·nb + ib)·na + ia]: shape (nx, ny, nb, na), a fastest —
                                     the layout of fc_reconstruct()'s output (reconstruct.h) */
            int32_t n[4];       /**< counts along x, y, a, b */
            double origin[4];   /**< coordinate of sample 0 along x, y (mm), a, b (slopes) */
            double step[4];     /**< sample spacing along x, y, a, b (> 0) */
            fc_interp interp;
        } lf; /**< FC_SOURCE_LIGHTFIELD */
        struct {
            const struct fc_source *const *parts;
            const double *weights;
            size_t count;
        } sum; /**< SUM */
    } u;
} fc_source;

/** Total emitted flux and the part of it that crosses S (travelling toward −z), both in W. */
typedef struct fc_source_flux_info {
    double total_w;     /**< all flux the model emits (for a light field: the flux it carries through S) */
    double through_s_w; /**< the flux crossing the plane S = what an infinite open aperture would pass */
} fc_source_flux_info;

/** Isotropic point source at pos (z > 0) of intensity `intensity` W/sr (≥ 0). */
FC_API fc_result fc_source_point(fc_source *out, const double pos[3], double intensity);

/** Lambertian disk of radius `radius` mm (> 0) and exitance `exitance` W/m² (≥ 0) at `pose`. */
FC_API fc_result fc_source_disk(fc_source *out, const fc_pose *pose, double radius, double exitance);

/** Lambertian rectangle of `width` × `height` mm along e1 × e2 (> 0), exitance W/m² (≥ 0), at `pose`. */
FC_API fc_result fc_source_rect(fc_source *out, const fc_pose *pose, double width, double height, double exitance);

/** Textured emitting panel `width` × `height` mm at `pose`: radiance scale·tex(α, β) with tex the cols × rows
 *  array `texels` (finite, ≥ 0) covering the panel, texel (0, 0) at the (−α, −β) corner, interpolated by `interp`. */
FC_API fc_result fc_source_panel(fc_source *out, const fc_pose *pose, double width, double height, const double *texels,
                                 int32_t cols, int32_t rows, fc_interp interp, double scale);

/** LED: disk of radius `radius` mm at `pose` with radiance L0·cos^(n−1)θ′ (θ′ from the normal), n = `exponent`
 *  ≥ 1, so that its intensity is I0·cosⁿθ′ — normalised by the AXIAL intensity I0 = `axial_intensity` W/sr (≥ 0),
 *  L0 = I0/(πr²). Its total flux is 2π·I0/(n + 1) (fc_led_axial_intensity converts from flux). */
FC_API fc_result fc_source_led(fc_source *out, const fc_pose *pose, double radius, double exponent,
                               double axial_intensity);

/** The axial intensity I0 (W/sr) of a cosⁿ LED of total flux `flux_w` W: I0 = flux·(n + 1)/(2π), into *i0. */
FC_API fc_result fc_led_axial_intensity(double flux_w, double exponent, double *i0);

/** Sampled light field on S: radiance samples `data` (finite, ≥ 0; layout in fc_source.u.lf) at
 *  (x, y, a, b) = origin + index·step, counts n[0..3] ≥ 1, interpolated by `interp`; zero outside the sampled
 *  box [origin − step/2, origin + (n − ½)·step] in every coordinate. */
FC_API fc_result fc_source_lightfield(fc_source *out, const double *data, const int32_t n[4], const double origin[4],
                                      const double step[4], fc_interp interp);

/** Sum Σ weights[i]·parts[i] of `count` ≥ 1 valid sources (weights NULL = all 1; weights finite). */
FC_API fc_result fc_source_sum(fc_source *out, const fc_source *const *parts, const double *weights, size_t count);

/** Check a source (recursively, depth ≤ FC_SOURCE_MAX_DEPTH): FC_OK or FC_ERR_INVALID_ARGUMENT. */
FC_API fc_result fc_source_validate(const fc_source *src);

/** Radiance (W·m⁻²·sr⁻¹) of the ray (x, y, a, b) into *radiance. A point source's radiance is a delta: it
 *  contributes 0 here (the forward model handles its single ray analytically, fc_source_point_ray()). */
FC_API fc_result fc_source_radiance(const fc_source *src, double x, double y, double a, double b, double *radiance);

/** The one ray of a point source that reaches the world point q (z < 0): its crossing (x, y) of S and slopes
 *  (a, b) into out[0..3], and the irradiance I·cosθ/r² it produces at q on a plane parallel to S (W/m²) into
 *  *irradiance (may be NULL). FC_ERR_INVALID_ARGUMENT unless src is a point source and q_z < 0. */
FC_API fc_result fc_source_point_ray(const fc_source *src, const double q[3], double out[4], double *irradiance);

/** Flux of a source (sums: weighted sums of their parts) into *out. */
FC_API fc_result fc_source_flux(const fc_source *src, fc_source_flux_info *out);

#ifdef __cplusplus
}
#endif
#endif
