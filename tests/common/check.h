/* Assertion macros shared by the C tests: report the expression, the values and (for codec results) error names,
 * count failures, and make TEST_DONE() the test's exit status.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_TESTS_COMMON_CHECK_H
#define FILTERCAM_TESTS_COMMON_CHECK_H

#include <inttypes.h>
#include <math.h>
#include <stdio.h>

#include "fcproto/codes.h"

static int g_failures;

#define EXPECT(cond)                                                                                                   \
    do {                                                                                                               \
        if (!(cond)) {                                                                                                 \
            g_failures++;                                                                                              \
            fprintf(stderr, "%s:%d: expected %s\n", __FILE__, __LINE__, #cond);                                        \
        }                                                                                                              \
    } while (0)

#define EXPECT_EQ(a, b)                                                                                                \
    do {                                                                                                               \
        int64_t ea_ = (int64_t)(a), eb_ = (int64_t)(b);                                                                \
        if (ea_ != eb_) {                                                                                              \
            g_failures++;                                                                                              \
            fprintf(stderr, "%s:%d: %s = %" PRId64 ", expected %s = %" PRId64 "\n", __FILE__, __LINE__, #a, ea_, #b,   \
                    eb_);                                                                                              \
        }                                                                                                              \
    } while (0)

#define EXPECT_ERR(expr, want)                                                                                         \
    do {                                                                                                               \
        fcp_err_t ee_ = (expr), ew_ = (want);                                                                          \
        if (ee_ != ew_) {                                                                                              \
            g_failures++;                                                                                              \
            fprintf(stderr, "%s:%d: %s gave %s, expected %s\n", __FILE__, __LINE__, #expr, fcp_err_name(ee_),          \
                    fcp_err_name(ew_));                                                                                \
        }                                                                                                              \
    } while (0)

/* A call returning a result code (0 = success) must succeed. */
#define EXPECT_OK(expr)                                                                                                \
    do {                                                                                                               \
        int eo_ = (int)(expr);                                                                                         \
        if (eo_ != 0) {                                                                                                \
            g_failures++;                                                                                              \
            fprintf(stderr, "%s:%d: %s returned %d\n", __FILE__, __LINE__, #expr, eo_);                                \
        }                                                                                                              \
    } while (0)

#define EXPECT_NEAR(a, b, tol)                                                                                         \
    do {                                                                                                               \
        double na_ = (a), nb_ = (b);                                                                                   \
        if (!(fabs(na_ - nb_) <= (tol))) {                                                                             \
            g_failures++;                                                                                              \
            fprintf(stderr, "%s:%d: %s = %.17g, expected %.17g (tol %g)\n", __FILE__, __LINE__, #a, na_, nb_,          \
                    (double)(tol));                                                                                    \
        }                                                                                                              \
    } while (0)

#define TEST_DONE()                                                                                                    \
    do {                                                                                                               \
        if (g_failures)                                                                                                \
            fprintf(stderr, "%d expectation(s) failed\n", g_failures);                                                 \
        return g_failures ? 1 : 0;                                                                                     \
    } while (0)

#endif
