/* limit_switch: a limit switch at a fixed position — NO/NC contact, contact bounce, stuck and missing faults.
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_LIMIT_SWITCH_H
#define FCSIM_LIMIT_SWITCH_H

#include <stdbool.h>
#include <stdint.h>

#include "fcsim/sim.h"

/** One switch: where it is, how it is wired, and when its contact last changed. */
struct limit_switch {
    struct fcsim_switch_cfg cfg;
    enum fcsim_end end;
    int64_t at_steps; /**< pressed at steps <= at_steps (MIN) or >= at_steps (MAX) */
    enum fcsim_switch_fault fault;
    bool pressed;         /**< mechanical contact state (after fault), settled */
    bool changed;         /**< the contact changed at least once (else nothing bounces) */
    uint64_t changed_ns;  /**< virtual time of the last contact change (bounce window start) */
    uint64_t bounce_salt; /**< varies the chatter pattern per switch and per change */
};

/** Set up switch `end` with its position converted to steps (steps_per_mm) at head position `steps`. */
void limit_switch_init(struct limit_switch *sw, const struct fcsim_switch_cfg *cfg, enum fcsim_end end,
                       double steps_per_mm, int64_t steps, uint64_t salt);

/** Tell the switch the head is now at `steps` (time `now_ns`). Returns true if the contact changed. */
bool limit_switch_update(struct limit_switch *sw, int64_t steps, uint64_t now_ns);

/** Apply a fault; the contact is re-evaluated at `steps`. */
void limit_switch_set_fault(struct limit_switch *sw, enum fcsim_switch_fault f, int64_t steps, uint64_t now_ns);

/** Electrical level the firmware reads at `now_ns`: NO → 1 when pressed, NC → 0 when pressed (an absent switch reads
 *  as an NO switch that is never pressed); during bounce_us after a change the level chatters pseudo-randomly. */
bool limit_switch_level(const struct limit_switch *sw, uint64_t now_ns);

/** Virtual time after which the level is settled (no chatter), i.e. changed_ns + bounce. */
uint64_t limit_switch_settled_ns(const struct limit_switch *sw);

#endif
