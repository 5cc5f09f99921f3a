/* Shared by the photometry sources. SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_PHOTOMETRY_LF_INTERNAL_H
#define FILTERCAM_PHOTOMETRY_LF_INTERNAL_H

#include "filtercam/photometry.h"

/* Positions are in mm, radiance per m²: a flux or an intensity picks up this factor from dx·dy. */
#define LF_MM2_TO_M2 1e-6

/* W_ij = ∫∫ φ_i(a) φ_j(b) cos⁴θ da db for every direction sample into w[j·na + i]. */
fc_result lf_direction_weights(const fc_lf_view *lf, double *w);

#endif
