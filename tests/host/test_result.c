/* The one result table: every host code has a unique FC_ERR_ name and a message; positive codes are the protocol's.
 * SPDX-License-Identifier: MIT */
#include <string.h>

#include "check.h"
#include "filtercam/result.h"

int main(void)
{
    EXPECT(strcmp(fc_result_name(FC_OK), "FC_OK") == 0);
    for (fc_result r = -1; r >= FC_ERR_LAST_; r--) {
        const char *name = fc_result_name(r);
        EXPECT(strncmp(name, "FC_ERR_", 7) == 0);
        EXPECT(fc_result_message(r)[0] != '\0');
        EXPECT(fc_result_remedy(r) != NULL);
        for (fc_result q = r + 1; q < 0; q++) {
            EXPECT(strcmp(name, fc_result_name(q)) != 0);
        }
    }
    EXPECT(strcmp(fc_result_name(FC_ERR_TIMEOUT), "FC_ERR_TIMEOUT") == 0);
    EXPECT(strstr(fc_result_remedy(FC_ERR_ACCESS), "70-filtercam.rules") != NULL);
    /* a controller's refusal passes through as the protocol's code, with the protocol's text */
    EXPECT(strcmp(fc_result_name((fc_result)FCP_ERR_OUT_OF_TRAVEL), "OUT_OF_TRAVEL") == 0);
    EXPECT(strcmp(fc_result_remedy((fc_result)FCP_ERR_OUT_OF_TRAVEL), fcp_err_remedy(FCP_ERR_OUT_OF_TRAVEL)) == 0);
    EXPECT(strcmp(fc_result_name(FC_ERR_LAST_ - 1), "UNKNOWN") == 0);
    EXPECT(strcmp(fc_result_message(FC_ERR_LAST_ - 1), "unknown result code") == 0);
    TEST_DONE();
}
