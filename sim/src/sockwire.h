/* sockwire: the filtercam-sim socket protocol (sim/SOCKET.md) — constants, little-endian packing, and the encodings of
 * the observation structs, shared by the client (client.c) and the daemon (daemon/server.c).
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_SOCKWIRE_H
#define FCSIM_SOCKWIRE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fcsim/sim.h"

#define WIRE_MAGIC       0x4D534346u /* "FCSM" */
#define WIRE_MAJOR       1u
#define WIRE_MINOR       0u
#define WIRE_HEADER      12u
#define WIRE_MAX_PAYLOAD 131072u
#define WIRE_MAX_BULK    65536u
#define WIRE_MAX_PULSES  256u
#define WIRE_MAX_CONTROL 4096u
#define WIRE_RESPONSE    0x8000u
#define WIRE_PULSE_SIZE  88u
#define WIRE_INFO_SIZE   56u /* without the serial */
#define WIRE_AXIS_SIZE   46u
#define WIRE_IO_SIZE     21u

/** Operation codes. */
enum sockwire_op {
    WIRE_HELLO = 0x0001,
    WIRE_INFO = 0x0002,
    WIRE_CLAIM = 0x0003,
    WIRE_RELEASE = 0x0004,
    WIRE_BULK_OUT = 0x0010,
    WIRE_BULK_IN = 0x0011,
    WIRE_CONTROL = 0x0012,
    WIRE_DESCRIPTORS = 0x0013,
    WIRE_RUN = 0x0020,
    WIRE_ADVANCE = 0x0021,
    WIRE_RUN_IDLE = 0x0022,
    WIRE_AXIS = 0x0030,
    WIRE_TRIGGER_COUNT = 0x0031,
    WIRE_TRIGGER_LOG = 0x0032,
    WIRE_IO = 0x0033,
    WIRE_SET_INPUT = 0x0034,
    WIRE_FAULT = 0x0040,
};

/** A message header. */
struct sockwire_header {
    uint32_t len;
    uint16_t op;
    uint16_t ctrl;
    uint32_t tag;
};

/** A bounds-checked writer over a caller's buffer; `ok` turns false on overflow (and stays false). */
struct sockwire_w {
    uint8_t *p;
    size_t cap, n;
    bool ok;
};

/** A bounds-checked reader; `ok` turns false when reading past the end (values then read as 0). */
struct sockwire_r {
    const uint8_t *p;
    size_t len, n;
    bool ok;
};

/** Start writing into buf[cap]. */
void sockwire_w_init(struct sockwire_w *w, uint8_t *buf, size_t cap);
void sockwire_put_u8(struct sockwire_w *w, uint8_t v);
void sockwire_put_u16(struct sockwire_w *w, uint16_t v);
void sockwire_put_u32(struct sockwire_w *w, uint32_t v);
void sockwire_put_u64(struct sockwire_w *w, uint64_t v);
void sockwire_put_f64(struct sockwire_w *w, double v);
void sockwire_put_bytes(struct sockwire_w *w, const void *data, size_t n);

/** Start reading buf[len]. */
void sockwire_r_init(struct sockwire_r *r, const uint8_t *buf, size_t len);
uint8_t sockwire_get_u8(struct sockwire_r *r);
uint16_t sockwire_get_u16(struct sockwire_r *r);
uint32_t sockwire_get_u32(struct sockwire_r *r);
uint64_t sockwire_get_u64(struct sockwire_r *r);
double sockwire_get_f64(struct sockwire_r *r);
/** Pointer to the next n bytes (NULL and ok = false if fewer remain). */
const uint8_t *sockwire_get_bytes(struct sockwire_r *r, size_t n);
/** Bytes left to read. */
size_t sockwire_left(const struct sockwire_r *r);

/** Encode / decode a header (WIRE_HEADER bytes). */
void sockwire_put_header(uint8_t out[WIRE_HEADER], const struct sockwire_header *h);
void sockwire_get_header(const uint8_t in[WIRE_HEADER], struct sockwire_header *h);

/** The observation structs on the wire (layouts in SOCKET.md). */
void sockwire_put_info(struct sockwire_w *w, const struct fcsim_info *info, const char *serial);
void sockwire_get_info(struct sockwire_r *r, struct fcsim_info *info, char *serial, size_t cap);
void sockwire_put_axis(struct sockwire_w *w, const struct fcsim_axis_state *a);
void sockwire_get_axis(struct sockwire_r *r, struct fcsim_axis_state *a);
void sockwire_put_pulse(struct sockwire_w *w, const struct fcsim_trigger_pulse *p);
void sockwire_get_pulse(struct sockwire_r *r, struct fcsim_trigger_pulse *p);
void sockwire_put_io(struct sockwire_w *w, const struct fcsim_io_state *io);
void sockwire_get_io(struct sockwire_r *r, struct fcsim_io_state *io);

#endif
