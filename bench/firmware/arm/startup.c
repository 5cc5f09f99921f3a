/* startup.c — vector table and reset handler of the ISR bench image (QEMU netduinoplus2, Cortex-M4).
 * SPDX-License-Identifier: MIT */
#include <stdint.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);
void bench_reset(void);
void bench_fault(void);

void bench_fault(void)
{
    for (;;) {
    }
}

__attribute__((section(".vectors"), used)) static void *const vectors[16] = {&_estack,
                                                                             (void *)bench_reset,
                                                                             (void *)bench_fault,
                                                                             (void *)bench_fault,
                                                                             (void *)bench_fault,
                                                                             (void *)bench_fault,
                                                                             (void *)bench_fault,
                                                                             0,
                                                                             0,
                                                                             0,
                                                                             0,
                                                                             (void *)bench_fault,
                                                                             (void *)bench_fault,
                                                                             0,
                                                                             (void *)bench_fault,
                                                                             (void *)bench_fault};

void bench_reset(void)
{
    uint32_t *src = &_sidata, *dst = &_sdata;
    while (dst < &_edata) {
        *dst++ = *src++;
    }
    for (dst = &_sbss; dst < &_ebss; dst++) {
        *dst = 0;
    }
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20; /* CPACR: FPU access (the hard-float ABI may use it) */
    __asm volatile("dsb\n\tisb" ::: "memory");
    (void)main();
    for (;;) {
    }
}
