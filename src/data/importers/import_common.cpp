#include "data/importers/import_common.h"

#include <algorithm>
#include <set>
#include <charconv>
#include <cmath>
#include <cstring>

#include <unistd.h>

#include <fmt/format.h>

#include "common/error.h"
#include "common/fs.h"

namespace ne::data::import {

std::string Report::summary() const {
  std::string s;
  for (const auto& d : datasets) {
    s += fmt::format("wrote {}:", d.dir.string());
    for (const auto& [name, n] : d.splits) s += fmt::format(" {} {}", name, n);
    s += "\n";
  }
  if (!excluded.empty()) {
    const std::size_t shown = std::min<std::size_t>(excluded.size(), 10);
    s += fmt::format("excluded by the missing-skeleton list ({}): {}{}\n", excluded.size(),
                     join({excluded.begin(), excluded.begin() + static_cast<std::ptrdiff_t>(shown)}),
                     shown < excluded.size() ? ", ..." : "");
  }
  if (!unmatched.empty()) {
    const std::size_t shown = std::min<std::size_t>(unmatched.size(), 10);
    s += fmt::format("samples in no split ({}): {}{}\n", unmatched.size(),
                     join({unmatched.begin(), unmatched.begin() + static_cast<std::ptrdiff_t>(shown)}),
                     shown < unmatched.size() ? ", ..." : "");
  } else if (split_rule) {
    s += "samples in no split: none\n";
  }
  if (skipped.empty()) {
    s += "skipped files: none\n";
  } else {
    s += fmt::format("skipped files ({}):\n", skipped.size());
    for (const auto& k : skipped) s += "  " + k + "\n";
  }
  for (const auto& w : warnings) s += "warning: " + w + "\n";
  return s;
}

StagedDir::StagedDir(std::filesystem::path dir) : dir_(std::move(dir)) {
  tmp_ = dir_;
  tmp_ += fmt::format(".tmp-{}", ::getpid());
  std::filesystem::remove_all(tmp_);  // left by a crashed run with the same pid
  std::filesystem::create_directories(tmp_);
}

StagedDir::~StagedDir() {
  if (done_) return;
  std::error_code ec;
  std::filesystem::remove_all(tmp_, ec);
}

void StagedDir::commit() {
  namespace sfs = std::filesystem;
  sfs::path old = dir_;
  old += fmt::format(".old-{}", ::getpid());
  std::error_code ec, ignored;
  const bool replace = sfs::exists(dir_);
  if (replace) {
    sfs::remove_all(old, ignored);
    sfs::rename(dir_, old, ec);
  }
  if (!ec) {
    sfs::rename(tmp_, dir_, ec);
    if (ec && replace) sfs::rename(old, dir_, ignored);
  }
  if (ec) throw Error(fmt::format("cannot move {} into place as {}: {}", tmp_.string(), dir_.string(), ec.message()));
  done_ = true;
  if (replace) {
    if (sfs::is_directory(old / "labels")) sfs::rename(old / "labels", dir_ / "labels", ignored);
    sfs::remove_all(old, ignored);
  }
}

void tmvc_to_ctvm(const float* tmvc, int frames, int T, int V, int M, int C, float* out) {
  std::memset(out, 0, sizeof(float) * static_cast<std::size_t>(C) * T * V * M);
  for (int t = 0; t < frames; ++t)
    for (int m = 0; m < M; ++m)
      for (int v = 0; v < V; ++v)
        for (int c = 0; c < C; ++c)
          out[((static_cast<std::size_t>(c) * T + t) * V + v) * M + m] =
              tmvc[((static_cast<std::size_t>(t) * M + m) * V + v) * C + c];
}

bool parse_double(std::string_view tok, double& out) {
  if (tok.empty()) return false;
  const char* b = tok.data();
  const char* e = b + tok.size();
  if (*b == '+') ++b;  // from_chars rejects a leading '+'
  auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e && std::isfinite(out);
}

bool parse_int64(std::string_view tok, std::int64_t& out) {
  if (tok.empty()) return false;
  const char* b = tok.data();
  const char* e = b + tok.size();
  if (*b == '+') ++b;
  auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e;
}

bool is_number(std::string_view t) {
  std::size_t i = 0, n = t.size();
  if (i < n && (t[i] == '+' || t[i] == '-')) ++i;
  std::size_t digits = 0;
  while (i < n && t[i] >= '0' && t[i] <= '9') ++i, ++digits;
  if (i < n && t[i] == '.') {
    ++i;
    while (i < n && t[i] >= '0' && t[i] <= '9') ++i, ++digits;
  }
  if (digits == 0) return false;
  if (i < n && (t[i] == 'e' || t[i] == 'E')) {
    ++i;
    if (i < n && (t[i] == '+' || t[i] == '-')) ++i;
    std::size_t ed = 0;
    while (i < n && t[i] >= '0' && t[i] <= '9') ++i, ++ed;
    if (ed == 0) return false;
  }
  return i == n;
}

void split_ws(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0, n = line.size();
  while (n > 0 && (line[n - 1] == '\r' || line[n - 1] == ' ' || line[n - 1] == '\t')) --n;
  while (i < n) {
    while (i < n && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::size_t s = i;
    while (i < n && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > s) out.push_back(line.substr(s, i - s));
  }
}

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string r;
  for (std::size_t i = 0; i < v.size(); ++i) r += (i ? sep : "") + v[i];
  return r;
}

std::string trim(std::string_view s) {
  std::size_t a = 0, b = s.size();
  while (a < b && (s[a] == ' ' || s[a] == '\t')) ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t' || s[b - 1] == '\r')) --b;
  return std::string(s.substr(a, b - a));
}

std::vector<std::pair<int, std::string>> text_lines(const std::filesystem::path& file) {
  const std::string text = fs::read_text(file);
  std::vector<std::pair<int, std::string>> out;
  std::size_t start = 0;
  for (int n = 1; start <= text.size(); ++n) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = trim(std::string_view(text).substr(start, end - start));
    if (!line.empty()) out.emplace_back(n, std::move(line));
    start = end + 1;
  }
  return out;
}

std::vector<std::string> read_class_file(const std::filesystem::path& file) {
  std::vector<std::string> names;
  std::set<std::string> seen;
  for (const auto& [n, line] : text_lines(file)) {
    NE_CHECK(seen.insert(line).second, DataError, "{}:{}: class '{}' listed twice", file.string(), n, line);
    names.push_back(line);
  }
  NE_CHECK(!names.empty(), DataError, "{}: no class names", file.string());
  return names;
}

}  // namespace ne::data::import
