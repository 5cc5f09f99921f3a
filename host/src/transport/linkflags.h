/* SPDX-License-Identifier: MIT */
/* The connected / wake / kick flags a polling backend (sim, socket) shares between its reader and writers. */
#ifndef FILTERCAM_LINKFLAGS_H
#define FILTERCAM_LINKFLAGS_H

#include <pthread.h>
#include <stdint.h>

/* All fields under mu; cv is broadcast on every change. Thread-safe. */
typedef struct fc_linkflags {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int connected; /* the device is believed attached */
    int woken;     /* fc_transport_wake: the blocked read/reopen returns FC_ERR_INTERRUPTED */
    int kicked;    /* a write happened: a polling reader should poll at once */
} fc_linkflags;

/* Initialise (connected = 0). Returns 0 or an errno value. */
int fc_linkflags_init(fc_linkflags *f);
void fc_linkflags_destroy(fc_linkflags *f);

void fc_linkflags_set_connected(fc_linkflags *f, int connected);
int fc_linkflags_connected(fc_linkflags *f);

/* Set woken / kicked and wake waiters. */
void fc_linkflags_wake(fc_linkflags *f);
void fc_linkflags_kick(fc_linkflags *f);

/* Consume a pending wake: 1 if there was one. */
int fc_linkflags_take_wake(fc_linkflags *f);

/* Sleep until a kick, a wake or the monotonic time until_us; consumes and returns the kick (1 if kicked). */
int fc_linkflags_nap(fc_linkflags *f, int64_t until_us);

#endif
