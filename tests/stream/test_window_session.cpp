// The window buffer (when predictions are due, the window's layout) and the session loop with a
// fake model: bad lines on stderr with their line numbers, the hop, the flush at the end.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <sstream>

#include "stream/session.h"

using namespace ne::stream;

namespace {
std::vector<std::int64_t> due_at(WindowPlan plan, int frames) {
  WindowBuffer b(plan, 1);
  std::vector<std::int64_t> at;
  for (int t = 0; t < frames; ++t)
    if (b.push({float(t)}, t)) at.push_back(b.pushed());
  if (b.flush()) at.push_back(-b.pushed());  // negative: the flush
  return at;
}
std::string frame_line(int t, int joints = 2) {
  nlohmann::json j = nlohmann::json::array();
  for (int v = 0; v < joints; ++v) j.push_back({t, 10 * v, 0});
  return nlohmann::json{{"frame", 100 + t}, {"joints", j}}.dump();
}
}  // namespace

TEST_CASE("stream window: due every hop once full, the flush only when frames came after the last", "[unit][stream]") {
  REQUIRE(due_at({4, 2, 0}, 9) == std::vector<std::int64_t>{4, 6, 8, -9});
  REQUIRE(due_at({4, 2, 0}, 8) == std::vector<std::int64_t>{4, 6, 8});     // nothing left to flush
  REQUIRE(due_at({4, 2, 0}, 3) == std::vector<std::int64_t>{-3});          // shorter than the window: one, at the end
  REQUIRE(due_at({4, 3, 1}, 8) == std::vector<std::int64_t>{1, 4, 7, -8}); // --min-frames 1
  REQUIRE(due_at({4, 2, 0}, 0).empty());                                    // no frame: nothing
  REQUIRE_THROWS(WindowPlan{4, 0, 0}.validate());
  REQUIRE_THROWS(WindowPlan{4, 1, 5}.validate());
}

TEST_CASE("stream window: the last frames oldest first as (C, window, V, M), zero after the valid ones", "[unit][stream]") {
  WindowBuffer b({3, 1, 1}, 2 * 2 * 1);  // M 1, V 2, C 2: frame t = (t, t+0.5 | -t, -t-0.5)
  auto frame = [](float t) { return std::vector<float>{t, t + 0.5f, -t, -t - 0.5f}; };
  std::vector<float> x(2 * 3 * 2);
  b.push(frame(1), 1);
  b.copy_ctvm(x.data(), 2, 2, 1);
  // c 0: t 0 = (v0 1, v1 -1), t 1, 2 zero; c 1: (1.5, -1.5), zeros
  REQUIRE(x == std::vector<float>{1, -1, 0, 0, 0, 0, 1.5f, -1.5f, 0, 0, 0, 0});
  for (int t = 2; t <= 5; ++t) b.push(frame(t), 10 * t);
  REQUIRE(b.size() == 3);
  REQUIRE(b.first_number() == 30);
  REQUIRE(b.last_number() == 50);
  b.copy_ctvm(x.data(), 2, 2, 1);
  REQUIRE(x == std::vector<float>{3, -3, 4, -4, 5, -5, 3.5f, -3.5f, 4.5f, -4.5f, 5.5f, -5.5f});
}

TEST_CASE("stream session: bad lines reported with their numbers and skipped, one line per hop, the flush",
          "[unit][stream]") {
  std::ostringstream in;
  int t = 0;
  for (int k = 0; k < 5; ++k) in << frame_line(t++) << "\n";
  in << "garbage\n\n" << R"({"joints": [[1,2,3]]})" << "\n";  // lines 6, 7 (blank), 8
  for (int k = 0; k < 2; ++k) in << frame_line(t++) << "\n";
  in << frame_line(t++);  // no newline at the end
  SessionOptions o;
  o.shape = {2, 3, 1};
  o.plan = {4, 3, 0};
  o.class_names = {"a", "b", "c"};
  std::vector<int> valid;
  std::vector<float> first;  // channel 0 (x = t for both joints) of the last window's frames
  auto model = [&](const float* x, int window, int v) {
    REQUIRE(window == 4);
    valid.push_back(v);
    first.assign(x, x + window * 2);
    return WindowScores{{}, {0.2f, 0.5f, 0.3f}};
  };
  std::istringstream is(in.str());
  std::ostringstream out, err;
  const auto st = run_session(is, out, err, o, model);
  REQUIRE(st.lines == 11);
  REQUIRE(st.frames == 8);
  REQUIRE(st.bad == 2);
  REQUIRE(st.windows == 3);  // at frames 4, 7 and the flush at 8
  REQUIRE(err.str() == "stream: line 6: not JSON; skipped\nstream: line 8: 1 joints, the model takes 2; skipped\n");
  REQUIRE(valid == std::vector<int>{4, 4, 4});
  REQUIRE(first == std::vector<float>{4, 4, 5, 5, 6, 6, 7, 7}); // frames 4..7 (x of joints 0, 1)
  std::istringstream lines(out.str());
  std::vector<nlohmann::json> js;
  for (std::string l; std::getline(lines, l);) js.push_back(nlohmann::json::parse(l));
  REQUIRE(js.size() == 3);
  REQUIRE(js[0]["frame"] == 103);
  REQUIRE(js[1]["frame"] == 106);
  REQUIRE(js[2]["frame"] == 107);
  REQUIRE(js[2]["label"] == 1);
  REQUIRE(js[2]["name"] == "b");
  REQUIRE(js[2]["confidence"].get<double>() == Approx(0.5));
  REQUIRE(js[2]["top5"].dump() == nlohmann::json{{1, 0.5f}, {2, 0.3f}, {0, 0.2f}}.dump());
  REQUIRE(js[2]["latency_ms"].get<double>() >= 0);
}

TEST_CASE("stream session: only the first bad lines are reported, the rest counted", "[unit][stream]") {
  std::string text;
  for (int k = 0; k < 5; ++k) text += "{}\n";
  SessionOptions o;
  o.shape = {2, 3, 1};
  o.max_reported = 2;
  std::istringstream is(text);
  std::ostringstream out, err;
  const auto st = run_session(is, out, err, o, [](const float*, int, int) { return WindowScores{{0}, {1}}; });
  REQUIRE(st.bad == 5);
  REQUIRE(st.windows == 0);
  REQUIRE(out.str().empty());
  REQUIRE(err.str() ==
          "stream: line 1: no \"joints\" or \"persons\" key; skipped\nstream: line 2: no \"joints\" or \"persons\" key; "
          "skipped\nstream: further bad lines are counted, not reported\n");
}
