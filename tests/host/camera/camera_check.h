/* Assertions of the camera tests: the shared ones plus EXPECT_RESULT for fc_result codes (by message).
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_TESTS_CAMERA_CHECK_H
#define FILTERCAM_TESTS_CAMERA_CHECK_H

#include "check.h"
#include "filtercam/result.h"

#define EXPECT_RESULT(expr, want)                                                                                      \
    do {                                                                                                               \
        fc_result er_ = (expr), ew_ = (want);                                                                          \
        if (er_ != ew_) {                                                                                              \
            g_failures++;                                                                                              \
            fprintf(stderr, "%s:%d: %s gave %s, expected %s\n", __FILE__, __LINE__, #expr, fc_result_message(er_),     \
                    fc_result_message(ew_));                                                                           \
        }                                                                                                              \
    } while (0)

#endif
