/* The geometry of a Setup-3 scan (head grid on S, sensor behind the filter), shared by forward model and reconstruction.
 * SPDX-License-Identifier: MIT
 *
 * Project convention (docs/theory.md): lengths in mm. S is z = 0, the head (m, n) has its filter centred at
 * x_m = x0 + m·h, y_n = y0 + n·h; its sensor is at z = −d with local coordinates (s, t), origin on the filter
 * axis, +s ∥ +x, +t ∥ +y. Image pixel (col i, row j) is centred at s_i = (i + ½ − width/2)·pitch_x,
 * t_j = (j + ½ − height/2)·pitch_y; images are row-major, row index ↔ t, column index ↔ s.
 * A ray (x, y, a, b) crosses S at (x, y) and z = −d at (x + a·d, y + b·d); G = cos²θ/R² = cos⁴θ/d² with
 * cos θ = 1/√(1 + a² + b²).
 */
#ifndef FILTERCAM_GEOMETRY_H
#define FILTERCAM_GEOMETRY_H

#include <stdint.h>

#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Geometry of a scan: the head grid on S and the sensor. */
typedef struct fc_scan_geometry {
    double h;       /**< grid spacing of filter positions on S, mm (> 0); the basis is Φ(x/h − m) */
    double d;       /**< filter (S) to sensor (M) distance, mm (> 0) */
    double x0, y0;  /**< filter centre of head (0, 0) on S, mm */
    int32_t nx, ny; /**< number of head positions along x (index m) and y (index n), ≥ 1 */
    double pitch_x; /**< pixel pitch along s (columns), mm (> 0) */
    double pitch_y; /**< pixel pitch along t (rows), mm (> 0) */
    int32_t width;  /**< sensor columns (along s), ≥ 1 */
    int32_t height; /**< sensor rows (along t), ≥ 1 */
} fc_scan_geometry;

/** FC_OK if every field is finite and in range, else FC_ERR_INVALID_ARGUMENT (FC_ERR_NULL_ARGUMENT for NULL). */
FC_API fc_result fc_geometry_validate(const fc_scan_geometry *g);

/** Sensor-local centre (s, t) in mm of pixel (col i, row j) into *s, *t (i, j may be outside the sensor). */
FC_API fc_result fc_geometry_pixel_centre(const fc_scan_geometry *g, double i, double j, double *s, double *t);

/** The geometric term G = cos⁴θ/d² (mm⁻²) of the ray with slopes (a, b), into *out. */
FC_API fc_result fc_geometry_term(const fc_scan_geometry *g, double a, double b, double *out);

#ifdef __cplusplus
}
#endif
#endif
