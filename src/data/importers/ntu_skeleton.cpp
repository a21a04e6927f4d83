#include "data/importers/ntu_skeleton.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <sstream>

#include "common/error.h"
#include "data/importers/import_common.h"

namespace ne::data::import {
namespace {

// The shortest joint line: 12 one-character numbers, 11 blanks and '\n'.
constexpr std::uint64_t kMinJointLineBytes = 24;

// Walks the text line by line, keeping the 1-based line number for messages.
class Lines {
 public:
  Lines(std::string_view text, const std::string& what) : text_(text), what_(what) {}
  // The next line (without its '\r\n' / '\n'); throws "unexpected end of file" with `expecting`.
  std::string_view next(const char* expecting) {
    if (pos_ >= text_.size()) fail_eof(expecting);
    std::size_t e = text_.find('\n', pos_);
    if (e == std::string_view::npos) e = text_.size();
    std::string_view l = text_.substr(pos_, e - pos_);
    pos_ = e + 1;
    ++line_;
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    return l;
  }
  bool only_blank_left() const {
    for (std::size_t i = pos_; i < text_.size(); ++i)
      if (text_[i] != ' ' && text_[i] != '\t' && text_[i] != '\r' && text_[i] != '\n') return false;
    return true;
  }
  std::size_t bytes_left() const { return pos_ >= text_.size() ? 0 : text_.size() - pos_; }
  int line() const { return line_; }
  [[noreturn]] void fail(const std::string& msg) const {
    throw DataError(fmt::format("{}:{}: {}", what_, line_, msg));
  }
  [[noreturn]] void fail_eof(const char* expecting) const {
    throw DataError(fmt::format("{}:{}: unexpected end of file (truncated?) while expecting {}", what_, line_ + 1,
                                expecting));
  }

 private:
  std::string_view text_;
  const std::string& what_;
  std::size_t pos_ = 0;
  int line_ = 0;
};

// `what_count` is "<article> <noun>", e.g. "a body count".
std::int64_t read_count(Lines& in, std::vector<std::string_view>& tok, const char* what_count) {
  auto l = in.next(what_count);
  split_ws(l, tok);
  std::int64_t v = 0;
  if (tok.size() != 1 || !parse_int64(tok[0], v))
    in.fail(fmt::format("expected {} (one integer), got '{}'", what_count, std::string(l)));
  if (v < 0) in.fail(fmt::format("negative {} {}", std::strchr(what_count, ' ') + 1, v));
  return v;
}

double motion_of(const float* p, std::size_t points, const std::vector<int>* frames = nullptr) {
  // sum over x, y, z of the population variance over the selected points (numpy np.var, ddof 0)
  double total = 0;
  for (int c = 0; c < 3; ++c) {
    double mean = 0;
    std::size_t n = 0;
    auto each = [&](auto&& fn) {
      if (!frames) {
        for (std::size_t k = 0; k < points; ++k) fn(p[k * 3 + c]);
      } else {
        for (int f : *frames)
          for (int v = 0; v < kNtuJoints; ++v) fn(p[(static_cast<std::size_t>(f) * kNtuJoints + v) * 3 + c]);
      }
    };
    each([&](float x) { mean += x; ++n; });
    if (n == 0) return 0;
    mean /= static_cast<double>(n);
    double var = 0;
    each([&](float x) { var += (x - mean) * (x - mean); });
    total += var / static_cast<double>(n);
  }
  return total;
}

// One body info line of frame f (bodyID and 9 numbers); the bodyID must not repeat within the
// frame (in_frame: the frame's bodyIDs so far, with their line). Returns the bodyID.
std::string read_body_info(Lines& in, std::vector<std::string_view>& tok, int f, int frame_line,
                           std::vector<std::pair<std::string_view, int>>& in_frame) {
  auto info = in.next("a body info line");
  split_ws(info, tok);
  if (tok.size() != 10)
    in.fail(fmt::format("body info line has {} tokens, expected 10 (bodyID clippedEdges ... trackingState)", tok.size()));
  bool id_ok = true;
  for (char ch : tok[0]) id_ok = id_ok && ch >= '0' && ch <= '9';
  if (!id_ok) in.fail(fmt::format("bad bodyID '{}'", std::string(tok[0])));
  for (std::size_t k = 1; k < tok.size(); ++k) {
    if (!is_number(tok[k])) in.fail(fmt::format("bad token '{}' (body info field {})", std::string(tok[k]), k + 1));
  }
  for (const auto& [seen, ln] : in_frame)
    if (seen == tok[0])
      in.fail(fmt::format("bodyID {} appears twice in frame {} (frame from line {}, first seen on line {})",
                          std::string(seen), f + 1, frame_line, ln));
  in_frame.emplace_back(tok[0], in.line());
  return std::string(tok[0]);
}

// The body with this bodyID, added (first seen at valid frame `valid`) when new.
NtuBody& body_of(NtuSequence& s, const std::string& id, int valid, std::int64_t F, int f, const Lines& in) {
  for (auto& x : s.bodies)
    if (x.id == id) return x;
  s.bodies.push_back({id, {}, valid, 0});
  NtuBody& body = s.bodies.back();
  // Room for the frames this body can still have: the rest of the frame count, and no more
  // than the bytes left can hold (a body frame is >= 25 joint lines of >= 24 bytes), so a
  // file of many short-lived bodyIDs and a large frame count does not reserve F frames each.
  const auto room = std::min<std::uint64_t>(static_cast<std::uint64_t>(F - f),
                                            in.bytes_left() / (kNtuJoints * kMinJointLineBytes) + 1);
  body.joints.reserve(static_cast<std::size_t>(room) * kNtuJoints * 3);
  return body;
}

// A body's 25 joint lines of 12 numbers: x, y, z appended to its joints, the rest only checked.
void read_joints(Lines& in, std::vector<std::string_view>& tok, NtuBody& body) {
  for (int j = 0; j < kNtuJoints; ++j) {
    auto l = in.next("a joint line");
    split_ws(l, tok);
    if (tok.size() != 12) in.fail(fmt::format("joint line has {} tokens, expected 12", tok.size()));
    for (int k = 0; k < 12; ++k) {
      double v = 0;
      // x, y, z are converted; the other 9 fields are only checked to be numbers
      if (k < 3 ? !parse_double(tok[k], v) : !is_number(tok[k]))
        in.fail(fmt::format("bad token '{}' (joint {}, field {})", std::string(tok[k]), j + 1, k + 1));
      if (k < 3) body.joints.push_back(static_cast<float>(v));
    }
  }
}

}  // namespace

double ntu_motion(const NtuBody& b, const std::vector<int>* frames) {
  return motion_of(b.joints.data(), b.joints.size() / 3, frames);
}

NtuSequence parse_ntu_skeleton(std::string_view text, const std::string& name, const std::string& what,
                               const NtuLimits& lim) {
  NtuSequence s;
  s.name = name;
  Lines in(text, what);
  std::vector<std::string_view> tok;
  std::int64_t F = read_count(in, tok, "the frame count");
  if (F > lim.max_frames) in.fail(fmt::format("absurd frame count {} (limit {})", F, lim.max_frames));
  // Every frame needs at least a body-count line ("0\n"), so a count the rest of the file cannot
  // hold is a frame count mismatch, reported before any work.
  if (static_cast<std::uint64_t>(F) * 2 > in.bytes_left() + 1)
    in.fail(fmt::format("frame count {} but only {} bytes follow (frame count mismatch or truncated file)", F,
                        in.bytes_left()));
  s.file_frames = static_cast<int>(F);
  int valid = -1;
  for (int f = 0; f < F; ++f) {
    std::int64_t B = read_count(in, tok, "a body count");
    if (B > lim.max_bodies) in.fail(fmt::format("absurd body count {} in frame {} (limit {})", B, f + 1, lim.max_bodies));
    if (B == 0) {
      s.dropped.push_back(f);
      continue;
    }
    ++valid;
    const int frame_line = in.line();
    std::vector<std::pair<std::string_view, int>> in_frame;  // bodyIDs of this frame, with their line
    for (int b = 0; b < B; ++b) {
      const std::string id = read_body_info(in, tok, f, frame_line, in_frame);
      std::int64_t J = read_count(in, tok, "the joint count");
      if (J != kNtuJoints) in.fail(fmt::format("joint count {} (expected {})", J, kNtuJoints));
      read_joints(in, tok, body_of(s, id, valid, F, f, in));
    }
  }
  if (!in.only_blank_left()) {
    while (in.next("trailing data").find_first_not_of(" \t") == std::string_view::npos) {
    }
    in.fail(fmt::format("data after the {} frames declared on line 1 (frame count mismatch)", F));
  }
  s.valid_frames = valid + 1;
  if (s.valid_frames == 0) throw DataError(fmt::format("{}: all {} frames have no body", what, F));
  // A bodyID appears at most once per valid frame (checked above), so every interval ends
  // within the valid frames.
  if (s.bodies.size() > 1)
    for (auto& b : s.bodies) b.motion = ntu_motion(b, nullptr);
  return s;
}

NtuSequence read_ntu_skeleton(const std::filesystem::path& path, const NtuLimits& lim) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw DataError(fmt::format("{}: cannot open", path.string()));
  std::string text;
  f.seekg(0, std::ios::end);
  auto size = static_cast<std::size_t>(f.tellg());
  f.seekg(0);
  text.resize(size);
  f.read(text.data(), static_cast<std::streamsize>(size));
  if (!f) throw DataError(fmt::format("{}: read error", path.string()));
  return parse_ntu_skeleton(text, path.stem().string(), path.string(), lim);
}

}  // namespace ne::data::import
