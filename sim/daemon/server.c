/* server: decode a request, call the in-process fcsim API on the addressed controller, encode the response.
 * SPDX-License-Identifier: MIT */
#include "server.h"

#include <string.h>

/* The response being built: status is patched in at the end. */
struct reply {
    struct sockwire_w w;
    int32_t status;
};

static int need_claim(struct server *s, const struct server_conn *c, unsigned idx)
{
    return s->owner[idx] == c->id ? FC_OK : FC_ERR_BUSY;
}

static int op_control(struct fcsim *sim, struct sockwire_r *r, struct sockwire_w *w)
{
    struct fcsim_setup st;
    st.bmRequestType = sockwire_get_u8(r);
    st.bRequest = sockwire_get_u8(r);
    st.wValue = sockwire_get_u16(r);
    st.wIndex = sockwire_get_u16(r);
    st.wLength = sockwire_get_u16(r);
    bool in = (st.bmRequestType & 0x80u) != 0;
    if (!r->ok || st.wLength > WIRE_MAX_CONTROL) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    uint8_t data[WIRE_MAX_CONTROL];
    if (!in) {
        const uint8_t *p = sockwire_get_bytes(r, st.wLength);
        if (!p || sockwire_left(r) != 0) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        memcpy(data, p, st.wLength);
    } else if (sockwire_left(r) != 0) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    int rc = fcsim_control(sim, &st, data);
    if (rc > 0 && in) {
        sockwire_put_bytes(w, data, (size_t)rc);
    }
    return rc;
}

static int op_trigger_log(struct fcsim *sim, struct sockwire_r *r, struct sockwire_w *w)
{
    uint64_t first = sockwire_get_u64(r);
    uint32_t cap = sockwire_get_u32(r);
    if (!r->ok || sockwire_left(r) != 0 || cap > WIRE_MAX_PULSES) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    static struct fcsim_trigger_pulse pulses[WIRE_MAX_PULSES]; /* the daemon is single-threaded */
    int n = fcsim_trigger_log(sim, first, pulses, cap);
    if (n < 0) {
        return n;
    }
    sockwire_put_u32(w, (uint32_t)n);
    for (int i = 0; i < n; i++) {
        sockwire_put_pulse(w, &pulses[i]);
    }
    return n;
}

static int op_fault(struct fcsim *sim, const uint8_t *payload, size_t len, struct sockwire_w *w)
{
    char spec[1024];
    char err[256] = "";
    if (len >= sizeof spec || memchr(payload, 0, len)) {
        return FC_ERR_INVALID_ARGUMENT;
    }
    memcpy(spec, payload, len);
    spec[len] = '\0';
    int rc = fcsim_inject_spec(sim, spec, err, sizeof err);
    if (rc == FC_ERR_INVALID_ARGUMENT) {
        sockwire_put_bytes(w, err, strlen(err));
    }
    return rc;
}

/* Requests on controller `idx` (the session is established and idx is valid). */
static int dispatch(struct server *s, struct server_conn *c, unsigned idx, uint16_t op, const uint8_t *payload,
                    size_t len, struct sockwire_w *w)
{
    struct fcsim *sim = s->sims[idx];
    struct sockwire_r r;
    sockwire_r_init(&r, payload, len);
    int rc;
    switch (op) {
    case WIRE_INFO: {
        if (len != 0) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        struct fcsim_info info;
        char serial[64];
        rc = fcsim_info(sim, &info);
        if (rc == FC_OK) {
            rc = fcsim_serial(sim, serial, sizeof serial) < 0 ? FC_ERR_INVALID_ARGUMENT : FC_OK;
        }
        if (rc == FC_OK) {
            sockwire_put_info(w, &info, serial);
        }
        return rc;
    }
    case WIRE_CLAIM:
        if (len != 0) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        if (s->owner[idx] >= 0 && s->owner[idx] != c->id) {
            return FC_ERR_BUSY;
        }
        s->owner[idx] = c->id;
        return FC_OK;
    case WIRE_RELEASE:
        if (len != 0) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        if (s->owner[idx] != c->id) {
            return FC_ERR_BUSY;
        }
        s->owner[idx] = -1;
        return FC_OK;
    case WIRE_BULK_OUT:
        if (len > WIRE_MAX_BULK) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        rc = need_claim(s, c, idx);
        return rc ? rc : fcsim_bulk_out(sim, payload, len);
    case WIRE_BULK_IN: {
        uint32_t cap = sockwire_get_u32(&r);
        uint8_t run = sockwire_get_u8(&r);
        if (!r.ok || sockwire_left(&r) != 0 || cap > WIRE_MAX_BULK || run > 1) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        rc = need_claim(s, c, idx);
        if (rc) {
            return rc;
        }
        static uint8_t buf[WIRE_MAX_BULK];
        rc = run ? fcsim_bulk_in_run(sim, buf, cap) : fcsim_bulk_in(sim, buf, cap);
        if (rc > 0) {
            sockwire_put_bytes(w, buf, (size_t)rc);
        }
        return rc;
    }
    case WIRE_CONTROL:
        return op_control(sim, &r, w);
    case WIRE_DESCRIPTORS: {
        uint32_t cap = sockwire_get_u32(&r);
        if (!r.ok || sockwire_left(&r) != 0 || cap > WIRE_MAX_BULK) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        uint8_t buf[256];
        rc = fcsim_descriptors(sim, buf, sizeof buf);
        size_t n = rc > 0 ? (size_t)rc : 0;
        if (n > cap) {
            n = cap;
        }
        if (n > sizeof buf) {
            n = sizeof buf;
        }
        sockwire_put_bytes(w, buf, n);
        return rc;
    }
    case WIRE_RUN:
    case WIRE_ADVANCE:
    case WIRE_RUN_IDLE: {
        uint64_t arg = sockwire_get_u64(&r);
        if (!r.ok || sockwire_left(&r) != 0) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        if (op == WIRE_RUN) {
            return fcsim_run(sim, arg);
        }
        if (op == WIRE_ADVANCE) {
            rc = fcsim_advance(sim, arg);
            if (rc == FC_OK) {
                sockwire_put_u64(w, fcsim_now_us(sim));
            }
            return rc;
        }
        uint64_t ran = 0;
        rc = fcsim_run_until_idle(sim, arg, &ran);
        if (rc == FC_OK || rc == FC_ERR_AGAIN) {
            sockwire_put_u64(w, ran);
        }
        return rc;
    }
    case WIRE_AXIS: {
        uint8_t axis = sockwire_get_u8(&r);
        if (!r.ok || sockwire_left(&r) != 0) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        struct fcsim_axis_state a;
        rc = fcsim_axis(sim, axis, &a);
        if (rc == FC_OK) {
            sockwire_put_axis(w, &a);
        }
        return rc;
    }
    case WIRE_TRIGGER_COUNT:
        if (len != 0) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        sockwire_put_u64(w, fcsim_trigger_count(sim));
        return FC_OK;
    case WIRE_TRIGGER_LOG:
        return op_trigger_log(sim, &r, w);
    case WIRE_IO: {
        if (len != 0) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        struct fcsim_io_state io;
        rc = fcsim_io(sim, &io);
        if (rc == FC_OK) {
            sockwire_put_io(w, &io);
        }
        return rc;
    }
    case WIRE_SET_INPUT: {
        uint8_t input = sockwire_get_u8(&r);
        uint8_t value = sockwire_get_u8(&r);
        if (!r.ok || sockwire_left(&r) != 0 || value > 1) {
            return FC_ERR_INVALID_ARGUMENT;
        }
        return fcsim_set_input(sim, input, value != 0);
    }
    case WIRE_FAULT:
        return op_fault(sim, payload, len, w);
    default:
        return FC_ERR_PROTOCOL;
    }
}

static int hello(struct server *s, struct server_conn *c, const uint8_t *payload, size_t len, struct sockwire_w *w)
{
    struct sockwire_r r;
    sockwire_r_init(&r, payload, len);
    uint32_t magic = sockwire_get_u32(&r);
    uint16_t major = sockwire_get_u16(&r);
    (void)sockwire_get_u16(&r);
    sockwire_put_u16(w, WIRE_MAJOR);
    sockwire_put_u16(w, WIRE_MINOR);
    sockwire_put_u16(w, (uint16_t)s->count);
    if (!r.ok || sockwire_left(&r) != 0 || magic != WIRE_MAGIC || major != WIRE_MAJOR) {
        return FC_ERR_PROTOCOL;
    }
    c->hello = true;
    return FC_OK;
}

size_t server_handle(struct server *s, struct server_conn *conn, const struct sockwire_header *h,
                     const uint8_t *payload, uint8_t *out, size_t cap, bool *close_after)
{
    struct sockwire_w w;
    sockwire_w_init(&w, out + WIRE_HEADER + 4, cap - WIRE_HEADER - 4);
    int rc;
    *close_after = false;
    if (h->op == WIRE_HELLO) {
        rc = hello(s, conn, payload, h->len, &w);
        *close_after = rc != FC_OK;
    } else if (!conn->hello) {
        rc = FC_ERR_PROTOCOL;
        *close_after = true;
    } else if (h->ctrl >= s->count) {
        rc = FC_ERR_RANGE;
    } else {
        rc = dispatch(s, conn, h->ctrl, h->op, payload, h->len, &w);
    }
    if (!w.ok) { /* cannot happen with the documented limits; answer without a payload rather than truncate */
        w.n = 0;
        rc = FC_ERR_NO_MEMORY;
    }
    if (rc < 0 && rc != FC_ERR_INVALID_ARGUMENT && h->op != WIRE_HELLO && h->op != WIRE_RUN_IDLE) {
        w.n = 0;
    }
    struct sockwire_header rh = {
        .len = (uint32_t)(4 + w.n), .op = (uint16_t)(h->op | WIRE_RESPONSE), .ctrl = h->ctrl, .tag = h->tag};
    sockwire_put_header(out, &rh);
    struct sockwire_w st;
    sockwire_w_init(&st, out + WIRE_HEADER, 4);
    sockwire_put_u32(&st, (uint32_t)rc);
    return WIRE_HEADER + 4 + w.n;
}

void server_conn_closed(struct server *s, const struct server_conn *conn)
{
    for (unsigned i = 0; i < s->count; i++) {
        if (s->owner[i] == conn->id) {
            s->owner[i] = -1;
        }
    }
}
