/* SPDX-License-Identifier: MIT */
/* The bounded event queue: order, drop-oldest overflow, timeouts, wake, close, and a two-thread hand-off. */
#include <pthread.h>

#include "check.h"
#include "common/monotime.h"
#include "device/evqueue.h"

static void test_order_and_overflow(void)
{
    fc_evq q;
    EXPECT_RC(fc_evq_init(&q, sizeof(int), 4), FC_OK);
    for (int i = 0; i < 6; i++) {
        fc_evq_push(&q, &i);
    }
    EXPECT_EQ(fc_evq_count(&q), 4);
    EXPECT_EQ(fc_evq_dropped(&q), 2);
    for (int want = 2; want < 6; want++) {
        int v = -1;
        EXPECT_RC(fc_evq_pop(&q, &v, 0), FC_OK);
        EXPECT_EQ(v, want); /* the two oldest were dropped */
    }
    int v;
    int64_t t0 = fc_mono_us();
    EXPECT_RC(fc_evq_pop(&q, &v, 30), FC_ERR_AGAIN);
    EXPECT(fc_mono_us() - t0 >= 30000);
    fc_evq_wake(&q);
    EXPECT_RC(fc_evq_pop(&q, &v, -1), FC_ERR_INTERRUPTED);
    int x = 7;
    fc_evq_push(&q, &x);
    fc_evq_close(&q);
    EXPECT_RC(fc_evq_pop(&q, &v, -1), FC_OK);
    EXPECT_EQ(v, 7);
    EXPECT_RC(fc_evq_pop(&q, &v, -1), FC_ERR_CLOSED);
    fc_evq_destroy(&q);
    EXPECT_RC(fc_evq_init(&q, 0, 4), FC_ERR_INVALID_ARGUMENT);
}

enum { N = 20000 };

static void *producer(void *arg)
{
    fc_evq *q = arg;
    for (int i = 0; i < N; i++) {
        fc_evq_push(q, &i);
    }
    fc_evq_close(q);
    return NULL;
}

/* With a queue as large as the stream nothing is dropped and everything arrives in order. */
static void test_threads(void)
{
    fc_evq q;
    EXPECT_RC(fc_evq_init(&q, sizeof(int), N), FC_OK);
    pthread_t t;
    EXPECT_EQ(pthread_create(&t, NULL, producer, &q), 0);
    int next = 0, v, rc;
    while ((rc = fc_evq_pop(&q, &v, -1)) == FC_OK) {
        EXPECT_EQ(v, next);
        next = v + 1;
    }
    EXPECT_RC(rc, FC_ERR_CLOSED);
    EXPECT_EQ(next, N);
    pthread_join(t, NULL);
    fc_evq_destroy(&q);
}

int main(void)
{
    test_order_and_overflow();
    test_threads();
    TEST_DONE();
}
