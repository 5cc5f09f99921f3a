/* What a camera backend implements behind filtercam/camera.h, and the shared handle it fills.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_CAMERA_IMPL_H
#define FILTERCAM_CAMERA_IMPL_H

#include <pthread.h>
#include <stdarg.h>

#include "filtercam/camera.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Backend operations. The core (camera.c) checks arguments and state before calling them, keeps the statistics,
 * marks late frames and maps timestamps to the controller clock; backends only talk to their device. */
typedef struct fc_camera_ops {
    void (*destroy)(fc_camera *cam);
    fc_result (*formats)(fc_camera *cam, fc_camera_format *out, size_t cap, size_t *count);
    fc_result (*ranges)(fc_camera *cam, fc_camera_ranges *out);
    fc_result (*configure)(fc_camera *cam, const fc_camera_config *cfg, fc_camera_config *applied);
    fc_result (*set_exposure)(fc_camera *cam, double exposure_us); /* > 0 (configure: 0 keeps the camera's own) */
    fc_result (*set_gain)(fc_camera *cam, double gain);
    fc_result (*set_trigger)(fc_camera *cam, fc_trigger_mode mode);
    fc_result (*start)(fc_camera *cam);
    fc_result (*stop)(fc_camera *cam);
    /* Fill *out (info.sequence, dropped_before, error, timestamp_ns, exposure, gain, black, bits; and for the
     * simulator controller time and late) or fail; the core adds late and controller time otherwise. */
    fc_result (*dequeue)(fc_camera *cam, int timeout_ms, fc_camera_frame *out);
    fc_result (*release)(fc_camera *cam, uint32_t slot);
    void (*interrupt)(fc_camera *cam);
    /* Optional: the simulator follows the controller's trigger log. NULL: timestamps are mapped only. */
    fc_result (*attach)(fc_camera *cam, struct fc_gantry *gantry);
} fc_camera_ops;

struct fc_camera {
    const fc_camera_ops *ops;
    void *impl;
    fc_camera_desc desc;
    char err[FC_CAMERA_ERR_MAX];
    pthread_mutex_t lock;    /* serialises every call except interrupt */
    fc_camera_config config; /* as applied by the last configure */
    int configured, streaming;
    uint32_t held;            /* frames dequeued and not yet released */
    int backend_times_frames; /* 1: the backend sets late and controller time itself (simulator) */
    fc_camera_stats stats;
    struct fc_gantry *gantry;
};

/* A new handle for a backend (desc.uri set to uri, backend as given); NULL when out of memory. */
fc_camera *fc_camera_new(const fc_camera_ops *ops, fc_camera_backend backend, const char *uri);

/* Free a handle whose backend has been destroyed (or never opened). */
void fc_camera_free(fc_camera *cam);

/* Set the handle's message: "camera URI: " followed by the formatted text. Returns rc for `return fc_camera_fail()`. */
fc_result fc_camera_fail(fc_camera *cam, fc_result rc, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* The FC_ERR_INVALID_ARGUMENT of a pulse-width configuration without an exposure, for backends that cannot measure
 * the pulse themselves. */
fc_result fc_camera_fail_pulse_width_unknown(fc_camera *cam);

/* Copy a message into a caller's err buffer (NULL allowed). */
void fc_camera_copy_err(char *err, size_t errlen, const char *msg);

/* A frame's host CLOCK_MONOTONIC ns on the controller's clock (fc_gantry_host_to_device, rounded to µs); 0 on
 * success, -1 before the first clock sample. */
int fc_camera_host_to_controller(struct fc_gantry *gantry, int64_t host_ns, uint64_t *dev_us, double *bound_us);

/* Backend openers (uri's part after the scheme; the handle is created by the core). */
fc_result fc_camera_v4l2_open(fc_camera *cam, const char *rest);
fc_result fc_camera_v4l2_list(fc_camera_desc *out, size_t cap, size_t *count);
fc_result fc_camera_libcamera_open(fc_camera *cam, const char *rest);
fc_result fc_camera_libcamera_list(fc_camera_desc *out, size_t cap, size_t *count, char *err, size_t errlen);
/* Defined by the filtercam_camera_sim target when it is linked (camera.c refers to it weakly). */
fc_result fc_camera_sim_open_uri(fc_camera *cam, const char *options);

/* Parse "k=v&k=v" calling fn for each pair (key and value NUL-terminated copies); stops at fn's first error. */
fc_result fc_camera_parse_options(fc_camera *cam, const char *options,
                                  fc_result (*fn)(fc_camera *cam, const char *key, const char *value, void *ctx),
                                  void *ctx);
/* Parse a finite double / an unsigned integer option value; failures name the key. */
fc_result fc_camera_option_double(fc_camera *cam, const char *key, const char *value, double *out);
fc_result fc_camera_option_u32(fc_camera *cam, const char *key, const char *value, uint32_t *out);

/* A delivered frame's place in its stream, from the driver's sequence number `seq` and the last one delivered (*last,
 * -1 after start): returns the frames lost before it. A number not after the last one — a driver fault; vivid does
 * it when generating a frame takes more than half a frame period (docs/vm-tests.md) — is still one more frame: it is
 * delivered as *last + 1 and *renumbered says so, so that sequences stay strictly increasing. *delivered and *last
 * become the delivered sequence. Shared by the V4L2 and libcamera backends. */
static inline uint32_t fc_camera_sequence_step(int64_t *last, int64_t seq, int64_t *delivered, uint32_t *renumbered)
{
    *renumbered = (uint32_t)(*last >= 0 && seq <= *last);
    if (*renumbered) {
        seq = *last + 1;
    }
    const uint32_t gap = (*last >= 0 && seq > *last + 1) ? (uint32_t)(seq - *last - 1) : 0;
    *last = seq;
    *delivered = seq;
    return gap;
}

#ifdef __cplusplus
}
#endif
#endif
