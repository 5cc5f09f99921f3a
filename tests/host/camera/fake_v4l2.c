/* A fake V4L2 capture device at the ioctl boundary (see fake_v4l2.h).
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include "fake_v4l2.h"

#include <errno.h>
#include <poll.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#include <linux/videodev2.h>

#include "camera/format.h"

#define FAKE_FD           1000
#define SYSFS_FD          1001
#define MAX_BUFS          8
#define BUF_STRIDE_OFFSET 0x4000000u

enum { BUF_USER = 0, BUF_QUEUED, BUF_FILLING, BUF_DONE };

typedef struct fake_ctrl {
    uint32_t id;
    const char *name;
    uint32_t type;
    int32_t min, max, step, def, value;
    int64_t value64;
    int present;
} fake_ctrl;

static struct {
    pthread_mutex_t mu;
    fake_v4l2_config cfg;
    int open_fds, streaming, removed, mapped, sysfs_trigger;
    struct v4l2_pix_format fmt;
    uint32_t nbufs, sequence;
    uint8_t *mem[MAX_BUFS];
    size_t length;
    int state[MAX_BUFS];
    uint64_t order[MAX_BUFS], order_counter;
    uint32_t seq_of[MAX_BUFS];
    int64_t ts_ns[MAX_BUFS];
    fake_ctrl ctrls[8];
    size_t nctrls;
} g = {.mu = PTHREAD_MUTEX_INITIALIZER};

static const char *k_trigger_menu[] = {"Off", "Edge", "Pulse Width"};

static void free_buffers(void)
{
    for (uint32_t i = 0; i < g.nbufs; i++) {
        free(g.mem[i]);
    }
    g.nbufs = 0;
}

static void set_format(uint32_t fourcc, uint32_t w, uint32_t h)
{
    fc_camera_format f;
    fc_format_lookup(fourcc, &f);
    g.fmt.pixelformat = fourcc;
    g.fmt.width = w;
    g.fmt.height = h;
    g.fmt.field = V4L2_FIELD_NONE;
    g.fmt.bytesperline = (uint32_t)fc_format_min_stride(&f, w) + g.cfg.stride_pad;
    g.fmt.sizeimage = g.fmt.bytesperline * h;
}

void fake_v4l2_reset(const fake_v4l2_config *cfg)
{
    pthread_mutex_lock(&g.mu);
    free_buffers();
    g.cfg = *cfg;
    g.open_fds = g.streaming = g.removed = g.mapped = 0;
    g.sysfs_trigger = -1;
    g.sequence = 0;
    set_format(cfg->formats[0], cfg->width, cfg->height);
    const int exposure = !cfg->no_exposure, lines = exposure && cfg->exposure_in_lines;
    const fake_ctrl ctrls[] = {
        {V4L2_CID_EXPOSURE, "Exposure", V4L2_CTRL_TYPE_INTEGER, 1, 10000, 1, 100, 100, 0, lines},
        {V4L2_CID_EXPOSURE_AUTO, "Auto Exposure", V4L2_CTRL_TYPE_MENU, 0, 3, 1, 3, 3, 0, exposure},
        {V4L2_CID_EXPOSURE_ABSOLUTE, "Exposure Time, Absolute", V4L2_CTRL_TYPE_INTEGER, 1, 10000, 1, 100, 100, 0,
         exposure && !lines},
        {V4L2_CID_HBLANK, "Horizontal Blanking", V4L2_CTRL_TYPE_INTEGER, 100, 100, 1, 100, 100, 0, lines},
        {V4L2_CID_ANALOGUE_GAIN, "Analogue Gain", V4L2_CTRL_TYPE_INTEGER, 0, 480, 1, 0, 0, 0, !cfg->no_gain},
        {V4L2_CID_PIXEL_RATE, "Pixel Rate", V4L2_CTRL_TYPE_INTEGER64, 0, 0, 1, 0, 0, 100000000, lines},
        {FAKE_V4L2_CID_TRIGGER, "Trigger Mode", V4L2_CTRL_TYPE_MENU, 0, 2, 1, 0, 0, 0, cfg->trigger_menu},
    };
    g.nctrls = sizeof ctrls / sizeof ctrls[0];
    memcpy(g.ctrls, ctrls, sizeof ctrls);
    pthread_mutex_unlock(&g.mu);
}

uint16_t fake_v4l2_sample(uint32_t seq, uint32_t x, uint32_t y, uint32_t bits)
{
    const uint32_t h = (x * 2654435761u) ^ (y * 40503u) ^ (seq * 2246822519u) ^ ((x + y) >> 3);
    return (uint16_t)((h ^ (h >> 16)) & ((1u << bits) - 1u));
}

void fake_mipi_pack_row(uint32_t bits, const uint16_t *samples, uint32_t width, uint8_t *out)
{
    const uint32_t n = bits == 12 ? 2 : 4, low = bits - 8, group_bytes = n * bits / 8;
    for (uint32_t x0 = 0; x0 < width; x0 += n, out += group_bytes) {
        memset(out, 0, group_bytes);
        for (uint32_t k = 0; k < n; k++) {
            out[k] = (uint8_t)(samples[x0 + k] >> low);
        }
        for (uint32_t k = 0; k < n; k++) {
            for (uint32_t b = 0; b < low; b++) {
                const uint32_t pos = k * low + b;
                if ((samples[x0 + k] >> b) & 1u) {
                    out[n + pos / 8] |= (uint8_t)(1u << (pos % 8));
                }
            }
        }
    }
}

void fake_mipi_unpack_row(uint32_t bits, const uint8_t *in, uint32_t width, uint16_t *samples)
{
    const uint32_t n = bits == 12 ? 2 : 4, low = bits - 8, group_bytes = n * bits / 8;
    for (uint32_t x0 = 0; x0 < width; x0 += n, in += group_bytes) {
        for (uint32_t k = 0; k < n; k++) {
            uint32_t v = (uint32_t)in[k] << low;
            for (uint32_t b = 0; b < low; b++) {
                const uint32_t pos = k * low + b;
                v |= (uint32_t)((in[n + pos / 8] >> (pos % 8)) & 1u) << b;
            }
            samples[x0 + k] = (uint16_t)v;
        }
    }
}

/* Write frame `seq` in the wire format into buffer i (rows up to `rows`). */
static void fill(uint32_t i, uint32_t seq, uint32_t rows)
{
    fc_camera_format f;
    fc_format_lookup(g.fmt.pixelformat, &f);
    uint16_t *row = malloc(g.fmt.width * sizeof *row);
    if (!row) {
        abort();
    }
    for (uint32_t y = 0; y < rows; y++) {
        uint8_t *dst = g.mem[i] + (size_t)y * g.fmt.bytesperline;
        for (uint32_t x = 0; x < g.fmt.width; x++) {
            row[x] = fake_v4l2_sample(seq, x, y, f.bits);
        }
        if (f.packing == FC_PACKING_MIPI) {
            fake_mipi_pack_row(f.bits, row, g.fmt.width, dst);
        } else if (f.bits == 8) {
            for (uint32_t x = 0; x < g.fmt.width; x++) {
                dst[x] = (uint8_t)row[x];
            }
        } else {
            for (uint32_t x = 0; x < g.fmt.width; x++) {
                dst[2 * x] = (uint8_t)(row[x] & 0xff);
                dst[2 * x + 1] = (uint8_t)(row[x] >> 8);
            }
        }
    }
    free(row);
}

static int oldest(int state)
{
    int best = -1;
    for (uint32_t i = 0; i < g.nbufs; i++) {
        if (g.state[i] == state && (best < 0 || g.order[i] < g.order[best])) {
            best = (int)i;
        }
    }
    return best;
}

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* One frame stamped ts_ns; call with g.mu held. */
static void produce_one(int64_t ts_ns)
{
    if (!g.streaming || g.removed) {
        return;
    }
    const uint32_t seq = g.sequence++;
    int i = oldest(BUF_FILLING);
    if (i < 0) {
        i = oldest(BUF_QUEUED);
    }
    if (i < 0) {
        return; /* no buffer: the frame is lost */
    }
    fill((uint32_t)i, seq, g.fmt.height);
    g.state[i] = BUF_DONE;
    g.seq_of[i] = seq;
    g.ts_ns[i] = ts_ns;
    g.order[i] = g.order_counter++;
}

void fake_v4l2_produce(uint32_t n)
{
    pthread_mutex_lock(&g.mu);
    for (uint32_t k = 0; k < n; k++) {
        produce_one(now_ns());
    }
    pthread_mutex_unlock(&g.mu);
}

void fake_v4l2_produce_at(int64_t timestamp_ns)
{
    pthread_mutex_lock(&g.mu);
    produce_one(timestamp_ns);
    pthread_mutex_unlock(&g.mu);
}

void fake_v4l2_skip(uint32_t n)
{
    pthread_mutex_lock(&g.mu);
    g.sequence += n;
    pthread_mutex_unlock(&g.mu);
}

void fake_v4l2_repeat(uint32_t n)
{
    pthread_mutex_lock(&g.mu);
    g.sequence -= n < g.sequence ? n : g.sequence;
    pthread_mutex_unlock(&g.mu);
}

void fake_v4l2_begin_frame(void)
{
    pthread_mutex_lock(&g.mu);
    int i = oldest(BUF_QUEUED);
    if (i >= 0) {
        fill((uint32_t)i, g.sequence, g.fmt.height / 2);
        g.state[i] = BUF_FILLING;
    }
    pthread_mutex_unlock(&g.mu);
}

void fake_v4l2_remove(void)
{
    pthread_mutex_lock(&g.mu);
    g.removed = 1;
    pthread_mutex_unlock(&g.mu);
}

fake_v4l2_state fake_v4l2_get(void)
{
    pthread_mutex_lock(&g.mu);
    fake_v4l2_state s = {.open_fds = g.open_fds,
                         .streaming = g.streaming,
                         .mapped = g.mapped,
                         .buffers = g.nbufs,
                         .sysfs_trigger = g.sysfs_trigger,
                         .sequence = g.sequence};
    for (uint32_t i = 0; i < g.nbufs; i++) {
        s.queued += g.state[i] == BUF_QUEUED || g.state[i] == BUF_FILLING;
        s.done += g.state[i] == BUF_DONE;
    }
    for (size_t i = 0; i < g.nctrls; i++) {
        if (g.ctrls[i].id == V4L2_CID_EXPOSURE_ABSOLUTE && g.ctrls[i].present) {
            s.exposure = g.ctrls[i].value;
        }
        if (g.ctrls[i].id == V4L2_CID_EXPOSURE && g.ctrls[i].present) {
            s.exposure = g.ctrls[i].value;
        }
        if (g.ctrls[i].id == V4L2_CID_ANALOGUE_GAIN) {
            s.gain = g.ctrls[i].value;
        }
        if (g.ctrls[i].id == V4L2_CID_EXPOSURE_AUTO) {
            s.auto_exposure = g.ctrls[i].value;
        }
        if (g.ctrls[i].id == FAKE_V4L2_CID_TRIGGER) {
            s.trigger = g.ctrls[i].value;
        }
    }
    pthread_mutex_unlock(&g.mu);
    return s;
}

/* ---- the system-call table */

static int f_open(const char *path, int flags)
{
    (void)flags;
    pthread_mutex_lock(&g.mu);
    int fd = -1;
    if (strcmp(path, FAKE_V4L2_TRIGGER_PARAM) == 0) {
        fd = SYSFS_FD;
    } else if (strcmp(path, FAKE_V4L2_PATH) != 0 || g.removed) {
        errno = ENOENT;
    } else if (g.cfg.open_errno) {
        errno = g.cfg.open_errno;
    } else {
        g.open_fds++;
        fd = FAKE_FD;
    }
    pthread_mutex_unlock(&g.mu);
    return fd;
}

static int f_close(int fd)
{
    pthread_mutex_lock(&g.mu);
    if (fd == FAKE_FD) {
        g.open_fds--;
        if (g.open_fds == 0) {
            g.streaming = 0;
            free_buffers();
        }
    }
    pthread_mutex_unlock(&g.mu);
    return 0;
}

static ssize_t f_write(int fd, const void *buf, size_t len)
{
    if (fd != SYSFS_FD) {
        errno = EBADF;
        return -1;
    }
    pthread_mutex_lock(&g.mu);
    g.sysfs_trigger = atoi((const char *)buf);
    pthread_mutex_unlock(&g.mu);
    return (ssize_t)len;
}

static fake_ctrl *find_ctrl(uint32_t id)
{
    for (size_t i = 0; i < g.nctrls; i++) {
        if (g.ctrls[i].present && g.ctrls[i].id == id) {
            return &g.ctrls[i];
        }
    }
    return NULL;
}

static int fail(int err)
{
    errno = err;
    return -1;
}

static int has_format(uint32_t fourcc)
{
    for (uint32_t i = 0; i < g.cfg.nformats; i++) {
        if (g.cfg.formats[i] == fourcc) {
            return 1;
        }
    }
    return 0;
}

static int ioctl_ctrl(unsigned long req, void *arg)
{
    switch (req) {
    case VIDIOC_QUERYCTRL: {
        struct v4l2_queryctrl *q = arg;
        fake_ctrl *c = NULL;
        if (q->id & V4L2_CTRL_FLAG_NEXT_CTRL) {
            const uint32_t after = q->id & ~(V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND);
            for (size_t i = 0; i < g.nctrls; i++) {
                if (g.ctrls[i].present && g.ctrls[i].id > after && (!c || g.ctrls[i].id < c->id)) {
                    c = &g.ctrls[i];
                }
            }
        } else {
            c = find_ctrl(q->id);
        }
        if (!c) {
            return fail(EINVAL);
        }
        memset(q, 0, sizeof *q);
        q->id = c->id;
        q->type = c->type;
        strncpy((char *)q->name, c->name, sizeof q->name - 1);
        q->minimum = c->min;
        q->maximum = c->max;
        q->step = c->step;
        q->default_value = c->def;
        return 0;
    }
    case VIDIOC_QUERYMENU: {
        struct v4l2_querymenu *m = arg;
        if (m->id != FAKE_V4L2_CID_TRIGGER || !find_ctrl(m->id) || m->index > 2) {
            return fail(EINVAL);
        }
        strncpy((char *)m->name, k_trigger_menu[m->index], sizeof m->name - 1);
        return 0;
    }
    case VIDIOC_G_CTRL:
    case VIDIOC_S_CTRL: {
        struct v4l2_control *c = arg;
        fake_ctrl *fc = find_ctrl(c->id);
        if (!fc || fc->type == V4L2_CTRL_TYPE_INTEGER64) {
            return fail(EINVAL);
        }
        if (req == VIDIOC_G_CTRL) {
            c->value = fc->value;
            return 0;
        }
        if (fc->id == V4L2_CID_HBLANK) {
            return fail(EACCES); /* read-only */
        }
        if (c->value < fc->min || c->value > fc->max) {
            return fail(ERANGE);
        }
        if (fc->id == FAKE_V4L2_CID_TRIGGER && g.streaming) {
            return fail(EBUSY);
        }
        fc->value = c->value;
        return 0;
    }
    case VIDIOC_G_EXT_CTRLS: {
        struct v4l2_ext_controls *cs = arg;
        for (uint32_t i = 0; i < cs->count; i++) {
            fake_ctrl *fc = find_ctrl(cs->controls[i].id);
            if (!fc) {
                return fail(EINVAL);
            }
            if (fc->type == V4L2_CTRL_TYPE_INTEGER64) {
                cs->controls[i].value64 = fc->value64;
            } else {
                cs->controls[i].value = fc->value;
            }
        }
        return 0;
    }
    }
    return fail(ENOTTY);
}

static int ioctl_format(unsigned long req, void *arg)
{
    switch (req) {
    case VIDIOC_ENUM_FMT: {
        struct v4l2_fmtdesc *d = arg;
        if (d->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || d->index >= g.cfg.nformats) {
            return fail(EINVAL);
        }
        d->pixelformat = g.cfg.formats[d->index];
        return 0;
    }
    case VIDIOC_ENUM_FRAMESIZES: {
        struct v4l2_frmsizeenum *fs = arg;
        if (!has_format(fs->pixel_format) || fs->index > 1) {
            return fail(EINVAL);
        }
        fs->type = V4L2_FRMSIZE_TYPE_DISCRETE;
        fs->discrete.width = g.cfg.width >> fs->index;
        fs->discrete.height = g.cfg.height >> fs->index;
        return 0;
    }
    case VIDIOC_G_FMT:
    case VIDIOC_S_FMT: {
        struct v4l2_format *f = arg;
        if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) {
            return fail(EINVAL);
        }
        if (req == VIDIOC_S_FMT) {
            if (g.nbufs > 0) {
                return fail(EBUSY);
            }
            /* Like a driver: an unknown format becomes the first one, an unknown size the full size. */
            const uint32_t fourcc = has_format(f->fmt.pix.pixelformat) ? f->fmt.pix.pixelformat : g.cfg.formats[0];
            const int half = f->fmt.pix.width == g.cfg.width / 2 && f->fmt.pix.height == g.cfg.height / 2;
            set_format(fourcc, half ? g.cfg.width / 2 : g.cfg.width, half ? g.cfg.height / 2 : g.cfg.height);
        }
        f->fmt.pix = g.fmt;
        return 0;
    }
    }
    return fail(ENOTTY);
}

static int ioctl_buffers(unsigned long req, void *arg)
{
    switch (req) {
    case VIDIOC_REQBUFS: {
        struct v4l2_requestbuffers *rb = arg;
        if (rb->memory != V4L2_MEMORY_MMAP) {
            return fail(EINVAL);
        }
        if (g.streaming || g.mapped) {
            return fail(EBUSY);
        }
        free_buffers();
        g.nbufs = rb->count > MAX_BUFS ? MAX_BUFS : rb->count;
        g.length = g.fmt.sizeimage;
        for (uint32_t i = 0; i < g.nbufs; i++) {
            g.mem[i] = calloc(1, g.length);
            if (!g.mem[i]) {
                abort();
            }
            g.state[i] = BUF_USER;
        }
        rb->count = g.nbufs;
        return 0;
    }
    case VIDIOC_QUERYBUF:
    case VIDIOC_QBUF: {
        struct v4l2_buffer *b = arg;
        if (b->index >= g.nbufs) {
            return fail(EINVAL);
        }
        if (req == VIDIOC_QBUF) {
            if (g.state[b->index] != BUF_USER) {
                return fail(EINVAL);
            }
            g.state[b->index] = BUF_QUEUED;
            g.order[b->index] = g.order_counter++;
        }
        b->length = (uint32_t)g.length;
        b->m.offset = b->index * BUF_STRIDE_OFFSET;
        return 0;
    }
    case VIDIOC_DQBUF: {
        struct v4l2_buffer *b = arg;
        if (!g.streaming) {
            return fail(EINVAL);
        }
        const int i = oldest(BUF_DONE);
        if (i < 0) {
            return fail(EAGAIN);
        }
        g.state[i] = BUF_USER;
        memset(b, 0, sizeof *b);
        b->index = (uint32_t)i;
        b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        b->memory = V4L2_MEMORY_MMAP;
        b->bytesused = g.fmt.sizeimage;
        b->flags = g.cfg.untyped_stamps ? 0 : V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
        b->sequence = g.seq_of[i];
        b->timestamp.tv_sec = g.ts_ns[i] / 1000000000;
        b->timestamp.tv_usec = (g.ts_ns[i] % 1000000000) / 1000;
        b->field = V4L2_FIELD_NONE;
        return 0;
    }
    case VIDIOC_STREAMON:
        if (g.nbufs == 0) {
            return fail(EINVAL);
        }
        g.streaming = 1;
        g.sequence = 0;
        return 0;
    case VIDIOC_STREAMOFF:
        g.streaming = 0;
        for (uint32_t i = 0; i < g.nbufs; i++) {
            g.state[i] = BUF_USER; /* a frame being filled is discarded */
        }
        return 0;
    }
    return fail(ENOTTY);
}

static int f_ioctl(int fd, unsigned long req, void *arg)
{
    if (fd != FAKE_FD) {
        return fail(EBADF);
    }
    pthread_mutex_lock(&g.mu);
    int r;
    if (g.removed) {
        r = fail(ENODEV);
    } else if (req == VIDIOC_QUERYCAP) {
        struct v4l2_capability *cap = arg;
        memset(cap, 0, sizeof *cap);
        strcpy((char *)cap->driver, "fake");
        strcpy((char *)cap->card, "Fake raw sensor");
        strcpy((char *)cap->bus_info, "platform:fake");
        cap->device_caps = V4L2_CAP_VIDEO_CAPTURE | (g.cfg.no_streaming ? 0 : V4L2_CAP_STREAMING);
        cap->capabilities = cap->device_caps | V4L2_CAP_DEVICE_CAPS;
        r = 0;
    } else if ((r = ioctl_ctrl(req, arg)) < 0 && errno == ENOTTY && (r = ioctl_format(req, arg)) < 0 &&
               errno == ENOTTY) {
        r = ioctl_buffers(req, arg);
    }
    int err = errno;
    pthread_mutex_unlock(&g.mu);
    errno = err;
    return r;
}

static void *f_mmap(void *addr, size_t len, int prot, int flags, int fd, off_t offset)
{
    (void)addr;
    (void)prot;
    (void)flags;
    pthread_mutex_lock(&g.mu);
    void *p = MAP_FAILED;
    const uint32_t i = (uint32_t)((uint64_t)offset / BUF_STRIDE_OFFSET);
    if (fd != FAKE_FD || g.removed) {
        errno = ENODEV;
    } else if (i >= g.nbufs || len > g.length) {
        errno = EINVAL;
    } else {
        p = g.mem[i];
        g.mapped++;
    }
    pthread_mutex_unlock(&g.mu);
    return p;
}

static int f_munmap(void *addr, size_t len)
{
    (void)addr;
    (void)len;
    pthread_mutex_lock(&g.mu);
    g.mapped--;
    pthread_mutex_unlock(&g.mu);
    return 0;
}

/* The fake's fd is ready per its state; other fds (the backend's eventfd) are asked of the real poll(). */
static int f_poll(struct pollfd *fds, nfds_t nfds, int timeout_ms)
{
    const int64_t deadline = timeout_ms < 0 ? INT64_MAX : now_ns() + (int64_t)timeout_ms * 1000000;
    for (;;) {
        int ready = 0;
        for (nfds_t k = 0; k < nfds; k++) {
            fds[k].revents = 0;
            if (fds[k].fd == FAKE_FD) {
                pthread_mutex_lock(&g.mu);
                if (g.removed) {
                    fds[k].revents = POLLERR | POLLHUP;
                } else if (oldest(BUF_DONE) >= 0) {
                    fds[k].revents = POLLIN;
                } else if (g.streaming && oldest(BUF_QUEUED) < 0 && oldest(BUF_FILLING) < 0) {
                    fds[k].revents = POLLERR;
                }
                pthread_mutex_unlock(&g.mu);
            } else {
                struct pollfd one = fds[k];
                if (poll(&one, 1, 0) > 0) {
                    fds[k].revents = one.revents;
                }
            }
            ready += fds[k].revents != 0;
        }
        if (ready > 0 || now_ns() >= deadline) {
            return ready;
        }
        const struct timespec pause = {0, 200000};
        nanosleep(&pause, NULL);
    }
}

const fc_v4l2_sys fake_v4l2_sys = {
    .open = f_open,
    .close = f_close,
    .ioctl = f_ioctl,
    .mmap = f_mmap,
    .munmap = f_munmap,
    .poll = f_poll,
    .write = f_write,
};
