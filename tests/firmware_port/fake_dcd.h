/* A fake device controller for the host tests of the port's USB stack: records what usbd asks the hardware to do
   and lets a test play the host (SETUP, data and status stages, bulk packets). */
/* SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_TESTS_FAKE_DCD_H
#define FILTERCAM_TESTS_FAKE_DCD_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "usb/dcd.h"
#include "usb/usbd.h"

struct fake_ep {
    bool open, busy, stalled;
    uint8_t *buf;
    uint16_t len, mps;
    unsigned xfers;
};

/* Endpoint state, index = endpoint number. */
extern struct fake_ep fake_in[4], fake_out[4];
extern uint8_t fake_address;

/* The fake controller's operations (for usbd_init). */
extern const struct dcd_ops fake_dcd_ops;

/* Resets the fake controller (all endpoints closed and idle). */
void fake_dcd_reset(void);

/* Outcome of one control transfer played by control(). */
struct ctrl_result {
    bool stalled;       /* the device refused the request */
    bool acked;         /* no-data request answered with a zero-length status packet */
    uint8_t data[1024]; /* data stage bytes */
    size_t len;
    unsigned packets; /* data-stage packets, the terminating zero-length one included */
    bool zlp;         /* the data stage ended with a zero-length packet */
};

/* Delivers one SETUP packet as the controller would (EP0 stall and pending transfers cleared first). */
void host_setup(struct usbd *dev, const uint8_t setup[8]);

/* Plays a whole control transfer against dev: SETUP, every IN data packet, the host's status packet. */
struct ctrl_result control(struct usbd *dev, uint8_t rt, uint8_t req, uint16_t value, uint16_t index, uint16_t length);

/* Completes the current EP0 IN transfer if one is pending (used after usbd_control_send in tests). */
struct ctrl_result drain_ep0(struct usbd *dev);

/* The host sends one bulk OUT packet on EP1 (the endpoint must be armed); false if it was not. */
bool host_bulk_out(struct usbd *dev, const uint8_t *data, uint16_t n);

/* The host reads the pending bulk IN packet of EP1; returns its length or -1 if none is pending. */
int host_bulk_in(struct usbd *dev, uint8_t *out);

/* Brings dev to the configured state: reset, SET_ADDRESS 7, SET_CONFIGURATION 1. */
void enumerate(struct usbd *dev);

#endif
