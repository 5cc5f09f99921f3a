/* fault_spec: the text syntax of fault plans ("seed=7,drop=0.05,unplug@2s,…") parsed into struct fcsim_fault.
 * SPDX-License-Identifier: MIT */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fcsim/sim.h"

#define TOKEN_MAX 128

static int fail(char *err, size_t errlen, const char *fmt, ...)
{
    if (err && errlen > 0) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
    return FC_ERR_INVALID_ARGUMENT;
}

/* A time: digits with an optional fraction and unit us (default), ms or s; into µs. */
static int parse_time(const char *s, uint64_t *us)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || errno != 0 || !(v >= 0.0)) {
        return -1;
    }
    double scale = 1.0;
    if (strcmp(end, "") == 0 || strcmp(end, "us") == 0) {
        scale = 1.0;
    } else if (strcmp(end, "ms") == 0) {
        scale = 1e3;
    } else if (strcmp(end, "s") == 0) {
        scale = 1e6;
    } else {
        return -1;
    }
    double t = v * scale;
    if (t > 1.8e19) {
        return -1;
    }
    *us = (uint64_t)llround(t);
    return 0;
}

static int parse_prob(const char *s, double *p)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end != '\0' || errno != 0 || !(v >= 0.0 && v <= 1.0)) {
        return -1;
    }
    *p = v;
    return 0;
}

static int parse_u64(const char *s, uint64_t *v)
{
    char *end = NULL;
    if (*s == '\0' || *s == '-') {
        return -1;
    }
    errno = 0;
    unsigned long long x = strtoull(s, &end, 0);
    if (*end != '\0' || errno != 0) {
        return -1;
    }
    *v = (uint64_t)x;
    return 0;
}

/* "AXIS:REST" → axis 0..3 and the text after the colon. */
static int parse_axis(const char *s, uint8_t *axis, const char **rest)
{
    if (s[0] < '0' || s[0] >= '0' + (int)FCSIM_MAX_AXES || s[1] != ':') {
        return -1;
    }
    *axis = (uint8_t)(s[0] - '0');
    *rest = s + 2;
    return 0;
}

struct link_key {
    const char *name;
    enum fcsim_fault_kind kind;
    enum fcsim_link_dir dir;
};

static const struct link_key link_keys[] = {
    {"drop", FCSIM_FAULT_LINK_DROP, FCSIM_DIR_BOTH},          {"drop-out", FCSIM_FAULT_LINK_DROP, FCSIM_DIR_OUT},
    {"drop-in", FCSIM_FAULT_LINK_DROP, FCSIM_DIR_IN},         {"corrupt", FCSIM_FAULT_LINK_CORRUPT, FCSIM_DIR_BOTH},
    {"corrupt-out", FCSIM_FAULT_LINK_CORRUPT, FCSIM_DIR_OUT}, {"corrupt-in", FCSIM_FAULT_LINK_CORRUPT, FCSIM_DIR_IN},
};

struct event_key {
    const char *name;
    enum fcsim_fault_kind kind;
};

static const struct event_key event_keys[] = {
    {"unplug", FCSIM_FAULT_UNPLUG},
    {"replug", FCSIM_FAULT_REPLUG},
    {"reset", FCSIM_FAULT_RESET},
    {"power-loss", FCSIM_FAULT_POWER_LOSS},
};

struct switch_key {
    const char *name;
    enum fcsim_switch_fault sw;
};

static const struct switch_key switch_keys[] = {
    {"stuck", FCSIM_SWITCH_STUCK}, {"missing", FCSIM_SWITCH_MISSING}, {"working", FCSIM_SWITCH_WORKING}};

/* One token "key=value" or "event[@time]". */
static int parse_token(char *tok, struct fcsim_fault *f, char *err, size_t errlen)
{
    *f = (struct fcsim_fault){.at_us = FCSIM_NOW};
    char *at = strchr(tok, '@');
    if (at) {
        *at = '\0';
        if (parse_time(at + 1, &f->at_us) != 0) {
            return fail(err, errlen, "bad time '%s' in fault '%s'", at + 1, tok);
        }
    }
    char *eq = strchr(tok, '=');
    const char *val = "";
    if (eq) {
        *eq = '\0';
        val = eq + 1;
    }
    for (size_t i = 0; i < sizeof event_keys / sizeof event_keys[0]; i++) {
        if (strcmp(tok, event_keys[i].name) != 0) {
            continue;
        }
        if (eq) {
            return fail(err, errlen, "fault '%s' takes no value (use %s@TIME)", tok, tok);
        }
        f->kind = event_keys[i].kind;
        return FC_OK;
    }
    if (!eq) {
        return fail(err, errlen, "unknown fault '%s'", tok);
    }
    for (size_t i = 0; i < sizeof link_keys / sizeof link_keys[0]; i++) {
        if (strcmp(tok, link_keys[i].name) != 0) {
            continue;
        }
        f->kind = link_keys[i].kind;
        f->dir = link_keys[i].dir;
        if (parse_prob(val, &f->probability) != 0) {
            return fail(err, errlen, "%s needs a probability 0..1, got '%s'", tok, val);
        }
        return FC_OK;
    }
    for (size_t i = 0; i < sizeof switch_keys / sizeof switch_keys[0]; i++) {
        if (strcmp(tok, switch_keys[i].name) != 0) {
            continue;
        }
        const char *rest = NULL;
        f->kind = FCSIM_FAULT_SWITCH;
        f->sw = switch_keys[i].sw;
        if (parse_axis(val, &f->axis, &rest) != 0 || (strcmp(rest, "min") != 0 && strcmp(rest, "max") != 0)) {
            return fail(err, errlen, "%s needs AXIS:min or AXIS:max (axis 0..%u), got '%s'", tok, FCSIM_MAX_AXES - 1,
                        val);
        }
        f->end = strcmp(rest, "min") == 0 ? FCSIM_END_MIN : FCSIM_END_MAX;
        return FC_OK;
    }
    if (strcmp(tok, "missed-steps") == 0) {
        const char *rest = NULL;
        f->kind = FCSIM_FAULT_MISSED_STEPS;
        if (parse_axis(val, &f->axis, &rest) != 0 || parse_prob(rest, &f->probability) != 0) {
            return fail(err, errlen, "missed-steps needs AXIS:FRACTION (fraction 0..1), got '%s'", val);
        }
        return FC_OK;
    }
    struct {
        const char *name;
        enum fcsim_fault_kind kind;
    } numeric[] = {{"seed", FCSIM_FAULT_SEED},
                   {"power-loss-flash", FCSIM_FAULT_POWER_LOSS_FLASH},
                   {"power-loss-erase", FCSIM_FAULT_POWER_LOSS_ERASE}};
    for (size_t i = 0; i < sizeof numeric / sizeof numeric[0]; i++) {
        if (strcmp(tok, numeric[i].name) != 0) {
            continue;
        }
        f->kind = numeric[i].kind;
        if (parse_u64(val, &f->value) != 0) {
            return fail(err, errlen, "%s needs a non-negative integer, got '%s'", tok, val);
        }
        if (f->kind == FCSIM_FAULT_POWER_LOSS_ERASE && f->value == 0) {
            return fail(err, errlen, "power-loss-erase counts from 1 (the next erase)");
        }
        return FC_OK;
    }
    return fail(err, errlen, "unknown fault '%s'", tok);
}

int fcsim_parse_faults(const char *spec, struct fcsim_fault *out, size_t cap, size_t *n, char *err, size_t errlen)
{
    *n = 0;
    if (!spec) {
        return FC_OK;
    }
    const char *p = spec;
    while (*p) {
        const char *comma = strchr(p, ',');
        size_t len = comma ? (size_t)(comma - p) : strlen(p);
        char tok[TOKEN_MAX];
        if (len == 0) {
            return fail(err, errlen, "empty item in fault plan '%s'", spec);
        }
        if (len >= sizeof tok) {
            return fail(err, errlen, "fault item too long in '%s'", spec);
        }
        memcpy(tok, p, len);
        tok[len] = '\0';
        if (*n >= cap) {
            return fail(err, errlen, "too many faults (at most %zu)", cap);
        }
        int rc = parse_token(tok, &out[*n], err, errlen);
        if (rc != FC_OK) {
            return rc;
        }
        (*n)++;
        p += len;
        if (*p == ',') {
            p++;
            if (*p == '\0') {
                return fail(err, errlen, "fault plan '%s' ends with a comma", spec);
            }
        }
    }
    return FC_OK;
}
