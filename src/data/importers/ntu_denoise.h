#pragma once
// The official NTU preprocessing after parsing (algorithms.md §0.3-0.4):
//   ntu_denoise   get_raw_denoised_data: length filter (<= 11 frames), spread filter (0.8 and
//                 0.69754, updating motion), motion ordering, two-actor assembly, removal of
//                 all-zero frames;
//   ntu_center    seq_translation: subtract joint 2 of actor 1 in its first non-zero frame, then
//                 re-zero each actor's missing frames;
//   ntu_to_sample align_frames + layout: pad at the end to T frames, a missing second actor as
//                 zeros (NTU-60 script) or as a copy of actor 1 (NTU-120 script), written as
//                 (C=3, T, V=25, M=2).
#include <string>
#include <vector>

#include "data/importers/ntu_skeleton.h"

namespace ne::data::import {

struct NtuDenoiseParams {
  int length_threshold = 11;          // bodies with <= this many frames are noise
  double spread_ratio = 0.8;          // a frame is valid when x-spread <= ratio * y-spread
  double spread_noise_fraction = 0.69754;  // bodies with this fraction of invalid frames or more go
};

struct NtuActors {
  int cols = 75;             // 75 (one actor) or 150 (two actors)
  int frames = 0;
  std::vector<float> rows;   // frames x cols, col = m*75 + v*3 + c
  std::vector<std::string> notes;  // what the denoising did, for debug logs
  float at(int f, int col) const { return rows[static_cast<std::size_t>(f) * cols + col]; }
};

// `what` names the file in errors (sequences the reference scripts would crash on).
NtuActors ntu_denoise(const NtuSequence& s, const std::string& what, const NtuDenoiseParams& p = {});
void ntu_center(NtuActors& a, const std::string& what);

enum class NtuPad { zeros, copy };
// out holds 3*T*25*2 floats. Throws DataError when the sequence is longer than T.
void ntu_to_sample(const NtuActors& a, int T, NtuPad pad, float* out, const std::string& what);

}  // namespace ne::data::import
