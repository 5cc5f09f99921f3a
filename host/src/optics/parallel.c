/* A minimal deterministic parallel-for on pthreads (atomic work counter, caller participates).
 * SPDX-License-Identifier: MIT */
#include "optics/parallel.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>

#define PARALLEL_MAX_THREADS 256

typedef struct parallel_job {
    parallel_fn fn;
    void *ctx;
    int64_t count;
    atomic_int_fast64_t next;
} parallel_job;

typedef struct parallel_worker {
    parallel_job *job;
    int32_t id;
} parallel_worker;

static void run(parallel_job *job, int32_t id)
{
    for (;;) {
        const int64_t i = atomic_fetch_add(&job->next, 1);
        if (i >= job->count) {
            return;
        }
        job->fn(job->ctx, i, id);
    }
}

static void *thread_main(void *arg)
{
    parallel_worker *w = arg;
    run(w->job, w->id);
    return NULL;
}

int32_t parallel_for(int32_t threads, int64_t count, parallel_fn fn, void *ctx)
{
    parallel_job job = {.fn = fn, .ctx = ctx, .count = count};
    atomic_init(&job.next, 0);
    if (threads > PARALLEL_MAX_THREADS) {
        threads = PARALLEL_MAX_THREADS;
    }
    if (threads > count) {
        threads = (int32_t)(count > 0 ? count : 1);
    }
    pthread_t tid[PARALLEL_MAX_THREADS];
    parallel_worker workers[PARALLEL_MAX_THREADS];
    int32_t started = 0;
    for (int32_t t = 1; t < threads; ++t) {
        workers[t] = (parallel_worker){.job = &job, .id = t};
        if (pthread_create(&tid[t], NULL, thread_main, &workers[t]) != 0) {
            break;
        }
        started = t;
    }
    run(&job, 0);
    for (int32_t t = 1; t <= started; ++t) {
        (void)pthread_join(tid[t], NULL);
    }
    return started + 1;
}
