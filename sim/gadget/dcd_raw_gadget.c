/* dcd_raw_gadget: the firmware's USB stack on Linux raw_gadget (see dcd_raw_gadget.h).
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE
#include "dcd_raw_gadget.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/usb/ch9.h>
#include <linux/usb/raw_gadget.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include "usb/usbd.h"

#define EP0_MAX     1024u /* longest data stage of this device (the configuration descriptor set is shorter) */
#define WAKE_SIGNAL SIGUSR2

/* A bulk endpoint: the transfer the stack started (ep_xfer) and the session's raw_gadget handle. */
struct rg_ep {
    bool open, busy;
    uint8_t *buf;
    uint16_t len;
    uint32_t seq; /* +1 per started transfer: a completion for an older one is dropped */
    int handle;   /* -1 until enabled in this session */
};

enum rg_worker { W_EP0, W_OUT, W_IN, W_COUNT };

struct raw_gadget {
    char driver[UDC_NAME_LENGTH_MAX], device[UDC_NAME_LENGTH_MAX];
    int wake_fd;
    pthread_mutex_t m; /* guards everything below except the ep0 fields; taken after the simulator's lock */
    pthread_cond_t cv;
    struct fcsim *sim;
    bool want_on, quit;
    uint32_t epoch; /* +1 per connect(false): a disconnect must reach the host even if connect(true) follows */
    uint32_t session_epoch;
    int fd; /* the session's /dev/raw-gadget, -1 when off the bus */
    bool running;
    pthread_t supervisor, worker[W_COUNT];
    volatile bool worker_done[W_COUNT];
    struct rg_ep in, out;
    bool in_stalled, out_stalled;
    char err[256];
    /* EP0, touched only under the simulator's lock (stack calls and the EP0 thread's events) */
    bool ep0_in_busy, ep0_out_busy, ep0_stalled;
    uint8_t *ep0_buf;
    uint16_t ep0_len;
};

static void set_err(struct raw_gadget *rg, const char *what)
{
    snprintf(rg->err, sizeof rg->err, "%s: %s", what, strerror(errno));
    fprintf(stderr, "raw_gadget: %s\n", rg->err);
}

static void wake(struct raw_gadget *rg)
{
    const uint8_t one = 1;
    if (rg->wake_fd >= 0 && write(rg->wake_fd, &one, 1) < 0 && errno != EAGAIN) {
        /* a full pipe already wakes the loop */
    }
}

static struct rg_ep *bulk_ep(struct raw_gadget *rg, uint8_t ep_addr)
{
    if (ep_addr == FCP_USB_EP_IN) {
        return &rg->in;
    }
    if (ep_addr == FCP_USB_EP_OUT) {
        return &rg->out;
    }
    return NULL;
}

/* ------------------------------------------------------------------ dcd operations (simulator lock held) */

static void op_connect(void *ctx, bool on)
{
    struct raw_gadget *rg = ctx;
    pthread_mutex_lock(&rg->m);
    if (!on) {
        rg->epoch++;
    }
    rg->want_on = on;
    pthread_cond_broadcast(&rg->cv);
    pthread_mutex_unlock(&rg->m);
}

static void op_ep_open(void *ctx, uint8_t ep_addr, uint16_t mps)
{
    struct raw_gadget *rg = ctx;
    pthread_mutex_lock(&rg->m);
    struct rg_ep *e = bulk_ep(rg, ep_addr);
    if (e && rg->fd >= 0) {
        if (e->handle < 0) {
            struct usb_endpoint_descriptor d = {.bLength = USB_DT_ENDPOINT_SIZE,
                                                .bDescriptorType = USB_DT_ENDPOINT,
                                                .bEndpointAddress = ep_addr,
                                                .bmAttributes = USB_ENDPOINT_XFER_BULK,
                                                .wMaxPacketSize = mps};
            e->handle = ioctl(rg->fd, USB_RAW_IOCTL_EP_ENABLE, &d);
            if (e->handle < 0) {
                set_err(rg, "USB_RAW_IOCTL_EP_ENABLE");
            }
        }
        e->open = e->handle >= 0;
        e->busy = false;
    }
    pthread_mutex_unlock(&rg->m);
}

/* raw_gadget refuses to disable an endpoint with a transfer queued: the endpoints stay enabled for the session and
 * are closed here only for the stack (pending transfers forgotten). */
static void op_ep_close_all(void *ctx)
{
    struct raw_gadget *rg = ctx;
    pthread_mutex_lock(&rg->m);
    rg->in.open = rg->out.open = false;
    rg->in.busy = rg->out.busy = false;
    rg->in.seq++;
    rg->out.seq++;
    pthread_mutex_unlock(&rg->m);
}

static bool op_ep_xfer(void *ctx, uint8_t ep_addr, uint8_t *buf, uint16_t len)
{
    struct raw_gadget *rg = ctx;
    if (DCD_EP_NUM(ep_addr) == 0u) {
        bool *busy = DCD_EP_IS_IN(ep_addr) ? &rg->ep0_in_busy : &rg->ep0_out_busy;
        if (*busy) {
            return false;
        }
        *busy = true;
        rg->ep0_buf = buf;
        rg->ep0_len = len;
        return true;
    }
    pthread_mutex_lock(&rg->m);
    struct rg_ep *e = bulk_ep(rg, ep_addr);
    bool ok = e && e->open && !e->busy && len <= FCP_USB_BULK_SIZE;
    if (ok) {
        e->busy = true;
        e->buf = buf;
        e->len = len;
        e->seq++;
        pthread_cond_broadcast(&rg->cv);
    }
    pthread_mutex_unlock(&rg->m);
    return ok;
}

static void op_ep_stall(void *ctx, uint8_t ep_addr, bool stall)
{
    struct raw_gadget *rg = ctx;
    if (DCD_EP_NUM(ep_addr) == 0u) {
        if (stall) {
            rg->ep0_stalled = true;
        }
        return;
    }
    pthread_mutex_lock(&rg->m);
    struct rg_ep *e = bulk_ep(rg, ep_addr);
    if (e) {
        *(e == &rg->in ? &rg->in_stalled : &rg->out_stalled) = stall;
        /* With a transfer queued raw_gadget answers EBUSY; the UDC then keeps the halt state it had. */
        if (rg->fd >= 0 && e->handle >= 0 && !e->busy) {
            (void)ioctl(rg->fd, stall ? USB_RAW_IOCTL_EP_SET_HALT : USB_RAW_IOCTL_EP_CLEAR_HALT, e->handle);
        }
    }
    pthread_mutex_unlock(&rg->m);
}

static bool op_ep_stalled(void *ctx, uint8_t ep_addr)
{
    struct raw_gadget *rg = ctx;
    if (DCD_EP_NUM(ep_addr) == 0u) {
        return rg->ep0_stalled;
    }
    pthread_mutex_lock(&rg->m);
    bool st = ep_addr == FCP_USB_EP_IN ? rg->in_stalled : ep_addr == FCP_USB_EP_OUT ? rg->out_stalled : false;
    pthread_mutex_unlock(&rg->m);
    return st;
}

const struct dcd_ops raw_gadget_ops = {
    .connect = op_connect,
    .set_address = NULL, /* the UDC handles SET_ADDRESS */
    .ep_open = op_ep_open,
    .ep_close_all = op_ep_close_all,
    .ep_xfer = op_ep_xfer,
    .ep_stall = op_ep_stall,
    .ep_stalled = op_ep_stalled,
    /* Every stack call already runs under the simulator's lock (fcsim_usb_event or the board's main loop). */
    .lock = dcd_lock_none,
    .unlock = dcd_unlock_none,
};

/* ------------------------------------------------------------------ events into the stack */

struct rg_event {
    struct raw_gadget *rg;
    uint8_t setup[8];
    /* EP0 outcome of a SETUP */
    enum { EP0_NONE, EP0_WRITE, EP0_ACK, EP0_STALL } action;
    uint8_t data[EP0_MAX];
    uint32_t len;
    bool zlp;
    /* bulk completion */
    uint8_t ep;
    uint32_t seq;
};

static void ev_bus_reset(struct usbd *usb, void *arg)
{
    struct rg_event *ev = arg;
    ev->rg->ep0_in_busy = ev->rg->ep0_out_busy = ev->rg->ep0_stalled = false;
    usbd_on_bus_reset(usb);
}

/* A SETUP: the stack answers; its data-stage packets are collected into one raw_gadget EP0 transfer. */
static void ev_setup(struct usbd *usb, void *arg)
{
    struct rg_event *ev = arg;
    struct raw_gadget *rg = ev->rg;
    rg->ep0_in_busy = rg->ep0_out_busy = rg->ep0_stalled = false;
    usbd_on_setup(usb, ev->setup);
    bool device_to_host = (ev->setup[0] & USB_DIR_IN) != 0;
    for (unsigned guard = 0; guard <= EP0_MAX / FCP_USB_EP0_SIZE + 1u; guard++) {
        if (rg->ep0_stalled) {
            ev->action = EP0_STALL;
            return;
        }
        if (rg->ep0_in_busy && device_to_host) {
            uint16_t n = rg->ep0_len;
            if (ev->len + n > sizeof ev->data) {
                break;
            }
            memcpy(ev->data + ev->len, rg->ep0_buf, n);
            ev->len += n;
            ev->zlp = n == 0u;
            rg->ep0_in_busy = false;
            usbd_on_xfer_done(usb, USB_DIR_IN, n);
            continue;
        }
        if (rg->ep0_in_busy) { /* the zero-length status packet of a request without data stage */
            ev->action = EP0_ACK;
            return;
        }
        if (rg->ep0_out_busy && device_to_host) { /* data stage complete; the stack waits for the status stage */
            ev->action = EP0_WRITE;
            return;
        }
        break;
    }
    ev->action = EP0_STALL;
}

/* The status stage of the request handled by ev_setup completed. */
static void ev_status_done(struct usbd *usb, void *arg)
{
    struct rg_event *ev = arg;
    struct raw_gadget *rg = ev->rg;
    uint8_t ep = ev->action == EP0_ACK ? USB_DIR_IN : 0u;
    bool *busy = ep ? &rg->ep0_in_busy : &rg->ep0_out_busy;
    if (!*busy) {
        return;
    }
    *busy = false;
    usbd_on_xfer_done(usb, ep, 0u);
}

static void ev_bulk_done(struct usbd *usb, void *arg)
{
    struct rg_event *ev = arg;
    struct raw_gadget *rg = ev->rg;
    pthread_mutex_lock(&rg->m);
    struct rg_ep *e = bulk_ep(rg, ev->ep);
    bool current = e && e->busy && e->seq == ev->seq;
    if (current) {
        if (ev->ep == FCP_USB_EP_OUT) {
            memcpy(e->buf, ev->data, ev->len < e->len ? ev->len : e->len);
        }
        e->busy = false;
    }
    pthread_mutex_unlock(&rg->m);
    if (current) {
        usbd_on_xfer_done(usb, ev->ep, (uint16_t)ev->len);
    }
}

static void post(struct raw_gadget *rg, void (*fn)(struct usbd *, void *), struct rg_event *ev)
{
    (void)fcsim_usb_event(rg->sim, fn, ev);
    wake(rg);
}

/* ------------------------------------------------------------------ session threads */

struct rg_io {
    struct usb_raw_ep_io io;
    uint8_t data[EP0_MAX];
};

static bool still_running(struct raw_gadget *rg)
{
    pthread_mutex_lock(&rg->m);
    bool r = rg->running;
    pthread_mutex_unlock(&rg->m);
    return r;
}

static void *ep0_thread(void *arg)
{
    struct raw_gadget *rg = arg;
    int fd = rg->fd;
    static __thread struct rg_event ev;
    static __thread struct rg_io io;
    while (still_running(rg)) {
        struct {
            struct usb_raw_event e;
            uint8_t setup[8];
        } fetched = {.e = {.length = 8}};
        if (ioctl(fd, USB_RAW_IOCTL_EVENT_FETCH, &fetched) < 0) {
            if (errno != EINTR) {
                usleep(1000);
            }
            continue;
        }
        if (fetched.e.type != USB_RAW_EVENT_CONTROL) {
            continue;
        }
        memset(&ev, 0, sizeof ev);
        ev.rg = rg;
        memcpy(ev.setup, fetched.setup, sizeof ev.setup);
        post(rg, ev_setup, &ev);
        int rc = 0;
        if (ev.action == EP0_WRITE) {
            io.io = (struct usb_raw_ep_io){.ep = 0, .flags = ev.zlp ? USB_RAW_IO_FLAGS_ZERO : 0, .length = ev.len};
            memcpy(io.data, ev.data, ev.len);
            rc = ioctl(fd, USB_RAW_IOCTL_EP0_WRITE, &io);
        } else if (ev.action == EP0_ACK) {
            /* SET_CONFIGURATION: tell the UDC the configured state before acknowledging (as gadget drivers do). */
            if (ev.setup[0] == 0x00 && ev.setup[1] == USB_REQ_SET_CONFIGURATION && ev.setup[2] != 0) {
                (void)ioctl(fd, USB_RAW_IOCTL_CONFIGURE, 0);
            }
            io.io = (struct usb_raw_ep_io){.ep = 0, .flags = 0, .length = 0};
            rc = ioctl(fd, USB_RAW_IOCTL_EP0_READ, &io);
        } else {
            rc = ioctl(fd, USB_RAW_IOCTL_EP0_STALL, 0);
            continue;
        }
        if (rc >= 0) {
            post(rg, ev_status_done, &ev);
        }
    }
    rg->worker_done[W_EP0] = true;
    return NULL;
}

/* One bulk direction: wait for the stack's transfer, do it with a blocking raw_gadget call, report it. */
static void bulk_loop(struct raw_gadget *rg, struct rg_ep *e, uint8_t ep_addr)
{
    static __thread struct rg_event ev;
    static __thread struct rg_io io;
    int fd = rg->fd;
    pthread_mutex_lock(&rg->m);
    while (rg->running) {
        if (!(e->open && e->busy)) {
            pthread_cond_wait(&rg->cv, &rg->m);
            continue;
        }
        uint32_t seq = e->seq;
        uint16_t len = e->len;
        io.io = (struct usb_raw_ep_io){.ep = (uint16_t)e->handle, .flags = 0, .length = len};
        bool in = ep_addr == FCP_USB_EP_IN;
        if (in) {
            memcpy(io.data, e->buf, len);
        }
        pthread_mutex_unlock(&rg->m);
        int rc = ioctl(fd, in ? USB_RAW_IOCTL_EP_WRITE : USB_RAW_IOCTL_EP_READ, &io);
        if (rc >= 0) {
            memset(&ev, 0, sizeof ev);
            ev.rg = rg;
            ev.ep = ep_addr;
            ev.seq = seq;
            ev.len = (uint32_t)rc;
            if (!in) {
                memcpy(ev.data, io.data, (size_t)rc < sizeof ev.data ? (size_t)rc : sizeof ev.data);
            }
            post(rg, ev_bulk_done, &ev);
        } else if (errno != EINTR) {
            usleep(1000); /* the UDC went away or reset: the session ends or the stack restarts the transfer */
        }
        pthread_mutex_lock(&rg->m);
    }
    pthread_mutex_unlock(&rg->m);
}

static void *out_thread(void *arg)
{
    struct raw_gadget *rg = arg;
    bulk_loop(rg, &rg->out, FCP_USB_EP_OUT);
    rg->worker_done[W_OUT] = true;
    return NULL;
}

static void *in_thread(void *arg)
{
    struct raw_gadget *rg = arg;
    bulk_loop(rg, &rg->in, FCP_USB_EP_IN);
    rg->worker_done[W_IN] = true;
    return NULL;
}

static void on_wake_signal(int sig)
{
    (void)sig;
}

/* Open, bind to the UDC, run: the host sees the device arrive. */
static bool start_session(struct raw_gadget *rg)
{
    int fd = open("/dev/raw-gadget", O_RDWR);
    if (fd < 0) {
        set_err(rg, "open /dev/raw-gadget (is the raw_gadget module loaded?)");
        return false;
    }
    struct usb_raw_init init = {.speed = USB_SPEED_FULL};
    memcpy(init.driver_name, rg->driver, sizeof init.driver_name);
    memcpy(init.device_name, rg->device, sizeof init.device_name);
    if (ioctl(fd, USB_RAW_IOCTL_INIT, &init) < 0 || ioctl(fd, USB_RAW_IOCTL_RUN, 0) < 0) {
        set_err(rg, "raw_gadget INIT/RUN (is a UDC such as dummy_hcd loaded?)");
        close(fd);
        return false;
    }
    pthread_mutex_lock(&rg->m);
    rg->fd = fd;
    rg->running = true;
    rg->session_epoch = rg->epoch;
    rg->in = rg->out = (struct rg_ep){.handle = -1};
    rg->in_stalled = rg->out_stalled = false;
    pthread_mutex_unlock(&rg->m);
    struct rg_event ev = {.rg = rg};
    post(rg, ev_bus_reset, &ev);
    void *(*fns[W_COUNT])(void *) = {ep0_thread, out_thread, in_thread};
    for (int w = 0; w < W_COUNT; w++) {
        rg->worker_done[w] = false;
        if (pthread_create(&rg->worker[w], NULL, fns[w], rg) != 0) {
            abort();
        }
    }
    return true;
}

/* Stop the threads (interrupting their blocking ioctls) and close: the host sees the device leave. */
static void stop_session(struct raw_gadget *rg)
{
    pthread_mutex_lock(&rg->m);
    rg->running = false;
    pthread_cond_broadcast(&rg->cv);
    pthread_mutex_unlock(&rg->m);
    for (int w = 0; w < W_COUNT; w++) {
        while (!rg->worker_done[w]) {
            pthread_kill(rg->worker[w], WAKE_SIGNAL);
            usleep(2000);
        }
        pthread_join(rg->worker[w], NULL);
    }
    pthread_mutex_lock(&rg->m);
    close(rg->fd);
    rg->fd = -1;
    pthread_mutex_unlock(&rg->m);
}

static void *supervisor(void *arg)
{
    struct raw_gadget *rg = arg;
    pthread_mutex_lock(&rg->m);
    bool failed = false; /* a session that could not start is not retried until the board reconnects */
    uint32_t failed_epoch = 0;
    for (;;) {
        bool on = rg->fd >= 0;
        if (on && (rg->quit || !rg->want_on || rg->session_epoch != rg->epoch)) {
            pthread_mutex_unlock(&rg->m);
            stop_session(rg);
            pthread_mutex_lock(&rg->m);
            continue;
        }
        if (rg->quit) {
            break;
        }
        if (!on && rg->want_on && rg->sim && !(failed && failed_epoch == rg->epoch)) {
            pthread_mutex_unlock(&rg->m);
            failed = !start_session(rg);
            pthread_mutex_lock(&rg->m);
            failed_epoch = rg->epoch;
            continue;
        }
        pthread_cond_wait(&rg->cv, &rg->m);
    }
    pthread_mutex_unlock(&rg->m);
    return NULL;
}

struct raw_gadget *raw_gadget_new(const char *driver, const char *device, int wake_fd)
{
    struct raw_gadget *rg = calloc(1, sizeof *rg);
    if (!rg) {
        return NULL;
    }
    snprintf(rg->driver, sizeof rg->driver, "%s", driver);
    snprintf(rg->device, sizeof rg->device, "%s", device);
    rg->wake_fd = wake_fd;
    rg->fd = -1;
    rg->in = rg->out = (struct rg_ep){.handle = -1};
    pthread_mutex_init(&rg->m, NULL);
    pthread_cond_init(&rg->cv, NULL);
    /* No SA_RESTART: the signal makes a blocking raw_gadget ioctl return EINTR. */
    struct sigaction sa = {.sa_handler = on_wake_signal};
    sigemptyset(&sa.sa_mask);
    sigaction(WAKE_SIGNAL, &sa, NULL);
    if (pthread_create(&rg->supervisor, NULL, supervisor, rg) != 0) {
        free(rg);
        return NULL;
    }
    return rg;
}

void raw_gadget_bind(struct raw_gadget *rg, struct fcsim *sim)
{
    pthread_mutex_lock(&rg->m);
    rg->sim = sim;
    pthread_cond_broadcast(&rg->cv);
    pthread_mutex_unlock(&rg->m);
}

const char *raw_gadget_error(struct raw_gadget *rg)
{
    return rg->err;
}

void raw_gadget_free(struct raw_gadget *rg)
{
    if (!rg) {
        return;
    }
    pthread_mutex_lock(&rg->m);
    rg->quit = true;
    pthread_cond_broadcast(&rg->cv);
    pthread_mutex_unlock(&rg->m);
    pthread_join(rg->supervisor, NULL);
    pthread_cond_destroy(&rg->cv);
    pthread_mutex_destroy(&rg->m);
    free(rg);
}
