/* The host tests' simulated controller: an in-process fcsim with a gantry client on it, and its axes configured
 * with the simulator's mechanics (80 steps/mm, 0–299 mm travel, limit switches) and homed; and the truth of the
 * simulated camera's default scene.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_TESTS_HOST_SIM_RIG_H
#define FILTERCAM_TESTS_HOST_SIM_RIG_H

#include <stddef.h>
#include <stdint.h>

#include "check.h"
#include "fcsim/sim.h"
#include "filtercam/forward.h"
#include "filtercam/gantry.h"
#include "filtercam/transport_sim.h"

/* The gantry client on a new simulator made from `sc` (*sim set, NULL on failure). */
static inline fc_gantry *sim_rig_open(const struct fcsim_config *sc, struct fcsim **sim)
{
    *sim = NULL;
    EXPECT_EQ(fcsim_create(sc, sim), FC_OK);
    fc_transport *t = NULL;
    EXPECT_EQ(fc_transport_open_sim(*sim, &t), 0);
    fc_gantry_options o;
    fc_gantry_options_init(&o);
    fc_gantry *g = NULL;
    EXPECT_EQ(fc_gantry_open_transport(t, &o, &g), 0);
    return g;
}

/* Configure axes 0 … naxes−1, with the one-sided approach from below over backlash_um (CONFIGURE_AXIS; 0: none), as
 * a scan configures them, and home them all. */
static inline void sim_rig_configure_approach_and_home(fc_gantry *g, uint8_t naxes, uint32_t backlash_um)
{
    for (uint8_t a = 0; a < naxes; a++) {
        fcp_configure_axis_msg_t c = {.axis = a,
                                      .flags = FCP_AXIS_FLAG_LIMITS_FITTED,
                                      .steps_per_mm_milli = 80000,
                                      .travel_min_um = 0,
                                      .travel_max_um = 299000,
                                      .max_velocity_um_s = 50000,
                                      .max_accel_um_s2 = 500000,
                                      .home_fast_um_s = 20000,
                                      .home_slow_um_s = 2000,
                                      .home_backoff_um = 2000,
                                      .backlash_um = backlash_um,
                                      .settle_us = 1000};
        EXPECT_EQ(fc_gantry_configure_axis(g, &c, NULL), 0);
    }
    EXPECT_EQ(fc_gantry_home(g, (uint8_t)((1u << naxes) - 1u), NULL), 0);
    EXPECT_EQ(fc_gantry_wait_state(g, FCP_SB_IDLE, 20000, NULL), 0);
}

/* The same without the one-sided approach. */
static inline void sim_rig_configure_and_home(fc_gantry *g, uint8_t naxes)
{
    sim_rig_configure_approach_and_home(g, naxes, 0);
}

/* The simulated camera's default scene (filtercam/camera_sim.h: the LED 200 mm in front of S behind the open
 * aperture) through the forward model: the noise-free image of head (0, 0) of `g` (n pixels). */
static inline void sim_rig_default_scene(const fc_scan_geometry *g, const fc_forward_options *opt, double *out,
                                         size_t n)
{
    fc_source led;
    const fc_pose pose = {.centre = {0, 0, 200}, .normal = {0, 0, -1}, .rotation = 0};
    EXPECT_OK(fc_source_led(&led, &pose, 1.0, 2.0, 1e-3));
    fc_filter1d open;
    EXPECT_OK(fc_filter_open(0.5, &open));
    const fc_head_filter filter = {.fx = &open, .scaling = FC_FILTER_TRANSMISSION, .kappa = 1.0};
    EXPECT_OK(fc_forward_image(&led, g, 0, 0, &filter, opt, out, n));
}

#endif
