/* USB device stack: the EP0 control transfer's data and status stages (USB 2.0 §8.5.3), shared by the stack core
   (usbd.c) and the class handlers (usbd_dfu.c); a leaf that calls neither. */
/* SPDX-License-Identifier: MIT */
#include <stdint.h>

#include "usbd.h"

void usbd_control_stall(struct usbd *dev)
{
    dev->ep0 = USBD_EP0_STALLED;
    dev->after_status = USBD_AFTER_NONE;
    dev->dcd->ep_stall(dev->dcd_ctx, 0x00u, true);
    dev->dcd->ep_stall(dev->dcd_ctx, DCD_EP_IN | 0x00u, true);
}

void usbd_control_ack(struct usbd *dev)
{
    dev->ep0 = USBD_EP0_STATUS_IN;
    if (!dev->dcd->ep_xfer(dev->dcd_ctx, DCD_EP_IN | 0x00u, NULL, 0u)) {
        usbd_control_stall(dev);
    }
}

void usbd_control_send_next(struct usbd *dev)
{
    uint16_t n = dev->ep0_left > FCP_USB_EP0_SIZE ? (uint16_t)FCP_USB_EP0_SIZE : dev->ep0_left;
    if (n == 0u && !dev->ep0_zlp) {
        /* Data stage done: expect the host's zero-length OUT status packet. */
        dev->ep0 = USBD_EP0_STATUS_OUT;
        if (!dev->dcd->ep_xfer(dev->dcd_ctx, 0x00u, dev->ep0_buf, sizeof dev->ep0_buf)) {
            usbd_control_stall(dev);
        }
        return;
    }
    if (n == 0u) {
        dev->ep0_zlp = false;
    }
    const uint8_t *p = dev->ep0_data;
    dev->ep0_data += n;
    dev->ep0_left = (uint16_t)(dev->ep0_left - n);
    /* ep_xfer takes a non-const buffer for both directions; IN transfers only read it. */
    if (!dev->dcd->ep_xfer(dev->dcd_ctx, DCD_EP_IN | 0x00u, (uint8_t *)(uintptr_t)p, n)) {
        usbd_control_stall(dev);
    }
}

void usbd_control_send(struct usbd *dev, const uint8_t *data, uint16_t len, uint16_t w_length)
{
    if (len > w_length) {
        len = w_length;
    }
    dev->ep0 = USBD_EP0_DATA_IN;
    dev->ep0_data = data;
    dev->ep0_left = len;
    /* A short reply whose last packet is full would leave the host waiting for more (USB 2.0 §5.5.3). */
    dev->ep0_zlp = len < w_length && (len % FCP_USB_EP0_SIZE) == 0u;
    usbd_control_send_next(dev);
}
