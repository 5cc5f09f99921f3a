/* Independent watchdog set-up (RM0383 §15.3 functional description, §15.4 registers). */
/* SPDX-License-Identifier: MIT */
#include "iwdg.h"

#include "regs/dbgmcu.h"
#include "regs/iwdg.h"
#include "wait.h"

/* LSI 32 kHz / 64 = 500 Hz: reload = timeout in ms / 2. */
#define IWDG_PR_DIV64 4u
#define IWDG_RELOAD   (IWDG_TIMEOUT_MS / 2u - 1u)
_Static_assert(IWDG_RELOAD <= IWDG_RLR_MAX, "IWDG reload out of range");

void iwdg_start(void)
{
    DBGMCU_APB1_FZ |= DBGMCU_APB1_FZ_DBG_IWDG_STOP;
    IWDG->KR = IWDG_KEY_START; /* also starts the LSI */
    IWDG->KR = IWDG_KEY_UNLOCK;
    IWDG->PR = IWDG_PR_DIV64;
    IWDG->RLR = IWDG_RELOAD;
    /* The new values cross into the LSI domain within a few LSI cycles (PVU/RVU). */
    (void)wait_bits(&IWDG->SR, IWDG_SR_PVU | IWDG_SR_RVU, 0u, 100000u);
    IWDG->KR = IWDG_KEY_RELOAD;
}

void iwdg_kick(void)
{
    IWDG->KR = IWDG_KEY_RELOAD;
}
