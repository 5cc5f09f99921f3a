/* SPDX-License-Identifier: MIT */
/* Large zeroed allocations on transparent huge pages where the kernel has them (big_alloc.h). */
#define _DEFAULT_SOURCE /* madvise, MADV_HUGEPAGE */
#include "common/big_alloc.h"

#include <stdlib.h>
#include <string.h>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#define HUGE_PAGE ((size_t)2 << 20)

void *big_alloc_zeroed(size_t bytes)
{
    if (bytes < HUGE_PAGE) {
        return calloc(1, bytes ? bytes : 1);
    }
    void *p = NULL;
    if (posix_memalign(&p, HUGE_PAGE, bytes) != 0) {
        return NULL;
    }
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    (void)madvise(p, bytes, MADV_HUGEPAGE); /* a hint: failure (no THP) leaves ordinary pages */
#endif
    memset(p, 0, bytes); /* also faults the pages in now rather than in the first merge */
    return p;
}
