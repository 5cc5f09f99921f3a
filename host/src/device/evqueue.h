/* SPDX-License-Identifier: MIT */
/* A bounded, thread-safe FIFO of fixed-size elements: the controller client's event queue. */
#ifndef FILTERCAM_EVQUEUE_H
#define FILTERCAM_EVQUEUE_H

#include <pthread.h>
#include <stddef.h>
#include <stdint.h>

/*
 * Producers (the client's reader thread) push; consumers pop with a timeout. When full, a push drops the
 * OLDEST element and counts it, so a slow consumer sees the latest state and learns how much it missed.
 * Every function is thread-safe.
 */
typedef struct fc_evq {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    uint8_t *buf;
    size_t elem, cap, head, count;
    uint64_t dropped;
    int woken, closed;
} fc_evq;

/* Allocate a queue of `cap` elements of `elem` bytes. Returns 0 or FC_ERR_NO_MEMORY / FC_ERR_INVALID_ARGUMENT. */
int fc_evq_init(fc_evq *q, size_t elem, size_t cap);

/* Free the queue's storage (no call may be in progress). */
void fc_evq_destroy(fc_evq *q);

/* Append a copy of *e; drops the oldest element when full. */
void fc_evq_push(fc_evq *q, const void *e);

/*
 * Remove the oldest element into *e, waiting up to timeout_ms (< 0 forever, 0 poll).
 * Returns 0, FC_ERR_AGAIN on timeout, FC_ERR_INTERRUPTED after fc_evq_wake, FC_ERR_CLOSED once closed and empty.
 */
int fc_evq_pop(fc_evq *q, void *e, int timeout_ms);

/* Make one blocked (or the next) pop return FC_ERR_INTERRUPTED. */
void fc_evq_wake(fc_evq *q);

/* Mark closed: pops return what is left, then FC_ERR_CLOSED. */
void fc_evq_close(fc_evq *q);

/* Number of elements dropped by overflow since init. */
uint64_t fc_evq_dropped(fc_evq *q);

/* Number of elements currently queued. */
size_t fc_evq_count(fc_evq *q);

#endif
