/* The scan sequencer's core: per position move, settle, fire the exposure bracket through the controller's trigger,
 * capture through the camera API, match every frame to its trigger pulse, HDR-merge with the camera calibration and
 * hand the result to a writer — the merge and the writer on a worker thread that overlaps the next move.
 * SPDX-License-Identifier: MIT
 *
 * docs/scans.md describes the state machine, the frame matching rule, the pipelining and what an abort leaves.
 *
 * Per position (in the order given):
 *   1. move: one MOVE to the target; the one-sided approach (backlash) is the controller's: the caller configures
 *      the axes' backlash_um (CONFIGURE_AXIS), and an axis that would arrive from the wrong side overshoots and comes
 *      back within the same MOVE, without settling at the overshoot point;
 *   2. the move carries the trigger flag: the controller settles (its settle_us) and fires pulse 0 of the
 *      bracket; a bracket of equal exposures is one burst of that move, otherwise each further exposure is one TRIGGER
 *      request sent after the previous frame arrived (the camera in EXTERNAL mode gets its exposure set first);
 *   3. each pulse's TRIGGER_FIRED event gives its device time; each frame must match its pulse: its controller time
 *      (the camera's clock mapped through the controller client's clock sync, fc_camera_attach_controller) within
 *      match_tolerance_us + the frame's stated bound of the pulse's rising edge, consecutive sequence numbers and no
 *      drop inside the bracket, no corrupt buffer. Anything else — a missing frame (timeout), a missing or repeated
 *      event, a frame of another pulse — rejects the whole bracket, which is fired again (up to `retries` times,
 *      each a warning); after the last retry the run fails with FC_ERR_IO. Nothing unmatched is ever merged.
 *      Pipelining: MOVE_DONE of the move that fired a burst comes after its last pulse ended (the exposure is
 *      over), so the head leaves at once: the burst's frames are taken and matched while the next position's first
 *      move runs. A burst rejected then is fired again at its own position: the running move is waited for, the
 *      head goes back (one-sided) and fires there, then the next position starts afresh. An unequal bracket's
 *      frames are taken before the head leaves (each further TRIGGER waits for the previous frame);
 *   4. the raw frames are copied out of the camera's buffers (released at once) into a slot of a bounded queue
 *      (queue_depth, plus the slot of the position matched during the next move); the worker merges them
 *      (fc_hdr_merge with `calibration`) into the slot's irradiance and variance and calls `write`, then frees the
 *      slot. The sequencer thread meanwhile moves on.
 * Host GPIO trigger (fc_seq_config.gpio set): the final move to a position carries no trigger flag; once it is done
 * (MOVE_DONE: reached and settled) the core fires each exposure itself with fc_gpio_trigger_pulse (width = the
 * exposure) and takes its frame before the next pulse. A frame matches its pulse by host CLOCK_MONOTONIC time: its
 * start of exposure within match_tolerance_us of the strobe's rising edge (the kernel's edge timestamp, when the
 * handle has a STROBE line) or, without a strobe, of the interval in which the host set the trigger line active;
 * sequence, drop and retry rules as for the controller's trigger. docs/scans.md, "Host GPIO trigger".
 * Film passes: before the first position of a new pass the queue is drained (everything of the last film is
 * written), then the filter slide aux output is set (slide_output ≥ 0: level = pass index odd) and/or change_pass
 * is called (an operator prompt).
 *
 * Control, from any thread: fc_seq_pause() holds before the next position; fc_seq_resume() continues;
 * fc_seq_abort() lets the current position finish (its bracket, merge and write) and ends the run with
 * FC_ERR_INTERRUPTED — every position handed to `write` is complete, none after it was started, so a new run over the
 * positions not written continues the scan.
 *
 * The caller opens, configures and homes the gantry and opens the camera; the run attaches the camera to the gantry,
 * configures (trigger mode, buffers), starts and stops it. Thread safety: fc_seq_run on one thread; fc_seq_pause,
 * fc_seq_resume, fc_seq_abort, fc_seq_get_progress and fc_seq_next_warning from any thread, also during the run.
 * `write` runs on the worker thread, `change_pass` on the run's thread; neither may call fc_seq_run or destroy.
 */
#ifndef FILTERCAM_SEQUENCER_H
#define FILTERCAM_SEQUENCER_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/calib.h"
#include "filtercam/camera.h"
#include "filtercam/gantry.h"
#include "filtercam/gpio.h"
#include "filtercam/hdr.h"
#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Longest message of a warning or error (bytes, with the NUL). */
#define FC_SEQ_MSG_MAX 320

/** One position to measure. */
typedef struct fc_seq_position {
    int32_t m, n;        /**< grid index (reported back, not interpreted) */
    uint32_t pass;       /**< film pass index */
    double target_mm[2]; /**< gantry coordinates to command on axis_x, axis_y */
} fc_seq_position;

/** A measured position, handed to the writer (pointers valid during the call only). */
typedef struct fc_seq_result {
    size_t index;                    /**< into fc_seq_config.positions */
    const fc_seq_position *position; /**< that position */
    uint32_t width, height;
    const float *irradiance;    /**< width × height, e⁻/s of a unit-response pixel (calib.h); NaN: unusable pixel */
    const float *variance;      /**< its variance; +inf where irradiance is NaN */
    const uint16_t *const *raw; /**< the bracket's raw frames (width × height each), in bracket order */
    uint32_t frames;            /**< frames of the bracket */
    double exposure_us[FC_HDR_MAX_FRAMES];         /**< exposure each frame was taken with (its metadata) */
    uint64_t trigger_device_us[FC_HDR_MAX_FRAMES]; /**< rising edge of each frame's pulse, controller clock (0 with
                                                        the host GPIO trigger) */
    uint64_t trigger_host_ns[FC_HDR_MAX_FRAMES];   /**< host GPIO trigger: each pulse's rising edge, CLOCK_MONOTONIC
                                                        ns (the strobe's edge, else just before the host set the line);
                                                        0 with the controller's trigger */
    uint64_t sequence[FC_HDR_MAX_FRAMES];          /**< the camera's frame sequence numbers */
    double head_mm[2]; /**< position the controller reported at the end of the move (whole steps) */
    uint16_t move_id;  /**< the MOVE that fired pulse 0 */
    uint32_t attempts; /**< brackets fired for this position (1 + retries) */
    fc_hdr_stats hdr;  /**< what the merge found */
} fc_seq_result;

/** The writer: store the result durably; a non-zero return (with err filled) fails the run. */
typedef fc_result (*fc_seq_write_fn)(void *user, const fc_seq_result *result, char *err, size_t errlen);
/** Progress: position `index` was measured (its bracket matched) and queued for the writer; `written` positions are
 *  stored so far. Runs on the run's thread — for a burst while the next position's move runs, so that one is
 *  the current position: fc_seq_abort/fc_seq_pause called here take effect after it. */
typedef void (*fc_seq_measured_fn)(void *user, size_t index, size_t written);
/** Put the film of `pass` in place (e.g. ask the operator); a non-zero return fails the run. */
typedef fc_result (*fc_seq_pass_fn)(void *user, uint32_t pass, char *err, size_t errlen);

/** Configuration; fill with fc_seq_config_init() and set the required fields (gantry … write). */
typedef struct fc_seq_config {
    fc_gantry *gantry;                 /**< required: open, axes configured and homed */
    fc_camera *camera;                 /**< required: open, stopped; a 16-bit (or narrower) raw format */
    const fc_calibration *calibration; /**< required: the camera's calibration at the sensor's size (its id is the
                                            data's calibration id) */
    const fc_seq_position *positions;  /**< required */
    size_t position_count;
    const double *exposures_us; /**< required: the bracket, 1..FC_HDR_MAX_FRAMES exposures */
    uint32_t exposure_count;
    fc_seq_write_fn write; /**< required */
    void *write_user;
    fc_seq_measured_fn measured; /**< NULL: none */
    void *measured_user;
    fc_seq_pass_fn change_pass; /**< NULL: none */
    void *pass_user;
    int32_t slide_output;      /**< aux output 0..3 carrying the filter slide, −1 (default): none */
    uint32_t axis_x, axis_y;   /**< controller axes of the head (default 0, 1) */
    fc_trigger_mode trigger;   /**< PULSE_WIDTH (default: the pulse is the exposure), EXTERNAL (each edge starts
                                     an exposure of the set length), or FREE_RUN: the camera is not told of the
                                     trigger (a sensor hard-wired to the trigger line, a v4l2loopback fed per
                                     pulse); its frames are matched to the pulses all the same, and a frame that
                                     reports no exposure is taken to have the pulse's */
    uint32_t readout_us;       /**< gap between the pulses of a burst (default 1000) */
    uint32_t retries;          /**< brackets fired again after a mismatch (default 3) */
    uint32_t queue_depth;      /**< positions waiting for the worker, 1..16 (default 2) */
    uint32_t camera_buffers;   /**< camera queue depth (default bracket + 2) */
    int32_t frame_timeout_ms;  /**< a frame later than this after its pulse is missing (default 5000) */
    int32_t move_timeout_ms;   /**< a move longer than this fails the run (default 120000) */
    double match_tolerance_us; /**< frame time vs pulse edge (default 1000) */
    fc_hdr_options hdr;        /**< merge options (default fc_hdr_options_default) */
    fc_gpio *gpio; /**< NULL (default): the controller fires the brackets. Else the host fires them on this handle's
                        TRIGGER line (required) and, if it has a STROBE line, matches frames by its edges (the
                        caller's handle, opened and closed by the caller; not used by anything else during the run) */
} fc_seq_config;

/** Defaults as listed in fc_seq_config; required fields NULL / 0. */
FC_API void fc_seq_config_init(fc_seq_config *cfg);

/** States of a sequencer (fc_seq_progress.state). */
typedef enum fc_seq_state {
    FC_SEQ_IDLE = 0,     /**< created, not running */
    FC_SEQ_RUNNING = 1,  /**< measuring */
    FC_SEQ_PAUSED = 2,   /**< held between positions by fc_seq_pause */
    FC_SEQ_DRAINING = 3, /**< the last position measured (or abort): waiting for the worker */
    FC_SEQ_DONE = 4,     /**< fc_seq_run returned */
} fc_seq_state;

/** Progress counters. */
typedef struct fc_seq_progress {
    fc_seq_state state;
    size_t measured;   /**< positions whose bracket matched */
    size_t written;    /**< positions the writer stored */
    size_t total;      /**< positions of the run */
    uint64_t retries;  /**< brackets fired again */
    uint64_t warnings; /**< warnings raised (also those no longer queued) */
    double merge_s;    /**< worker time in the HDR merge */
    double write_s;    /**< worker time in the writer */
} fc_seq_progress;

typedef struct fc_sequencer fc_sequencer;

/** Check the configuration (err names the bad field) and make a sequencer. The configuration's arrays are copied;
 *  gantry, camera and calibration must outlive the sequencer. */
FC_API fc_result fc_seq_create(const fc_seq_config *cfg, fc_sequencer **out, char *err, size_t errlen);
/** NULL is ignored. Not during fc_seq_run. */
FC_API void fc_seq_destroy(fc_sequencer *s);

/** Measure every position (blocks). FC_OK: all written; FC_ERR_INTERRUPTED: aborted, consistent (see above);
 *  otherwise the failure (camera format FC_ERR_UNSUPPORTED, frames never matching FC_ERR_IO, the writer's error,
 *  gantry and camera errors), described by fc_seq_last_error(). Once per sequencer. */
FC_API fc_result fc_seq_run(fc_sequencer *s);

FC_API void fc_seq_pause(fc_sequencer *s);
FC_API void fc_seq_resume(fc_sequencer *s);
FC_API void fc_seq_abort(fc_sequencer *s);

FC_API void fc_seq_get_progress(fc_sequencer *s, fc_seq_progress *out);
/** Take the oldest queued warning (dropped frame, retry, saturated pixels, link retransmissions) into buf: 1 if
 *  there was one, 0 if none. At most 64 are queued; older ones are counted, not kept. */
FC_API int fc_seq_next_warning(fc_sequencer *s, char *buf, size_t len);
/** The failure of the last fc_seq_run ("" if none); valid until destroy. */
FC_API const char *fc_seq_last_error(const fc_sequencer *s);

#ifdef __cplusplus
}
#endif
#endif
