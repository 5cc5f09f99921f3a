/* SPDX-License-Identifier: MIT */
/* Shared connected / wake / kick flags of the polling transports. */
#include "transport/linkflags.h"

#include "common/monotime.h"

int fc_linkflags_init(fc_linkflags *f)
{
    f->connected = f->woken = f->kicked = 0;
    int rc = pthread_mutex_init(&f->mu, NULL);
    if (rc) {
        return rc;
    }
    rc = fc_cond_init_mono(&f->cv);
    if (rc) {
        pthread_mutex_destroy(&f->mu);
    }
    return rc;
}

void fc_linkflags_destroy(fc_linkflags *f)
{
    pthread_cond_destroy(&f->cv);
    pthread_mutex_destroy(&f->mu);
}

/* Set *field = value under the lock and wake everyone. */
static void set_flag(fc_linkflags *f, int *field, int value)
{
    pthread_mutex_lock(&f->mu);
    *field = value;
    pthread_cond_broadcast(&f->cv);
    pthread_mutex_unlock(&f->mu);
}

void fc_linkflags_set_connected(fc_linkflags *f, int connected)
{
    set_flag(f, &f->connected, connected);
}

int fc_linkflags_connected(fc_linkflags *f)
{
    pthread_mutex_lock(&f->mu);
    int c = f->connected;
    pthread_mutex_unlock(&f->mu);
    return c;
}

void fc_linkflags_wake(fc_linkflags *f)
{
    set_flag(f, &f->woken, 1);
}

void fc_linkflags_kick(fc_linkflags *f)
{
    set_flag(f, &f->kicked, 1);
}

int fc_linkflags_take_wake(fc_linkflags *f)
{
    pthread_mutex_lock(&f->mu);
    int w = f->woken;
    f->woken = 0;
    pthread_mutex_unlock(&f->mu);
    return w;
}

int fc_linkflags_nap(fc_linkflags *f, int64_t until_us)
{
    pthread_mutex_lock(&f->mu);
    while (!f->woken && !f->kicked && fc_cond_wait_until(&f->cv, &f->mu, until_us) == 0) {
    }
    int k = f->kicked;
    f->kicked = 0;
    pthread_mutex_unlock(&f->mu);
    return k;
}
