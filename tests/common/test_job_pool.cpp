// The one child-process runner (common/job_pool.h): slots, environment, logs, exit codes, and
// stopping after a failure.
#include <catch2/catch.hpp>

#include <fstream>
#include <iterator>
#include <set>

#include "common/job_pool.h"
#include "test_util.h"

using namespace ne;

namespace {
Job shell(const std::string& name, const std::string& script, const std::filesystem::path& dir) {
  Job j;
  j.name = name;
  j.argv = {"/bin/sh", "-c", script};
  j.log = dir / (name + ".log");
  return j;
}
std::string read(const std::filesystem::path& p) {
  std::ifstream f(p);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
}  // namespace

TEST_CASE("run_jobs: at most `slots` at once, each job's environment and log, every exit code", "[unit][jobs]") {
  test::TempDir dir("ne-jobs");
  // each job records when it runs: the count of running jobs (a file per job) never exceeds 2
  const std::string probe = "touch " + dir.path.string() + "/run.$NAME; ls " + dir.path.string() +
                            " | grep -c '^run\\.' > " + dir.path.string() + "/seen.$NAME; sleep 0.3; rm " +
                            dir.path.string() + "/run.$NAME; echo \"hello $NAME $EXTRA\"; exit $CODE";
  std::vector<Job> jobs;
  for (int i = 0; i < 4; ++i) {
    jobs.push_back(shell("j" + std::to_string(i), probe, dir.path));
    jobs.back().env = {{"NAME", "j" + std::to_string(i)}, {"CODE", i == 2 ? "3" : "0"}, {"EXTRA", "x" + std::to_string(i)}};
  }
  std::set<std::string> started;
  const auto ended = run_jobs(jobs, 2, /*stop_on_failure=*/false, [&](const Job& j, pid_t pid) {
    CHECK(pid > 0);
    started.insert(j.name);
  });
  REQUIRE(ended.size() == 4);
  CHECK(started.size() == 4);
  for (const auto& e : ended) {
    INFO(e.name);
    CHECK(e.code == (e.name == "j2" ? 3 : 0));
    CHECK(e.ok() == (e.name != "j2"));
    CHECK(e.wall_s >= 0.25);
    CHECK(read(e.log) == "hello " + e.name + " x" + e.name.substr(1) + "\n");
    const int seen = std::stoi(read(dir.path / ("seen." + e.name)));
    CHECK(seen >= 1);
    CHECK(seen <= 2);
  }
  CHECK_THAT(ended[0].describe(), Catch::Contains("exit 0"));
}

TEST_CASE("run_jobs: after a failure no further job starts when asked, the running ones finish", "[unit][jobs]") {
  test::TempDir dir("ne-jobs-stop");
  std::vector<Job> jobs = {shell("fails", "echo 'error: no such file x.npy' >&2; exit 2", dir.path),
                           shell("never", "echo ran", dir.path)};
  const auto ended = run_jobs(jobs, 1, /*stop_on_failure=*/true);
  REQUIRE(ended.size() == 1);
  CHECK(ended[0].name == "fails");
  CHECK(ended[0].code == 2);
  // the failure's one-line description names the exit, the log's error line and the log
  CHECK_THAT(ended[0].describe(), Catch::Contains("exit 2: error: no such file x.npy"));
  CHECK_THAT(ended[0].describe(), Catch::Contains("fails.log"));
  CHECK(!std::filesystem::exists(dir.path / "never.log"));
  // a program that does not exist fails to start with the job named
  CHECK_THROWS_WITH(run_jobs({Job{"ghost", {"/nonexistent/prog"}, dir.path / "g.log", {}}}, 1, false),
                    Catch::Contains("ghost"));
}
