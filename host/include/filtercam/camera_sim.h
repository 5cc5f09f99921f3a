/* The simulated camera: frames rendered through the forward model and the sensor model, when the simulated
 * controller fires its trigger, at the head position the simulated steppers are at.
 * SPDX-License-Identifier: MIT
 *
 * Not part of libfiltercam (it links the simulator): target filtercam_camera_sim. Linking it makes "sim:" URIs
 * open in fc_camera_open(); without it they fail with FC_ERR_UNSUPPORTED.
 *
 * A frame: the head's filter centre on S is origin_mm + axis_sign·(axis position) of the simulated axes
 * (axis_x, axis_y); the forward model renders E(s, t) there (filtercam/forward.h, one head of a 1 × 1 scan
 * geometry centred at that point), times irradiance_scale (to W/m²: κh² for a DUAL filter, 1 for TRANSMISSION),
 * and the sensor model (filtercam/sensor_model.h) turns it into raw DN.
 *
 * Trigger modes. FREE_RUN: each dequeue renders one frame at the current head position with the set exposure.
 * EXTERNAL / PULSE_WIDTH (need a controller: fc_camera_attach_controller with a gantry on the in-process "sim"
 * transport, or fc_camera_open_sim with the fcsim): every trigger pulse the controller fires becomes one frame,
 * exposed for the set exposure (EXTERNAL) or for the pulse width (PULSE_WIDTH), at the head position of its rising
 * edge. A pulse that finds every buffer held by the caller is dropped and reported, as a driver would.
 * With a trigger input line (gpio_chip, gpio_line) the camera follows that GPIO line instead of the controller's
 * trigger: a camera wired to a host's trigger output (filtercam/gpio.h). Each pulse on it — a rising edge and the
 * falling edge after it, read through fc_gpio with their kernel timestamps — becomes one frame, stamped with the
 * rising edge's CLOCK_MONOTONIC time and exposed (as above) at the head position the attached simulated controller's
 * axes are at when the edge is read (head_mm without one).
 *
 * URI options of "sim:?k=v&k=v" (all optional):
 *   width, height, pitch_um, d_mm                  sensor size, pixel pitch, filter-to-sensor distance
 *   qe, full_well, k (DN/e⁻), read_noise, dark (e⁻/s), prnu, dsnu, black, bits, gamma, hot, hot_dark, dead, seed,
 *   threads                                        the sensor model's fields
 *   x_mm, y_mm                                     head position without a controller (default 0, 0)
 *   output=raw|irradiance                          U16 raw DN (default) or F32 noise-free irradiance (W/m²)
 *   gpio_chip, gpio_line                           the trigger input line (chip path, name or label; line name)
 *   order                                          forward-model quadrature order (default 4)
 * The default scene is a cos-law LED of 1 mm radius, 200 mm in front of S, axial intensity 1 mW/sr, seen through an
 * open 10 mm aperture (TRANSMISSION, κ = 1) 30 mm in front of the sensor.
 */
#ifndef FILTERCAM_CAMERA_SIM_H
#define FILTERCAM_CAMERA_SIM_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/camera.h"
#include "filtercam/forward.h"
#include "filtercam/sensor_model.h"

#ifdef __cplusplus
extern "C" {
#endif

struct fcsim;

/** A scene rendered by the caller instead of the forward model: the noise-free irradiance (W/m², width·height,
 *  row-major, finite and ≥ 0) seen with the filter centre at (x_mm, y_mm) on S, for a frame of exposure_us.
 *  *noise_index comes in as the frame's sequence number, the sensor's temporal-noise index; the hook may replace it
 *  (e.g. by a key of the scan position, so that a frame measured again in a resumed scan gets the same noise).
 *  Runs on the camera's render thread (triggered modes) or in dequeue (free run); a non-zero return fails that
 *  frame's dequeue. */
typedef fc_result (*fc_sim_render_fn)(void *user, double x_mm, double y_mm, double exposure_us, double *irradiance,
                                      size_t n, uint64_t *noise_index);

/** The scene and optics of a simulated camera (pointers are the caller's and must outlive the camera). */
typedef struct fc_sim_scene {
    const fc_source *source;      /**< NULL: the default LED */
    const fc_head_filter *filter; /**< NULL: the default open aperture */
    double filter_h_mm;           /**< the filter's spacing h (stretch of its unit profile) */
    double d_mm;                  /**< filter to sensor distance */
    fc_forward_options forward;
    double irradiance_scale; /**< multiplies the forward model's E to give W/m² */
    uint32_t axis_x, axis_y; /**< simulated axes that carry the head along x and y */
    double origin_mm[2];     /**< filter centre on S when both axes read 0 mm */
    double axis_sign[2];     /**< +1 or −1: direction of each axis in the world frame */
    fc_sim_render_fn render; /**< NULL: the forward model renders source through filter; else this hook (times
                                  irradiance_scale) */
    void *render_user;
} fc_sim_scene;

/** Configuration of a simulated camera. */
typedef struct fc_sim_camera_config {
    fc_sensor_model sensor;
    fc_sim_scene scene;
    double head_mm[2];          /**< head position when no controller is attached */
    uint32_t output_irradiance; /**< 1: deliver F32 noise-free irradiance instead of raw DN */
    char gpio_chip[64];         /**< with gpio_line: the chip of the trigger input line ("" none) */
    char gpio_line[64];         /**< the trigger input line's name ("": follow the controller's trigger) */
} fc_sim_camera_config;

/** Defaults (the URI defaults above). */
FC_API fc_result fc_sim_camera_config_default(fc_sim_camera_config *cfg);

/** Parse the options part of a "sim:" URI (after '?', may be NULL or "") onto *cfg. */
FC_API fc_result fc_sim_camera_config_parse(const char *options, fc_sim_camera_config *cfg, char *err, size_t errlen);

/** Open a simulated camera; sim (may be NULL) is the simulated controller whose trigger and axes it follows
 *  (the caller's; it must outlive the camera). */
FC_API fc_result fc_camera_open_sim(struct fcsim *sim, const fc_sim_camera_config *cfg, fc_camera **out, char *err,
                                    size_t errlen);

/** The sensor of a simulated camera (its patterns are the calibration's ground truth); NULL for other cameras. */
FC_API const fc_sensor *fc_camera_sim_sensor(const fc_camera *cam);

/** Set (or clear, NULL) the render hook of a simulated camera opened by URI or fc_camera_open_sim; only while it
 *  is stopped (FC_ERR_STATE otherwise), FC_ERR_INVALID_ARGUMENT for other cameras. */
FC_API fc_result fc_camera_sim_set_render(fc_camera *cam, fc_sim_render_fn fn, void *user);

/** Fault injection: the next `count` trigger pulses that end are lost as if every buffer were held (reported as
 *  drops on the next frame, like a driver's). FC_ERR_INVALID_ARGUMENT for other cameras. */
FC_API fc_result fc_camera_sim_drop_pulses(fc_camera *cam, uint32_t count);

/** Fault injection: the camera is unplugged after `frames` more frames are handed out (0: now). From then on every
 *  dequeue and start fails with FC_ERR_DISCONNECTED and a message saying the camera is gone, as the V4L2 backend's
 *  do on ENODEV; only a camera opened again works. FC_ERR_INVALID_ARGUMENT for other cameras. */
FC_API fc_result fc_camera_sim_unplug_after(fc_camera *cam, uint32_t frames);

/** The noise-free irradiance (W/m², width·height) of the last frame dequeued; NULL for other cameras or before
 *  the first frame. Valid until the next dequeue. */
FC_API const double *fc_camera_sim_last_irradiance(const fc_camera *cam);

#ifdef __cplusplus
}
#endif
#endif
