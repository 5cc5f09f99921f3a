/* The firmware's USB device stack (portable): enumeration and EP0 control transfers over a device controller
   driver (dcd.h), serving the descriptor tables of fcproto/usb.h, with the vendor bulk interface (usbd_vendor.c),
   the DFU run-time interface (usbd_dfu.c) and the Microsoft OS 2.0 descriptor set (fcp_usb_vendor_request). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_USB_USBD_H
#define FC_USB_USBD_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fcproto/usb.h"
#include "usb/dcd.h"

/* What the stack hands to the rest of the firmware. All three are called from the USB interrupt. */
struct usbd_app {
    void *ctx;
    /* Bytes that arrived on the bulk OUT endpoint; returns how many were taken (0..n). What is not taken is
       offered again on usbd_vendor_resume(); until then the endpoint NAKs. */
    size_t (*rx)(void *ctx, const uint8_t *data, size_t n);
    /* DFU_DETACH was received and its status stage has completed: the host expects the device to leave and
       come back as the DFU bootloader within wDetachTimeout. */
    void (*dfu_detach)(void *ctx);
    /* The configuration was set (true) or lost by SET_CONFIGURATION 0 or a bus reset (false). May be NULL. */
    void (*configured)(void *ctx, bool on);
    /* The safety channel (fcproto/usb.h): queue protocol request `request_id` (STOP or ESTOP); false refuses it
       (STALL). May be NULL (the requests are STALLed). */
    bool (*safety)(void *ctx, uint8_t request_id);
    /* The safety channel's status read: the STATUS_RSP payload and its length. May be NULL (STALL). */
    const uint8_t *(*status)(void *ctx, uint16_t *len);
};

/* The control pipe's phases (USB 2.0 §8.5.3). */
enum usbd_ep0_state {
    USBD_EP0_IDLE = 0,   /* waiting for SETUP */
    USBD_EP0_DATA_IN,    /* sending the data stage */
    USBD_EP0_STATUS_OUT, /* data sent, waiting for the host's zero-length status packet */
    USBD_EP0_STATUS_IN,  /* no data stage: our zero-length status packet is on its way */
    USBD_EP0_STALLED     /* request refused; a new SETUP clears it */
};

/* Deferred action taken when the status stage completes. */
enum usbd_after_status { USBD_AFTER_NONE = 0, USBD_AFTER_DFU_DETACH };

#define USBD_TX_RING 1024u /* bulk IN queue (bytes, power of two) */

/* One USB device. All fields are owned by the USB interrupt except where noted. */
struct usbd {
    struct usbd_app app;
    const struct dcd_ops *dcd;
    void *dcd_ctx;
    uint8_t address;
    uint8_t configuration; /* 0 = not configured */
    uint8_t dfu_state;     /* FCP_DFU_STATE_APP_IDLE / _APP_DETACH */
    enum usbd_ep0_state ep0;
    enum usbd_after_status after_status;
    const uint8_t *ep0_data; /* remaining data-stage bytes */
    uint16_t ep0_left;
    bool ep0_zlp;       /* a zero-length packet must end the data stage */
    uint8_t ep0_buf[8]; /* small replies (status, configuration, DFU status) */
    uint8_t serial_desc[FCP_USB_SERIAL_DESC_LEN];
    /* bulk OUT: the last packet and how much of it the application has not taken yet */
    uint8_t rx_buf[FCP_USB_BULK_SIZE];
    uint16_t rx_len, rx_off;
    bool rx_armed;
    /* bulk IN: ring written by the main loop (tx_head), drained by the interrupt (tx_tail) */
    uint8_t tx_ring[USBD_TX_RING];
    volatile uint32_t tx_head; /* main loop writes, interrupt reads */
    volatile uint32_t tx_tail; /* interrupt writes, main loop reads */
    uint8_t tx_pkt[FCP_USB_BULK_SIZE];
    uint16_t tx_inflight; /* bytes of the packet on the wire, 0 = idle */
    bool tx_busy;
    bool tx_zlp_due; /* last packet was full and the ring is empty: end with a ZLP */
};

/* Initialises dev for the MCU with unique id uid (serial number), the application hooks and the controller
   driver dcd (with its ctx). Does not touch the controller: start the controller afterwards. */
void usbd_init(struct usbd *dev, const uint32_t uid[3], const struct usbd_app *app, const struct dcd_ops *dcd,
               void *dcd_ctx);

/* ---- events from the dcd (USB interrupt context) ---- */
/* Bus reset: back to the default state, address 0, not configured. */
void usbd_on_bus_reset(struct usbd *dev);
/* A SETUP packet (8 bytes, USB 2.0 §9.3) arrived on EP0. */
void usbd_on_setup(struct usbd *dev, const uint8_t setup[8]);
/* A transfer started with dcd_ep_xfer() completed with len bytes. */
void usbd_on_xfer_done(struct usbd *dev, uint8_t ep_addr, uint16_t len);

/* ---- EP0 stages, for the core and the class handlers (usbd_control.c) ---- */
/* Starts the data stage of a device-to-host control request: min(len, w_length) bytes from data, ending
   with a zero-length packet when that is shorter than w_length and a multiple of the packet size. */
void usbd_control_send(struct usbd *dev, const uint8_t *data, uint16_t len, uint16_t w_length);
/* Answers a request without a data stage with a zero-length status packet. */
void usbd_control_ack(struct usbd *dev);
/* Refuses the current request (STALL on both EP0 directions). */
void usbd_control_stall(struct usbd *dev);
/* Sends the next data-stage packet (or the terminating zero-length one) after the previous one went. */
void usbd_control_send_next(struct usbd *dev);

/* ---- DFU run-time interface (usbd_dfu.c) ---- */
/* Handles a class request addressed to the DFU interface; answers or stalls it. */
void usbd_dfu_request(struct usbd *dev, const uint8_t setup[8]);

/* ---- vendor bulk interface (usbd_vendor.c) ---- */
/* Opens the bulk endpoints and starts receiving (SET_CONFIGURATION 1). */
void usbd_vendor_open(struct usbd *dev);
/* Forgets pending bulk data (SET_CONFIGURATION 0, bus reset). */
void usbd_vendor_close(struct usbd *dev);
/* Completion of a bulk transfer. */
void usbd_vendor_xfer_done(struct usbd *dev, uint8_t ep_addr, uint16_t len);
/* [main loop] Queues up to n bytes for the host; returns how many fit (0 when not configured). */
size_t usbd_vendor_write(struct usbd *dev, const uint8_t *data, size_t n);
/* [main loop] Offers the not-yet-taken OUT bytes to the application again and re-arms the endpoint once all
   were taken. */
void usbd_vendor_resume(struct usbd *dev);
/* [main loop] Bytes usbd_vendor_write() would take now. */
size_t usbd_vendor_space(const struct usbd *dev);
/* [main loop] True when the bulk IN queue is empty and nothing is on the wire (everything reached the host). */
bool usbd_vendor_drained(const struct usbd *dev);

#endif
