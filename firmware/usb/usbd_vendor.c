/* Vendor bulk interface: bulk OUT bytes go to the application (the core's link_rx), the bulk IN queue is filled
   by the main loop (the core's link_tx) and drained packet by packet from the USB interrupt. */
/* SPDX-License-Identifier: MIT */
#include "usbd.h"

#include <string.h>

_Static_assert((USBD_TX_RING & (USBD_TX_RING - 1u)) == 0u, "TX ring size must be a power of two");

/* Arms bulk OUT for the next packet. Interrupt context (or with the USB interrupt masked). */
static void rx_arm(struct usbd *dev)
{
    dev->rx_len = 0u;
    dev->rx_off = 0u;
    dev->rx_armed = dev->dcd->ep_xfer(dev->dcd_ctx, FCP_USB_EP_OUT, dev->rx_buf, FCP_USB_BULK_SIZE);
}

/* Offers the unread part of rx_buf to the application; re-arms when all of it was taken. */
static void rx_deliver(struct usbd *dev)
{
    if (dev->rx_off < dev->rx_len && dev->app.rx != NULL) {
        size_t took = dev->app.rx(dev->app.ctx, dev->rx_buf + dev->rx_off, (size_t)(dev->rx_len - dev->rx_off));
        if (took > (size_t)(dev->rx_len - dev->rx_off)) {
            took = (size_t)(dev->rx_len - dev->rx_off);
        }
        dev->rx_off = (uint16_t)(dev->rx_off + took);
    }
    if (dev->rx_off >= dev->rx_len) {
        rx_arm(dev);
    }
}

/* Starts the next bulk IN packet if the endpoint is idle. Interrupt context (or USB interrupt masked). */
static void tx_kick(struct usbd *dev)
{
    if (dev->tx_busy || dev->configuration == 0u) {
        return;
    }
    uint32_t tail = dev->tx_tail;
    uint32_t avail = dev->tx_head - tail;
    uint16_t n = avail > FCP_USB_BULK_SIZE ? (uint16_t)FCP_USB_BULK_SIZE : (uint16_t)avail;
    if (n == 0u && !dev->tx_zlp_due) {
        return;
    }
    for (uint16_t i = 0; i < n; i++) {
        dev->tx_pkt[i] = dev->tx_ring[(tail + i) & (USBD_TX_RING - 1u)];
    }
    if (!dev->dcd->ep_xfer(dev->dcd_ctx, FCP_USB_EP_IN, dev->tx_pkt, n)) {
        return;
    }
    dev->tx_busy = true;
    dev->tx_inflight = n;
    dev->tx_zlp_due = false;
}

void usbd_vendor_open(struct usbd *dev)
{
    dev->dcd->ep_open(dev->dcd_ctx, FCP_USB_EP_OUT, FCP_USB_BULK_SIZE);
    dev->dcd->ep_open(dev->dcd_ctx, FCP_USB_EP_IN, FCP_USB_BULK_SIZE);
    dev->tx_busy = false;
    dev->tx_inflight = 0u;
    dev->tx_zlp_due = false;
    rx_arm(dev);
    tx_kick(dev);
}

void usbd_vendor_close(struct usbd *dev)
{
    dev->rx_armed = false;
    dev->rx_len = 0u;
    dev->rx_off = 0u;
    dev->tx_busy = false;
    dev->tx_inflight = 0u;
    dev->tx_zlp_due = false;
    dev->tx_tail = dev->tx_head; /* drop what the host can no longer read */
}

void usbd_vendor_xfer_done(struct usbd *dev, uint8_t ep_addr, uint16_t len)
{
    if (ep_addr == FCP_USB_EP_OUT) {
        dev->rx_armed = false;
        dev->rx_len = len > FCP_USB_BULK_SIZE ? (uint16_t)FCP_USB_BULK_SIZE : len;
        dev->rx_off = 0u;
        rx_deliver(dev);
    } else if (ep_addr == FCP_USB_EP_IN) {
        uint16_t sent = dev->tx_inflight;
        dev->tx_tail = dev->tx_tail + sent;
        dev->tx_busy = false;
        dev->tx_inflight = 0u;
        /* A full packet with nothing behind it needs a ZLP so the host's read completes (USB 2.0 §5.8.3). */
        dev->tx_zlp_due = sent == FCP_USB_BULK_SIZE && dev->tx_head == dev->tx_tail;
        tx_kick(dev);
    }
}

size_t usbd_vendor_write(struct usbd *dev, const uint8_t *data, size_t n)
{
    uint32_t st = dev->dcd->lock(dev->dcd_ctx);
    size_t took = 0u;
    if (dev->configuration != 0u) {
        uint32_t head = dev->tx_head;
        size_t room = USBD_TX_RING - (size_t)(head - dev->tx_tail);
        took = n < room ? n : room;
        for (size_t i = 0; i < took; i++) {
            dev->tx_ring[(head + (uint32_t)i) & (USBD_TX_RING - 1u)] = data[i];
        }
        dev->tx_head = head + (uint32_t)took;
        tx_kick(dev);
    }
    dev->dcd->unlock(dev->dcd_ctx, st);
    return took;
}

void usbd_vendor_resume(struct usbd *dev)
{
    uint32_t st = dev->dcd->lock(dev->dcd_ctx);
    if (dev->configuration != 0u && !dev->rx_armed) {
        rx_deliver(dev);
    }
    dev->dcd->unlock(dev->dcd_ctx, st);
}

bool usbd_vendor_drained(const struct usbd *dev)
{
    return dev->tx_head == dev->tx_tail && !dev->tx_busy && !dev->tx_zlp_due;
}

size_t usbd_vendor_space(const struct usbd *dev)
{
    return dev->configuration != 0u ? USBD_TX_RING - (size_t)(dev->tx_head - dev->tx_tail) : 0u;
}
