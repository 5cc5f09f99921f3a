/* loop: ppoll over the listening socket and up to LOOP_MAX_CONNS clients; one request at a time per client.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include "loop.h"

#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "server.h"
#include "sockwire.h"

#define LOOP_MAX_CONNS 32
#define MSG_MAX        (WIRE_HEADER + WIRE_MAX_PAYLOAD)
#define SLICE_NS       500000u

struct conn {
    int fd;
    struct server_conn sc;
    uint8_t *in; /* MSG_MAX */
    size_t in_n;
    uint8_t *out; /* MSG_MAX */
    size_t out_n, out_off;
    bool close_after;
};

static void conn_close(struct server *s, struct conn *c)
{
    server_conn_closed(s, &c->sc);
    close(c->fd);
    free(c->in);
    free(c->out);
    memset(c, 0, sizeof *c);
    c->fd = -1;
}

static void accept_one(int lfd, struct conn *conns, int *next_id)
{
    int fd = accept4(lfd, NULL, NULL, SOCK_CLOEXEC | SOCK_NONBLOCK);
    if (fd < 0) {
        return;
    }
    for (int i = 0; i < LOOP_MAX_CONNS; i++) {
        if (conns[i].fd >= 0) {
            continue;
        }
        conns[i].in = malloc(MSG_MAX);
        conns[i].out = malloc(MSG_MAX);
        if (!conns[i].in || !conns[i].out) {
            free(conns[i].in);
            free(conns[i].out);
            conns[i].in = conns[i].out = NULL;
            break;
        }
        conns[i].fd = fd;
        conns[i].sc = (struct server_conn){.id = (*next_id)++, .hello = false};
        return;
    }
    close(fd); /* full: the client sees the connection closed */
}

/* Flush pending output; false if the connection broke. */
static bool flush_out(struct conn *c)
{
    while (c->out_off < c->out_n) {
        ssize_t w = send(c->fd, c->out + c->out_off, c->out_n - c->out_off, MSG_NOSIGNAL | MSG_DONTWAIT);
        if (w > 0) {
            c->out_off += (size_t)w;
        } else if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
            return true;
        } else {
            return false;
        }
    }
    c->out_n = c->out_off = 0;
    return !c->close_after;
}

/* Answer complete requests while no output is pending; false if the connection must go. */
static bool serve(struct server *s, struct conn *c)
{
    while (c->out_n == 0 && c->in_n >= WIRE_HEADER) {
        struct sockwire_header h;
        sockwire_get_header(c->in, &h);
        if (h.len > WIRE_MAX_PAYLOAD) {
            return false;
        }
        if (c->in_n < WIRE_HEADER + h.len) {
            break;
        }
        c->out_n = server_handle(s, &c->sc, &h, c->in + WIRE_HEADER, c->out, MSG_MAX, &c->close_after);
        c->out_off = 0;
        size_t used = WIRE_HEADER + h.len;
        memmove(c->in, c->in + used, c->in_n - used);
        c->in_n -= used;
        if (!flush_out(c)) {
            return false;
        }
    }
    return true;
}

static bool read_in(struct conn *c)
{
    ssize_t r = recv(c->fd, c->in + c->in_n, MSG_MAX - c->in_n, MSG_DONTWAIT);
    if (r > 0) {
        c->in_n += (size_t)r;
        return true;
    }
    return r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR);
}

/* Time until the earliest real-time event, for ppoll (NULL: wait for input only). */
static struct timespec *next_timeout(struct fcsim **sims, unsigned count, bool realtime, struct timespec *ts)
{
    if (!realtime) {
        return NULL;
    }
    bool any = false;
    uint64_t earliest = 0;
    for (unsigned i = 0; i < count; i++) {
        uint64_t at;
        if (fcsim_next_deadline(sims[i], &at) != FC_OK) {
            continue;
        }
        if (!any || at < earliest) {
            earliest = at;
        }
        any = true;
    }
    if (!any) {
        return NULL;
    }
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    uint64_t now_ns = (uint64_t)now.tv_sec * 1000000000u + (uint64_t)now.tv_nsec;
    /* Events run at their exact virtual times whenever the loop wakes; waking at most every SLICE_NS while the
   * board is busy (a main-loop pass every 20 µs) only delays when the host sees their results. */
    uint64_t wait = earliest > now_ns ? earliest - now_ns : 0;
    if (wait > 0 && wait < SLICE_NS) {
        wait = SLICE_NS;
    }
    ts->tv_sec = (time_t)(wait / 1000000000u);
    ts->tv_nsec = (long)(wait % 1000000000u);
    return ts;
}

int loop_run(int listen_fd, struct fcsim **sims, unsigned count, bool realtime, const sigset_t *waitmask,
             volatile sig_atomic_t *stop)
{
    int owner[64];
    if (count > 64) {
        return -1;
    }
    struct server srv = {.sims = sims, .count = count, .owner = owner};
    for (unsigned i = 0; i < count; i++) {
        owner[i] = -1;
    }
    struct conn conns[LOOP_MAX_CONNS];
    for (int i = 0; i < LOOP_MAX_CONNS; i++) {
        conns[i] = (struct conn){.fd = -1};
    }
    int next_id = 1;
    int rc = 0;
    while (!*stop) {
        struct pollfd pfd[1 + LOOP_MAX_CONNS];
        int map[1 + LOOP_MAX_CONNS];
        nfds_t n = 0;
        pfd[n++] = (struct pollfd){.fd = listen_fd, .events = POLLIN};
        for (int i = 0; i < LOOP_MAX_CONNS; i++) {
            if (conns[i].fd < 0) {
                continue;
            }
            short ev = conns[i].out_n ? POLLOUT : POLLIN;
            map[n] = i;
            pfd[n++] = (struct pollfd){.fd = conns[i].fd, .events = ev};
        }
        struct timespec ts;
        int pr = ppoll(pfd, n, next_timeout(sims, count, realtime, &ts), waitmask);
        if (pr < 0 && errno != EINTR) {
            fprintf(stderr, "filtercam-sim: error: ppoll: %s\n", strerror(errno));
            rc = -1;
            break;
        }
        if (realtime) {
            for (unsigned i = 0; i < count; i++) {
                (void)fcsim_run(sims[i], 0);
            }
        }
        if (pr <= 0) {
            continue;
        }
        if (pfd[0].revents & POLLIN) {
            accept_one(listen_fd, conns, &next_id);
        }
        for (nfds_t k = 1; k < n; k++) {
            struct conn *c = &conns[map[k]];
            bool ok = true;
            if (pfd[k].revents & (POLLERR | POLLNVAL)) {
                ok = false;
            }
            if (ok && (pfd[k].revents & POLLOUT)) {
                ok = flush_out(c) && serve(&srv, c);
            }
            if (ok && (pfd[k].revents & (POLLIN | POLLHUP))) {
                ok = read_in(c) && serve(&srv, c);
            }
            if (!ok) {
                conn_close(&srv, c);
            }
        }
    }
    for (int i = 0; i < LOOP_MAX_CONNS; i++) {
        if (conns[i].fd >= 0) {
            conn_close(&srv, &conns[i]);
        }
    }
    return rc;
}
