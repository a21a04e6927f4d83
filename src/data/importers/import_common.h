#pragma once
// Shared pieces of the `prepare` importers: the import report, the (C, T, V, M) sample layout and
// strict number parsing with file:line error messages.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace ne::data::import {

// What an importer did: the dataset folders written (with their split counts) and the input files
// it skipped under --skip-bad ("file: reason").
struct Report {
  struct Written {
    std::filesystem::path dir;
    std::vector<std::pair<std::string, std::int64_t>> splits;
  };
  std::vector<Written> datasets;
  std::vector<std::string> skipped;
  std::vector<std::string> excluded;  // sample names left out by the missing-skeleton list (NTU)
  // Samples a split rule assigned to no split ("name (subject 7)"; generic split_by), and whether
  // the import had such a rule (then the summary says "samples in no split: none" when empty).
  std::vector<std::string> unmatched;
  bool split_rule = false;
  std::vector<std::string> warnings;  // things the import accepted but later stages may refuse
  // human-readable: one line per dataset, the excluded names, the samples in no split, the skipped
  // files, the warnings
  std::string summary() const;
};

// A dataset folder written under the temporary sibling "<dir>.tmp-<pid>" and renamed to <dir> by
// commit(), so a failed import leaves no half-written <dir>; destroyed without commit(), the
// temporary is removed. An existing <dir> is replaced, keeping its labels/ (noisy label files,
// which are checked against the new true labels by their fingerprint).
class StagedDir {
 public:
  explicit StagedDir(std::filesystem::path dir);
  ~StagedDir();
  StagedDir(const StagedDir&) = delete;
  StagedDir& operator=(const StagedDir&) = delete;
  const std::filesystem::path& temp_path() const { return tmp_; }
  void commit();

 private:
  std::filesystem::path dir_, tmp_;
  bool done_ = false;
};

// Copies frames laid out [t][m][v][c] (frames x persons x joints x channels, C-order) into a
// zeroed (C, T, V, M) sample of T >= frames frames.
void tmvc_to_ctvm(const float* tmvc, int frames, int T, int V, int M, int C, float* out);

// Parses a whole token as a number (no trailing characters). Returns false on failure.
bool parse_double(std::string_view tok, double& out);
bool parse_int64(std::string_view tok, std::int64_t& out);

// True when tok is a decimal number ([+-]digits[.digits][(e|E)[+-]digits], at least one digit
// before the exponent) — the same tokens parse_double accepts apart from inf/nan/hex forms, checked
// without converting (for fields that are validated but not used).
bool is_number(std::string_view tok);

// Splits a line into whitespace-separated tokens (spaces, tabs; a trailing '\r' is ignored).
void split_ws(std::string_view line, std::vector<std::string_view>& out);

// s without leading blanks and trailing blanks / '\r'.
std::string trim(std::string_view s);
// (line number, text) of a text file's non-blank lines, trimmed; DataError naming the file if unreadable.
std::vector<std::pair<int, std::string>> text_lines(const std::filesystem::path& file);
// A class list, one name per non-blank line (`--classes`): a name twice or none is a DataError.
std::vector<std::string> read_class_file(const std::filesystem::path& file);

// "1, 2, 3" for log lines.
std::string join(const std::vector<std::string>& v, const std::string& sep = ", ");

}  // namespace ne::data::import
