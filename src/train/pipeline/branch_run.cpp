#include "train/pipeline/branch_run.h"

#include <system_error>

#include "common/error.h"
#include "common/json_util.h"
#include "train/engine/run_lock.h"

namespace ne::train {
namespace stdfs = std::filesystem;  // not "fs": ne::fs exists, and unity batches share a scope

nlohmann::json with_run_dir_replaced(nlohmann::json json, const std::string& from, const std::string& to) {
  if (json.is_string()) {
    const auto& s = json.get_ref<const std::string&>();
    if (s == from) return to;
    if (s.size() > from.size() && s.compare(0, from.size(), from) == 0 && s[from.size()] == '/')
      return to + s.substr(from.size());
    return json;
  }
  if (json.is_structured())
    for (auto& v : json) v = with_run_dir_replaced(std::move(v), from, to);
  return json;
}

namespace {

// The run directory as the other run's stages wrote it: the first of their config.json's "out"
// (the stage folders' parent as the pipeline named it: stages without a config.json, such as
// select or knn, wrote their paths the same way), else the path given.
std::string written_run_dir(const stdfs::path& from, const std::vector<std::string>& stages) {
  for (const auto& name : stages) {
    const auto cfg = from / name / "config.json";
    if (!stdfs::exists(cfg)) continue;
    const auto j = json::read_file(cfg);
    if (j.contains("out") && j["out"].is_string()) return j["out"].get<std::string>();
  }
  return from.string();
}

// dst: a copy of src's files (but its lock), file times kept, the run directory in JSON rewritten
void copy_stage(const stdfs::path& src, const stdfs::path& dst, const std::string& from, const std::string& to) {
  stdfs::create_directories(dst);
  for (const auto& e : stdfs::recursive_directory_iterator(src)) {
    const auto rel = stdfs::relative(e.path(), src);
    const auto out = dst / rel;
    if (e.is_directory()) {
      stdfs::create_directories(out);
      continue;
    }
    if (rel == "lock") continue;
    const auto t = stdfs::last_write_time(e.path());
    if (e.path().extension() == ".json") {
      json::write_file(out, with_run_dir_replaced(json::read_file(e.path()), from, to));
    } else {
      std::error_code ec;
      stdfs::copy_file(e.path(), out, stdfs::copy_options::overwrite_existing, ec);
      NE_CHECK(!ec, DataError, "--branch-from: copying {} to {}: {}", e.path().string(), out.string(), ec.message());
    }
    stdfs::last_write_time(out, t);
  }
}

}  // namespace

std::vector<std::string> branch_stages(const stdfs::path& from, const stdfs::path& to, const std::vector<std::string>& stages) {
  NE_CHECK(stdfs::is_directory(from), ConfigError, "--branch-from {}: no such run directory", from.string());
  NE_CHECK(!stdfs::exists(to) || !stdfs::equivalent(from, to), ConfigError,
           "--branch-from {}: that is this run's own directory", from.string());
  stdfs::create_directories(to);
  const auto written = written_run_dir(from, stages);
  std::vector<std::string> copied;
  for (const auto& name : stages) {
    const auto src = from / name;
    const auto dst = to / name;
    if (!stdfs::is_directory(src) || stdfs::exists(dst)) continue;
    RunLock hold(src);  // refuses a stage another process is writing; released after the copy
    const auto tmp = to / (".branch-" + name + ".tmp");
    stdfs::remove_all(tmp);
    copy_stage(src, tmp, written, to.string());
    stdfs::rename(tmp, dst);
    copied.push_back(name);
  }
  return copied;
}

}  // namespace ne::train
