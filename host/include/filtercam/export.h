/* FC_API marks libfiltercam's public functions. The library is built with hidden symbol visibility, so that these
 * are the only symbols a program linking the shared library (libfiltercam.so) can reach.
 * Every function declared in a public header carries it; internal functions never do.
 * SPDX-License-Identifier: MIT */
#ifndef FILTERCAM_EXPORT_H
#define FILTERCAM_EXPORT_H

#if defined(__GNUC__) || defined(__clang__)
#define FC_API __attribute__((visibility("default")))
#else
#define FC_API
#endif

#endif
