/* Delivering an event to the gantry's queue and, if set, its callback queue: a leaf that both the I/O thread
 * (gantry_io.c) and the session (gantry_session.c) call, so neither calls the other back.
 * SPDX-License-Identifier: MIT */
#include "device/gantry_internal.h"

void gantry_emit(fc_gantry *g, const fc_gantry_event *ev)
{
    fc_evq_push(&g->q, ev);
    pthread_mutex_lock(&g->mu);
    int has_cb = g->cb != NULL;
    pthread_mutex_unlock(&g->mu);
    if (has_cb) {
        fc_evq_push(&g->cbq, ev);
    }
}
