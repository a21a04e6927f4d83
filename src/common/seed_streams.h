#pragma once
// The named random streams derived from a run's seed (derive_seed(seed, stream), common/rng.h).
// Each random choice draws from its own stream, so adding a draw in one place never shifts
// another; the values are fixed (changing one changes every result made with it).
#include <cstdint>

namespace ne::seed_stream {

constexpr std::uint64_t kNetInit = 100;        // + k: initialisation of network k of a method
constexpr std::uint64_t kSopParams = 200;      // SOP's per-sample u, v initialisation
constexpr std::uint64_t kGateInit = 7;         // CM-MoE gate initialisation (added to the seed, not derived)
constexpr std::uint64_t kLoader = 0xDA7A;      // the loaders' order and augmentation (data/loader.cpp)
constexpr std::uint64_t kValSplit = 0x7A1;     // the validation hold-out
constexpr std::uint64_t kNpcInit = 0x4E50;     // NPC's generative model ("NP")
constexpr std::uint64_t kNoiseRate = 0x4E52;   // the noise-rate estimate's bootstrap resamples
constexpr std::uint64_t kPretrainHead = 0x5052;   // pretraining's projection head ("PR")
constexpr std::uint64_t kPretrainQueue = 0x5051;  // pretraining's initial queue of negatives
constexpr std::uint64_t kPretrainViews = 0x5056;  // pretraining's two augmented views per sample
constexpr std::uint64_t kSubset = 0x5342;         // prepare subset: the per-class draw ("SB")

}  // namespace ne::seed_stream
