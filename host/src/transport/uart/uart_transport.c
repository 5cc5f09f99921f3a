/* SPDX-License-Identifier: MIT */
/* The UART transport: the protocol's byte stream over a serial line — a tty (a USB-serial adapter, a pty) or the
   Unix socket of an emulator's serial port (QEMU -chardev socket). Frames are the same as over USB; a write is
   one chunk of whole frames, a read returns what arrived (the caller's deframer reassembles frames). */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <termios.h>
#include <unistd.h>

#include "common/monotime.h"
#include "transport/transport_impl.h"

enum { REOPEN_POLL_MS = 20 };

typedef struct uartt {
    fc_transport base;
    char path[108];
    int fd;              /* -1 while disconnected; replaced only by the reader (reopen) */
    int wake[2];         /* fc_transport_wake writes [1]; read and reopen poll [0] */
    pthread_mutex_t wmu; /* serialises writers; guards fd against reopen */
    volatile int connected;
} uartt;

static int open_line(const char *path, int *fd_out)
{
    struct stat st;
    if (stat(path, &st) != 0) {
        return errno == EACCES ? FC_ERR_ACCESS : FC_ERR_NO_DEVICE;
    }
    int fd;
    if (S_ISSOCK(st.st_mode)) {
        struct sockaddr_un a = {.sun_family = AF_UNIX};
        snprintf(a.sun_path, sizeof a.sun_path, "%s", path);
        fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
        if (fd < 0) {
            return FC_ERR_IO;
        }
        if (connect(fd, (struct sockaddr *)&a, sizeof a) != 0) {
            int e = errno;
            close(fd);
            return e == EACCES ? FC_ERR_ACCESS : FC_ERR_NO_DEVICE;
        }
    } else {
        fd = open(path, O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
        if (fd < 0) {
            return errno == EACCES ? FC_ERR_ACCESS : FC_ERR_NO_DEVICE;
        }
        struct termios tio;
        if (tcgetattr(fd, &tio) == 0) { /* raw 8N1; the speed is the line's (a pty or emulator ignores it) */
            cfmakeraw(&tio);
            (void)tcsetattr(fd, TCSANOW, &tio);
        }
    }
    *fd_out = fd;
    return FC_OK;
}

static int gone(uartt *u)
{
    u->connected = 0;
    return FC_ERR_DISCONNECTED;
}

static int uart_write(fc_transport *t, const uint8_t *data, size_t len, int timeout_ms)
{
    uartt *u = (uartt *)t;
    int64_t deadline = fc_deadline_us(timeout_ms);
    pthread_mutex_lock(&u->wmu);
    int rc = FC_OK;
    size_t done = 0;
    while (done < len) {
        if (u->fd < 0 || !u->connected) {
            rc = FC_ERR_DISCONNECTED;
            break;
        }
        ssize_t n = send(u->fd, data + done, len - done, MSG_NOSIGNAL);
        if (n < 0 && errno == ENOTSOCK) {
            n = write(u->fd, data + done, len - done);
        }
        if (n > 0) {
            done += (size_t)n;
            continue;
        }
        if (n < 0 && errno != EAGAIN && errno != EINTR) {
            rc = gone(u);
            break;
        }
        int64_t left = deadline - fc_mono_us();
        if (left <= 0) {
            rc = FC_ERR_TIMEOUT;
            break;
        }
        struct pollfd p = {.fd = u->fd, .events = POLLOUT};
        (void)poll(&p, 1, (int)(left / 1000 + 1));
    }
    pthread_mutex_unlock(&u->wmu);
    return rc;
}

/* Waits for fd readable, a wake, or the deadline: 1 readable, 0 timeout, FC_ERR_INTERRUPTED. */
static int wait_readable(uartt *u, int fd, int64_t deadline)
{
    for (;;) {
        int64_t left = deadline - fc_mono_us();
        if (left <= 0) {
            return 0;
        }
        struct pollfd p[2] = {{.fd = fd, .events = POLLIN}, {.fd = u->wake[0], .events = POLLIN}};
        int n = poll(p, fd >= 0 ? 2 : 1, left > INT32_MAX / 1000 ? INT32_MAX : (int)(left / 1000 + 1));
        if (n < 0 && errno != EINTR) {
            return 0;
        }
        if (n > 0 && (p[1].revents & POLLIN)) {
            char buf[16];
            while (read(u->wake[0], buf, sizeof buf) > 0) {
            }
            return FC_ERR_INTERRUPTED;
        }
        if (n > 0 && p[0].revents) {
            return 1;
        }
    }
}

static int uart_read(fc_transport *t, uint8_t *buf, size_t cap, size_t *got, int timeout_ms)
{
    uartt *u = (uartt *)t;
    if (u->fd < 0 || !u->connected) {
        return FC_ERR_DISCONNECTED;
    }
    int64_t deadline = fc_deadline_us(timeout_ms);
    for (;;) {
        ssize_t n = read(u->fd, buf, cap);
        if (n > 0) {
            *got = (size_t)n;
            return FC_OK;
        }
        if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
            return gone(u); /* end of file: the emulator or adapter went away */
        }
        int w = wait_readable(u, u->fd, deadline);
        if (w == 0) {
            return FC_ERR_AGAIN;
        }
        if (w < 0) {
            return w;
        }
    }
}

static int uart_reopen(fc_transport *t, int timeout_ms)
{
    uartt *u = (uartt *)t;
    int64_t deadline = fc_deadline_us(timeout_ms);
    pthread_mutex_lock(&u->wmu);
    if (u->fd >= 0) {
        close(u->fd);
    }
    u->fd = -1;
    u->connected = 0;
    pthread_mutex_unlock(&u->wmu);
    for (;;) {
        int fd = -1;
        int rc = open_line(u->path, &fd);
        if (rc == FC_OK) {
            pthread_mutex_lock(&u->wmu);
            u->fd = fd;
            u->connected = 1;
            pthread_mutex_unlock(&u->wmu);
            return FC_OK;
        }
        if (rc == FC_ERR_ACCESS) {
            return rc;
        }
        int64_t next = fc_mono_us() + REOPEN_POLL_MS * 1000;
        if (wait_readable(u, -1, next < deadline ? next : deadline) == FC_ERR_INTERRUPTED) {
            return FC_ERR_INTERRUPTED;
        }
        if (fc_mono_us() >= deadline) {
            return FC_ERR_NO_DEVICE;
        }
    }
}

static void uart_wake(fc_transport *t)
{
    uartt *u = (uartt *)t;
    const char c = 1;
    if (write(u->wake[1], &c, 1) < 0) { /* a full pipe already wakes the reader */
    }
}

static int uart_connected(const fc_transport *t)
{
    return ((const uartt *)t)->connected;
}

static void uart_destroy(fc_transport *t)
{
    uartt *u = (uartt *)t;
    if (u->fd >= 0) {
        close(u->fd);
    }
    close(u->wake[0]);
    close(u->wake[1]);
    pthread_mutex_destroy(&u->wmu);
    free(u);
}

static const fc_transport_ops uart_ops = {
    .write = uart_write,
    .read = uart_read,
    .control = NULL,
    .reopen = uart_reopen,
    .wake = uart_wake,
    .connected = uart_connected,
    .destroy = uart_destroy,
};

fc_result fc_transport_uart_open(const char *path, fc_transport **out)
{
    if (strlen(path) >= sizeof((uartt *)0)->path) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    uartt *u = calloc(1, sizeof *u);
    if (!u) {
        return FC_ERR_NO_MEMORY;
    }
    if (pipe2(u->wake, O_NONBLOCK | O_CLOEXEC) != 0) {
        free(u);
        return FC_ERR_NO_MEMORY;
    }
    pthread_mutex_init(&u->wmu, NULL);
    u->base.ops = &uart_ops;
    u->base.kind = FC_TRANSPORT_UART;
    snprintf(u->path, sizeof u->path, "%s", path);
    snprintf(u->base.describe, sizeof u->base.describe, "uart %.200s", path);
    u->fd = -1;
    int rc = open_line(path, &u->fd);
    if (rc != FC_OK) {
        uart_destroy(&u->base);
        return rc;
    }
    u->connected = 1;
    *out = &u->base;
    return FC_OK;
}
