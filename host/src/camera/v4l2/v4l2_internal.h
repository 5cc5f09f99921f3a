/* State shared by the V4L2 backend's files (open and formats, controls, streaming).
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_CAMERA_V4L2_INTERNAL_H
#define FILTERCAM_CAMERA_V4L2_INTERNAL_H

#include <pthread.h>
#include <time.h>

#include <linux/videodev2.h>

#include "../camera_impl.h"
#include "v4l2_sys.h"

/* How the exposure control counts. */
typedef enum v4l2_exposure_kind {
    V4L2_EXPOSURE_NONE = 0,  /* no exposure control */
    V4L2_EXPOSURE_ABS_100US, /* V4L2_CID_EXPOSURE_ABSOLUTE: units of 100 µs */
    V4L2_EXPOSURE_LINES      /* V4L2_CID_EXPOSURE: sensor lines of line_us each */
} v4l2_exposure_kind;

/* How the trigger mode is switched. */
typedef enum v4l2_trigger_kind {
    V4L2_TRIGGER_NONE = 0, /* free-run only */
    V4L2_TRIGGER_CONTROL,  /* a driver control named "Trigger Mode" (menu or integer) */
    V4L2_TRIGGER_SYSFS     /* a sysfs parameter (0 free-run, 1 pulse width), e.g. the imx296's trigger_mode */
} v4l2_trigger_kind;

typedef struct v4l2_slot {
    uint8_t *map;
    size_t length;
    uint16_t *unpacked; /* MIPI-packed formats: the delivered samples */
    int held;           /* dequeued by the caller */
    int queued;         /* owned by the driver */
    int stale;          /* queued before the last exposure or gain change: discarded when it comes back */
} v4l2_slot;

typedef struct v4l2_cam {
    const fc_v4l2_sys *sys;
    int fd, wake_fd;
    char path[128];
    /* URI options */
    double line_us_option, gain_unity, gain_db_step, black_level;
    double pulse_offset_us; /* PULSE_WIDTH: exposure = pulse width + this (imx296: 14.26 µs) */
    int clock_monotonic;    /* option clock=monotonic: the driver stamps in CLOCK_MONOTONIC without saying so */
    char trigger_param[160];
    /* negotiated */
    fc_camera_format fmt;
    uint32_t width, height, bytesperline;
    v4l2_slot *slots;
    uint32_t nslots;
    /* controls */
    v4l2_exposure_kind exposure_kind;
    double line_us;
    uint32_t gain_id; /* 0: no gain control */
    int32_t gain_min, gain_max;
    v4l2_trigger_kind trigger_kind;
    uint32_t trigger_id;
    int32_t trigger_value[3]; /* control value of each fc_trigger_mode, −1 when not offered */
    double exposure_applied_us, gain_applied;
    int exposure_known; /* 0: no exposure control (free-run at the driver's timing); exposure_applied_us NaN */
    int64_t gain_raw;
    fc_trigger_mode trigger;
    /* streaming */
    pthread_mutex_t lock; /* slot states, against release from another thread */
    int streaming, gone;
    int64_t last_seq;   /* −1 before the first frame of a stream */
    uint32_t discarded; /* stale frames discarded since the last delivered one */
} v4l2_cam;

/* The leaf (v4l2_io.c). ioctl with EINTR retried; returns 0 or −1 with errno. */
int v4l2_xioctl(v4l2_cam *v, unsigned long request, void *arg);

/* Map an errno from the device to a result and message naming the camera and the remedy. */
fc_result v4l2_fail_errno(fc_camera *cam, int err, const char *what);

/* Controls (v4l2_controls.c): discover them for the negotiated format, and apply values. */
fc_result v4l2_controls_discover(fc_camera *cam);
fc_result v4l2_controls_ranges(fc_camera *cam, fc_camera_ranges *out);
fc_result v4l2_auto_off(fc_camera *cam);
fc_result v4l2_set_exposure(fc_camera *cam, double exposure_us);
fc_result v4l2_set_gain(fc_camera *cam, double gain);
fc_result v4l2_set_trigger(fc_camera *cam, fc_trigger_mode mode);

/* Streaming (v4l2_stream.c). */
fc_result v4l2_buffers_alloc(fc_camera *cam, uint32_t count, uint32_t *got);
void v4l2_buffers_free(fc_camera *cam);
fc_result v4l2_start(fc_camera *cam);
fc_result v4l2_stop(fc_camera *cam);
fc_result v4l2_dequeue(fc_camera *cam, int timeout_ms, fc_camera_frame *out);
fc_result v4l2_release(fc_camera *cam, uint32_t slot);
void v4l2_interrupt(fc_camera *cam);
/* After a control change while streaming: every buffer the driver holds may be exposed with the old values. */
void v4l2_mark_in_flight_stale(fc_camera *cam);

#endif
