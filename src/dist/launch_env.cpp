#include "dist/launch_env.h"

#include <cstdlib>
#include <limits>

#include "common/error.h"

namespace ne::dist {
namespace {

int parse_int(const std::string& name, const std::string& v, long lo, long hi) {
  std::size_t used = 0;
  long x = 0;
  try {
    x = std::stol(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  NE_CHECK(used == v.size() && !v.empty() && x >= lo && x <= hi, ConfigError,
           "environment variable {}='{}' is not an integer in [{}, {}]", name, v, lo, hi);
  return static_cast<int>(x);
}

}  // namespace

std::string first_slurm_host(const std::string& nodelist) {
  // the first entry ends at the first ',' outside brackets
  std::string first;
  int depth = 0;
  for (char c : nodelist) {
    if (c == '[') ++depth;
    if (c == ']') --depth;
    if (c == ',' && depth == 0) break;
    first += c;
  }
  const auto open = first.find('[');
  if (open == std::string::npos) return first;
  const auto close = first.find(']', open);
  NE_CHECK(close != std::string::npos, ConfigError, "SLURM_JOB_NODELIST='{}': unbalanced '['", nodelist);
  // the first element of the range list: "03-05,09" -> "03"
  std::string range = first.substr(open + 1, close - open - 1);
  const auto stop = range.find_first_of(",-");
  return first.substr(0, open) + range.substr(0, stop) + first.substr(close + 1);
}

LaunchEnv read_launch_env(const EnvLookup& lookup_in) {
  EnvLookup lookup = lookup_in ? lookup_in : EnvLookup([](const std::string& k) -> std::optional<std::string> {
    const char* v = std::getenv(k.c_str());
    if (!v) return std::nullopt;
    return std::string(v);
  });
  LaunchEnv e;
  constexpr long kMaxWorld = 1 << 20;
  auto get_int = [&](const char* name, long lo, long hi) -> std::optional<int> {
    auto v = lookup(name);
    if (!v) return std::nullopt;
    return parse_int(name, *v, lo, hi);
  };
  if (auto w = get_int("WORLD_SIZE", 1, kMaxWorld)) {
    e.source = "torchrun";
    e.world_size = *w;
    auto r = get_int("RANK", 0, kMaxWorld);
    NE_CHECK(r.has_value() || e.world_size == 1, ConfigError, "WORLD_SIZE={} is set but RANK is not", e.world_size);
    e.rank = r.value_or(0);
    e.local_rank = get_int("LOCAL_RANK", 0, kMaxWorld).value_or(e.rank);
  } else if (auto n = get_int("SLURM_NTASKS", 1, kMaxWorld)) {
    e.source = "slurm";
    e.world_size = *n;
    e.rank = get_int("SLURM_PROCID", 0, kMaxWorld).value_or(0);
    e.local_rank = get_int("SLURM_LOCALID", 0, kMaxWorld).value_or(0);
    if (auto nodes = lookup("SLURM_JOB_NODELIST"); nodes && !nodes->empty()) e.master_addr = first_slurm_host(*nodes);
  }
  NE_CHECK(e.rank < e.world_size, ConfigError, "rank {} is outside a world of {} processes ({} variables)", e.rank,
           e.world_size, e.source);
  if (auto a = lookup("MASTER_ADDR"); a && !a->empty()) e.master_addr = *a;
  if (auto p = get_int("MASTER_PORT", 1, 65535)) e.master_port = *p;
  return e;
}

}  // namespace ne::dist
