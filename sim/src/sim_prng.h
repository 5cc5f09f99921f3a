/* sim_prng: the simulator's seeded pseudo-random generator (xoshiro256**, seeded by splitmix64), deterministic per seed.
 * SPDX-License-Identifier: MIT */
#ifndef FCSIM_SIM_PRNG_H
#define FCSIM_SIM_PRNG_H

#include <stdint.h>

/** Generator state; one per simulated controller so runs are reproducible. */
struct sim_prng {
    uint64_t s[4];
};

/** Seed the generator (any value, 0 included). */
void sim_prng_seed(struct sim_prng *p, uint64_t seed);

/** Next 64 random bits. */
uint64_t sim_prng_next(struct sim_prng *p);

/** Uniform double in [0, 1). */
double sim_prng_unit(struct sim_prng *p);

/** True with probability `p` (p <= 0: never, p >= 1: always; consumes no randomness at either extreme). */
int sim_prng_chance(struct sim_prng *p, double prob);

/** Uniform integer in [0, n) for n > 0. */
uint64_t sim_prng_below(struct sim_prng *p, uint64_t n);

/** A stateless 64-bit mix of `x` (splitmix64 finaliser), for deterministic per-event noise. */
uint64_t sim_prng_mix(uint64_t x);

#endif
