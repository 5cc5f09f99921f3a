/* SPDX-License-Identifier: MIT */
/* A loopback transport with a minimal protocol device behind it (the codec's server), for client unit tests. */
#ifndef FILTERCAM_TESTS_FAKEDEV_H
#define FILTERCAM_TESTS_FAKEDEV_H

#include <stdint.h>

#include "filtercam/transport.h"

/*
 * The fake device answers IDENTIFY, GET_STATUS, CLOCK_QUERY, HEARTBEAT, GET_AUX, SET_AUX and TRIGGER
 * (each TRIGGER pulse is emitted as a TRIGGER_FIRED event); everything else gets NOT_SUPPORTED. Its clock
 * is host CLOCK_MONOTONIC + clock_offset_us. Link faults drop or corrupt whole transfers with the given
 * probabilities (deterministic PRNG). Executions are counted by the handler, so a request executed twice shows.
 */
typedef struct fakedev_cfg {
    uint8_t proto_major; /* reported in IDENTIFY_RSP */
    double drop_out, drop_in, corrupt_out, corrupt_in;
    int64_t clock_offset_us;
    uint32_t seed;
} fakedev_cfg;

typedef struct fakedev fakedev;

/* Create the device and a transport to it (closing the transport does not free the device). */
fakedev *fakedev_create(const fakedev_cfg *cfg, fc_transport **t);
void fakedev_destroy(fakedev *d);

/* Observation: handler executions of TRIGGER and SET_AUX, trigger pulses fired, current outputs. */
uint64_t fakedev_triggers_executed(fakedev *d);
uint64_t fakedev_aux_executed(fakedev *d);
uint64_t fakedev_frames_dropped(fakedev *d);

/* The next write of a frame carrying message msg_id waits stall_ms before it reaches the device: a writer
 * descheduled between numbering its request and handing it to the link, or an endpoint that NAKs meanwhile. */
void fakedev_stall_next_write(fakedev *d, uint8_t msg_id, uint32_t stall_ms);

/* Unplug (reads and writes fail with FC_ERR_DISCONNECTED) or replug (reopen succeeds, a new session). */
void fakedev_set_plugged(fakedev *d, int plugged);

#endif
