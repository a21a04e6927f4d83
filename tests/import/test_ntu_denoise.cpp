// The official NTU denoising rules, actor assembly, centring and padding, on hand-built bodies.
#include <catch2/catch.hpp>

#include "common/error.h"
#include "data/importers/ntu_denoise.h"

using namespace ne;
namespace imp = ne::data::import;

namespace {

// A body of `frames` frames from valid-frame `start`; joint v of frame k is
// (x0 + xs * v + 0.01 k * wiggle, y0 + 0.1 v, 3), so the y-spread is 2.4 and the x-spread 24 * xs.
imp::NtuBody body(const std::string& id, int start, int frames, float x0, float xs = 0.01f, float wiggle = 1.f,
                  float y0 = 0.f) {
  imp::NtuBody b;
  b.id = id;
  b.start = start;
  for (int k = 0; k < frames; ++k)
    for (int v = 0; v < 25; ++v) {
      b.joints.push_back(x0 + xs * v + 0.01f * k * wiggle);
      b.joints.push_back(y0 + 0.1f * v);
      b.joints.push_back(3.f);
    }
  return b;
}

imp::NtuSequence seq(int frames, std::vector<imp::NtuBody> bodies) {
  imp::NtuSequence s;
  s.name = "S001C001P001R001A050";
  s.file_frames = s.valid_frames = frames;
  s.bodies = std::move(bodies);
  if (s.bodies.size() > 1)
    for (auto& b : s.bodies) b.motion = imp::ntu_motion(b);
  return s;
}

float x_of(const imp::NtuActors& a, int f, int m, int v) { return a.at(f, m * 75 + v * 3); }

}  // namespace

TEST_CASE("denoising: one bodyID is taken as is (75 columns, all frames)", "[unit][ntu][denoise]") {
  auto s = seq(5, {body("a", 0, 5, 1.f)});
  auto a = imp::ntu_denoise(s, "t");
  REQUIRE(a.cols == 75);
  REQUIRE(a.frames == 5);
  REQUIRE(x_of(a, 4, 0, 0) == Approx(1.04f));
}

TEST_CASE("denoising: bodies of <= 11 frames are removed (length rule)", "[unit][ntu][denoise]") {
  // 11 frames: noise; 12 frames: kept. One body left -> one actor, its frames only.
  auto s = seq(30, {body("short", 0, 11, 5.f, 0.01f, 50.f), body("long", 10, 12, 1.f)});
  auto a = imp::ntu_denoise(s, "t");
  REQUIRE(a.cols == 75);
  // all-zero frames outside the kept body are cut: 12 frames remain, starting with its first
  REQUIRE(a.frames == 12);
  REQUIRE(x_of(a, 0, 0, 0) == Approx(1.f));
  auto all_short = seq(20, {body("a", 0, 11, 1.f), body("b", 5, 3, 1.f)});
  REQUIRE_THROWS_AS(imp::ntu_denoise(all_short, "t"), DataError);
}

TEST_CASE("denoising: spread rule removes wide bodies and lowers motion of partly wide ones", "[unit][ntu][denoise]") {
  // x-spread 24*0.2 = 4.8 > 0.8 * 2.4 in every frame: noise fraction 1 >= 0.69754 -> removed.
  auto wide = body("wide", 0, 20, 0.f, 0.2f, 100.f);
  auto ok = body("ok", 0, 20, 2.f);
  auto s = seq(20, {wide, ok});
  auto a = imp::ntu_denoise(s, "t");
  REQUIRE(a.cols == 75);
  REQUIRE(x_of(a, 0, 0, 0) == Approx(2.f));

  // 6 of 20 frames wide (fraction 0.3 < 0.69754): kept, motion recomputed on the 14 valid frames.
  auto part = body("part", 0, 20, 0.f, 0.01f, 10.f);
  for (int k = 0; k < 6; ++k)
    for (int v = 0; v < 25; ++v) part.joints[(k * 25 + v) * 3] = 0.3f * v;
  auto other = body("other", 0, 20, 5.f, 0.01f, 0.f);
  auto s2 = seq(20, {part, other});
  const double before = s2.bodies[0].motion;
  std::vector<int> valid;
  for (int k = 6; k < 20; ++k) valid.push_back(k);
  const double after = imp::ntu_motion(s2.bodies[0], &valid);
  REQUIRE(after < before);
  auto a2 = imp::ntu_denoise(s2, "t");
  REQUIRE(a2.cols == 150);
  // "part" still has more motion than the static "other": it is actor 1.
  REQUIRE(x_of(a2, 19, 0, 0) == Approx(0.01f * 19 * 10));
  REQUIRE(x_of(a2, 19, 1, 0) == Approx(5.f));
}

TEST_CASE("denoising: actor 1 is the body with the most motion, ties keep appearance order", "[unit][ntu][denoise]") {
  auto calm = body("calm", 0, 15, 1.f, 0.01f, 0.1f);
  auto busy = body("busy", 0, 15, 2.f, 0.01f, 5.f);
  auto a = imp::ntu_denoise(seq(15, {calm, busy}), "t");
  REQUIRE(a.cols == 150);
  REQUIRE(x_of(a, 0, 0, 0) == Approx(2.f));  // busy -> actor 1
  REQUIRE(x_of(a, 0, 1, 0) == Approx(1.f));
  // identical motion (z is constant in both, only its value differs)
  auto t1 = body("first", 0, 15, 1.f), t2 = t1;
  t2.id = "second";
  for (std::size_t k = 2; k < t2.joints.size(); k += 3) t2.joints[k] = 4.f;
  auto b = imp::ntu_denoise(seq(15, {t1, t2}), "t");
  REQUIRE(b.at(0, 2) == 3.f);
  REQUIRE(b.at(0, 77) == 4.f);
}

TEST_CASE("two-actor assembly: non-overlapping bodies join actor 1, overlapping ones actor 2, the rest is dropped",
          "[unit][ntu][denoise]") {
  // A [0,19] most motion; B [20,39] does not overlap A -> actor-1 columns; C [5,24] overlaps A ->
  // actor 2 (its virtual [0,0] start never blocks); D [10,30] overlaps both -> discarded;
  // E [25,39] overlaps actor 1 (now [0,39]) but not actor 2 ([0,24]) -> actor 2.
  auto A = body("A", 0, 20, 1.f, 0.01f, 9.f);
  auto B = body("B", 20, 20, 2.f, 0.01f, 8.f);
  auto C = body("C", 5, 20, 3.f, 0.01f, 7.f);
  auto D = body("D", 10, 21, 4.f, 0.01f, 6.f);
  auto E = body("E", 25, 15, 5.f, 0.01f, 5.f);
  auto a = imp::ntu_denoise(seq(40, {E, D, C, B, A}), "t");
  REQUIRE(a.cols == 150);
  REQUIRE(a.frames == 40);
  REQUIRE(x_of(a, 0, 0, 0) == Approx(1.f));
  REQUIRE(x_of(a, 20, 0, 0) == Approx(2.f));
  REQUIRE(x_of(a, 0, 1, 0) == 0.f);
  REQUIRE(x_of(a, 5, 1, 0) == Approx(3.f));
  REQUIRE(x_of(a, 24, 1, 0) == Approx(3.f + 0.01f * 19 * 7));
  REQUIRE(x_of(a, 25, 1, 0) == Approx(5.f));
  // Intervals sharing one frame count as not overlapping (min(ends) - max(starts) = 0).
  auto P = body("P", 0, 20, 1.f, 0.01f, 9.f), Q = body("Q", 19, 20, 2.f, 0.01f, 1.f);
  auto b = imp::ntu_denoise(seq(39, {P, Q}), "t");
  REQUIRE(b.cols == 150);
  REQUIRE(x_of(b, 19, 0, 0) == Approx(2.f));  // Q overwrote frame 19 of actor 1
  REQUIRE(x_of(b, 25, 1, 0) == 0.f);
}

TEST_CASE("centring on joint 2 of actor 1 in its first non-zero frame, missing actors stay zero",
          "[unit][ntu][centre]") {
  imp::NtuActors a;
  a.cols = 150;
  a.frames = 3;
  a.rows.assign(3 * 150, 0.f);
  // frame 0: only actor 2; frames 1-2: both. Joint 2 (cols 3..5) of actor 1 in frame 1 = (1, 2, 3).
  for (int c = 75; c < 150; ++c) a.rows[c] = 7.f;
  for (int f = 1; f < 3; ++f)
    for (int c = 0; c < 150; ++c) a.rows[f * 150 + c] = static_cast<float>(c % 3 + 1) + f - 1;
  imp::ntu_center(a, "t");
  REQUIRE(a.at(0, 0) == 0.f);                 // actor 1 missing in frame 0: re-zeroed
  REQUIRE(a.at(0, 75) == Approx(7.f - 1.f));  // actor 2 shifted by the same origin
  REQUIRE(a.at(0, 76) == Approx(7.f - 2.f));
  REQUIRE(a.at(1, 3) == 0.f);
  REQUIRE(a.at(1, 5) == 0.f);
  REQUIRE(a.at(2, 3) == Approx(1.f));
  imp::NtuActors z;
  z.cols = 75;
  z.frames = 1;
  z.rows.assign(75, 0.f);
  REQUIRE_THROWS_AS(imp::ntu_center(z, "t"), DataError);
}

TEST_CASE("padding to T at the end, (C, T, V, M) layout, second actor zeros or copy", "[unit][ntu][pad]") {
  imp::NtuActors a;
  a.cols = 75;
  a.frames = 2;
  for (int f = 0; f < 2; ++f)
    for (int c = 0; c < 75; ++c) a.rows.push_back(100.f * f + c);
  const int T = 4;
  std::vector<float> out(3 * T * 25 * 2, -1.f);
  auto at = [&](int c, int t, int v, int m) { return out[((c * T + t) * 25 + v) * 2 + m]; };
  imp::ntu_to_sample(a, T, imp::NtuPad::zeros, out.data(), "t");
  REQUIRE(at(0, 0, 0, 0) == 0.f);
  REQUIRE(at(2, 1, 24, 0) == 174.f);  // col = 24*3 + 2
  REQUIRE(at(1, 1, 3, 0) == 110.f);
  REQUIRE(at(1, 1, 3, 1) == 0.f);
  REQUIRE(at(1, 2, 3, 0) == 0.f);     // padding frames
  REQUIRE(at(1, 3, 3, 0) == 0.f);
  imp::ntu_to_sample(a, T, imp::NtuPad::copy, out.data(), "t");
  REQUIRE(at(1, 1, 3, 1) == 110.f);
  REQUIRE(at(1, 2, 3, 1) == 0.f);
  REQUIRE_THROWS_WITH(imp::ntu_to_sample(a, 1, imp::NtuPad::zeros, out.data(), "long.skeleton"),
                      Catch::Contains("long.skeleton") && Catch::Contains("--max-frames"));
}
