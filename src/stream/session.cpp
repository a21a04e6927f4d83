#include "stream/session.h"

#include <algorithm>
#include <chrono>
#include <istream>
#include <numeric>
#include <ostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "common/error.h"

namespace ne::stream {

nlohmann::json window_json(const std::vector<float>& probs, std::int64_t frame, int frames,
                           const std::vector<std::string>& class_names, int top_k) {
  NE_CHECK(!probs.empty(), Error, "stream: the model gave no class scores");
  std::vector<int> order(probs.size());
  std::iota(order.begin(), order.end(), 0);
  // best first; ties to the lower label (argmax's choice)
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return probs[a] > probs[b]; });
  const int best = order[0];
  nlohmann::json top = nlohmann::json::array();
  for (int k = 0; k < std::min<int>(top_k, static_cast<int>(order.size())); ++k)
    top.push_back({order[k], static_cast<double>(probs[order[k]])});
  nlohmann::json name = nullptr;
  if (best < static_cast<int>(class_names.size())) name = class_names[best];
  return {{"frame", frame}, {"frames", frames},     {"label", best},
          {"name", name},   {"confidence", static_cast<double>(probs[best])}, {"top5", top}};
}

namespace {

struct Loop {
  const SessionOptions& o;
  const WindowModel& model;
  std::ostream& out;
  std::ostream& err;
  WindowBuffer buf;
  std::vector<float> ctvm;
  SessionStats st;

  void emit(std::chrono::steady_clock::time_point t0) {
    buf.copy_ctvm(ctvm.data(), o.shape.channels, o.shape.joints, o.shape.persons);
    const auto s = model(ctvm.data(), o.plan.window, buf.size());
    auto j = window_json(s.probs, buf.last_number(), buf.size(), o.class_names, o.top_k);
    if (o.scores) j["scores"] = s.logits;
    j["latency_ms"] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    out << j.dump() << '\n' << std::flush;  // one line per window, at once (a live consumer reads it)
    ++st.windows;
  }

  void bad(const std::string& why) {
    ++st.bad;
    if (st.bad <= o.max_reported) err << fmt::format("stream: line {}: {}; skipped\n", st.lines, why);
    if (st.bad == o.max_reported) err << "stream: further bad lines are counted, not reported\n";
  }

  void line(const std::string& text) {
    const auto t0 = std::chrono::steady_clock::now();
    ++st.lines;
    auto p = parse_frame(text, o.shape);
    if (p.status == ParsedLine::Status::blank) return;
    if (p.status == ParsedLine::Status::bad) return bad(p.error);
    const auto number = p.frame.number >= 0 ? p.frame.number : buf.pushed();
    ++st.frames;
    if (buf.push(p.frame.coords, number)) emit(t0);
  }
};

// One line into `text`; of a line longer than kMaxLineBytes only the start is kept (parse_frame
// then calls it bad), so a hostile input cannot make the line buffer grow without bound.
bool read_line(std::istream& in, std::string& text) {
  text.clear();
  std::streambuf* sb = in.rdbuf();
  bool any = false;
  for (;;) {
    const int c = sb->sbumpc();
    if (c == std::char_traits<char>::eof()) {
      in.setstate(std::ios::eofbit);
      return any;
    }
    any = true;
    if (c == '\n') return true;
    if (text.size() <= kMaxLineBytes) text.push_back(static_cast<char>(c));
  }
}

}  // namespace

SessionStats run_session(std::istream& in, std::ostream& out, std::ostream& err, const SessionOptions& o,
                         const WindowModel& model) {
  Loop l{o, model, out, err, WindowBuffer(o.plan, o.shape.floats()), {}, {}};
  l.ctvm.resize(o.shape.floats() * o.plan.window);
  std::string text;
  while (read_line(in, text)) l.line(text);
  if (l.buf.flush()) l.emit(std::chrono::steady_clock::now());
  err << std::flush;
  return l.st;
}

}  // namespace ne::stream
