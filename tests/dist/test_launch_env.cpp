// The launcher environment: torchrun's variables, SLURM's, and their errors.
#include <catch2/catch.hpp>

#include <map>

#include "common/error.h"
#include "dist/launch_env.h"

using ne::dist::LaunchEnv;
using ne::dist::read_launch_env;

namespace {
ne::dist::EnvLookup env(std::map<std::string, std::string> m) {
  return [m](const std::string& k) -> std::optional<std::string> {
    auto it = m.find(k);
    if (it == m.end()) return std::nullopt;
    return it->second;
  };
}
}  // namespace

TEST_CASE("launch env: no launcher variables is a single process", "[unit]") {
  auto e = read_launch_env(env({}));
  CHECK(e.world_size == 1);
  CHECK(e.rank == 0);
  CHECK_FALSE(e.distributed());
  CHECK(e.source == "none");
}

TEST_CASE("launch env: torchrun variables", "[unit]") {
  auto e = read_launch_env(env({{"RANK", "3"}, {"WORLD_SIZE", "8"}, {"LOCAL_RANK", "1"}, {"MASTER_ADDR", "node7"},
                                {"MASTER_PORT", "29601"}}));
  CHECK(e.rank == 3);
  CHECK(e.world_size == 8);
  CHECK(e.local_rank == 1);
  CHECK(e.master_addr == "node7");
  CHECK(e.master_port == 29601);
  CHECK(e.source == "torchrun");
  CHECK(e.distributed());
  // LOCAL_RANK defaults to the rank (one node), the address and port to torchrun's defaults
  auto d = read_launch_env(env({{"RANK", "1"}, {"WORLD_SIZE", "2"}}));
  CHECK(d.local_rank == 1);
  CHECK(d.master_addr == "127.0.0.1");
  CHECK(d.master_port == 29500);
}

TEST_CASE("launch env: SLURM variables, the first host of the node list as the master", "[unit]") {
  auto e = read_launch_env(env({{"SLURM_PROCID", "5"}, {"SLURM_NTASKS", "16"}, {"SLURM_LOCALID", "1"},
                                {"SLURM_JOB_NODELIST", "gpu[03-05,09],cpu1"}}));
  CHECK(e.rank == 5);
  CHECK(e.world_size == 16);
  CHECK(e.local_rank == 1);
  CHECK(e.master_addr == "gpu03");
  CHECK(e.source == "slurm");
  // torchrun's variables win over SLURM's; MASTER_ADDR over the node list
  auto t = read_launch_env(env({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"SLURM_PROCID", "5"}, {"SLURM_NTASKS", "16"}}));
  CHECK(t.world_size == 2);
  CHECK(t.source == "torchrun");
  auto m = read_launch_env(env({{"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "2"}, {"SLURM_JOB_NODELIST", "a,b"},
                                {"MASTER_ADDR", "10.0.0.2"}}));
  CHECK(m.master_addr == "10.0.0.2");
}

TEST_CASE("launch env: SLURM node lists", "[unit]") {
  CHECK(ne::dist::first_slurm_host("n1") == "n1");
  CHECK(ne::dist::first_slurm_host("n1,n2") == "n1");
  CHECK(ne::dist::first_slurm_host("gpu[03-05,09]") == "gpu03");
  CHECK(ne::dist::first_slurm_host("rack[7]-node[2-3]") == "rack7-node[2-3]");
  CHECK(ne::dist::first_slurm_host("a[1,2],b[3-4]") == "a1");
  CHECK_THROWS_AS(ne::dist::first_slurm_host("gpu[03-05"), ne::ConfigError);
}

TEST_CASE("launch env: malformed or inconsistent variables name the variable", "[unit]") {
  auto msg = [](std::map<std::string, std::string> m) {
    try {
      read_launch_env(env(std::move(m)));
    } catch (const ne::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK_THAT(msg({{"RANK", "x"}, {"WORLD_SIZE", "2"}}), Catch::Contains("RANK='x'"));
  CHECK_THAT(msg({{"RANK", "2"}, {"WORLD_SIZE", "2"}}), Catch::Contains("rank 2 is outside a world of 2"));
  CHECK_THAT(msg({{"WORLD_SIZE", "2"}}), Catch::Contains("RANK is not"));
  CHECK_THAT(msg({{"WORLD_SIZE", "0"}}), Catch::Contains("WORLD_SIZE='0'"));
  CHECK_THAT(msg({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_PORT", "70000"}}), Catch::Contains("MASTER_PORT='70000'"));
  CHECK_THAT(msg({{"RANK", "0"}, {"WORLD_SIZE", "2 "}}), Catch::Contains("WORLD_SIZE='2 '"));
}
