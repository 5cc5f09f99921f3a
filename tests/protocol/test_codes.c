/* Error, fault and state tables: every code has a name, meaning and remedy; lookups; version mismatch message.
 * SPDX-License-Identifier: MIT */
#include <string.h>

#include "check.h"
#include "fcproto/messages.h"
#include "fcproto/version.h"

int main(void)
{
    for (int e = 0; e < FCP_ERR_COUNT_; e++) {
        EXPECT(strcmp(fcp_err_name((fcp_err_t)e), "UNKNOWN") != 0);
        EXPECT(strlen(fcp_err_meaning((fcp_err_t)e)) > 5 && strlen(fcp_err_remedy((fcp_err_t)e)) > 3);
    }
    EXPECT(strcmp(fcp_err_name(FCP_ERR_BAD_CRC), "BAD_CRC") == 0);
    EXPECT(strcmp(fcp_err_name((fcp_err_t)200), "UNKNOWN") == 0);
    EXPECT(fcp_err_on_wire(FCP_ERR_QUEUE_FULL) && !fcp_err_on_wire(FCP_ERR_BAD_CRC));
    for (int f = 1; f < FCP_FAULT_COUNT_; f++) {
        EXPECT(strlen(fcp_fault_remedy((fcp_fault_t)f)) > 10);
    }
    EXPECT(strcmp(fcp_fault_name(FCP_FAULT_WATCHDOG), "WATCHDOG") == 0);
    EXPECT(strcmp(fcp_fault_name((fcp_fault_t)77), "UNKNOWN") == 0);
    EXPECT(strcmp(fcp_state_name(FCP_STATE_ESTOP), "ESTOP") == 0);
    EXPECT(strcmp(fcp_state_name((fcp_state_t)9), "UNKNOWN") == 0);
    EXPECT(strlen(fcp_state_doc(FCP_STATE_IDLE)) > 10);

    fcp_cfg_info_t c;
    EXPECT(fcp_cfg_lookup(FCP_CFG_QUEUE_LOW_MARK, &c) && c.def == 2 && strcmp(c.name, "QUEUE_LOW_MARK") == 0);
    EXPECT(fcp_cfg_lookup(FCP_CFG_AXIS(1, 5), &c) && strcmp(c.name, "max_velocity_um_s") == 0 && c.max == 2000000);
    EXPECT(fcp_cfg_lookup(FCP_CFG_AXIS(3, 12), &c) && strcmp(c.name, "settle_us") == 0);
    EXPECT(!fcp_cfg_lookup(FCP_CFG_AXIS(0, 0), &c));
    EXPECT(!fcp_cfg_lookup(FCP_CFG_AXIS(0, 13), &c));
    EXPECT(!fcp_cfg_lookup(FCP_CFG_AXIS(4, 1), &c));
    EXPECT(!fcp_cfg_lookup(0x0999, &c));

    char msg[200];
    EXPECT_ERR(fcp_version_check(FCP_PROTO_MAJOR, 77, msg, sizeof msg), FCP_ERR_OK);
    EXPECT(msg[0] == '\0');
    EXPECT_ERR(fcp_version_check(FCP_PROTO_MAJOR + 1, 3, msg, sizeof msg), FCP_ERR_VERSION);
    EXPECT(strstr(msg, "protocol 2.3") != NULL && strstr(msg, "speaks 1.0") != NULL);
    EXPECT(strstr(msg, "update the host software") != NULL);
    EXPECT_ERR(fcp_version_check(0, 9, msg, sizeof msg), FCP_ERR_VERSION);
    EXPECT(strstr(msg, "protocol 0.9") != NULL && strstr(msg, "update the controller firmware") != NULL);
    EXPECT_ERR(fcp_version_check(250, 255, msg, 10), FCP_ERR_VERSION); /* truncated, still terminated */
    EXPECT_EQ(strlen(msg), 9);
    EXPECT_ERR(fcp_version_check(2, 0, NULL, 0), FCP_ERR_VERSION);
    TEST_DONE();
}
