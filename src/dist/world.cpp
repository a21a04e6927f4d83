#include <torch/torch.h>

#include "dist/world.h"

#include "dist/grad_reducer.h"

#include <chrono>
#include <map>

#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#ifdef NE_HAVE_GLOO
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#endif
#ifdef NE_HAVE_NCCL
#include <torch/csrc/distributed/c10d/ProcessGroupNCCL.hpp>
#endif

#include "common/error.h"
#include "common/log.h"

namespace ne::dist {
namespace {

struct World {
  LaunchEnv env;
  Options opts;
  std::string backend = "none";
  c10::intrusive_ptr<c10d::Store> store;
#ifdef NE_HAVE_GLOO
  c10::intrusive_ptr<c10d::ProcessGroupGloo> gloo;
#endif
#ifdef NE_HAVE_NCCL
  c10::intrusive_ptr<c10d::ProcessGroupNCCL> nccl;
#endif
  bool up = false;
};

World& world() {
  // never destroyed: a process group whose peer died must not be joined at exit
  static World* w = new World;
  return *w;
}

[[noreturn]] void fail(const std::string& op, const std::string& what) {
  const auto& w = world();
  throw Error(fmt::format("[dist] {}: {} failed: {} (another process of the job exited, or did not answer within {} s)",
                          describe(), op, what, w.opts.timeout_s));
}

// Runs one collective on whichever process group is up and waits for it.
template <class F>
void run(const std::string& op, F&& f) {
  auto& w = world();
  try {
#ifdef NE_HAVE_GLOO
    if (w.gloo) {
      f(*w.gloo)->wait();
      return;
    }
#endif
#ifdef NE_HAVE_NCCL
    if (w.nccl) {
      f(*w.nccl)->wait();
      return;
    }
#endif
  } catch (const c10::Error& e) {
    fail(op, e.what_without_backtrace());
  } catch (const std::exception& e) {
    fail(op, e.what());
  }
  throw Error(fmt::format("[dist] {}: no process group", op));
}

}  // namespace

void init(const LaunchEnv& env, const Options& o, bool cuda) {
  auto& w = world();
  NE_CHECK(!w.up, Error, "[dist] init called twice");
  w.env = env;
  w.opts = o;
  NE_CHECK(o.backend == "auto" || o.backend == "gloo" || o.backend == "nccl", ConfigError,
           "--dist-backend must be auto, gloo or nccl, got '{}'", o.backend);
  NE_CHECK(o.timeout_s > 0, ConfigError, "--dist-timeout must be positive, got {}", o.timeout_s);
  NE_CHECK(o.bucket_cap_mb > 0 && o.bucket_cap_mb <= 4096, ConfigError, "--bucket-cap-mb must be in (0, 4096], got {}",
           o.bucket_cap_mb);
  if (!env.distributed()) return;
  w.backend = o.backend == "auto" ? (cuda ? "nccl" : "gloo") : o.backend;
  NE_CHECK(w.backend != "nccl" || cuda, ConfigError, "--dist-backend nccl needs --device cuda");
  const auto timeout = std::chrono::milliseconds(std::int64_t(o.timeout_s) * 1000);
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<std::uint16_t>(env.master_port);
    so.isServer = env.rank == 0;
    so.numWorkers = env.world_size;
    so.timeout = timeout;
    w.store = c10::make_intrusive<c10d::TCPStore>(env.master_addr, so);
  } catch (const std::exception& e) {
    throw Error(fmt::format("[dist] rank {}/{}: rendezvous at {}:{} failed within {} s: {}", env.rank, env.world_size,
                            env.master_addr, env.master_port, o.timeout_s, e.what()));
  }
  if (w.backend == "gloo") {
#ifdef NE_HAVE_GLOO
    auto go = c10d::ProcessGroupGloo::Options::create(timeout);
    const bool loopback = env.master_addr == "127.0.0.1" || env.master_addr == "localhost";
    go->devices.push_back(loopback ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                                   : c10d::ProcessGroupGloo::createDefaultDevice());
    try {
      w.gloo = c10::make_intrusive<c10d::ProcessGroupGloo>(w.store, env.rank, env.world_size, go);
    } catch (const std::exception& e) {
      throw Error(fmt::format("[dist] rank {}/{}: the Gloo process group did not form: {}", env.rank, env.world_size, e.what()));
    }
#else
    throw ConfigError("this build has no Gloo backend (build with the Gloo headers: Debian's libgloo-dev)");
#endif
  } else {
#ifdef NE_HAVE_NCCL
    auto no = c10d::ProcessGroupNCCL::Options::create();
    no->timeout = timeout;
    w.nccl = c10::make_intrusive<c10d::ProcessGroupNCCL>(w.store, env.rank, env.world_size, no);
#else
    throw ConfigError("this build has no NCCL backend (it needs a CUDA LibTorch built with NCCL)");
#endif
  }
  w.up = true;
  NE_LOG_INFO("[dist] {} joined: {} processes, rendezvous {}:{}, timeout {} s, BatchNorm {}", describe(),
              env.world_size, env.master_addr, env.master_port, o.timeout_s,
              o.sync_bn ? "synchronised (--sync-bn)" : "per process");
}

void shutdown() {
  auto& w = world();
#ifdef NE_HAVE_GLOO
  w.gloo.reset();
#endif
#ifdef NE_HAVE_NCCL
  w.nccl.reset();
#endif
  w.store.reset();
  w.up = false;
}

bool active() { return world().up; }
int rank() { return world().up ? world().env.rank : 0; }
int world_size() { return world().up ? world().env.world_size : 1; }
int local_rank() { return world().up ? world().env.local_rank : 0; }
bool is_writer() { return rank() == 0; }
const std::string& backend_name() { return world().backend; }
bool sync_bn() { return world().up && world().opts.sync_bn; }
double lr_scale() { return world().up && world().opts.scale_lr ? world().env.world_size : 1.0; }

namespace {
// NCCL reduces tensors on the process's GPU; Gloo on the CPU (it also takes CUDA tensors)
torch::Device comm_device(const torch::Tensor& t) {
  if (world().backend == "nccl") return torch::Device(torch::kCUDA, static_cast<c10::DeviceIndex>(world().env.local_rank));
  return t.device();
}
}  // namespace

std::string describe() {
  const auto& w = world();
  return fmt::format("rank {}/{} ({}, {})", w.env.rank, w.env.world_size, w.backend, w.env.source);
}

void allreduce_sum(std::vector<torch::Tensor>& tensors) {
  if (!active() || tensors.empty()) return;
  std::vector<torch::Tensor> on;
  for (auto& t : tensors) {
    NE_CHECK(t.is_contiguous(), Error, "[dist] allreduce of a non-contiguous tensor");
    on.push_back(t.device() == comm_device(t) ? t : t.to(comm_device(t)));
  }
  run("allreduce", [&](auto& pg) { return pg.allreduce(on); });
  torch::NoGradGuard ng;
  for (std::size_t i = 0; i < tensors.size(); ++i)
    if (!on[i].is_same(tensors[i])) tensors[i].copy_(on[i]);
}

void allreduce_sum(torch::Tensor& t) {
  std::vector<torch::Tensor> v{t};
  allreduce_sum(v);
}

bool any(bool flag) {
  if (!active()) return flag;
  auto t = torch::tensor({flag ? 1.0f : 0.0f});
  allreduce_sum(t);
  return t.item<float>() > 0;
}

namespace {

// Tensors grouped by (device, dtype) into flat buffers of at most `bytes`: the groups in order.
std::vector<std::vector<std::size_t>> buckets(const std::vector<torch::Tensor>& ts, std::int64_t bytes) {
  std::map<std::string, std::vector<std::size_t>> by_kind;
  std::vector<std::string> order;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    auto key = ts[i].device().str() + "/" + std::string(c10::toString(ts[i].scalar_type()));
    if (!by_kind.count(key)) order.push_back(key);
    by_kind[key].push_back(i);
  }
  std::vector<std::vector<std::size_t>> out;
  for (const auto& key : order) {
    std::vector<std::size_t> cur;
    std::int64_t size = 0;
    for (auto i : by_kind[key]) {
      const auto b = ts[i].numel() * static_cast<std::int64_t>(ts[i].element_size());
      if (!cur.empty() && size + b > bytes) {
        out.push_back(std::move(cur));
        cur.clear();
        size = 0;
      }
      cur.push_back(i);
      size += b;
    }
    if (!cur.empty()) out.push_back(std::move(cur));
  }
  return out;
}

torch::Tensor flatten(const std::vector<torch::Tensor>& ts, const std::vector<std::size_t>& idx) {
  std::vector<torch::Tensor> flat;
  for (auto i : idx) flat.push_back(ts[i].reshape({-1}));
  return torch::cat(flat);
}

void unflatten(const torch::Tensor& flat, const std::vector<torch::Tensor>& ts, const std::vector<std::size_t>& idx) {
  std::int64_t off = 0;
  for (auto i : idx) {
    const auto n = ts[i].numel();
    ts[i].copy_(flat.narrow(0, off, n).view_as(ts[i]));
    off += n;
  }
}

}  // namespace

namespace {
std::pair<int, int> g_last_overlap{0, 0};
}

void backward_and_average(const torch::Tensor& loss, const std::vector<torch::Tensor>& params, std::int64_t bucket_bytes,
                          bool overlap) {
  if (!active() || params.empty()) {
    loss.backward();
    return;
  }
  if (bucket_bytes <= 0)
    bucket_bytes = std::max<std::int64_t>(1, static_cast<std::int64_t>(world().opts.bucket_cap_mb * (1 << 20)));
  // which gradients exist anywhere, agreed before backward so every process builds the same buckets
  const auto local = params_in_graph(loss, params);
  auto flags = torch::zeros({static_cast<std::int64_t>(local.size())});
  for (std::size_t i = 0; i < local.size(); ++i)
    if (local[i]) flags[static_cast<std::int64_t>(i)] = 1.0f;
  allreduce_sum(flags);
  const auto f = flags.accessor<float, 1>();
  std::vector<bool> used(local.size());
  for (std::size_t i = 0; i < local.size(); ++i) used[i] = f[static_cast<std::int64_t>(i)] > 0;
  GradReducer reducer(params, used, bucket_bytes, std::min<std::int64_t>(bucket_bytes, 1LL << 20), world_size(),
                      [](int, torch::Tensor& flat) -> std::function<void()> {
    std::vector<torch::Tensor> one{flat};
    c10::intrusive_ptr<c10d::Work> work;
    try {
#ifdef NE_HAVE_GLOO
      if (world().gloo) work = world().gloo->allreduce(one);
#endif
#ifdef NE_HAVE_NCCL
      if (world().nccl) work = world().nccl->allreduce(one);
#endif
    } catch (const c10::Error& e) {
      fail("gradient allreduce", e.what_without_backtrace());
    }
    NE_CHECK(work, Error, "[dist] gradient allreduce: no process group");
    return [work]() {
      try {
        work->wait();
      } catch (const c10::Error& e) {
        fail("gradient allreduce", e.what_without_backtrace());
      } catch (const std::exception& e) {
        fail("gradient allreduce", e.what());
      }
    };
  });
  reducer.backward(loss, overlap);
  g_last_overlap = {reducer.launched_early(), reducer.buckets()};
}

std::pair<int, int> last_overlap() { return g_last_overlap; }

void broadcast(const std::vector<torch::Tensor>& tensors, int root) {
  if (!active() || tensors.empty()) return;
  torch::NoGradGuard ng;
  const auto groups = buckets(tensors, 64LL << 20);
  for (const auto& g : groups) {
    auto flat = flatten(tensors, g).contiguous();
    std::vector<torch::Tensor> one{flat.to(comm_device(flat))};
    c10d::BroadcastOptions bo;
    bo.rootRank = root;
    run("broadcast", [&](auto& pg) { return pg.broadcast(one, bo); });
    unflatten(one[0], tensors, g);
  }
}

std::vector<torch::Tensor> all_gather_rows(const torch::Tensor& rows_in) {
  if (!active()) return {rows_in};
  const auto home = rows_in.device();
  auto rows = rows_in.to(comm_device(rows_in)).contiguous();
  const int n = world_size();
  auto dev = rows.device();
  std::vector<torch::Tensor> count_in{torch::tensor({rows.size(0)}, torch::kLong).to(dev)};
  std::vector<std::vector<torch::Tensor>> count_out(1);
  for (int r = 0; r < n; ++r) count_out[0].push_back(torch::empty({1}, torch::kLong).to(dev));
  run("allgather (row counts)", [&](auto& pg) { return pg.allgather(count_out, count_in); });
  std::int64_t most = 0;
  std::vector<std::int64_t> counts;
  for (auto& c : count_out[0]) {
    counts.push_back(c.to(torch::kCPU).item<std::int64_t>());
    most = std::max(most, counts.back());
  }
  auto shape = rows.sizes().vec();
  shape[0] = most;
  auto padded = torch::zeros(shape, rows.options());
  if (rows.size(0) > 0) padded.narrow(0, 0, rows.size(0)).copy_(rows);
  std::vector<torch::Tensor> in{padded};
  std::vector<std::vector<torch::Tensor>> out(1);
  for (int r = 0; r < n; ++r) out[0].push_back(torch::empty(shape, rows.options()));
  run("allgather", [&](auto& pg) { return pg.allgather(out, in); });
  std::vector<torch::Tensor> res;
  for (int r = 0; r < n; ++r) res.push_back(out[0][r].narrow(0, 0, counts[r]).to(home));
  return res;
}

void barrier() {
  if (!active()) return;
  run("barrier", [&](auto& pg) { return pg.barrier(); });
}

}  // namespace ne::dist
