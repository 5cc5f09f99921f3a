/* A fake V4L2 capture device behind the V4L2 backend's system-call table, for tests at the ioctl boundary.
 * SPDX-License-Identifier: MIT
 *
 * One device per process (the table has no context pointer). The test decides when the "sensor" produces a frame
 * (fake_v4l2_produce), skips frames (sequence gaps), starts filling a buffer and leaves it half-done (STREAMOFF
 * mid-frame) or removes the device (every later call fails with ENODEV, poll reports POLLERR | POLLHUP).
 * Frame n's sample at (x, y) is fake_v4l2_sample(n, x, y, bits), written in the wire format by an independent,
 * bit-by-bit packer (MIPI CSI-2 groups: high bytes, then the low bits least significant first).
 */
#ifndef FILTERCAM_TESTS_FAKE_V4L2_H
#define FILTERCAM_TESTS_FAKE_V4L2_H

#include <stdint.h>

#include "camera/v4l2/v4l2_sys.h"

#define FAKE_V4L2_PATH          "/dev/video7"
#define FAKE_V4L2_TRIGGER_PARAM "/sys/fake/trigger_mode"
#define FAKE_V4L2_CID_TRIGGER   (V4L2_CID_USER_BASE + 0x1000)

typedef struct fake_v4l2_config {
    uint32_t formats[8]; /* fourccs offered, in order */
    uint32_t nformats;
    uint32_t width, height; /* the one discrete size (a second one, half of it, is listed too) */
    uint32_t stride_pad;    /* bytes added to each line */
    int exposure_in_lines;  /* 1: V4L2_CID_EXPOSURE (lines) + PIXEL_RATE + HBLANK, not EXPOSURE_ABSOLUTE */
    int trigger_menu;       /* 1: a "Trigger Mode" menu control (Off, Edge, Pulse Width) */
    int no_exposure;        /* 1: no exposure controls at all, nor auto exposure (as vivid, v4l2loopback) */
    int no_gain;            /* 1: no gain control (as v4l2loopback) */
    int no_streaming;       /* 1: QUERYCAP without V4L2_CAP_STREAMING */
    int open_errno;         /* non-zero: open fails with it */
    int untyped_stamps;     /* 1: buffer flags name neither the clock nor the source of the timestamp (both 0:
                             * type unknown, end of frame), as v4l2loopback 0.12.7's */
} fake_v4l2_config;

/* Install a fresh device with this configuration. */
void fake_v4l2_reset(const fake_v4l2_config *cfg);

/* The table to give the backend. */
extern const fc_v4l2_sys fake_v4l2_sys;

/* The sensor produces `n` frames: each fills the oldest queued buffer, or is lost when none is queued. */
void fake_v4l2_produce(uint32_t n);
/* One frame with the given CLOCK_MONOTONIC timestamp: the time the sensor delivered it, which a driver records
 * however late its reader comes (a feeder thread that follows trigger pulses stamps the pulse's end). */
void fake_v4l2_produce_at(int64_t timestamp_ns);
/* The driver loses `n` frames (its sequence counter advances without a buffer). */
void fake_v4l2_skip(uint32_t n);
/* The driver's counter steps back `n` (as vivid's does when a frame took it more than half a period): the next
 * frame gets a number already given out. */
void fake_v4l2_repeat(uint32_t n);
/* Take the oldest queued buffer and fill half of it (a frame in progress), not completing it. */
void fake_v4l2_begin_frame(void);
/* The device disappears (unplug). */
void fake_v4l2_remove(void);

/* Introspection for assertions. */
typedef struct fake_v4l2_state {
    int open_fds, streaming, mapped;
    uint32_t buffers, queued, done;
    int32_t exposure, gain, auto_exposure, trigger;
    int sysfs_trigger; /* last value written to FAKE_V4L2_TRIGGER_PARAM (−1 none) */
    uint32_t sequence; /* next frame's sequence number */
} fake_v4l2_state;
fake_v4l2_state fake_v4l2_get(void);

/* The sample value of frame `seq` at (x, y) for a format of `bits` bits. */
uint16_t fake_v4l2_sample(uint32_t seq, uint32_t x, uint32_t y, uint32_t bits);

/* Independent bit-by-bit MIPI CSI-2 packing and unpacking of one row (reference for the tests). */
void fake_mipi_pack_row(uint32_t bits, const uint16_t *samples, uint32_t width, uint8_t *out);
void fake_mipi_unpack_row(uint32_t bits, const uint8_t *in, uint32_t width, uint16_t *samples);

#endif
