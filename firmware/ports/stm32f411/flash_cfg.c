/* Flash sector erase and word programming of the configuration slots (RM0383 §3.5 erase and program operations). */
/* SPDX-License-Identifier: MIT */
#include "flash_cfg.h"

#include <stdbool.h>
#include <string.h>

#include "memory_map.h"
#include "regs/flash.h"
#include "wait.h"

/* Sector erase takes up to 2 s in the worst case (datasheet t_ERASE); a status poll is >= 4 cycles at
   <= 96 MHz, so 50 M polls are >= 2 s. Word programming takes at most 100 us. */
#define FLASH_ERASE_POLLS   50000000u
#define FLASH_PROGRAM_POLLS 100000u

/* Results as in enum hal_flash_result (hal.h). */
#define RES_OK   0
#define RES_EIO  (-1)
#define RES_EARG (-2)

static uint32_t slot_addr(uint8_t slot)
{
    return slot == 0u ? FC_CFG_SLOT0_ADDR : FC_CFG_SLOT1_ADDR;
}

static bool range_ok(uint8_t slot, uint32_t offset, uint32_t len)
{
    return slot < 2u && offset <= FC_CFG_SLOT_SIZE && len <= FC_CFG_SLOT_SIZE - offset;
}

static bool unlock(void)
{
    if (FLASH_IF->CR & FLASH_CR_LOCK) {
        FLASH_IF->KEYR = FLASH_KEY1;
        FLASH_IF->KEYR = FLASH_KEY2;
    }
    return (FLASH_IF->CR & FLASH_CR_LOCK) == 0u;
}

/* Ends an operation: clears the command bits, locks, and drops stale lines from the data cache, which would
   otherwise serve the old contents of the rewritten sector (RM0383 §3.4.2 / §3.5). */
static void finish(void)
{
    FLASH_IF->CR &= ~(FLASH_CR_PG | FLASH_CR_SER | FLASH_CR_SNB_MASK);
    FLASH_IF->CR |= FLASH_CR_LOCK;
    uint32_t acr = FLASH_IF->ACR;
    FLASH_IF->ACR = acr & ~FLASH_ACR_DCEN;
    FLASH_IF->ACR = (acr & ~FLASH_ACR_DCEN) | FLASH_ACR_DCRST;
    FLASH_IF->ACR = acr;
}

int flash_cfg_erase(uint8_t slot)
{
    if (slot >= 2u) {
        return RES_EARG;
    }
    if (!wait_bits(&FLASH_IF->SR, FLASH_SR_BSY, 0u, FLASH_PROGRAM_POLLS) || !unlock()) {
        return RES_EIO;
    }
    FLASH_IF->SR = FLASH_SR_ERRORS | FLASH_SR_EOP; /* rc_w1 */
    uint32_t sector = slot == 0u ? FC_CFG_SLOT0_SECTOR : FC_CFG_SLOT1_SECTOR;
    FLASH_IF->CR = (FLASH_IF->CR & ~(FLASH_CR_SNB_MASK | FLASH_CR_PSIZE_MASK | FLASH_CR_PG)) | FLASH_CR_PSIZE_X32 |
                   FLASH_CR_SER | FLASH_CR_SNB(sector);
    FLASH_IF->CR |= FLASH_CR_STRT;
    bool done = wait_bits(&FLASH_IF->SR, FLASH_SR_BSY, 0u, FLASH_ERASE_POLLS);
    bool err = (FLASH_IF->SR & FLASH_SR_ERRORS) != 0u;
    finish();
    if (!done || err) {
        return RES_EIO;
    }
    const uint32_t *p = (const uint32_t *)slot_addr(slot);
    for (uint32_t i = 0; i < FC_CFG_SLOT_SIZE / 4u; i++) {
        if (p[i] != 0xFFFFFFFFu) {
            return RES_EIO;
        }
    }
    return RES_OK;
}

int flash_cfg_program(uint8_t slot, uint32_t offset, const void *data, uint32_t len)
{
    if (!range_ok(slot, offset, len) || (offset % FLASH_CFG_ALIGN) != 0u || (len % FLASH_CFG_ALIGN) != 0u ||
        (data == NULL && len != 0u)) {
        return RES_EARG;
    }
    if (len == 0u) {
        return RES_OK;
    }
    if (!wait_bits(&FLASH_IF->SR, FLASH_SR_BSY, 0u, FLASH_PROGRAM_POLLS) || !unlock()) {
        return RES_EIO;
    }
    FLASH_IF->SR = FLASH_SR_ERRORS | FLASH_SR_EOP;
    FLASH_IF->CR = (FLASH_IF->CR & ~(FLASH_CR_PSIZE_MASK | FLASH_CR_SER)) | FLASH_CR_PSIZE_X32 | FLASH_CR_PG;
    volatile uint32_t *dst = (volatile uint32_t *)(slot_addr(slot) + offset);
    const uint8_t *src = data;
    bool ok = true;
    for (uint32_t i = 0; ok && i < len / 4u; i++) {
        uint32_t w;
        memcpy(&w, src + 4u * i, 4u);
        dst[i] = w;
        ok = wait_bits(&FLASH_IF->SR, FLASH_SR_BSY, 0u, FLASH_PROGRAM_POLLS) && (FLASH_IF->SR & FLASH_SR_ERRORS) == 0u;
    }
    finish();
    if (!ok || memcmp((const void *)(slot_addr(slot) + offset), data, len) != 0) {
        return RES_EIO;
    }
    return RES_OK;
}

int flash_cfg_read(uint8_t slot, uint32_t offset, void *buf, uint32_t len)
{
    if (!range_ok(slot, offset, len) || (buf == NULL && len != 0u)) {
        return RES_EARG;
    }
    memcpy(buf, (const void *)(slot_addr(slot) + offset), len);
    return RES_OK;
}
