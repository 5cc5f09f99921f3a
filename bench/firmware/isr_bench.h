/* isr_bench.h — a worst-case 3-axis move driven through the step interrupt, with a minimal HAL whose members cost
 * about what the STM32 port's register accesses cost; portable C so the same scenario runs on the host (callgrind,
 * ptrace single-stepping) and cross-compiled for the Cortex-M4 (QEMU instruction count).
 * SPDX-License-Identifier: MIT */
#ifndef BENCH_FIRMWARE_ISR_BENCH_H
#define BENCH_FIRMWARE_ISR_BENCH_H

#include <stdbool.h>
#include <stdint.h>

#include "fwcore/core.h"

/** Scenarios. */
enum bench_scenario {
    BENCH_STAGGERED = 0, /**< 3 axes (50 kHz allowed each, held at the 100 kHz aggregate cap) with different
                              lengths: steps rarely coincide, so almost every interrupt serves one axis (the worst
                              case for the aggregate rate) */
    BENCH_COINCIDENT = 1 /**< 3 axes with equal lengths: every interrupt serves three axes */
};

/** The bench's HAL and world. */
struct bench {
    struct hal_ops ops;
    struct fw_core core;
    uint32_t now; /**< virtual timer ticks */
    uint32_t armed_at;
    bool armed;
    uint32_t pins;   /**< step outputs, toggled like a GPIO output data register */
    uint32_t inputs; /**< input pin levels */
    uint64_t steps;  /**< step pulses emitted */
    uint64_t isr_calls;
    uint8_t flash[HAL_CONFIG_SLOTS][512];
    uint8_t tx_sink;
};

/** Boot the core on the bench HAL, configure 3 axes, home them and start the move of `scenario`.
 *  `scale` divides the move length (1 = full move; larger = shorter move with the same phases). Returns false if
 *  a request was refused (a bench bug). */
bool bench_setup(struct bench *b, enum bench_scenario scenario, uint32_t scale);

/** True while the move runs (the step timer is armed). */
bool bench_running(const struct bench *b);

/** Advance virtual time to the armed tick (what the timer hardware does). */
void bench_advance(struct bench *b);

/** One step interrupt, as the port's timer IRQ handler calls it (noinline: the unit that is measured). */
void bench_isr(struct bench *b);

/** The irreducible work of any step interrupt, for the baseline: one step() and one timer_arm() through the HAL. */
void bench_isr_baseline(struct bench *b);

#endif /* BENCH_FIRMWARE_ISR_BENCH_H */
