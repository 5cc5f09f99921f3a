/* SPDX-License-Identifier: MIT */
/* Gantry client round trips (median, p99) and commands/s over one path, each against a raw one-frame echo over
 * the same transport measured in the same run.
 *   bench_device inproc [N] | socket DAEMON [N] | usb [N]   (usb: under sim/umockdev/run.py) */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/monotime.h"
#include "fcproto/fcproto.h"
#include "filtercam/gantry.h"
#include "filtercam/transport_sim.h"
#include "simpath.h"

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

typedef struct stats {
    double median_us, p99_us, per_s;
} stats;

static stats summarize(int64_t *rtt, int n, int64_t total_us)
{
    qsort(rtt, (size_t)n, sizeof *rtt, cmp_i64);
    return (stats){
        .median_us = (double)rtt[n / 2], .p99_us = (double)rtt[(n * 99) / 100], .per_s = n / (total_us / 1e6)};
}

/* Baseline: one CLOCK_QUERY frame written on the bare transport, read back until its response frame decodes. */
static int raw_echo(fc_transport *t, uint16_t seq)
{
    fcp_msg_t m;
    fcp_msg_init(&m, FCP_MSG_CLOCK_QUERY, seq);
    uint8_t frame[FCP_MAX_FRAME], buf[1024];
    size_t len;
    if (fcp_msg_encode(&m, frame, sizeof frame, &len, NULL) != FCP_ERR_OK ||
        fc_transport_write(t, frame, len, 1000) != FC_OK) {
        return -1;
    }
    fcp_stream_t s;
    fcp_stream_init(&s);
    for (;;) {
        size_t got = 0;
        if (fc_transport_read(t, buf, sizeof buf, &got, 1000) != FC_OK) {
            return -1;
        }
        for (size_t off = 0; off < got;) {
            size_t used;
            fcp_frame_t f;
            fcp_err_t e = fcp_stream_feed(&s, buf + off, got - off, &used, &f);
            off += used;
            if (e == FCP_ERR_OK && f.seq == seq && f.id == FCP_MSG_CLOCK) {
                return 0;
            }
        }
    }
}

static int open_transport(simpath *p, fc_transport **t)
{
    if (p->kind == PATH_INPROC) {
        return fc_transport_open_sim(p->sim, t);
    }
    char spec[128];
    snprintf(spec, sizeof spec, "socket:%s", p->sock);
    return fc_transport_open_spec(p->kind == PATH_SOCKET ? spec : "usb", NULL, t);
}

typedef struct pipe_arg {
    fc_gantry *g;
    int n, fails;
    pthread_t th;
} pipe_arg;

static void *pipeline(void *arg)
{
    pipe_arg *a = arg;
    for (int i = 0; i < a->n; i++) {
        a->fails += fc_gantry_clock_query(a->g, NULL) != FC_OK;
    }
    return NULL;
}

int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "inproc";
    simpath_kind kind = strcmp(path, "socket") == 0 ? PATH_SOCKET : strcmp(path, "usb") == 0 ? PATH_USB : PATH_INPROC;
    int ai = kind == PATH_SOCKET ? 3 : 2;
    int n = argc > ai ? atoi(argv[ai]) : 2000;
    simpath p;
    if (n < 100 || simpath_start(&p, kind, kind == PATH_SOCKET && argc > 2 ? argv[2] : NULL) != 0) {
        fprintf(stderr, "usage: bench_device inproc [N] | socket DAEMON [N] | usb [N] (N >= 100)\n");
        return 2;
    }
    int64_t *rtt = calloc((size_t)n, sizeof *rtt);
    fc_transport *t = NULL;
    if (!rtt || open_transport(&p, &t) != FC_OK) {
        return 1;
    }
    int64_t t0 = fc_mono_us();
    for (int i = 0; i < n; i++) {
        int64_t a = fc_mono_us();
        if (raw_echo(t, (uint16_t)(1000 + i)) != 0) {
            return 1;
        }
        rtt[i] = fc_mono_us() - a;
    }
    stats raw = summarize(rtt, n, fc_mono_us() - t0);
    fc_transport_close(t);

    fc_gantry_options o;
    fc_gantry_options_init(&o);
    o.heartbeat_ms = 0;
    o.clock_sync_ms = 0;
    fc_gantry *g = NULL;
    if (open_transport(&p, &t) != FC_OK || fc_gantry_open_transport(t, &o, &g) != FC_OK) {
        return 1;
    }
    t0 = fc_mono_us();
    for (int i = 0; i < n; i++) {
        int64_t a = fc_mono_us();
        if (fc_gantry_clock_query(g, NULL) != FC_OK) {
            return 1;
        }
        rtt[i] = fc_mono_us() - a;
    }
    stats cl = summarize(rtt, n, fc_mono_us() - t0);
    pipe_arg pa[FCP_MAX_OUTSTANDING];
    t0 = fc_mono_us();
    for (unsigned i = 0; i < FCP_MAX_OUTSTANDING; i++) {
        pa[i] = (pipe_arg){.g = g, .n = n / FCP_MAX_OUTSTANDING};
        pthread_create(&pa[i].th, NULL, pipeline, &pa[i]);
    }
    int fails = 0;
    for (unsigned i = 0; i < FCP_MAX_OUTSTANDING; i++) {
        pthread_join(pa[i].th, NULL);
        fails += pa[i].fails;
    }
    double piped = (n / FCP_MAX_OUTSTANDING) * FCP_MAX_OUTSTANDING / ((fc_mono_us() - t0) / 1e6);
    fc_gantry_close(g);
    simpath_stop(&p);
    printf("path %-6s N=%d  raw echo: median %.0f us, p99 %.0f us, %.0f/s | client CLOCK_QUERY: median %.0f us "
           "(%.2fx), p99 %.0f us (%.2fx), %.0f/s (%.2fx) | 4 threads pipelined: %.0f/s (%.2fx raw), %d failed\n",
           simpath_name(&p), n, raw.median_us, raw.p99_us, raw.per_s, cl.median_us, cl.median_us / raw.median_us,
           cl.p99_us, cl.p99_us / raw.p99_us, cl.per_s, cl.per_s / raw.per_s, piped, piped / raw.per_s, fails);
    free(rtt);
    return fails ? 1 : 0;
}
