/* Assertion macros for the host device-layer C tests: the shared ones (tests/common/check.h), plus device-layer
 * result-code names (EXPECT_RC) and SKIP (ctest exit code 77).
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_TESTS_HOST_CHECK_H
#define FILTERCAM_TESTS_HOST_CHECK_H

#include "../common/check.h"
#include "filtercam/device.h"

/* A device-layer call must give `want` (FC_OK, an FC_ERR_*, or a protocol error code). */
#define EXPECT_RC(expr, want)                                                                                          \
    do {                                                                                                               \
        int er_ = (expr), ew_ = (want);                                                                                \
        if (er_ != ew_) {                                                                                              \
            g_failures++;                                                                                              \
            fprintf(stderr, "%s:%d: %s gave %s (%d), expected %s\n", __FILE__, __LINE__, #expr, fc_result_name(er_),   \
                    er_, fc_result_name(ew_));                                                                         \
        }                                                                                                              \
    } while (0)

/* Skip a test that needs something this machine lacks (ctest SKIP_RETURN_CODE 77). */
#define SKIP(why)                                                                                                      \
    do {                                                                                                               \
        fprintf(stderr, "SKIP: %s\n", (why));                                                                          \
        return 77;                                                                                                     \
    } while (0)

#endif
