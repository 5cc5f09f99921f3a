/* USB device stack core: bus reset, EP0 control transfers and the standard requests (USB 2.0 §9.4), routing class
   and vendor requests to the DFU handler and the Microsoft OS 2.0 descriptor set. */
/* SPDX-License-Identifier: MIT */
#include "usbd.h"

#include <string.h>

/* bmRequestType fields (USB 2.0 table 9-2). */
#define RT_DIR_IN        0x80u
#define RT_TYPE(rt)      ((rt) & 0x60u)
#define RT_STANDARD      0x00u
#define RT_CLASS         0x20u
#define RT_VENDOR        0x40u
#define RT_RECIPIENT(rt) ((rt) & 0x1Fu)
#define RT_DEVICE        0u
#define RT_INTERFACE     1u
#define RT_ENDPOINT      2u

/* Standard request codes (USB 2.0 table 9-4). */
enum {
    REQ_GET_STATUS = 0,
    REQ_CLEAR_FEATURE = 1,
    REQ_SET_FEATURE = 3,
    REQ_SET_ADDRESS = 5,
    REQ_GET_DESCRIPTOR = 6,
    REQ_SET_DESCRIPTOR = 7,
    REQ_GET_CONFIGURATION = 8,
    REQ_SET_CONFIGURATION = 9,
    REQ_GET_INTERFACE = 10,
    REQ_SET_INTERFACE = 11
};
#define FEATURE_ENDPOINT_HALT    0u
#define CONFIG_VALUE             1u /* bConfigurationValue of the one configuration */
#define CONFIG_ATTR_SELF_POWERED 0x40u
#define INTERFACE_COUNT          2u

static uint16_t get16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

void usbd_init(struct usbd *dev, const uint32_t uid[3], const struct usbd_app *app, const struct dcd_ops *dcd,
               void *dcd_ctx)
{
    memset(dev, 0, sizeof *dev);
    dev->app = *app;
    dev->dcd = dcd;
    dev->dcd_ctx = dcd_ctx;
    dev->dfu_state = FCP_DFU_STATE_APP_IDLE;
    (void)fcp_usb_serial_desc(uid, dev->serial_desc, sizeof dev->serial_desc);
}

uint32_t dcd_lock_none(void *ctx)
{
    (void)ctx;
    return 0u;
}

void dcd_unlock_none(void *ctx, uint32_t state)
{
    (void)ctx;
    (void)state;
}

void usbd_on_bus_reset(struct usbd *dev)
{
    bool was_configured = dev->configuration != 0u;
    dev->dcd->ep_close_all(dev->dcd_ctx);
    usbd_vendor_close(dev);
    dev->address = 0u;
    dev->configuration = 0u;
    dev->ep0 = USBD_EP0_IDLE;
    dev->after_status = USBD_AFTER_NONE;
    dev->ep0_left = 0u;
    /* A bus reset in appDETACH means the host wants the DFU mode now (DFU 1.1 §5.1, state appDETACH). */
    if (dev->dfu_state == FCP_DFU_STATE_APP_DETACH && dev->app.dfu_detach != NULL) {
        dev->app.dfu_detach(dev->app.ctx);
    }
    if (was_configured && dev->app.configured != NULL) {
        dev->app.configured(dev->app.ctx, false);
    }
}

static void send_small(struct usbd *dev, const uint8_t *bytes, uint16_t len, uint16_t w_length)
{
    memcpy(dev->ep0_buf, bytes, len);
    usbd_control_send(dev, dev->ep0_buf, len, w_length);
}

/* True if ep_addr is an endpoint of the current configuration (or EP0). */
static bool endpoint_valid(const struct usbd *dev, uint8_t ep_addr)
{
    if (DCD_EP_NUM(ep_addr) == 0u) {
        return true;
    }
    return dev->configuration != 0u && (ep_addr == FCP_USB_EP_OUT || ep_addr == FCP_USB_EP_IN);
}

static void set_configuration(struct usbd *dev, uint8_t value)
{
    if (value == dev->configuration) {
        /* Re-selecting the same configuration still resets the data toggles (USB 2.0 §9.1.1.5). */
        if (value != 0u) {
            dev->dcd->ep_stall(dev->dcd_ctx, FCP_USB_EP_OUT, false);
            dev->dcd->ep_stall(dev->dcd_ctx, FCP_USB_EP_IN, false);
        }
        return;
    }
    if (dev->configuration != 0u) {
        dev->dcd->ep_close_all(dev->dcd_ctx);
        usbd_vendor_close(dev);
    }
    dev->configuration = value;
    if (value != 0u) {
        usbd_vendor_open(dev);
    }
    if (dev->app.configured != NULL) {
        dev->app.configured(dev->app.ctx, value != 0u);
    }
}

static void standard_request(struct usbd *dev, const uint8_t s[8])
{
    uint8_t rt = s[0], req = s[1];
    uint16_t value = get16(s + 2), index = get16(s + 4), length = get16(s + 6);
    uint8_t recipient = RT_RECIPIENT(rt);
    bool in = (rt & RT_DIR_IN) != 0u;

    switch (req) {
    case REQ_GET_DESCRIPTOR: {
        const uint8_t *data = NULL;
        uint16_t len = 0u;
        if (!in || recipient != RT_DEVICE ||
            !fcp_usb_get_descriptor((uint8_t)(value >> 8), (uint8_t)value, dev->serial_desc, &data, &len)) {
            break;
        }
        usbd_control_send(dev, data, len, length);
        return;
    }
    case REQ_SET_ADDRESS:
        if (in || recipient != RT_DEVICE || value > 127u || index != 0u || length != 0u || dev->configuration) {
            break;
        }
        dev->address = (uint8_t)value;
        if (dev->dcd->set_address != NULL) {
            dev->dcd->set_address(dev->dcd_ctx, dev->address);
        }
        usbd_control_ack(dev);
        return;
    case REQ_GET_CONFIGURATION:
        if (!in || recipient != RT_DEVICE || length == 0u) {
            break;
        }
        send_small(dev, &dev->configuration, 1u, length);
        return;
    case REQ_SET_CONFIGURATION:
        if (in || recipient != RT_DEVICE || value > CONFIG_VALUE ||
            (dev->address == 0u && dev->dcd->set_address != NULL)) {
            break;
        }
        set_configuration(dev, (uint8_t)value);
        usbd_control_ack(dev);
        return;
    case REQ_GET_STATUS: {
        uint8_t st[2] = {0u, 0u};
        if (!in || length < 2u) {
            break;
        }
        if (recipient == RT_DEVICE) {
            st[0] = (fcp_usb_config_desc[7] & CONFIG_ATTR_SELF_POWERED) ? 1u : 0u;
        } else if (recipient == RT_INTERFACE) {
            if (dev->configuration == 0u || index >= INTERFACE_COUNT) {
                break;
            }
        } else if (recipient == RT_ENDPOINT) {
            if (!endpoint_valid(dev, (uint8_t)index)) {
                break;
            }
            st[0] = dev->dcd->ep_stalled(dev->dcd_ctx, (uint8_t)index) ? 1u : 0u;
        } else {
            break;
        }
        send_small(dev, st, 2u, length);
        return;
    }
    case REQ_CLEAR_FEATURE:
    case REQ_SET_FEATURE:
        /* Only ENDPOINT_HALT is supported (no remote wakeup, no test modes). */
        if (in || recipient != RT_ENDPOINT || value != FEATURE_ENDPOINT_HALT || !endpoint_valid(dev, (uint8_t)index) ||
            DCD_EP_NUM(index) == 0u) {
            break;
        }
        dev->dcd->ep_stall(dev->dcd_ctx, (uint8_t)index, req == REQ_SET_FEATURE);
        usbd_control_ack(dev);
        return;
    case REQ_GET_INTERFACE:
        if (!in || recipient != RT_INTERFACE || dev->configuration == 0u || index >= INTERFACE_COUNT || length == 0u) {
            break;
        }
        send_small(dev, (const uint8_t[]){0u}, 1u, length);
        return;
    case REQ_SET_INTERFACE:
        /* Both interfaces have only alternate setting 0. */
        if (in || recipient != RT_INTERFACE || dev->configuration == 0u || index >= INTERFACE_COUNT || value != 0u) {
            break;
        }
        /* Selecting a setting returns its endpoints to their defaults: halt cleared, toggle DATA0 (USB 2.0
           §9.1.1.5). */
        if (index == FCP_USB_IF_PROTOCOL) {
            dev->dcd->ep_stall(dev->dcd_ctx, FCP_USB_EP_OUT, false);
            dev->dcd->ep_stall(dev->dcd_ctx, FCP_USB_EP_IN, false);
        }
        usbd_control_ack(dev);
        return;
    default: /* SET_DESCRIPTOR, SYNCH_FRAME and anything unknown */
        break;
    }
    usbd_control_stall(dev);
}

void usbd_on_setup(struct usbd *dev, const uint8_t s[8])
{
    uint8_t rt = s[0];
    uint16_t index = get16(s + 4), length = get16(s + 6);
    /* A new SETUP aborts whatever control transfer was in progress (USB 2.0 §8.5.3.3). */
    dev->ep0 = USBD_EP0_IDLE;
    dev->after_status = USBD_AFTER_NONE;
    dev->ep0_left = 0u;
    dev->ep0_zlp = false;

    if ((rt & RT_DIR_IN) == 0u && length != 0u) {
        /* No request of this device has a host-to-device data stage. */
        usbd_control_stall(dev);
        return;
    }
    switch (RT_TYPE(rt)) {
    case RT_STANDARD:
        standard_request(dev, s);
        return;
    case RT_CLASS:
        if (RT_RECIPIENT(rt) == RT_INTERFACE && (index & 0xFFu) == FCP_USB_IF_DFU && dev->configuration) {
            usbd_dfu_request(dev, s);
            return;
        }
        break;
    case RT_VENDOR: {
        const uint8_t *data = NULL;
        uint16_t len = 0u;
        if (RT_RECIPIENT(rt) != RT_DEVICE) {
            break;
        }
        if ((rt & RT_DIR_IN) != 0u && fcp_usb_vendor_request(s[1], index, &data, &len)) {
            usbd_control_send(dev, data, len, length);
            return;
        }
        uint16_t value = get16(s + 2);
        if (rt == FCP_USB_RT_VENDOR_OUT && s[1] == FCP_USB_REQ_SAFETY && index == 0u && value <= 0xFFu &&
            dev->app.safety != NULL && dev->app.safety(dev->app.ctx, (uint8_t)value)) {
            usbd_control_ack(dev);
            return;
        }
        if (rt == FCP_USB_RT_VENDOR_IN && s[1] == FCP_USB_REQ_STATUS && index == 0u && dev->app.status != NULL &&
            (data = dev->app.status(dev->app.ctx, &len)) != NULL && length >= len) {
            usbd_control_send(dev, data, len, length);
            return;
        }
        break;
    }
    default:
        break;
    }
    usbd_control_stall(dev);
}

void usbd_on_xfer_done(struct usbd *dev, uint8_t ep_addr, uint16_t len)
{
    if (DCD_EP_NUM(ep_addr) != 0u) {
        usbd_vendor_xfer_done(dev, ep_addr, len);
        return;
    }
    if (ep_addr == (DCD_EP_IN | 0x00u)) {
        if (dev->ep0 == USBD_EP0_DATA_IN) {
            usbd_control_send_next(dev);
        } else if (dev->ep0 == USBD_EP0_STATUS_IN) {
            enum usbd_after_status after = dev->after_status;
            dev->ep0 = USBD_EP0_IDLE;
            dev->after_status = USBD_AFTER_NONE;
            if (after == USBD_AFTER_DFU_DETACH && dev->app.dfu_detach != NULL) {
                dev->app.dfu_detach(dev->app.ctx);
            }
        }
        return;
    }
    if (dev->ep0 == USBD_EP0_STATUS_OUT) {
        dev->ep0 = USBD_EP0_IDLE; /* the host acknowledged our data stage */
    }
}
