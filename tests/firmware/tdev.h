/* tdev.h — a device under test: the firmware core on the test HAL, plus a minimal host (encode requests, decode
 * responses and events with the protocol codec).
 * SPDX-License-Identifier: MIT */
#ifndef TESTS_FIRMWARE_TDEV_H
#define TESTS_FIRMWARE_TDEV_H

#include "fcproto/fcproto.h"
#include "thal.h"

#define TDEV_EVENTS 4096u

/** Device + host. Large: allocate with tdev_new(). */
struct tdev {
    struct thal hal;
    struct fw_core core;
    fcp_stream_t rx;
    uint16_t seq;
    fcp_msg_t ev[TDEV_EVENTS]; /**< events received, in order */
    size_t n_ev;
    fcp_msg_t rsp; /**< last response received */
    bool have_rsp;
    uint32_t bad_frames;
};

/** Allocate and boot a device with `axes` axes at timer frequency `hz`; `log_cap` step log entries. */
struct tdev *tdev_new(unsigned axes, uint32_t hz, size_t log_cap);
/** Free it (and its step log). */
void tdev_free(struct tdev *d);
/** Reboot the core on the same HAL/flash (power cycle): fw_core_init again, host state cleared. */
int tdev_reboot(struct tdev *d);
/** Decode everything the device sent so far into ev[] / rsp. */
void tdev_collect(struct tdev *d);
/** Send request `req` (seq assigned), run until its response arrives (at most 1 s virtual); returns the response
 *  id (FCP_MSG_ERROR on refusal, 0 if no response). *rsp (may be NULL) receives the response. */
uint8_t tdev_request(struct tdev *d, fcp_msg_t *req, fcp_msg_t *rsp);
/** tdev_request as a protocol host does it: retransmit the identical frame after 70 ms without an answer, up to
 *  3 times (PROTOCOL.md section 3). */
uint8_t tdev_request_retry(struct tdev *d, fcp_msg_t *req, fcp_msg_t *rsp);
/** Send raw bytes and run one poll period. */
void tdev_send_raw(struct tdev *d, const uint8_t *data, size_t n);
/** Number of events with id `id` received so far (0 = any). */
size_t tdev_count(const struct tdev *d, uint8_t id);
/** The k-th (0-based) event with id `id`, or NULL. */
const fcp_msg_t *tdev_event(const struct tdev *d, uint8_t id, size_t k);
/** Forget the events received so far. */
void tdev_clear_events(struct tdev *d);
/** Run until the core is idle (max `us` virtual microseconds); collects events. */
bool tdev_run_idle(struct tdev *d, uint64_t us);
/** Run `us` virtual microseconds; collects events. */
void tdev_run(struct tdev *d, uint64_t us);

/* Request shortcuts (return the response id). */
/** CONFIGURE_AXIS with the test defaults (see tdev.c) changed by the caller through *m if m != NULL. */
uint8_t tdev_configure(struct tdev *d, uint8_t axis, const fcp_configure_axis_msg_t *m);
/** Fill *m with the test axis defaults: 80 steps/mm, travel 0..300 mm, 100 mm/s, 1000 mm/s^2, homing toward min
 *  at 20 / 2 mm/s, back-off 2 mm, home 0, no backlash, no settle, no limit switches. */
void tdev_axis_defaults(fcp_configure_axis_msg_t *m, uint8_t axis);
/** HOME mask. */
uint8_t tdev_home(struct tdev *d, uint8_t mask);
/** MOVE id to targets (um) of mask, no caps, no trigger. */
uint8_t tdev_move(struct tdev *d, uint16_t id, uint8_t mask, const int32_t target_um[4]);
/** A request without fields (GET_STATUS, STOP, ESTOP, CLEAR_FAULT, CONFIG_SAVE...). */
uint8_t tdev_simple(struct tdev *d, uint8_t id);
/** GET_STATUS into *st. */
void tdev_status(struct tdev *d, fcp_status_rsp_msg_t *st);

#endif /* TESTS_FIRMWARE_TDEV_H */
