/* Embedded flash interface (FLASH) register map and bits (RM0383 §3.8). */
/* SPDX-License-Identifier: MIT */
#ifndef FC_STM32_REGS_FLASH_H
#define FC_STM32_REGS_FLASH_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    volatile uint32_t ACR;     /* 0x00 access control: latency, caches, prefetch (§3.8.1) */
    volatile uint32_t KEYR;    /* 0x04 key to unlock FLASH_CR (§3.8.2) */
    volatile uint32_t OPTKEYR; /* 0x08 */
    volatile uint32_t SR;      /* 0x0C status (§3.8.4) */
    volatile uint32_t CR;      /* 0x10 control (§3.8.5) */
    volatile uint32_t OPTCR;   /* 0x14 */
} flash_regs_t;

_Static_assert(offsetof(flash_regs_t, CR) == 0x10, "FLASH_CR offset");

#define FLASH_IF ((flash_regs_t *)0x40023C00u)

#define FLASH_ACR_LATENCY(ws)  ((uint32_t)(ws) << 0)
#define FLASH_ACR_LATENCY_MASK (0xFu << 0)
#define FLASH_ACR_PRFTEN       (1u << 8)
#define FLASH_ACR_ICEN         (1u << 9)
#define FLASH_ACR_DCEN         (1u << 10)
#define FLASH_ACR_ICRST        (1u << 11)
#define FLASH_ACR_DCRST        (1u << 12)

#define FLASH_KEY1 0x45670123u
#define FLASH_KEY2 0xCDEF89ABu

#define FLASH_SR_EOP    (1u << 0)
#define FLASH_SR_OPERR  (1u << 1)
#define FLASH_SR_WRPERR (1u << 4)
#define FLASH_SR_PGAERR (1u << 5)
#define FLASH_SR_PGPERR (1u << 6)
#define FLASH_SR_PGSERR (1u << 7)
#define FLASH_SR_RDERR  (1u << 8)
#define FLASH_SR_BSY    (1u << 16)
#define FLASH_SR_ERRORS                                                                                                \
    (FLASH_SR_OPERR | FLASH_SR_WRPERR | FLASH_SR_PGAERR | FLASH_SR_PGPERR | FLASH_SR_PGSERR | FLASH_SR_RDERR)

#define FLASH_CR_PG         (1u << 0)
#define FLASH_CR_SER        (1u << 1)
#define FLASH_CR_SNB(n)     ((uint32_t)(n) << 3)
#define FLASH_CR_SNB_MASK   (0xFu << 3)
#define FLASH_CR_PSIZE_X32  (2u << 8) /* 32-bit parallelism: needs VDD 2.7..3.6 V (§3.5.1) */
#define FLASH_CR_PSIZE_MASK (3u << 8)
#define FLASH_CR_STRT       (1u << 16)
#define FLASH_CR_LOCK       (1u << 31)

#endif
