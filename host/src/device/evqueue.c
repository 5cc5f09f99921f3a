/* SPDX-License-Identifier: MIT */
/* Bounded event FIFO with drop-oldest overflow and timed, interruptible pops. */
#include "device/evqueue.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "common/monotime.h"
#include "filtercam/device.h"

int fc_evq_init(fc_evq *q, size_t elem, size_t cap)
{
    memset(q, 0, sizeof *q);
    if (!elem || !cap) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    q->buf = calloc(cap, elem);
    if (!q->buf) {
        return FC_ERR_NO_MEMORY;
    }
    q->elem = elem;
    q->cap = cap;
    if (pthread_mutex_init(&q->mu, NULL) || fc_cond_init_mono(&q->cv)) {
        free(q->buf);
        q->buf = NULL;
        return FC_ERR_NO_MEMORY;
    }
    return FC_OK;
}

void fc_evq_destroy(fc_evq *q)
{
    if (!q->buf) {
        return;
    }
    pthread_cond_destroy(&q->cv);
    pthread_mutex_destroy(&q->mu);
    free(q->buf);
    q->buf = NULL;
}

void fc_evq_push(fc_evq *q, const void *e)
{
    pthread_mutex_lock(&q->mu);
    if (q->count == q->cap) {
        q->head = (q->head + 1) % q->cap;
        q->count--;
        q->dropped++;
    }
    memcpy(q->buf + ((q->head + q->count) % q->cap) * q->elem, e, q->elem);
    q->count++;
    pthread_cond_broadcast(&q->cv);
    pthread_mutex_unlock(&q->mu);
}

int fc_evq_pop(fc_evq *q, void *e, int timeout_ms)
{
    int64_t deadline = fc_deadline_us(timeout_ms);
    int rc = FC_ERR_AGAIN;
    pthread_mutex_lock(&q->mu);
    for (;;) {
        if (q->count) {
            memcpy(e, q->buf + q->head * q->elem, q->elem);
            q->head = (q->head + 1) % q->cap;
            q->count--;
            rc = FC_OK;
            break;
        }
        if (q->woken) {
            q->woken = 0;
            rc = FC_ERR_INTERRUPTED;
            break;
        }
        if (q->closed) {
            rc = FC_ERR_CLOSED;
            break;
        }
        if (fc_cond_wait_until(&q->cv, &q->mu, deadline) == ETIMEDOUT) {
            break;
        }
    }
    pthread_mutex_unlock(&q->mu);
    return rc;
}

void fc_evq_wake(fc_evq *q)
{
    pthread_mutex_lock(&q->mu);
    q->woken = 1;
    pthread_cond_broadcast(&q->cv);
    pthread_mutex_unlock(&q->mu);
}

void fc_evq_close(fc_evq *q)
{
    pthread_mutex_lock(&q->mu);
    q->closed = 1;
    pthread_cond_broadcast(&q->cv);
    pthread_mutex_unlock(&q->mu);
}

uint64_t fc_evq_dropped(fc_evq *q)
{
    pthread_mutex_lock(&q->mu);
    uint64_t d = q->dropped;
    pthread_mutex_unlock(&q->mu);
    return d;
}

size_t fc_evq_count(fc_evq *q)
{
    pthread_mutex_lock(&q->mu);
    size_t n = q->count;
    pthread_mutex_unlock(&q->mu);
    return n;
}
