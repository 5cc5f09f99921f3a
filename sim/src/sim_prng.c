/* sim_prng: xoshiro256** seeded with splitmix64 (Blackman & Vigna), the simulator's only source of randomness.
 * SPDX-License-Identifier: MIT */
#include "sim_prng.h"

uint64_t sim_prng_mix(uint64_t x)
{
    x += 0x9E3779B97F4A7C15u;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9u;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBu;
    return x ^ (x >> 31);
}

void sim_prng_seed(struct sim_prng *p, uint64_t seed)
{
    for (unsigned i = 0; i < 4; i++) {
        seed += 0x9E3779B97F4A7C15u;
        p->s[i] = sim_prng_mix(seed);
    }
}

static uint64_t rotl(uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

uint64_t sim_prng_next(struct sim_prng *p)
{
    uint64_t *s = p->s;
    const uint64_t result = rotl(s[1] * 5u, 7) * 9u;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

double sim_prng_unit(struct sim_prng *p)
{
    return (double)(sim_prng_next(p) >> 11) * 0x1.0p-53;
}

int sim_prng_chance(struct sim_prng *p, double prob)
{
    if (!(prob > 0.0)) {
        return 0;
    }
    if (prob >= 1.0) {
        return 1;
    }
    return sim_prng_unit(p) < prob;
}

uint64_t sim_prng_below(struct sim_prng *p, uint64_t n)
{
    /* Modulo bias is below n / 2^64: irrelevant for fault injection. */
    return sim_prng_next(p) % n;
}
