/* SPDX-License-Identifier: MIT */
/* Private state of a gantry session, shared by the I/O thread, the worker thread and the request path. */
#ifndef FILTERCAM_GANTRY_INTERNAL_H
#define FILTERCAM_GANTRY_INTERNAL_H

#include <pthread.h>
#include <stdatomic.h>

#include "device/clocksync.h"
#include "device/evqueue.h"
#include "fcproto/fcproto.h"
#include "filtercam/gantry.h"

enum { DONE_RING = 32, WRITE_TIMEOUT_MS = 250, IO_POLL_MS = 50, REOPEN_SLICE_MS = 200, CLOCK_SEED_SAMPLES = 8 };

/* A caller blocked in a request; lives on the caller's stack, linked from the slot it occupies. */
typedef struct gantry_waiter {
    int done, rc;
    fcp_msg_t rsp;
} gantry_waiter;

/* What the I/O thread needs to know about each in-flight request slot. */
typedef struct gantry_slot {
    gantry_waiter *waiter; /* NULL: nobody waits (heartbeat, clock query, or the caller gave up) */
    int64_t sent_us;       /* host time of submission (before the first transmission) */
    uint32_t epoch;        /* state_epoch at submission: a state in the response is older than later events */
    uint64_t ordinal;      /* submission number: bounds how far newer requests may run ahead (replay window) */
} gantry_slot;

struct fc_gantry {
    fc_transport *t;
    pthread_mutex_t mu; /* guards everything below except the evqs (own locks) and `stream` (I/O thread) */
    pthread_cond_t cv;  /* broadcast on: completion, slot freed, state, move done, connection, interrupt */
    fcp_client_t pc;
    gantry_slot slot[FCP_MAX_OUTSTANDING];
    uint64_t submitted;  /* requests submitted in this session (ordinals) */
    fcp_stream_t stream; /* I/O thread only */
    fc_clocksync cs;
    fc_evq q;   /* user-visible events */
    fc_evq cbq; /* events for the callback, consumed by the worker */
    pthread_t io, worker;
    int io_started, worker_started;
    atomic_int closing;
    int link_up;   /* transport connected */
    int connected; /* session established (identified after the last (re)connect) */
    int resync_pending, status_pending, resync_rc;
    uint32_t interrupt_gen;
    fcp_identify_rsp_msg_t ident;
    uint8_t state;
    uint32_t state_epoch;
    fcp_move_done_msg_t done[DONE_RING];
    size_t done_head, done_count;
    int heartbeat_ms, watchdog_ms, clock_sync_ms;
    uint32_t link_margin_us;
    int64_t next_heartbeat_us, next_clock_us;
    fc_gantry_event_cb cb;
    void *user;
    fc_gantry_stats st;
};

/* Record a failure for fc_gantry_last_error and return rc. msg may be NULL (the result code's message is used). */
int gantry_fail(int rc, const fcp_msg_t *error_rsp, const char *msg);

/* The request path (gantry_request.c): internal = 1 lets session setup run before `connected` is set. */
int gantry_request(fc_gantry *g, fcp_msg_t *req, fcp_msg_t *rsp, int internal);

/* Submit a request nobody waits for (heartbeat, clock query) from the I/O thread; skipped when no slot is free. */
void gantry_request_async(fc_gantry *g, uint8_t id, uint16_t heartbeat_timeout_ms);

/* True if one more request may be submitted without pushing an unanswered one out of the device's replay
 * cache; mu held. The device stores every executed request in arrival order; after an unanswered request O
 * it can store up to FCP_MAX_OUTSTANDING - 1 older ones (in flight with O) plus every newer one. So at most
 * FCP_REPLAY_DEPTH - FCP_MAX_OUTSTANDING requests may be submitted after the oldest unanswered one, else a
 * retransmission of O could find its cache entry evicted and be executed twice. */
int gantry_window_open(const fc_gantry *g);

/* Complete the request in `slot`: its waiter (if any) gets rc and the response (may be NULL); mu held. */
void gantry_finish(fc_gantry *g, unsigned slot, int rc, const fcp_msg_t *rsp);

/* Fail every waiting request with rc (disconnect, close); mu held. */
void gantry_fail_waiters(fc_gantry *g, int rc);

/* Establish the session on a fresh link: IDENTIFY + version check, clock seed, GET_STATUS (gantry_session.c). */
int gantry_setup_session(fc_gantry *g, fcp_status_rsp_msg_t *status);

/* Apply a state reported by a response submitted at `epoch` (ignored if an event changed it since); mu held. */
void gantry_note_state(fc_gantry *g, uint8_t state, uint32_t epoch);

/* Deliver an event to the queue and (if set) the callback (gantry_emit.c, a leaf). */
void gantry_emit(fc_gantry *g, const fc_gantry_event *ev);

/* The I/O thread's body (gantry_io.c). */
void *gantry_io_main(void *arg);

/* A fresh random first sequence number for a session. */
uint16_t gantry_random_seq(void);

#endif
