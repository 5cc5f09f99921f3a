/* Matching frames to strobe edges: nearest rising edge within the window, each edge used once, dropped frames and
 * lost edges left unmatched, falling edges ignored, unsorted input refused.
 * SPDX-License-Identifier: MIT */
#include "check.h"
#include "filtercam/gpio.h"

int main(void)
{
    /* Pulses every 10 ms, 1 ms wide; the camera stamps frames 50 µs after the rising edge; frame 3 was dropped
     * (no frame for edge 6) and the edge of the last frame was lost. */
    fc_gpio_edge e[10];
    for (int k = 0; k < 5; ++k) {
        e[2 * k] = (fc_gpio_edge){.timestamp_ns = 10000000ull * (uint64_t)k, .rising = 1};
        e[2 * k + 1] = (fc_gpio_edge){.timestamp_ns = 10000000ull * (uint64_t)k + 1000000, .rising = 0};
    }
    const uint64_t frames[5] = {50000, 10050300, 20049800, 40050000, 50050000};
    int64_t which[5];
    size_t matched = 0;
    EXPECT_OK(fc_gpio_match_frames(e, 10, frames, 5, 50000, 2000, which, &matched));
    EXPECT_EQ(matched, 4);
    EXPECT_EQ(which[0], 0);
    EXPECT_EQ(which[1], 2);
    EXPECT_EQ(which[2], 4);
    EXPECT_EQ(which[3], 8);
    EXPECT_EQ(which[4], -1);
    /* A falling edge never matches, even when it is nearest. */
    const uint64_t at_fall = 1000000 + 50000;
    EXPECT_OK(fc_gpio_match_frames(e, 10, &at_fall, 1, 50000, 2000, which, &matched));
    EXPECT_EQ(matched, 0);
    /* Two frames near one edge: the first takes it, the second finds none. */
    const uint64_t twice[2] = {50000, 50500};
    EXPECT_OK(fc_gpio_match_frames(e, 10, twice, 2, 50000, 2000, which, &matched));
    EXPECT(matched == 1 && which[0] == 0 && which[1] == -1);
    const uint64_t unsorted[2] = {20000000, 10000000};
    EXPECT_EQ(fc_gpio_match_frames(e, 10, unsorted, 2, 0, 10, which, &matched), FC_ERR_INVALID_ARGUMENT);
    EXPECT_EQ(fc_gpio_match_frames(e, 10, frames, 5, 0, -1, which, &matched), FC_ERR_INVALID_ARGUMENT);
    TEST_DONE();
}
