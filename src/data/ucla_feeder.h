#pragma once
// CTR-GCN's NW-UCLA feeder (feeders/feeder_ucla.py; restated in docs/ucla-feeder.md), per sample:
//   train: angles agx, agy ~ U{-60..60} degrees, scale s ~ U(0.5, 1.5); centre on joint 2 (idx 1)
//          of the first frame; p' = p * (Ry * (Rx * S)) (row vectors); per-axis min-max
//          normalisation to [-1, 1] over the whole sequence; `window` frames at sorted positions
//          drawn without replacement from range(L) repeated 100 times (frame = position mod L).
//   test:  no rotation/scale; frames at trunc(linspace(0, L-1, window)).
// The draws use our seeded RNG (not Python's), so the augmentation has the same distribution,
// not the same stream.
#include <cstdint>
#include <vector>

#include "common/rng.h"

namespace ne::data {

// src: one stored sample (C=3, T, V, M), `valid` frames; dst: (3, window, V, M).
void ucla_transform(const float* src, int T, int V, int M, int valid, bool train, int window, Rng& rng, float* dst);

}  // namespace ne::data
