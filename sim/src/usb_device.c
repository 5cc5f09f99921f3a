/* usb_device: endpoint 0 (standard, DFU run-time and MS OS 2.0 vendor requests) and bulk IN packet semantics.
 * SPDX-License-Identifier: MIT */
#include "usb_device.h"

#include <string.h>

/* bmRequestType fields (USB 2.0 §9.3). */
#define RT_IN 0x80u
#define RT_TYPE(rt) ((rt) & 0x60u)
#define RT_STANDARD 0x00u
#define RT_CLASS 0x20u
#define RT_VENDOR 0x40u
#define RT_RECIPIENT(rt) ((rt) & 0x1Fu)
#define RCPT_DEVICE 0u
#define RCPT_INTERFACE 1u
#define RCPT_ENDPOINT 2u

/* Standard requests (USB 2.0 table 9-4) and feature selectors. */
enum { GET_STATUS = 0, CLEAR_FEATURE = 1, SET_FEATURE = 3, SET_ADDRESS = 5, GET_DESCRIPTOR = 6,
       GET_CONFIGURATION = 8, SET_CONFIGURATION = 9, GET_INTERFACE = 10, SET_INTERFACE = 11 };
#define FEATURE_ENDPOINT_HALT 0u
#define CONFIG_ATTR_SELF_POWERED 0x40u

void usb_device_init(struct usb_device *u, const uint32_t uid[3]) {
  memset(u, 0, sizeof *u);
  size_t n = fcp_usb_serial_desc(uid, u->serial_desc, sizeof u->serial_desc);
  for (size_t i = 0; i < FCP_USB_SERIAL_DIGITS && 2 + 2 * i < n; i++) u->serial[i] = (char)u->serial_desc[2 + 2 * i];
}

void usb_device_attach(struct usb_device *u) {
  u->attached = true;
  u->configuration = 1;
  u->halt_in = u->halt_out = false;
  u->dfu_state = FCP_DFU_STATE_APP_IDLE;
  u->detach_requested = false;
  u->zlp_pending = false;
  byte_fifo_clear(&u->in);
  byte_fifo_clear(&u->out);
  u->generation++;
}

void usb_device_detach(struct usb_device *u) {
  u->attached = false;
  u->configuration = 0;
  u->zlp_pending = false;
  byte_fifo_clear(&u->in);
  byte_fifo_clear(&u->out);
}

int usb_device_descriptors(uint8_t *buf, size_t cap) {
  size_t total = FCP_USB_DEVICE_DESC_LEN + FCP_USB_CONFIG_DESC_LEN;
  uint8_t all[FCP_USB_DEVICE_DESC_LEN + FCP_USB_CONFIG_DESC_LEN];
  memcpy(all, fcp_usb_device_desc, FCP_USB_DEVICE_DESC_LEN);
  memcpy(all + FCP_USB_DEVICE_DESC_LEN, fcp_usb_config_desc, FCP_USB_CONFIG_DESC_LEN);
  memcpy(buf, all, cap < total ? cap : total);
  return (int)total;
}

static int reply(uint8_t *data, uint16_t w_length, const uint8_t *src, size_t n) {
  if (n > w_length) n = w_length;
  memcpy(data, src, n);
  return (int)n;
}

static bool *halt_flag(struct usb_device *u, uint16_t ep) {
  if (ep == FCP_USB_EP_IN) return &u->halt_in;
  if (ep == FCP_USB_EP_OUT) return &u->halt_out;
  return NULL;
}

static int standard(struct usb_device *u, const struct fcsim_setup *s, uint8_t *data) {
  const uint8_t rcpt = RT_RECIPIENT(s->bmRequestType);
  const bool in = (s->bmRequestType & RT_IN) != 0;
  switch (s->bRequest) {
    case GET_DESCRIPTOR: {
      const uint8_t *desc = NULL;
      uint16_t len = 0;
      if (!in || rcpt != RCPT_DEVICE ||
          !fcp_usb_get_descriptor((uint8_t)(s->wValue >> 8), (uint8_t)s->wValue, u->serial_desc, &desc, &len))
        return FC_ERR_STALL;
      return reply(data, s->wLength, desc, len);
    }
    case GET_STATUS: {
      if (!in) return FC_ERR_STALL;
      uint8_t st[2] = {0, 0};
      if (rcpt == RCPT_DEVICE) {
        st[0] = (fcp_usb_config_desc[7] & CONFIG_ATTR_SELF_POWERED) ? 1u : 0u;
      } else if (rcpt == RCPT_ENDPOINT) {
        bool *h = halt_flag(u, s->wIndex);
        if (!h && s->wIndex != 0) return FC_ERR_STALL;
        st[0] = h && *h ? 1u : 0u;
      } else if (rcpt != RCPT_INTERFACE || s->wIndex > FCP_USB_IF_DFU) {
        return FC_ERR_STALL;
      }
      return reply(data, s->wLength, st, sizeof st);
    }
    case CLEAR_FEATURE:
    case SET_FEATURE: {
      bool *h = rcpt == RCPT_ENDPOINT ? halt_flag(u, s->wIndex) : NULL;
      if (in || !h || s->wValue != FEATURE_ENDPOINT_HALT) return FC_ERR_STALL;
      *h = s->bRequest == SET_FEATURE;
      return 0;
    }
    case SET_ADDRESS:
      return in ? FC_ERR_STALL : 0;
    case GET_CONFIGURATION:
      if (!in || rcpt != RCPT_DEVICE) return FC_ERR_STALL;
      return reply(data, s->wLength, &u->configuration, 1);
    case SET_CONFIGURATION:
      if (in || rcpt != RCPT_DEVICE || s->wValue > 1) return FC_ERR_STALL;
      u->configuration = (uint8_t)s->wValue;
      u->halt_in = u->halt_out = false;
      return 0;
    case GET_INTERFACE: {
      uint8_t alt = 0;
      if (!in || rcpt != RCPT_INTERFACE || u->configuration == 0 || s->wIndex > FCP_USB_IF_DFU) return FC_ERR_STALL;
      return reply(data, s->wLength, &alt, 1);
    }
    case SET_INTERFACE:
      if (in || rcpt != RCPT_INTERFACE || u->configuration == 0 || s->wIndex > FCP_USB_IF_DFU || s->wValue != 0)
        return FC_ERR_STALL;
      if (s->wIndex == FCP_USB_IF_PROTOCOL) u->halt_in = u->halt_out = false;
      return 0;
    default:
      return FC_ERR_STALL;
  }
}

/* DFU 1.1 run-time requests on interface 1 (DFU 1.1 §5.1, §6.1.2). */
static int dfu(struct usb_device *u, const struct fcsim_setup *s, uint8_t *data) {
  if (RT_RECIPIENT(s->bmRequestType) != RCPT_INTERFACE || s->wIndex != FCP_USB_IF_DFU) return FC_ERR_STALL;
  const bool in = (s->bmRequestType & RT_IN) != 0;
  switch (s->bRequest) {
    case FCP_DFU_REQ_DETACH:
      if (in) return FC_ERR_STALL;
      u->dfu_state = FCP_DFU_STATE_APP_DETACH;
      u->detach_requested = true;
      return 0;
    case FCP_DFU_REQ_GETSTATUS: {
      /* bStatus OK, bwPollTimeout 0 (3 bytes), bState, iString 0. */
      const uint8_t st[6] = {0, 0, 0, 0, u->dfu_state, 0};
      return in ? reply(data, s->wLength, st, sizeof st) : FC_ERR_STALL;
    }
    case FCP_DFU_REQ_GETSTATE:
      return in ? reply(data, s->wLength, &u->dfu_state, 1) : FC_ERR_STALL;
    default:
      return FC_ERR_STALL;
  }
}

int usb_device_control(struct usb_device *u, const struct fcsim_setup *s, uint8_t *data) {
  if (!u->attached) return FC_ERR_NO_DEVICE;
  switch (RT_TYPE(s->bmRequestType)) {
    case RT_STANDARD:
      return standard(u, s, data);
    case RT_CLASS:
      return dfu(u, s, data);
    case RT_VENDOR: {
      const uint8_t *desc = NULL;
      uint16_t len = 0;
      if (!(s->bmRequestType & RT_IN) || !fcp_usb_vendor_request(s->bRequest, s->wIndex, &desc, &len))
        return FC_ERR_STALL;
      return reply(data, s->wLength, desc, len);
    }
    default:
      return FC_ERR_STALL;
  }
}

int usb_device_bulk_in(struct usb_device *u, uint8_t *buf, size_t cap) {
  if (!u->attached || u->configuration == 0) return FC_ERR_NO_DEVICE;
  if (u->halt_in) return FC_ERR_STALL;
  if (u->in.n == 0) {
    if (!u->zlp_pending) return FC_ERR_AGAIN;
    u->zlp_pending = false;
    return 0;
  }
  size_t got = 0;
  while (u->in.n > 0) {
    size_t pkt = u->in.n < FCSIM_PACKET_SIZE ? u->in.n : FCSIM_PACKET_SIZE;
    if (pkt > cap - got) {
      if (got == 0) return FC_ERR_CAPACITY;
      return (int)got; /* the host buffer is full: the transfer ends, the packet waits for the next one */
    }
    got += byte_fifo_peek(&u->in, buf + got, pkt);
    byte_fifo_drop(&u->in, pkt);
    if (pkt < FCSIM_PACKET_SIZE) return (int)got; /* short packet ends the transfer */
    if (u->in.n == 0) {
      /* A full last packet: the device follows it with a ZLP; it ends this transfer unless the buffer is full. */
      if (got == cap) u->zlp_pending = true;
      return (int)got;
    }
    if (got == cap) return (int)got;
  }
  return (int)got;
}
