/* isr_count.c — runs the bench scenario natively, under callgrind, or single-stepped with ptrace to count the
 * instructions of every step interrupt exactly (x86-64 Linux); see run.py and README.md.
 * SPDX-License-Identifier: MIT */
#define _GNU_SOURCE /* siginfo_t, TRAP_TRACE, ptrace */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ptrace.h>
#include <sys/types.h>
#include <sys/user.h>
#include <sys/wait.h>
#include <unistd.h>

#include "isr_bench.h"

static struct bench g_bench;

/* A call that is counted is bracketed by two int3 traps (x86): the tracer single-steps from one to the next. The
 * opening trap passes the call's index (rax) and the ticks since the previous interrupt (rdx) to the tracer. */
static inline void mark_open(uint64_t index, uint64_t spacing)
{
    __asm__ volatile("int3" ::"a"(index), "d"(spacing) : "memory");
}

static inline void mark_close(void)
{
    __asm__ volatile("int3" ::: "memory");
}

/* True if the next interrupt may end a profile phase (the calls worth tracing besides a uniform sample). */
static bool transition_next(const struct bench *b)
{
    for (unsigned a = 0; a < HAL_MAX_AXES; a++) {
        if ((b->core.st.running & (1u << a)) && b->core.st.gen[a].left <= 1) {
            return true;
        }
    }
    return !b->core.st.running;
}

/* Run the move to its end; trace == 0: plain; else bracket the calls chosen by `stride` with markers. */
static void run(enum bench_scenario sc, uint32_t scale, unsigned stride)
{
    struct bench *b = &g_bench;
    if (!bench_setup(b, sc, scale)) {
        fprintf(stderr, "fw_bench_isr: scenario setup failed\n");
        exit(2);
    }
    uint64_t i = 0;
    uint32_t prev = b->armed_at;
    while (bench_running(b)) {
        bench_advance(b);
        bool traced = stride != 0 && (i < 300 || i % stride == 0 || transition_next(b));
        if (traced) {
            mark_open(i, b->now - prev);
        }
        bench_isr(b);
        if (traced) {
            mark_close();
        }
        prev = b->now;
        i++;
    }
    uint64_t steps = b->steps;
    /* the baseline: as many calls of the irreducible interrupt */
    for (uint64_t k = 0; k < b->isr_calls; k++) {
        bool traced = stride != 0 && k < 1000;
        if (traced) {
            mark_open(UINT64_MAX, 0);
        }
        bench_isr_baseline(b);
        if (traced) {
            mark_close();
        }
    }
    printf("scenario=%s scale=%u isr_calls=%llu steps=%llu steps_per_call=%.3f\n",
           sc == BENCH_STAGGERED ? "staggered" : "coincident", scale, (unsigned long long)b->isr_calls,
           (unsigned long long)steps, (double)steps / (double)b->isr_calls);
    fflush(stdout);
}

struct traced {
    uint64_t count, index, spacing;
};

static int cmp_count(const void *a, const void *b)
{
    uint64_t x = ((const struct traced *)a)->count, y = ((const struct traced *)b)->count;
    return x < y ? -1 : x > y;
}

/* Parent side: count single steps between marker pairs. Prints the distribution, the worst call overall and the
 * worst among calls less than 9600 ticks (100 us at 96 MHz) after the previous interrupt. */
static int trace(enum bench_scenario sc, uint32_t scale, unsigned stride)
{
    fflush(stdout);
    pid_t pid = fork();
    if (pid < 0) {
        return perror("fork"), 1;
    }
    if (pid == 0) {
        ptrace(PTRACE_TRACEME, 0, NULL, NULL);
        raise(SIGSTOP);
        run(sc, scale, stride);
        _exit(0);
    }
    int st;
    size_t cap = 1 << 20, n = 0, nb = 0;
    struct traced *t = malloc(cap * sizeof *t);
    uint64_t base = 0;
    if (t == NULL || waitpid(pid, &st, 0) < 0) {
        return 1;
    }
    ptrace(PTRACE_CONT, pid, NULL, NULL);
    for (;;) {
        if (waitpid(pid, &st, 0) < 0 || WIFEXITED(st)) {
            break;
        }
        if (!WIFSTOPPED(st) || WSTOPSIG(st) != SIGTRAP) {
            ptrace(PTRACE_CONT, pid, NULL, (void *)(long)WSTOPSIG(st));
            continue;
        }
        struct user_regs_struct regs;
        ptrace(PTRACE_GETREGS, pid, NULL, &regs);
        uint64_t k = 0;
        for (;;) {
            ptrace(PTRACE_SINGLESTEP, pid, NULL, NULL);
            if (waitpid(pid, &st, 0) < 0 || !WIFSTOPPED(st)) {
                break;
            }
            siginfo_t si;
            ptrace(PTRACE_GETSIGINFO, pid, NULL, &si);
            if (si.si_code != TRAP_TRACE) {
                break; /* the closing int3 */
            }
            k++;
        }
        if (regs.rax == UINT64_MAX) {
            base += k;
            nb++;
        } else if (n < cap) {
            t[n++] = (struct traced){k, regs.rax, regs.rdx};
        }
        ptrace(PTRACE_CONT, pid, NULL, NULL);
    }
    if (n == 0 || nb == 0) {
        return fprintf(stderr, "fw_bench_isr: nothing traced\n"), 1;
    }
    struct traced worst = t[0], worst_fast = {0, 0, 0};
    uint64_t sum = 0;
    for (size_t i = 0; i < n; i++) {
        sum += t[i].count;
        if (t[i].count > worst.count) {
            worst = t[i];
        }
        if (t[i].spacing != 0 && t[i].spacing < 9600u && t[i].count > worst_fast.count) {
            worst_fast = t[i];
        }
    }
    qsort(t, n, sizeof *t, cmp_count);
    printf("traced_calls=%zu worst=%llu (call %llu, %llu ticks after the previous) worst_fast=%llu (call %llu, %llu "
           "ticks) "
           "p99=%llu median=%llu mean_traced=%.1f baseline=%.1f\n",
           n, (unsigned long long)worst.count, (unsigned long long)worst.index, (unsigned long long)worst.spacing,
           (unsigned long long)worst_fast.count, (unsigned long long)worst_fast.index,
           (unsigned long long)worst_fast.spacing, (unsigned long long)t[n * 99 / 100].count,
           (unsigned long long)t[n / 2].count, (double)sum / (double)n, (double)base / (double)nb);
    free(t);
    return 0;
}

/* Run natively up to call `index` and describe the generators before it (to explain a costly call). */
static void probe(enum bench_scenario sc, uint32_t scale, uint64_t index)
{
    static const char *phase[] = {"done", "accel", "cruise", "decel"};
    struct bench *b = &g_bench;
    if (!bench_setup(b, sc, scale)) {
        exit(2);
    }
    for (uint64_t i = 0; i < index && bench_running(b); i++) {
        bench_advance(b);
        bench_isr(b);
    }
    bench_advance(b);
    printf("call %llu at tick %u:", (unsigned long long)index, b->now);
    for (unsigned a = 0; a < 3; a++) {
        const struct profile_gen *g = &b->core.st.gen[a];
        bool due = (b->core.st.running & (1u << a)) && (int32_t)(b->core.st.next_abs[a] - b->now) <= 0;
        printf(" axis%u %s%s left=%u interval=%u", a, (b->core.st.running & (1u << a)) ? phase[g->phase] : "idle",
               due ? "(due)" : "", g->left, g->g);
    }
    printf("\n");
}

int main(int argc, char **argv)
{
    const char *mode = argc > 1 ? argv[1] : "run";
    enum bench_scenario sc = (argc > 2 && strcmp(argv[2], "coincident") == 0) ? BENCH_COINCIDENT : BENCH_STAGGERED;
    uint32_t scale = argc > 3 ? (uint32_t)strtoul(argv[3], NULL, 10) : 1u;
    unsigned stride = argc > 4 ? (unsigned)strtoul(argv[4], NULL, 10) : 25u;
    if (scale == 0) {
        scale = 1;
    }
    if (strcmp(mode, "run") == 0) {
        run(sc, scale, 0);
        return 0;
    }
    if (strcmp(mode, "ptrace") == 0) {
        return trace(sc, scale, stride ? stride : 1);
    }
    if (strcmp(mode, "probe") == 0) {
        probe(sc, scale, stride);
        return 0;
    }
    fprintf(stderr, "usage: fw_bench_isr run|ptrace|probe [staggered|coincident] [scale] [stride|call index]\n");
    return 2;
}
