/* limit_switch: contact state from position, then NO/NC polarity and chatter during the bounce window.
 * SPDX-License-Identifier: MIT */
#include "limit_switch.h"

#include <math.h>

#include "sim_prng.h"

/** Chatter changes at most once per this many ns inside the bounce window. */
#define CHATTER_NS 20000u

static bool contact(const struct limit_switch *sw, int64_t steps)
{
    if (!sw->cfg.present) {
        return false;
    }
    switch (sw->fault) {
    case FCSIM_SWITCH_STUCK:
        return true;
    case FCSIM_SWITCH_MISSING:
        return false;
    case FCSIM_SWITCH_WORKING:
        break;
    }
    return sw->end == FCSIM_END_MIN ? steps <= sw->at_steps : steps >= sw->at_steps;
}

void limit_switch_init(struct limit_switch *sw, const struct fcsim_switch_cfg *cfg, enum fcsim_end end,
                       double steps_per_mm, int64_t steps, uint64_t salt)
{
    *sw = (struct limit_switch){0};
    sw->cfg = *cfg;
    sw->end = end;
    sw->at_steps = (int64_t)llround(cfg->position_mm * steps_per_mm);
    sw->bounce_salt = salt;
    sw->pressed = contact(sw, steps);
    sw->changed = false; /* a switch pressed at power-on is settled from the start */
}

static bool apply(struct limit_switch *sw, bool now_pressed, uint64_t now_ns)
{
    if (now_pressed == sw->pressed) {
        return false;
    }
    sw->pressed = now_pressed;
    sw->changed_ns = now_ns;
    sw->changed = true;
    sw->bounce_salt = sim_prng_mix(sw->bounce_salt);
    return true;
}

bool limit_switch_update(struct limit_switch *sw, int64_t steps, uint64_t now_ns)
{
    return apply(sw, contact(sw, steps), now_ns);
}

void limit_switch_set_fault(struct limit_switch *sw, enum fcsim_switch_fault f, int64_t steps, uint64_t now_ns)
{
    sw->fault = f;
    (void)apply(sw, contact(sw, steps), now_ns);
}

uint64_t limit_switch_settled_ns(const struct limit_switch *sw)
{
    return sw->changed_ns + (uint64_t)sw->cfg.bounce_us * 1000u;
}

bool limit_switch_level(const struct limit_switch *sw, uint64_t now_ns)
{
    bool pressed = sw->pressed;
    if (sw->changed && now_ns < limit_switch_settled_ns(sw)) {
        /* Inside the bounce window the contact is open or closed at random, in CHATTER_NS slices. */
        uint64_t slice = (now_ns - sw->changed_ns) / CHATTER_NS;
        pressed = (sim_prng_mix(sw->bounce_salt ^ slice) & 1u) != 0;
    }
    bool no = !sw->cfg.present || sw->cfg.type == FCSIM_SWITCH_NO;
    return no ? pressed : !pressed;
}
