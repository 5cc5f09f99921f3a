/* Fake dcd and a scripted USB host for the port's USB stack tests (see fake_dcd.h). */
/* SPDX-License-Identifier: MIT */
#include "fake_dcd.h"

#include <string.h>

struct fake_ep fake_in[4], fake_out[4];
uint8_t fake_address;

static struct fake_ep *ep_of(uint8_t ep_addr)
{
    return DCD_EP_IS_IN(ep_addr) ? &fake_in[DCD_EP_NUM(ep_addr) & 3u] : &fake_out[DCD_EP_NUM(ep_addr) & 3u];
}

void fake_dcd_reset(void)
{
    memset(fake_in, 0, sizeof fake_in);
    memset(fake_out, 0, sizeof fake_out);
    fake_in[0].open = fake_out[0].open = true;
    fake_in[0].mps = fake_out[0].mps = 64u;
    fake_address = 0u;
}

static void connect(void *ctx, bool on)
{
    (void)ctx;
    (void)on;
}

static void set_address(void *ctx, uint8_t addr)
{
    (void)ctx;
    fake_address = addr;
}

static void ep_open(void *ctx, uint8_t ep_addr, uint16_t mps)
{
    (void)ctx;
    struct fake_ep *e = ep_of(ep_addr);
    *e = (struct fake_ep){.open = true, .mps = mps};
}

static void ep_close_all(void *ctx)
{
    (void)ctx;
    for (unsigned n = 1; n < 4u; n++) {
        memset(&fake_in[n], 0, sizeof fake_in[n]);
        memset(&fake_out[n], 0, sizeof fake_out[n]);
    }
}

static bool ep_xfer(void *ctx, uint8_t ep_addr, uint8_t *buf, uint16_t len)
{
    (void)ctx;
    struct fake_ep *e = ep_of(ep_addr);
    if (e->busy || !e->open || (DCD_EP_IS_IN(ep_addr) && len > e->mps)) {
        return false;
    }
    e->busy = true;
    e->buf = buf;
    e->len = len;
    e->xfers++;
    return true;
}

static void ep_stall(void *ctx, uint8_t ep_addr, bool stall)
{
    (void)ctx;
    struct fake_ep *e = ep_of(ep_addr);
    e->stalled = stall;
    if (stall) {
        e->busy = false;
    }
}

static bool ep_stalled(void *ctx, uint8_t ep_addr)
{
    (void)ctx;
    return ep_of(ep_addr)->stalled;
}

const struct dcd_ops fake_dcd_ops = {
    .connect = connect,
    .set_address = set_address,
    .ep_open = ep_open,
    .ep_close_all = ep_close_all,
    .ep_xfer = ep_xfer,
    .ep_stall = ep_stall,
    .ep_stalled = ep_stalled,
    .lock = dcd_lock_none,
    .unlock = dcd_unlock_none,
};

struct ctrl_result drain_ep0(struct usbd *dev)
{
    struct ctrl_result r;
    memset(&r, 0, sizeof r);
    for (unsigned guard = 0; guard < 64u; guard++) {
        if (fake_in[0].stalled || fake_out[0].stalled) {
            r.stalled = true;
            break;
        }
        if (fake_in[0].busy) {
            uint16_t n = fake_in[0].len;
            fake_in[0].busy = false;
            if (dev->ep0 == USBD_EP0_STATUS_IN) {
                r.acked = true;
                usbd_on_xfer_done(dev, 0x80u, 0u);
                break;
            }
            if (r.len + n <= sizeof r.data) {
                memcpy(r.data + r.len, fake_in[0].buf, n);
            }
            r.len += n;
            r.packets++;
            r.zlp = n == 0u;
            usbd_on_xfer_done(dev, 0x80u, n);
            continue;
        }
        if (fake_out[0].busy && dev->ep0 == USBD_EP0_STATUS_OUT) {
            fake_out[0].busy = false; /* the host's zero-length status packet */
            usbd_on_xfer_done(dev, 0x00u, 0u);
        }
        break;
    }
    return r;
}

void host_setup(struct usbd *dev, const uint8_t setup[8])
{
    /* A SETUP always clears an EP0 stall and any pending EP0 transfer in the controller (USB 2.0 §8.5.3.4). */
    fake_in[0].stalled = fake_out[0].stalled = false;
    fake_in[0].busy = fake_out[0].busy = false;
    usbd_on_setup(dev, setup);
}

struct ctrl_result control(struct usbd *dev, uint8_t rt, uint8_t req, uint16_t value, uint16_t index, uint16_t length)
{
    const uint8_t setup[8] = {rt,
                              req,
                              (uint8_t)value,
                              (uint8_t)(value >> 8),
                              (uint8_t)index,
                              (uint8_t)(index >> 8),
                              (uint8_t)length,
                              (uint8_t)(length >> 8)};
    host_setup(dev, setup);
    return drain_ep0(dev);
}

bool host_bulk_out(struct usbd *dev, const uint8_t *data, uint16_t n)
{
    if (!fake_out[1].busy || n > fake_out[1].len) {
        return false;
    }
    memcpy(fake_out[1].buf, data, n);
    fake_out[1].busy = false;
    usbd_on_xfer_done(dev, 0x01u, n);
    return true;
}

int host_bulk_in(struct usbd *dev, uint8_t *out)
{
    if (!fake_in[1].busy) {
        return -1;
    }
    uint16_t n = fake_in[1].len;
    memcpy(out, fake_in[1].buf, n);
    fake_in[1].busy = false;
    usbd_on_xfer_done(dev, 0x81u, n);
    return n;
}

void enumerate(struct usbd *dev)
{
    fake_dcd_reset();
    usbd_on_bus_reset(dev);
    (void)control(dev, 0x00u, 5u, 7u, 0u, 0u);
    (void)control(dev, 0x00u, 9u, 1u, 0u, 0u);
}
