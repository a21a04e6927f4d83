#include "experiments/grid.h"

#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <chrono>
#include <csignal>
#include <ctime>
#include <deque>
#include <fstream>
#include <map>

#include <fmt/format.h>

#include "common/child_process.h"
#include "common/job_pool.h"
#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/log.h"
#include "common/signal.h"
#include "common/threads.h"


namespace ne::experiments {
namespace {

namespace sfs = std::filesystem;
using nlohmann::json;

sfs::path cell_dir(const GridCell& c, const sfs::path& out) { return out / c.name; }
sfs::path status_path(const GridCell& c, const sfs::path& out) { return cell_dir(c, out) / "grid_cell.json"; }
sfs::path config_path(const GridCell& c, const sfs::path& out) { return out / "grid" / (c.name + ".json"); }

std::string now_iso() {
  std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", std::localtime(&t));
  return buf;
}

void write_status(const GridCell& c, const sfs::path& out, const json& j) {
  fs::ensure_dir(cell_dir(c, out));
  ne::json::write_file(status_path(c, out), j);
}

Job cell_job(const GridCell& c, const GridRunOptions& o, int threads) {
  const auto dir = cell_dir(c, o.out);
  fs::ensure_dir(dir);
  Job j;
  j.name = "grid: cell " + c.name;
  j.argv = {o.executable.string(), "run", "--config", config_path(c, o.out).string(), "--threads", std::to_string(threads)};
  for (const auto& a : o.extra_args) j.argv.push_back(a);
  j.log = dir / "grid.log";
  return j;
}

std::string format_minutes(double s) { return s > 0 ? fmt::format("{:.1f} min", s / 60) : "-"; }

}  // namespace

void write_cell_configs(const GridConfig& g, const sfs::path& out) {
  fs::ensure_dir(out / "grid");
  json all = {{"name", g.name}, {"description", g.description}, {"methods", g.methods}, {"cells", json::array()}};
  for (const auto& c : g.cells) {
    all["cells"].push_back({{"index", c.index}, {"name", c.name}, {"coords", c.coords()}});
    const auto p = config_path(c, out);
    // rewrite only on change: an unchanged config keeps its file (and the cell stays done)
    if (!sfs::exists(p) || ne::json::read_file(p) != c.config) ne::json::write_file(p, c.config);
  }
  ne::json::write_file(out / "grid" / "grid.json", all);
}

CellStatus read_cell_status(const GridCell& c, const sfs::path& out) {
  CellStatus s;
  const auto p = status_path(c, out);
  if (!sfs::exists(p)) return s;
  const auto j = ne::json::read_file(p);
  s.state = j.value("state", std::string("pending"));
  s.wall_s = j.value("wall_s", 0.0);
  s.exit_code = j.value("exit_code", 0);
  s.error = j.value("error", std::string());
  return s;
}

bool cell_done(const GridCell& c, const sfs::path& out) {
  const auto p = status_path(c, out);
  if (!sfs::exists(p) || !sfs::exists(cell_dir(c, out) / "summary.json")) return false;
  const auto j = ne::json::read_file(p);
  return j.value("state", std::string()) == "done" && j.contains("config") && j["config"] == c.config;
}

std::string format_cell_list(const GridConfig& g, const sfs::path& out) {
  std::string s = fmt::format("grid {}: {} cells in {}\n{:>5}  {:<56} {:<12} {:>9}  {}\n", g.name, g.cells.size(),
                              out.string(), "cell", "name", "state", "wall", "note");
  for (const auto& c : g.cells) {
    auto st = read_cell_status(c, out);
    if (st.state == "done" && !cell_done(c, out)) st.state = "stale";  // config changed or summary removed
    s += fmt::format("{:>5}  {:<56} {:<12} {:>9}  {}\n", c.index, c.name, st.state, format_minutes(st.wall_s), st.error);
  }
  return s;
}

json write_grid_status(const GridConfig& g, const sfs::path& out) {
  json j = {{"grid", g.name}, {"updated", now_iso()}, {"cells", json::array()}};
  std::map<std::string, int> counts;
  for (const auto& c : g.cells) {
    auto st = read_cell_status(c, out);
    if (st.state == "done" && !cell_done(c, out)) st.state = "stale";
    ++counts[st.state];
    json e = {{"index", c.index}, {"cell", c.name}, {"state", st.state}, {"wall_s", st.wall_s}};
    if (!st.error.empty()) {
      e["error"] = st.error;
      e["exit_code"] = st.exit_code;
    }
    j["cells"].push_back(e);
  }
  j["counts"] = counts;
  fs::ensure_dir(out);
  ne::json::write_file(out / "grid_status.json", j);
  return j;
}

int default_jobs(const GridConfig& g, int threads) {
  for (const auto& c : g.cells) {
    const auto& t = c.config.contains("train") ? c.config["train"] : json::object();
    if (t.contains("device") && t["device"].is_string() && t["device"].get<std::string>().rfind("cuda", 0) == 0) return 1;
  }
  return std::max(1, resolve_threads(threads));
}

GridRunResult run_grid(const GridConfig& g, const GridRunOptions& o, const std::vector<std::size_t>& only) {
  write_cell_configs(g, o.out);
  GridRunResult res;
  std::vector<std::size_t> queue;
  for (const auto& c : g.cells) {
    if (!only.empty() && std::find(only.begin(), only.end(), c.index) == only.end()) continue;
    if (!o.fresh && cell_done(c, o.out)) {
      ++res.skipped;
      NE_LOG_INFO("[grid] cell {} {}: done already, skipped", c.index, c.name);
      continue;
    }
    queue.push_back(c.index);
  }
  const int jobs = o.jobs > 0 ? o.jobs : default_jobs(g, o.threads);
  const int threads = std::max(1, resolve_threads(o.threads) / jobs);
  const std::size_t total = queue.size();
  NE_LOG_INFO("[grid] {}: {} cells to run ({} skipped), {} at once, {} thread(s) each; status: {}", g.name, total,
              res.skipped, jobs, threads, (o.out / "grid_status.json").string());

  std::vector<Job> cell_jobs;
  std::map<std::string, std::size_t> cell_of;  // job name -> cell index
  std::map<std::size_t, json> status;          // the running cells' status
  for (auto i : queue) {
    cell_jobs.push_back(cell_job(g.cells[i], o, threads));
    cell_of[cell_jobs.back().name] = i;
  }
  write_grid_status(g, o.out);
  auto on_start = [&](const Job& j, pid_t pid) {
    const auto& c = g.cells[cell_of.at(j.name)];
    json st = {{"cell", c.name}, {"index", c.index}, {"state", "running"}, {"started", now_iso()}, {"threads", threads},
               {"coords", c.coords()}, {"config", c.config}, {"log", j.log.string()}, {"pid", pid}};
    write_status(c, o.out, st);
    status[c.index] = st;
    NE_LOG_INFO("[grid] cell {} {}: started ({} thread(s), log {})", c.index, c.name, threads, j.log.string());
    write_grid_status(g, o.out);
  };
  std::size_t finished = 0;
  auto on_end = [&](const JobEnd& e) {
    const auto& c = g.cells[cell_of.at(e.name)];
    json st = status.at(c.index);
    status.erase(c.index);
    st.erase("pid");
    st["finished"] = now_iso();
    st["wall_s"] = e.wall_s;
    st["exit_code"] = e.code;
    const bool summary = sfs::exists(cell_dir(c, o.out) / "summary.json");
    if (e.ok() && summary) {
      st["state"] = "done";
      ++res.done;
      NE_LOG_INFO("[grid] cell {} {}: done in {}", c.index, c.name, format_minutes(st["wall_s"]));
    } else if (ne::interrupted()) {
      st["state"] = "interrupted";
      st["error"] = "interrupted (rerun the grid to resume)";
      ++res.interrupted;
      NE_LOG_WARN("[grid] cell {} {}: interrupted", c.index, c.name);
    } else {
      st["state"] = "failed";
      st["error"] = e.ok() ? std::string("exited 0 without writing summary.json")
                    : e.signal ? fmt::format("killed by signal {}", e.signal)
                               : last_error_line(e.log);
      ++res.failed;
      NE_LOG_WARN("[grid] cell {} {}: FAILED (exit {}): {} (log {})", c.index, c.name, e.code, st["error"].get<std::string>(),
                  e.log.string());
    }
    write_status(c, o.out, st);
    write_grid_status(g, o.out);
    ++finished;
    NE_LOG_INFO("[grid] {}/{} finished: {} done, {} failed, {} running", finished, total, res.done, res.failed,
                status.size());
  };
  run_jobs(cell_jobs, jobs, /*stop_on_failure=*/false, on_start, on_end);
  if (ne::interrupted() && finished < total)
    NE_LOG_WARN("[grid] interrupted: {} cell(s) not started", total - finished);
  return res;
}

}  // namespace ne::experiments
