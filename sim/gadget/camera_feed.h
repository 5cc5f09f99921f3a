/* camera_feed: the simulated rig's camera, wired to its trigger line — each pulse the simulated controller fires
 * becomes one frame of the simulated sensor (forward model + sensor model, exposed for the pulse's width at the
 * head position of its rising edge), written to a V4L2 output node (v4l2loopback) stamped with the pulse's falling
 * edge in CLOCK_MONOTONIC, as a camera driver stamps the end of a frame's exposure.
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_GADGET_CAMERA_FEED_H
#define FCSIM_GADGET_CAMERA_FEED_H

#include <stddef.h>

#include "filtercam/result.h"

struct fcsim;
struct camera_feed;

/** Start feeding `node` (a V4L2 output device) with the frames of the simulated camera "sim:?`options`" (its
 *  sensor must have bits=16: the node carries Y16) following `sim`'s trigger and axes; `centre_mm` are the gantry
 *  coordinates at which the filter centre is on the scene's axis. `sim` must run in real time and outlive the feed. */
fc_result camera_feed_start(struct fcsim *sim, const char *node, const char *options, const double centre_mm[2],
                            struct camera_feed **out, char *err, size_t errlen);

/** Stop (NULL is fine); returns the first error the feed met (FC_OK if none), its message in err. */
fc_result camera_feed_stop(struct camera_feed *f, char *err, size_t errlen);

#endif
