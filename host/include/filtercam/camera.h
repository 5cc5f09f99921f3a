/* The one camera API of libfiltercam: V4L2, libcamera and simulated cameras behind one handle, opened by URI.
 * SPDX-License-Identifier: MIT
 *
 * URIs (docs/camera.md):
 *   v4l2:/dev/videoN[?opt=v&…]     a V4L2 capture node (kernel ioctls, mmap streaming); options:
 *                                  line_us=T (exposure line time when the driver exposes V4L2_CID_EXPOSURE in lines
 *                                  and no PIXEL_RATE/HBLANK), gain_unity=R (control value meaning gain 1.0) or
 *                                  gain_db=S (dB per control step), black=DN (the sensor's black level),
 *                                  trigger_param=PATH (sysfs file switching the sensor to external trigger, e.g.
 *                                  /sys/module/imx296/parameters/trigger_mode on the Raspberry Pi GS camera),
 *                                  pulse_offset_us=T (pulse-width mode: exposure = pulse width + T; imx296 14.26)
 *   libcamera:<id or index>[?…]    a libcamera camera (Raw stream), by its id string or its index in the list;
 *                                  options trigger_param and pulse_offset_us as for v4l2
 *   sim:[?opt=v&…]                 the simulated sensor (filtercam/camera_sim.h lists the options)
 *
 * Life cycle: open → (formats, ranges) → configure → start → { dequeue → use → release }* → stop → close.
 * Exposure, gain and trigger mode may also be changed while streaming (fc_camera_set_*); the frames' metadata
 * then says which values each frame was actually taken with.
 *
 * Frames. fc_camera_dequeue() hands out one filled buffer: `data` points at the pixels, `stride` bytes per row.
 * When the wire format already is the delivered sample type (8-bit, or 16-bit little-endian containers such as
 * Y10/Y12/Y16 and unpacked Bayer 10/12/16) `data` IS the driver's mmap'd buffer (zero_copy = 1); MIPI CSI-2 packed
 * formats are unpacked in C into a library-owned buffer of that slot (zero_copy = 0). The buffer stays valid and
 * untouched until fc_camera_release() gives it back to the driver; while the caller holds buffers the driver has
 * fewer to fill, and frames it could not store are reported as drops. All buffers must be released before
 * fc_camera_close() (Python does this through the arrays' owners).
 *
 * Drops and late frames are never silent: each frame carries the number of frames lost immediately before it
 * (sequence gaps of the driver, or trigger pulses the simulated sensor could not serve) and a late flag (delivered
 * more than late_us after the end of its exposure); fc_camera_stats() keeps the totals.
 *
 * Time. timestamp_ns is CLOCK_MONOTONIC (the driver's buffer timestamp, the sensor timestamp of libcamera, the
 * trigger edge for the simulator). With a controller attached (fc_camera_attach_controller) every frame also gets
 * the same instant on the controller's clock, through the controller client's clock sync (filtercam/clocksync.h),
 * with its error bound.
 *
 * Errors: every call returns an fc_result (filtercam/result.h). The detail — which camera, what was wrong, what to
 * do — is in fc_camera_last_error() (per handle) or in the err buffer of the calls that have no handle yet.
 * Unplugging a streaming camera fails the pending and later calls with FC_ERR_DISCONNECTED.
 *
 * Thread safety: one thread at a time per handle, except fc_camera_interrupt() (any thread, any time) and
 * fc_camera_release() (may run on another thread than dequeue; calls are serialised internally).
 */
#ifndef FILTERCAM_CAMERA_H
#define FILTERCAM_CAMERA_H

#include <stddef.h>
#include <stdint.h>

#include "filtercam/result.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Longest URI, name and message the API stores (bytes, with the NUL). */
#define FC_CAMERA_URI_MAX  256
#define FC_CAMERA_NAME_MAX 128
#define FC_CAMERA_ERR_MAX  512

/** Backends. */
typedef enum fc_camera_backend { FC_CAMERA_V4L2 = 0, FC_CAMERA_LIBCAMERA = 1, FC_CAMERA_SIM = 2 } fc_camera_backend;

/** Colour filter layout of the sensor. */
typedef enum fc_pixel_layout {
    FC_LAYOUT_MONO = 0,
    FC_LAYOUT_BAYER_RGGB = 1,
    FC_LAYOUT_BAYER_BGGR = 2,
    FC_LAYOUT_BAYER_GRBG = 3,
    FC_LAYOUT_BAYER_GBRG = 4
} fc_pixel_layout;

/** How samples are stored on the wire. */
typedef enum fc_pixel_packing {
    FC_PACKING_NONE = 0, /**< one sample per byte (8 bit) or per 16-bit little-endian word, LSB-aligned */
    FC_PACKING_MIPI = 1, /**< MIPI CSI-2 RAW10/RAW12/RAW14: 4 (10, 14) or 2 (12) samples' high bytes, then low bits */
    FC_PACKING_FLOAT = 2 /**< 32-bit float per sample (simulated irradiance only) */
} fc_pixel_packing;

/** What a delivered frame holds per sample. */
typedef enum fc_sample_type {
    FC_SAMPLE_U8 = 0,  /**< uint8_t */
    FC_SAMPLE_U16 = 1, /**< uint16_t, host byte order, value in [0, 2^bits − 1] */
    FC_SAMPLE_F32 = 2  /**< float (the simulator's noise-free irradiance, W/m²) */
} fc_sample_type;

/** A raw format the camera offers, with its sizes. */
typedef struct fc_camera_format {
    uint32_t fourcc; /**< V4L2 fourcc code of the wire format (also used for libcamera and sim) */
    char name[16];   /**< "GREY", "Y10", "pRAA" …, printable */
    fc_pixel_layout layout;
    fc_pixel_packing packing;
    uint32_t bits;         /**< significant bits per sample, 8..16 (32 for float) */
    fc_sample_type sample; /**< what dequeued frames hold */
    /* Frame sizes: discrete (min == max) or a stepwise range. */
    uint32_t width_min, width_max, width_step;
    uint32_t height_min, height_max, height_step;
} fc_camera_format;

/** Trigger modes. */
typedef enum fc_trigger_mode {
    FC_TRIGGER_FREE_RUN = 0,   /**< the sensor's own frame timing */
    FC_TRIGGER_EXTERNAL = 1,   /**< each trigger edge starts one exposure of the set exposure time */
    FC_TRIGGER_PULSE_WIDTH = 2 /**< the exposure lasts exactly as long as the trigger pulse (e.g. Pi GS camera) */
} fc_trigger_mode;

/** Bit of fc_camera_ranges.trigger_modes for a mode. */
#define FC_TRIGGER_BIT(mode) (1u << (unsigned)(mode))

/** What the camera's controls allow. */
typedef struct fc_camera_ranges {
    double exposure_min_us, exposure_max_us, exposure_step_us; /**< all 0: no exposure control */
    double gain_min, gain_max; /**< linear analogue gain (1.0 unity); 0, 0: no gain control */
    uint32_t trigger_modes;    /**< FC_TRIGGER_BIT() of the supported modes (FREE_RUN always) */
    uint32_t max_buffers;      /**< largest queue depth accepted */
} fc_camera_ranges;

/** Capture configuration; fill with fc_camera_config_init() and change what you need. */
typedef struct fc_camera_config {
    uint32_t fourcc;         /**< wire format (0: the first raw format offered) */
    uint32_t width, height;  /**< frame size (0, 0: the largest of that format) */
    uint32_t buffers;        /**< buffer-queue depth (default 4) */
    fc_trigger_mode trigger; /**< default FREE_RUN */
    double exposure_us;      /**< > 0: set this exposure (FC_ERR_UNSUPPORTED on a camera without an exposure
                                     control); 0 (default): keep the camera's current exposure, and a camera without
                                     an exposure control free-runs at its own timing. Auto exposure is always off. */
    double gain;             /**< linear analogue gain (default 1.0); auto gain and white balance are off */
    uint32_t late_us;        /**< a frame delivered more than this after its exposure ended is late (default 200000) */
} fc_camera_config;

/** Defaults as documented in fc_camera_config. */
FC_API void fc_camera_config_init(fc_camera_config *cfg);

/** Per-frame metadata. */
typedef struct fc_camera_frame_info {
    uint64_t sequence;              /**< frame counter of the stream (driver's, extended to 64 bits) */
    uint32_t dropped_before;        /**< frames lost immediately before this one: sequence gaps, pulses that found no
                                     buffer (simulator), and V4L2 frames in flight at an exposure or gain change
                                     while streaming, discarded as exposed with the old value (docs/camera.md) */
    uint32_t renumbered;            /**< 1: the driver numbered this frame not after the previous one (a driver
                                     fault, e.g. vivid under slow frame generation); sequence is the previous + 1 */
    uint32_t late;                  /**< 1: delivered more than late_us after its exposure ended */
    uint32_t error;                 /**< 1: the driver flagged the buffer as corrupted (V4L2_BUF_FLAG_ERROR) */
    int64_t timestamp_ns;           /**< CLOCK_MONOTONIC ns: start of exposure where known (see timestamp_eof) */
    uint32_t timestamp_eof;         /**< 1: the driver's timestamp marks the end of frame instead */
    uint32_t controller_time_valid; /**< 1: controller_us is set (a controller is attached and synchronised) */
    uint64_t controller_us;         /**< timestamp_ns on the controller's clock (µs since its boot) */
    double controller_bound_us;     /**< stated error bound of controller_us (clock sync) */
    uint32_t exposure_known;        /**< 0: the camera has no exposure control and reports none: exposure_us is NaN */
    double exposure_us;             /**< exposure actually applied (read back; pulse width in PULSE_WIDTH mode) */
    double gain;                    /**< linear analogue gain actually applied */
    int64_t gain_raw;               /**< the driver's gain control value (driver units) */
    double black_level;             /**< black level in output DN */
    uint32_t bits;                  /**< significant bits of the samples */
    uint32_t white_level;           /**< largest sample value (2^bits − 1 unless the sensor clips lower) */
    int64_t trigger_index;          /**< simulator: the controller's trigger pulse this frame answered; −1 none */
    double head_mm[4];              /**< simulator: head position (axes 0..3) during the exposure; 0 otherwise */
} fc_camera_frame_info;

/** A dequeued frame (see the file comment for ownership). */
typedef struct fc_camera_frame {
    const void *data; /**< first sample of the top row */
    size_t stride;    /**< bytes between rows */
    size_t bytes;     /**< bytes from data to the end of the last row */
    uint32_t width, height;
    fc_sample_type sample;
    uint32_t zero_copy;      /**< 1: data is the driver's own buffer (no copy was made) */
    uint32_t slot;           /**< buffer slot (for fc_camera_release) */
    fc_camera_format format; /**< the wire format */
    fc_camera_frame_info info;
} fc_camera_frame;

/** Counters since start. */
typedef struct fc_camera_stats {
    uint64_t delivered;  /**< frames handed out by dequeue */
    uint64_t dropped;    /**< frames lost (sum of dropped_before) */
    uint64_t renumbered; /**< frames the driver numbered not after the previous one (sum of renumbered) */
    uint64_t late;       /**< late frames delivered */
    uint64_t errors;     /**< buffers flagged corrupted */
    uint64_t requeued;   /**< buffers given back to the driver */
} fc_camera_stats;

/** One camera found by fc_camera_list(). */
typedef struct fc_camera_desc {
    char uri[FC_CAMERA_URI_MAX];   /**< opens this camera */
    char name[FC_CAMERA_NAME_MAX]; /**< card / model name */
    char driver[64];               /**< kernel driver or pipeline handler ("uvcvideo", "unicam", "sim") */
    char bus[64];                  /**< bus info or libcamera id */
    fc_camera_backend backend;
} fc_camera_desc;

typedef struct fc_camera fc_camera;
struct fc_gantry;

/** Every camera of every backend: V4L2 capture nodes that stream, libcamera cameras, and the simulator (always
 *  listed as "sim:"). Fills at most cap entries of out and stores the number found in *count (may exceed cap).
 *  A backend that cannot enumerate (e.g. libcamera without permission) is skipped and named in err (may be NULL);
 *  the call still succeeds with the others. */
FC_API fc_result fc_camera_list(fc_camera_desc *out, size_t cap, size_t *count, char *err, size_t errlen);

/** Open the camera named by uri. Errors: FC_ERR_INVALID_ARGUMENT (malformed URI or option), FC_ERR_NO_DEVICE
 *  (no such camera), FC_ERR_ACCESS, FC_ERR_BUSY, FC_ERR_UNSUPPORTED (not a capture device / no raw format),
 *  FC_ERR_IO, FC_ERR_NO_MEMORY; err (may be NULL) gets a message naming the camera and the remedy. */
FC_API fc_result fc_camera_open(const char *uri, fc_camera **out, char *err, size_t errlen);

/** Stop (if streaming), unmap and close. All frames must have been released. NULL is ignored. */
FC_API void fc_camera_close(fc_camera *cam);

/** The message of this handle's last failed call ("" if none). Valid until the next call on the handle. */
FC_API const char *fc_camera_last_error(const fc_camera *cam);

/** The description of the open camera (uri as opened). */
FC_API fc_result fc_camera_describe(const fc_camera *cam, fc_camera_desc *out);

/** The raw formats offered: one entry per format and discrete size, or per format with its stepwise size range;
 *  fills at most cap entries and stores the number offered in *count (may exceed cap). */
FC_API fc_result fc_camera_formats(fc_camera *cam, fc_camera_format *out, size_t cap, size_t *count);

/** Ranges of exposure, gain, trigger modes and queue depth (for the configured format once configured). */
FC_API fc_result fc_camera_ranges_get(fc_camera *cam, fc_camera_ranges *out);

/** Negotiate format and size, allocate the queue, set trigger mode, exposure and gain with auto modes off.
 *  Only while stopped. FC_ERR_UNSUPPORTED: format or size not offered, trigger mode not available, or an exposure
 *  requested from a camera without an exposure control (the message names the missing control);
 *  FC_ERR_INVALID_ARGUMENT: exposure or gain out of range (the message gives the range). *applied (may be NULL)
 *  gets what the driver accepted (its size, its rounding of exposure and gain; exposure_us NaN when the camera has
 *  no exposure control). */
FC_API fc_result fc_camera_configure(fc_camera *cam, const fc_camera_config *cfg, fc_camera_config *applied);

/** The negotiated wire format (after configure). */
FC_API fc_result fc_camera_current_format(fc_camera *cam, fc_camera_format *fmt, uint32_t *width, uint32_t *height);

/** Change exposure, gain or trigger mode (also while streaming: later frames' metadata show when it applied). */
FC_API fc_result fc_camera_set_exposure(fc_camera *cam, double exposure_us);
FC_API fc_result fc_camera_set_gain(fc_camera *cam, double gain);
FC_API fc_result fc_camera_set_trigger(fc_camera *cam, fc_trigger_mode mode);

/** Queue every buffer and start streaming. FC_ERR_STATE unless configured and stopped. */
FC_API fc_result fc_camera_start(fc_camera *cam);

/** Stop streaming; a frame being filled is discarded. Frames the caller holds stay valid until released. */
FC_API fc_result fc_camera_stop(fc_camera *cam);

/** Wait up to timeout_ms (< 0 forever) for the next frame. FC_ERR_TIMEOUT, FC_ERR_INTERRUPTED
 *  (fc_camera_interrupt), FC_ERR_DISCONNECTED (camera unplugged: close it), FC_ERR_STATE (not streaming). */
FC_API fc_result fc_camera_dequeue(fc_camera *cam, int timeout_ms, fc_camera_frame *out);

/** Give a dequeued frame's buffer back to the driver (also after stop; then it is just marked free). */
FC_API fc_result fc_camera_release(fc_camera *cam, const fc_camera_frame *frame);

/** Make a dequeue blocked in another thread return FC_ERR_INTERRUPTED now. Async-safe. */
FC_API void fc_camera_interrupt(fc_camera *cam);

/** The counters since the last start. */
FC_API fc_result fc_camera_stats_get(fc_camera *cam, fc_camera_stats *out);

/** Map every later frame's timestamp to the clock of this controller (NULL: stop mapping). The gantry handle
 *  must outlive the camera or be detached first. The simulator's frames additionally know their trigger pulse. */
FC_API fc_result fc_camera_attach_controller(fc_camera *cam, struct fc_gantry *gantry);

/** Names for printing. */
FC_API const char *fc_camera_backend_name(fc_camera_backend b);
FC_API const char *fc_trigger_mode_name(fc_trigger_mode m);
/** Parse "free-run" | "external" | "pulse-width"; FC_ERR_INVALID_ARGUMENT otherwise. */
FC_API fc_result fc_trigger_mode_parse(const char *s, fc_trigger_mode *out);

#ifdef __cplusplus
}
#endif
#endif
