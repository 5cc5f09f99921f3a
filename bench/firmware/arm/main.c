/* main.c — the ISR bench scenario on the Cortex-M4 under QEMU -icount: SysTick (CPU clock) measures each step
 * interrupt; a block of exactly 1000 instructions calibrates ticks per instruction in the same run.
 * SPDX-License-Identifier: MIT */
#include <stdint.h>

#include "../isr_bench.h"
#include "semihost.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)

static struct bench g_bench;
#define HIST 2048u /* per-call histogram in SysTick ticks (about 1.3 per instruction at -icount shift=3) */
static uint32_t g_hist[HIST];

static uint32_t now(void)
{
    return SYST_CVR; /* 24-bit down-counter */
}

static uint32_t elapsed(uint32_t t0, uint32_t t1)
{
    return (t0 - t1) & 0xFFFFFFu;
}

/* Ticks taken by exactly 1000 NOPs plus the two counter reads (the reads are measured separately). */
static uint32_t calibrate(void)
{
    uint32_t t0 = now();
    __asm volatile(".rept 1000\n\tnop\n\t.endr" ::: "memory");
    uint32_t t1 = now();
    return elapsed(t0, t1);
}

static uint32_t empty(void)
{
    uint32_t t0 = now();
    uint32_t t1 = now();
    return elapsed(t0, t1);
}

static void put(const char *key, uint64_t v)
{
    char buf[64];
    unsigned n = 0;
    while (*key && n < 40) {
        buf[n++] = *key++;
    }
    buf[n++] = '=';
    char digits[21];
    unsigned k = 0;
    do {
        digits[k++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0 && k < 20);
    while (k > 0) {
        buf[n++] = digits[--k];
    }
    buf[n++] = ' ';
    buf[n] = '\0';
    semihost_puts(buf);
}

static void scenario(enum bench_scenario sc, uint32_t scale)
{
    struct bench *b = &g_bench;
    if (!bench_setup(b, sc, scale)) {
        semihost_puts("arm bench: setup failed\n");
        semihost_exit(1);
    }
    uint32_t overhead = empty(), prev = b->armed_at;
    uint64_t sum = 0, calls = 0;
    for (unsigned i = 0; i < HIST; i++) {
        g_hist[i] = 0;
    }
    uint32_t worst = 0, worst_fast = 0;
    uint64_t worst_at = 0;
    while (bench_running(b)) {
        bench_advance(b);
        uint32_t spacing = b->now - prev;
        prev = b->now;
        uint32_t t0 = now();
        bench_isr(b);
        uint32_t d = elapsed(t0, now()) - overhead;
        sum += d;
        calls++;
        if (d > worst) {
            worst = d;
            worst_at = calls - 1u;
        }
        g_hist[d < HIST ? d : HIST - 1u]++;
        if (spacing != 0 && spacing < 9600u && d > worst_fast) {
            worst_fast = d;
        }
    }
    uint64_t steps = b->steps;
    uint64_t base = 0;
    for (unsigned i = 0; i < 1000u; i++) {
        uint32_t t0 = now();
        bench_isr_baseline(b);
        base += elapsed(t0, now()) - overhead;
    }
    uint64_t acc = 0;
    uint32_t p99 = 0, median = 0;
    for (uint32_t i = 0; i < HIST; i++) {
        acc += g_hist[i];
        if (median == 0 && acc * 2u >= calls) {
            median = i;
        }
        if (p99 == 0 && acc * 100u >= calls * 99u) {
            p99 = i;
        }
    }
    semihost_puts(sc == BENCH_STAGGERED ? "scenario=staggered " : "scenario=coincident ");
    put("scale", scale);
    put("isr_calls", calls);
    put("steps", steps);
    put("sum_ticks", sum);
    put("worst_ticks", worst);
    put("worst_call", worst_at);
    put("worst_fast_ticks", worst_fast);
    put("p99_ticks", p99);
    put("median_ticks", median);
    put("baseline_ticks_x1000", base);
    semihost_puts("\n");
}

int main(void)
{
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0;
    SYST_CSR = 5u; /* enable, processor clock, no interrupt */
    uint32_t overhead = empty(), cal = calibrate() - overhead;
    put("calib_ticks_per_1000_instr", cal);
    semihost_puts("\n");
    scenario(BENCH_STAGGERED, 1);
    scenario(BENCH_COINCIDENT, 1);
    scenario(BENCH_STAGGERED, 20);
    semihost_exit(0);
    return 0;
}
