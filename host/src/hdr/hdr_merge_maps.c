/* The merge kernels' g·a map (hdr_merge_maps.h): derivation and the cache in the calibration.
 * SPDX-License-Identifier: MIT */
#include "hdr_merge_maps.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>

#include "common/big_alloc.h"

/* The header before the map: what they were derived from, and who uses them. */
struct hdr_merge_maps {
    const float *flat;
    const uint8_t *defect;
    uint32_t width, height, revision;
    double gain;
    uint32_t users; /* merges using the cached map now; under cache_lock */
    int cached;     /* 0: one merge's own, freed at release */
};

#define HEADER_BYTES 128 /* the map starts at a multiple of 16 bytes after it */
_Static_assert(sizeof(hdr_merge_maps) <= HEADER_BYTES, "header larger than its room");

/* Guards fc_calibration.merge_maps of every calibration: merges of one calibration may run in several threads. */
static pthread_mutex_t cache_lock = PTHREAD_MUTEX_INITIALIZER;

static float *ga_map(hdr_merge_maps *m)
{
    return (float *)((char *)m + HEADER_BYTES);
}

static int derived_from(const hdr_merge_maps *m, const fc_calibration *cal)
{
    return m->flat == cal->flat && m->defect == cal->defect && m->width == cal->width && m->height == cal->height &&
           m->revision == __atomic_load_n(&cal->revision, __ATOMIC_ACQUIRE) && m->gain == cal->gain;
}

static hdr_merge_maps *derive(const fc_calibration *cal, float g)
{
    const size_t n = (size_t)cal->width * cal->height;
    hdr_merge_maps *m = big_alloc_zeroed(HEADER_BYTES + n * sizeof(float)); /* huge pages, as the maps (calib.c) */
    if (!m) {
        return NULL;
    }
    *m = (hdr_merge_maps){.flat = cal->flat,
                          .defect = cal->defect,
                          .width = cal->width,
                          .height = cal->height,
                          .revision = __atomic_load_n(&cal->revision, __ATOMIC_ACQUIRE),
                          .gain = cal->gain};
    float *ga = ga_map(m);
    for (size_t j = 0; j < n; ++j) {
        ga[j] = cal->defect[j] ? NAN : g * cal->flat[j];
    }
    return m;
}

const float *hdr_merge_maps_acquire(const fc_calibration *cal, float g, hdr_merge_maps **held)
{
    fc_calibration *owner = (fc_calibration *)cal; /* the cache is the library's part of the calibration */
    pthread_mutex_lock(&cache_lock);
    hdr_merge_maps *m = owner->merge_maps;
    if (m && derived_from(m, cal)) {
        m->users++;
    } else if (!m || m->users == 0) { /* stale and unused: replace it */
        free(m);
        m = owner->merge_maps = derive(cal, g);
        if (m) {
            m->cached = 1;
            m->users = 1;
        }
    } else {
        m = NULL; /* another merge uses the cached map with another gain: derive this merge's own */
    }
    pthread_mutex_unlock(&cache_lock);
    if (!m) {
        m = derive(cal, g);
    }
    *held = m;
    return m ? ga_map(m) : NULL;
}

void hdr_merge_maps_release(hdr_merge_maps *held)
{
    if (!held) {
        return;
    }
    pthread_mutex_lock(&cache_lock);
    const int own = !held->cached;
    held->users -= held->cached ? 1u : 0u;
    pthread_mutex_unlock(&cache_lock);
    if (own) {
        free(held);
    }
}
