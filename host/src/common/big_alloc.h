/* SPDX-License-Identifier: MIT */
/* Allocation of large images that are streamed through (calibration maps): aligned to 2 MiB and advised to the
 * kernel as transparent huge pages, so that a pass over several such maps does not miss the TLB every 4 KiB
 * (numpy asks the same for its large arrays). Released with free(). */
#ifndef FILTERCAM_SRC_COMMON_BIG_ALLOC_H
#define FILTERCAM_SRC_COMMON_BIG_ALLOC_H

#include <stddef.h>

/* bytes of zeroed memory, or NULL when out of memory. The huge-page advice is a hint: where the kernel has no
 * transparent huge pages (or not for this range) the memory is ordinary pages. */
void *big_alloc_zeroed(size_t bytes);

#endif
