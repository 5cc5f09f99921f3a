/* Internal: what the CPU offers, for kernels chosen at run time.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_COMMON_CPU_FEATURES_H
#define FILTERCAM_COMMON_CPU_FEATURES_H

/** 1 if this is an x86-64 CPU with AVX2 and FMA and the build can target them, else 0. */
int cpu_has_avx2_fma(void);

/** 1 if the CPU also has AVX-512F and AVX-512VL (512-bit masks on 256-bit vectors) and the build can target them. */
int cpu_has_avx512vl(void);

#endif
