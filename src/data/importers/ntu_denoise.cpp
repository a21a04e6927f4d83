#include "data/importers/ntu_denoise.h"

#include <algorithm>
#include <cstring>

#include <fmt/format.h>

#include "common/error.h"

namespace ne::data::import {
namespace {

constexpr int kCols = kNtuJoints * 3;  // 75

void place(const NtuBody& b, NtuActors& a, int col0) {
  for (int k = 0; k < b.frames(); ++k)
    std::memcpy(&a.rows[static_cast<std::size_t>(b.start + k) * a.cols + col0], &b.joints[static_cast<std::size_t>(k) * kCols],
                sizeof(float) * kCols);
}

NtuActors one_actor(const NtuBody& b, int frames) {
  NtuActors a;
  a.cols = kCols;
  a.frames = frames;
  a.rows.assign(static_cast<std::size_t>(frames) * kCols, 0.f);
  place(b, a, 0);
  return a;
}

double row_sum(const NtuActors& a, int f, int c0, int c1) {
  double s = 0;
  for (int c = c0; c < c1; ++c) s += a.at(f, c);
  return s;
}

// remove_missing_frames: drop frames whose values sum to zero.
void remove_zero_frames(NtuActors& a) {
  int kept = 0;
  for (int f = 0; f < a.frames; ++f) {
    if (row_sum(a, f, 0, a.cols) == 0) continue;
    if (kept != f)
      std::memmove(&a.rows[static_cast<std::size_t>(kept) * a.cols], &a.rows[static_cast<std::size_t>(f) * a.cols],
                   sizeof(float) * a.cols);
    ++kept;
  }
  if (kept != a.frames) a.notes.push_back(fmt::format("removed {} all-zero frames", a.frames - kept));
  a.frames = kept;
  a.rows.resize(static_cast<std::size_t>(kept) * a.cols);
}

// Frame positions (within the body) whose x-spread <= ratio * y-spread over the 25 joints.
std::vector<int> spread_valid_frames(const NtuBody& b, double ratio) {
  std::vector<int> valid;
  for (int k = 0; k < b.frames(); ++k) {
    const float* p = &b.joints[static_cast<std::size_t>(k) * kCols];
    float xmin = p[0], xmax = p[0], ymin = p[1], ymax = p[1];
    for (int v = 1; v < kNtuJoints; ++v) {
      xmin = std::min(xmin, p[v * 3]);
      xmax = std::max(xmax, p[v * 3]);
      ymin = std::min(ymin, p[v * 3 + 1]);
      ymax = std::max(ymax, p[v * 3 + 1]);
    }
    float dx = xmax - xmin, dy = ymax - ymin;  // float32 differences, as numpy's on float32 arrays
    if (static_cast<double>(dx) <= ratio * static_cast<double>(dy)) valid.push_back(k);
  }
  return valid;
}

bool no_overlap(int s1, int e1, int s, int e) { return std::min(e1, e) - std::max(s1, s) <= 0; }

}  // namespace

NtuActors ntu_denoise(const NtuSequence& s, const std::string& what, const NtuDenoiseParams& p) {
  const int F = s.valid_frames;
  if (s.bodies.size() == 1) return one_actor(s.bodies[0], F);

  // 1. Length filter.
  std::vector<NtuBody> bodies;
  std::vector<std::string> notes;
  for (const auto& b : s.bodies) {
    if (b.frames() > p.length_threshold)
      bodies.push_back(b);
    else
      notes.push_back(fmt::format("body {}: {} frames, removed (length)", b.id, b.frames()));
  }
  if (bodies.empty())
    throw DataError(fmt::format("{}: every body has <= {} frames; the reference pipeline fails on this sequence", what,
                                p.length_threshold));
  // 2. Spread filter, in order of first appearance, while more than one body is left.
  if (bodies.size() > 1) {
    std::vector<bool> alive(bodies.size(), true);
    std::size_t left = bodies.size();
    for (std::size_t i = 0; i < bodies.size(); ++i) {
      if (left == 1) break;
      auto& b = bodies[i];
      auto valid = spread_valid_frames(b, p.spread_ratio);
      int noise = b.frames() - static_cast<int>(valid.size());
      if (noise == 0) continue;
      double ratio = noise / static_cast<double>(b.frames());
      if (ratio >= p.spread_noise_fraction) {
        alive[i] = false;
        --left;
        notes.push_back(fmt::format("body {}: spread noise {:.4f}, removed (spread)", b.id, ratio));
      } else {
        b.motion = std::min(b.motion, ntu_motion(b, &valid));
      }
    }
    std::vector<NtuBody> kept;
    for (std::size_t i = 0; i < bodies.size(); ++i)
      if (alive[i]) kept.push_back(std::move(bodies[i]));
    bodies = std::move(kept);
  }
  NtuActors a;
  if (bodies.size() == 1) {
    a = one_actor(bodies[0], F);
  } else {
    // 3. Motion order, descending; ties keep the order of first appearance (Python's stable sort).
    std::stable_sort(bodies.begin(), bodies.end(), [](const NtuBody& x, const NtuBody& y) { return x.motion > y.motion; });
    // 4. Two-actor assembly.
    a.cols = 2 * kCols;
    a.frames = F;
    a.rows.assign(static_cast<std::size_t>(F) * a.cols, 0.f);
    int s1 = bodies[0].start, e1 = bodies[0].end();
    int s2 = 0, e2 = 0;  // the reference's virtual initial interval of actor 2
    place(bodies[0], a, 0);
    for (std::size_t i = 1; i < bodies.size(); ++i) {
      const auto& b = bodies[i];
      if (no_overlap(s1, e1, b.start, b.end())) {
        place(b, a, 0);
        s1 = std::min(s1, b.start);
        e1 = std::max(e1, b.end());
      } else if (no_overlap(s2, e2, b.start, b.end())) {
        place(b, a, kCols);
        s2 = std::min(s2, b.start);
        e2 = std::max(e2, b.end());
      } else {
        notes.push_back(fmt::format("body {}: overlaps both actors, discarded", b.id));
      }
    }
  }
  a.notes = std::move(notes);
  // 5. Frames where every value is zero are cut (only for sequences with more than one bodyID).
  remove_zero_frames(a);
  if (a.frames == 0) throw DataError(fmt::format("{}: no non-zero frame left after denoising", what));
  return a;
}

void ntu_center(NtuActors& a, const std::string& what) {
  const bool two = a.cols == 2 * kCols;
  std::vector<int> miss1, miss2;
  if (two)
    for (int f = 0; f < a.frames; ++f) {
      if (row_sum(a, f, 0, kCols) == 0) miss1.push_back(f);
      if (row_sum(a, f, kCols, 2 * kCols) == 0) miss2.push_back(f);
    }
  int i = 0;
  for (; i < a.frames; ++i) {
    bool nz = false;
    for (int c = 0; c < kCols && !nz; ++c) nz = a.at(i, c) != 0.f;
    if (nz) break;
  }
  if (i == a.frames) throw DataError(fmt::format("{}: actor 1 is zero in every frame (cannot centre)", what));
  const float o[3] = {a.at(i, 3), a.at(i, 4), a.at(i, 5)};  // joint 2, middle of the spine
  for (int f = 0; f < a.frames; ++f) {
    float* r = &a.rows[static_cast<std::size_t>(f) * a.cols];
    for (int c = 0; c < a.cols; ++c) r[c] -= o[c % 3];
  }
  for (int f : miss1) std::fill_n(&a.rows[static_cast<std::size_t>(f) * a.cols], kCols, 0.f);
  for (int f : miss2) std::fill_n(&a.rows[static_cast<std::size_t>(f) * a.cols + kCols], kCols, 0.f);
}

void ntu_to_sample(const NtuActors& a, int T, NtuPad pad, float* out, const std::string& what) {
  if (a.frames > T)
    throw DataError(fmt::format("{}: {} frames after denoising, more than the {} of the output (raise --max-frames)",
                                what, a.frames, T));
  constexpr int V = kNtuJoints, M = 2;
  std::memset(out, 0, sizeof(float) * 3 * T * V * M);
  for (int f = 0; f < a.frames; ++f)
    for (int m = 0; m < M; ++m) {
      int src_m = m;
      if (a.cols == kCols && m == 1) {
        if (pad == NtuPad::zeros) continue;
        src_m = 0;
      }
      for (int v = 0; v < V; ++v)
        for (int c = 0; c < 3; ++c)
          out[((static_cast<std::size_t>(c) * T + f) * V + v) * M + m] = a.at(f, src_m * kCols + v * 3 + c);
    }
}

}  // namespace ne::data::import
