/* simtest: a minimal protocol host for the simulator tests — frames over fcsim's in-process USB API, checks.
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_SIMTEST_H
#define FCSIM_SIMTEST_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "fcproto/fcproto.h"
#include "fcsim/sim.h"

/** Failed checks so far (a test's exit status is non-zero when any failed). */
extern int simtest_failures;

/** Check a condition; on failure print where and why, and count it. */
#define CHECK(cond, ...)                                                                                               \
    do {                                                                                                               \
        if (!(cond)) {                                                                                                 \
            simtest_failures++;                                                                                        \
            fprintf(stderr, "%s:%d: check failed: %s: ", __FILE__, __LINE__, #cond);                                   \
            fprintf(stderr, __VA_ARGS__);                                                                              \
            fputc('\n', stderr);                                                                                       \
        }                                                                                                              \
    } while (0)

#define SH_EVENTS 512

/** A host talking to one simulated controller. */
struct simhost {
    struct fcsim *sim;
    fcp_stream_t rx;
    uint16_t seq;
    fcp_msg_t events[SH_EVENTS]; /**< events received, oldest first (those not yet taken) */
    uint64_t event_at_us[SH_EVENTS];
    size_t n_events;
    fcp_msg_t last_rsp; /**< the last response received */
    bool have_rsp;
    uint32_t bad_frames; /**< frames the host's decoder rejected */
};

/** Create a controller from cfg and attach the host. Returns FC_OK or the fcsim_create error. */
int sh_open(struct simhost *h, const struct fcsim_config *cfg);
/** Destroy the controller. */
void sh_close(struct simhost *h);
/** Read and decode everything the device has queued (after letting it run for up to max_us when nothing is). */
void sh_pump(struct simhost *h, uint64_t max_us);
/** Send `req` (seq assigned) and wait (virtual time, bounded) for its response into *rsp. Returns the response
 *  id, or -1 if none came. */
int sh_call(struct simhost *h, fcp_msg_t *req, fcp_msg_t *rsp);
/** Wait up to max_us of virtual time for an event `id`; removes and returns it (and its arrival time). */
bool sh_wait_event(struct simhost *h, uint8_t id, uint64_t max_us, fcp_msg_t *ev, uint64_t *at_us);
/** Drop all stored events. */
void sh_clear_events(struct simhost *h);
/** IDENTIFY; true on IDENTIFY_RSP. */
bool sh_identify(struct simhost *h, fcp_msg_t *rsp);
/** CONFIGURE_AXIS with the test mechanics (80 steps/mm, travel 0..290 mm, 100 mm/s, 1000 mm/s², homing 20 / 2 mm/s,
 *  2 mm back-off, home at 0, limit switches fitted, settle `settle_us`); true on ACK. */
bool sh_configure(struct simhost *h, unsigned axis, uint32_t settle_us);
/** HOME the axes in mask and wait for their HOMED events; true if all homed with result 0. */
bool sh_home(struct simhost *h, uint8_t mask);
/** MOVE (absolute, µm) of the axes in mask with the given trigger burst (count 0: none); true on MOVE_QUEUED. */
bool sh_move(struct simhost *h, uint16_t id, uint8_t mask, const int32_t target_um[4], uint16_t trig_count,
             uint32_t trig_width_us, uint32_t trig_interval_us);
/** GET_STATUS into *st; true on STATUS_RSP. */
bool sh_status(struct simhost *h, fcp_status_rsp_msg_t *st);
/** Physical head position of axis a in mm. */
double sh_head_mm(struct simhost *h, unsigned axis);
/** Exit status of a test: 0 if no check failed (prints a summary). */
int simtest_result(const char *name);

#endif
