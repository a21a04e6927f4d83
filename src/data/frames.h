#pragma once
// Valid-frame counting with the CTR-GCN feeder's rule: a frame is valid when the sum of all its
// values over (C, V, M) is non-zero; sequences are zero-padded at the end, so valid frames are
// a prefix and the count is the number of such frames.
#include <cstdint>

namespace ne::data {

int count_valid_frames(const float* sample, int C, int T, int V, int M);

}  // namespace ne::data
