/* sockwire: little-endian packing for the socket protocol, bounds-checked both ways.
 * SPDX-License-Identifier: MIT */
#include "sockwire.h"

#include <string.h>

void sockwire_w_init(struct sockwire_w *w, uint8_t *buf, size_t cap)
{
    *w = (struct sockwire_w){buf, cap, 0, true};
}

static uint8_t *w_take(struct sockwire_w *w, size_t n)
{
    if (!w->ok || n > w->cap - w->n) {
        w->ok = false;
        return NULL;
    }
    uint8_t *p = w->p + w->n;
    w->n += n;
    return p;
}

static void put_le(struct sockwire_w *w, uint64_t v, size_t n)
{
    uint8_t *p = w_take(w, n);
    for (size_t i = 0; p && i < n; i++) {
        p[i] = (uint8_t)(v >> (8 * i));
    }
}

void sockwire_put_u8(struct sockwire_w *w, uint8_t v)
{
    put_le(w, v, 1);
}
void sockwire_put_u16(struct sockwire_w *w, uint16_t v)
{
    put_le(w, v, 2);
}
void sockwire_put_u32(struct sockwire_w *w, uint32_t v)
{
    put_le(w, v, 4);
}
void sockwire_put_u64(struct sockwire_w *w, uint64_t v)
{
    put_le(w, v, 8);
}

void sockwire_put_f64(struct sockwire_w *w, double v)
{
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    put_le(w, bits, 8);
}

void sockwire_put_bytes(struct sockwire_w *w, const void *data, size_t n)
{
    uint8_t *p = w_take(w, n);
    if (p && n) {
        memcpy(p, data, n);
    }
}

void sockwire_r_init(struct sockwire_r *r, const uint8_t *buf, size_t len)
{
    *r = (struct sockwire_r){buf, len, 0, true};
}

const uint8_t *sockwire_get_bytes(struct sockwire_r *r, size_t n)
{
    if (!r->ok || n > r->len - r->n) {
        r->ok = false;
        return NULL;
    }
    const uint8_t *p = r->p + r->n;
    r->n += n;
    return p;
}

size_t sockwire_left(const struct sockwire_r *r)
{
    return r->ok ? r->len - r->n : 0;
}

static uint64_t get_le(struct sockwire_r *r, size_t n)
{
    const uint8_t *p = sockwire_get_bytes(r, n);
    uint64_t v = 0;
    for (size_t i = 0; p && i < n; i++) {
        v |= (uint64_t)p[i] << (8 * i);
    }
    return v;
}

uint8_t sockwire_get_u8(struct sockwire_r *r)
{
    return (uint8_t)get_le(r, 1);
}
uint16_t sockwire_get_u16(struct sockwire_r *r)
{
    return (uint16_t)get_le(r, 2);
}
uint32_t sockwire_get_u32(struct sockwire_r *r)
{
    return (uint32_t)get_le(r, 4);
}
uint64_t sockwire_get_u64(struct sockwire_r *r)
{
    return get_le(r, 8);
}

double sockwire_get_f64(struct sockwire_r *r)
{
    uint64_t bits = get_le(r, 8);
    double v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

void sockwire_put_header(uint8_t out[WIRE_HEADER], const struct sockwire_header *h)
{
    struct sockwire_w w;
    sockwire_w_init(&w, out, WIRE_HEADER);
    sockwire_put_u32(&w, h->len);
    sockwire_put_u16(&w, h->op);
    sockwire_put_u16(&w, h->ctrl);
    sockwire_put_u32(&w, h->tag);
}

void sockwire_get_header(const uint8_t in[WIRE_HEADER], struct sockwire_header *h)
{
    struct sockwire_r r;
    sockwire_r_init(&r, in, WIRE_HEADER);
    h->len = sockwire_get_u32(&r);
    h->op = sockwire_get_u16(&r);
    h->ctrl = sockwire_get_u16(&r);
    h->tag = sockwire_get_u32(&r);
}

void sockwire_put_info(struct sockwire_w *w, const struct fcsim_info *info, const char *serial)
{
    sockwire_put_u64(w, info->now_us);
    sockwire_put_u8(w, info->attached);
    sockwire_put_u8(w, info->powered);
    sockwire_put_u8(w, info->bootloader);
    sockwire_put_u8(w, info->configuration);
    sockwire_put_u32(w, info->boots);
    sockwire_put_u32(w, info->usb_generation);
    sockwire_put_u32(w, info->axes);
    sockwire_put_u64(w, info->dropped_out);
    sockwire_put_u64(w, info->dropped_in);
    sockwire_put_u64(w, info->corrupted_out);
    sockwire_put_u64(w, info->corrupted_in);
    size_t n = strlen(serial);
    if (n > 255) {
        n = 255;
    }
    sockwire_put_u8(w, (uint8_t)n);
    sockwire_put_bytes(w, serial, n);
}

void sockwire_get_info(struct sockwire_r *r, struct fcsim_info *info, char *serial, size_t cap)
{
    info->now_us = sockwire_get_u64(r);
    info->attached = sockwire_get_u8(r) != 0;
    info->powered = sockwire_get_u8(r) != 0;
    info->bootloader = sockwire_get_u8(r) != 0;
    info->configuration = sockwire_get_u8(r);
    info->boots = sockwire_get_u32(r);
    info->usb_generation = sockwire_get_u32(r);
    info->axes = sockwire_get_u32(r);
    info->dropped_out = sockwire_get_u64(r);
    info->dropped_in = sockwire_get_u64(r);
    info->corrupted_out = sockwire_get_u64(r);
    info->corrupted_in = sockwire_get_u64(r);
    size_t n = sockwire_get_u8(r);
    const uint8_t *s = sockwire_get_bytes(r, n);
    if (serial && cap > 0) {
        size_t m = s ? (n < cap - 1 ? n : cap - 1) : 0;
        if (m) {
            memcpy(serial, s, m);
        }
        serial[m] = '\0';
    }
}

void sockwire_put_axis(struct sockwire_w *w, const struct fcsim_axis_state *a)
{
    sockwire_put_u64(w, (uint64_t)a->steps);
    sockwire_put_f64(w, a->mm);
    sockwire_put_u8(w, a->pressed[0]);
    sockwire_put_u8(w, a->pressed[1]);
    sockwire_put_u8(w, a->level[0]);
    sockwire_put_u8(w, a->level[1]);
    sockwire_put_u8(w, a->dir);
    sockwire_put_u8(w, a->enabled);
    sockwire_put_u64(w, a->pulses);
    sockwire_put_u64(w, a->missed);
    sockwire_put_u64(w, a->stalled);
}

void sockwire_get_axis(struct sockwire_r *r, struct fcsim_axis_state *a)
{
    a->steps = (int64_t)sockwire_get_u64(r);
    a->mm = sockwire_get_f64(r);
    a->pressed[0] = sockwire_get_u8(r) != 0;
    a->pressed[1] = sockwire_get_u8(r) != 0;
    a->level[0] = sockwire_get_u8(r) != 0;
    a->level[1] = sockwire_get_u8(r) != 0;
    a->dir = sockwire_get_u8(r) != 0;
    a->enabled = sockwire_get_u8(r) != 0;
    a->pulses = sockwire_get_u64(r);
    a->missed = sockwire_get_u64(r);
    a->stalled = sockwire_get_u64(r);
}

void sockwire_put_pulse(struct sockwire_w *w, const struct fcsim_trigger_pulse *p)
{
    sockwire_put_u64(w, p->start_us);
    sockwire_put_u64(w, p->end_us);
    sockwire_put_u64(w, p->device_start_us);
    for (unsigned i = 0; i < FCSIM_MAX_AXES; i++) {
        sockwire_put_f64(w, p->start_mm[i]);
    }
    for (unsigned i = 0; i < FCSIM_MAX_AXES; i++) {
        sockwire_put_f64(w, p->end_mm[i]);
    }
}

void sockwire_get_pulse(struct sockwire_r *r, struct fcsim_trigger_pulse *p)
{
    p->start_us = sockwire_get_u64(r);
    p->end_us = sockwire_get_u64(r);
    p->device_start_us = sockwire_get_u64(r);
    for (unsigned i = 0; i < FCSIM_MAX_AXES; i++) {
        p->start_mm[i] = sockwire_get_f64(r);
    }
    for (unsigned i = 0; i < FCSIM_MAX_AXES; i++) {
        p->end_mm[i] = sockwire_get_f64(r);
    }
}

void sockwire_put_io(struct sockwire_w *w, const struct fcsim_io_state *io)
{
    sockwire_put_u8(w, io->trigger);
    sockwire_put_u32(w, io->aux_on);
    sockwire_put_u32(w, io->enabled);
    sockwire_put_u32(w, io->aux_changes);
    sockwire_put_u32(w, io->inputs);
    sockwire_put_u32(w, io->pins);
}

void sockwire_get_io(struct sockwire_r *r, struct fcsim_io_state *io)
{
    io->trigger = sockwire_get_u8(r) != 0;
    io->aux_on = sockwire_get_u32(r);
    io->enabled = sockwire_get_u32(r);
    io->aux_changes = sockwire_get_u32(r);
    io->inputs = sockwire_get_u32(r);
    io->pins = sockwire_get_u32(r);
}
