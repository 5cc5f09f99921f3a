/* sim_dcd: the in-process host controller under the firmware's USB stack (see sim_dcd.h).
 * SPDX-License-Identifier: MIT */
#include "sim_dcd.h"

#include <string.h>

#define SIM_ADDRESS 1u  /* the address the host assigns */
#define EP0_GUARD   64u /* more data-stage packets than any reply of this device needs */

static struct sim_dcd_ep *ep_of(struct sim_dcd *d, uint8_t ep_addr)
{
    uint8_t n = DCD_EP_NUM(ep_addr);
    if (n > 1u) {
        return NULL;
    }
    return DCD_EP_IS_IN(ep_addr) ? &d->in[n] : &d->out[n];
}

static void set_address(void *ctx, uint8_t addr)
{
    (void)ctx;
    (void)addr;
}

static void ep_open(void *ctx, uint8_t ep_addr, uint16_t mps)
{
    struct sim_dcd_ep *e = ep_of(ctx, ep_addr);
    (void)mps;
    if (e) {
        *e = (struct sim_dcd_ep){.open = true};
    }
}

static void ep_close_all(void *ctx)
{
    struct sim_dcd *d = ctx;
    memset(&d->in[1], 0, sizeof d->in[1]);
    memset(&d->out[1], 0, sizeof d->out[1]);
}

static bool ep_xfer(void *ctx, uint8_t ep_addr, uint8_t *buf, uint16_t len)
{
    struct sim_dcd_ep *e = ep_of(ctx, ep_addr);
    if (!e || !e->open || e->busy || len > FCSIM_PACKET_SIZE) {
        return false;
    }
    e->busy = true;
    e->buf = buf;
    e->len = len;
    return true;
}

static void ep_stall(void *ctx, uint8_t ep_addr, bool stall)
{
    struct sim_dcd_ep *e = ep_of(ctx, ep_addr);
    if (!e) {
        return;
    }
    e->stalled = stall;
    if (DCD_EP_NUM(ep_addr) == 0u && stall) {
        e->busy = false; /* a refused request: nothing more on EP0 */
    }
}

static bool ep_stalled(void *ctx, uint8_t ep_addr)
{
    struct sim_dcd_ep *e = ep_of(ctx, ep_addr);
    return e && e->stalled;
}

static void connect(void *ctx, bool on)
{
    if (on) {
        sim_dcd_attach(ctx);
    } else {
        sim_dcd_detach(ctx);
    }
}

const struct dcd_ops sim_dcd_ops = {
    .connect = connect,
    .set_address = set_address,
    .ep_open = ep_open,
    .ep_close_all = ep_close_all,
    .ep_xfer = ep_xfer,
    .ep_stall = ep_stall,
    .ep_stalled = ep_stalled,
    /* The simulator runs the firmware only inside its own locked calls: no controller event interrupts them. */
    .lock = dcd_lock_none,
    .unlock = dcd_unlock_none,
};

void sim_dcd_init(struct sim_dcd *d, struct usbd *dev)
{
    memset(d, 0, sizeof *d);
    d->dev = dev;
}

static void bus_reset(struct sim_dcd *d)
{
    memset(d->in, 0, sizeof d->in);
    memset(d->out, 0, sizeof d->out);
    d->in[0].open = d->out[0].open = true;
    byte_fifo_clear(&d->out_pending);
    usbd_on_bus_reset(d->dev);
}

/* Plays one control transfer: SETUP, every IN data packet, then the status stage. */
static int control(struct sim_dcd *d, const struct fcsim_setup *s, uint8_t *data)
{
    const uint8_t setup[8] = {s->bmRequestType,    s->bRequest,
                              (uint8_t)s->wValue,  (uint8_t)(s->wValue >> 8),
                              (uint8_t)s->wIndex,  (uint8_t)(s->wIndex >> 8),
                              (uint8_t)s->wLength, (uint8_t)(s->wLength >> 8)};
    /* A SETUP clears an EP0 stall and any EP0 transfer still pending (USB 2.0 §8.5.3.4). */
    d->in[0].stalled = d->out[0].stalled = false;
    d->in[0].busy = d->out[0].busy = false;
    usbd_on_setup(d->dev, setup);
    bool device_to_host = (s->bmRequestType & 0x80u) != 0u;
    size_t got = 0;
    for (unsigned guard = 0; guard < EP0_GUARD; guard++) {
        if (d->in[0].stalled || d->out[0].stalled) {
            return FC_ERR_STALL;
        }
        if (d->in[0].busy) {
            uint16_t n = d->in[0].len;
            d->in[0].busy = false;
            if (!device_to_host) { /* the zero-length status packet of a request without data stage */
                usbd_on_xfer_done(d->dev, DCD_EP_IN, 0u);
                return s->wLength;
            }
            if (got + n > s->wLength) {
                return FC_ERR_STALL; /* babble: the device sent more than asked */
            }
            memcpy(data + got, d->in[0].buf, n);
            got += n;
            usbd_on_xfer_done(d->dev, DCD_EP_IN, n);
            continue;
        }
        if (d->out[0].busy && device_to_host) { /* data stage over: the host's zero-length status packet */
            d->out[0].busy = false;
            usbd_on_xfer_done(d->dev, 0x00u, 0u);
            return (int)got;
        }
        break;
    }
    return FC_ERR_STALL; /* the device neither answered nor refused: the host times out */
}

int sim_dcd_control(struct sim_dcd *d, const struct fcsim_setup *s, uint8_t *data)
{
    if (!d->attached) {
        return FC_ERR_NO_DEVICE;
    }
    return control(d, s, data);
}

void sim_dcd_attach(struct sim_dcd *d)
{
    d->attached = true;
    bus_reset(d);
    (void)control(d, &(struct fcsim_setup){0x00u, 5u, SIM_ADDRESS, 0u, 0u}, NULL);
    (void)control(d, &(struct fcsim_setup){0x00u, 9u, 1u, 0u, 0u}, NULL);
}

void sim_dcd_detach(struct sim_dcd *d)
{
    if (!d->attached) {
        return;
    }
    d->attached = false;
    bus_reset(d);
}

bool sim_dcd_out_halted(const struct sim_dcd *d)
{
    return d->out[1].stalled;
}

void sim_dcd_pump_out(struct sim_dcd *d)
{
    struct sim_dcd_ep *e = &d->out[1];
    while (d->attached && d->out_pending.n > 0 && e->busy && !e->stalled) {
        size_t n = d->out_pending.n < e->len ? d->out_pending.n : e->len;
        n = byte_fifo_peek(&d->out_pending, e->buf, n);
        byte_fifo_drop(&d->out_pending, n);
        e->busy = false;
        usbd_on_xfer_done(d->dev, FCP_USB_EP_OUT, (uint16_t)n);
    }
}

bool sim_dcd_in_pending(const struct sim_dcd *d)
{
    return d->in[1].busy;
}

int sim_dcd_bulk_in(struct sim_dcd *d, uint8_t *buf, size_t cap)
{
    struct sim_dcd_ep *e = &d->in[1];
    if (!d->attached || d->dev->configuration == 0) {
        return FC_ERR_NO_DEVICE;
    }
    if (e->stalled) {
        return FC_ERR_STALL;
    }
    if (!e->busy) {
        return FC_ERR_AGAIN;
    }
    size_t got = 0;
    while (e->busy) {
        uint16_t n = e->len;
        if (n > cap - got) {
            return got == 0 ? FC_ERR_CAPACITY : (int)got; /* the packet waits for the next read */
        }
        memcpy(buf + got, e->buf, n);
        got += n;
        e->busy = false;
        usbd_on_xfer_done(d->dev, FCP_USB_EP_IN, n); /* the device queues its next packet, if any */
        if (n < FCSIM_PACKET_SIZE || got == cap) {
            break; /* a short (or zero-length) packet ends the transfer */
        }
    }
    return (int)got;
}
