/* Internal: what the CPU offers, for kernels chosen at run time.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_COMMON_CPU_FEATURES_H
#define FILTERCAM_COMMON_CPU_FEATURES_H

/** 1 if this is an x86-64 CPU with AVX2 and FMA and the build can target them, else 0. */
int cpu_has_avx2_fma(void);

#endif
