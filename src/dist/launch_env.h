#pragma once
// Where this process sits in a multi-process job, read from the launcher's environment:
// torchrun (RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT) first, then SLURM (srun:
// SLURM_PROCID, SLURM_NTASKS, SLURM_LOCALID, the first host of SLURM_JOB_NODELIST). Torch-free.
#include <functional>
#include <optional>
#include <string>

namespace ne::dist {

struct LaunchEnv {
  int rank = 0;
  int world_size = 1;
  int local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  std::string source = "none";  // "torchrun" (the RANK/WORLD_SIZE variables), "slurm" or "none"
  bool distributed() const { return world_size > 1; }
};

using EnvLookup = std::function<std::optional<std::string>(const std::string&)>;

// Reads the variables through `lookup` (default: getenv). Throws ConfigError naming the variable
// when one is malformed or inconsistent (rank outside the world, a port outside 1-65535).
LaunchEnv read_launch_env(const EnvLookup& lookup = {});

// The first host of a SLURM node list: "gpu[03-05,09],cpu1" -> "gpu03", "n1,n2" -> "n1".
std::string first_slurm_host(const std::string& nodelist);

}  // namespace ne::dist
