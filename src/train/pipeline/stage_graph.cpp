#include "train/pipeline/stage_graph.h"

#include <algorithm>

#include <fmt/format.h>

#include "common/error.h"
#include "common/log.h"

namespace ne::train {

nlohmann::json summary_row(const std::string& method, const std::string& modality, const nlohmann::json& eval,
                           const std::string& selected) {
  return {{"method", method}, {"modality", modality}, {"top1", eval.at("top1")}, {"top5", eval.at("top5")},
          {"selected", selected}};
}

void StageGraph::add(std::unique_ptr<StageNode> n) {
  for (const auto& in : n->inputs())
    NE_CHECK(find(in) != nullptr, ConfigError, "stage {}: its input {} is not a stage before it", n->name(), in);
  NE_CHECK(find(n->name()) == nullptr, ConfigError, "stage {} added twice", n->name());
  nodes_.push_back(std::move(n));
}

StageNode* StageGraph::find_mutable(const std::string& name) {
  for (auto& n : nodes_)
    if (n->name() == name) return n.get();
  return nullptr;
}

const StageNode* StageGraph::find(const std::string& name) const {
  for (const auto& n : nodes_)
    if (n->name() == name) return n.get();
  return nullptr;
}

std::vector<std::string> StageGraph::names() const {
  std::vector<std::string> out;
  for (const auto& n : nodes_) out.push_back(n->name());
  return out;
}

std::string StageGraph::describe(const RunContext& ctx, const std::string& unrun) const {
  std::size_t wn = 5, wi = 6;  // column widths
  for (const auto& n : nodes_) {
    wn = std::max(wn, n->name().size());
    wi = std::max(wi, fmt::format("{}", fmt::join(n->inputs(), ", ")).size());
  }
  std::string s = fmt::format("{:<{}}  {:<{}}  {}\n", "stage", wn, "inputs", wi, "state");
  for (const auto& n : nodes_) {
    const auto st = unrun.empty() ? n->status(ctx) : StageStatus{StageStatus::start, unrun};
    std::string state = st.kind == StageStatus::done     ? "done"
                        : st.kind == StageStatus::resume ? "to run: resumes (" + st.why + ")"
                        : st.stale                       ? "stale: " + st.why
                                                         : "to run: " + st.why;
    s += fmt::format("{:<{}}  {:<{}}  {}\n", n->name(), wn,
                     n->inputs().empty() ? "-" : fmt::format("{}", fmt::join(n->inputs(), ", ")), wi, state);
  }
  return s;
}

StageResult StageGraph::run_node(RunContext& ctx, StageNode& n) {
  auto it = done_.find(n.name());
  if (it != done_.end()) return it->second;
  StageResults in;
  for (const auto& name : n.inputs()) in[name] = done_.at(name);
  auto r = n.run(ctx, in);
  ctx.ran.insert(n.name());
  done_[n.name()] = r;
  return r;
}

StageResults StageGraph::run_all(RunContext& ctx) {
  for (auto& n : nodes_) run_node(ctx, *n);
  return done_;
}

StageResult StageGraph::run_one(RunContext& ctx, const std::string& name) {
  const StageNode* target = find(name);
  NE_CHECK(target != nullptr, ConfigError, "--only-stage {}: {} runs no such stage (its stages: {})", name, ctx.what,
           fmt::format("{}", fmt::join(names(), ", ")));
  // the node's inputs, transitively: the training ones must be done; the cheap ones are recomputed
  std::set<std::string> needed = {name};
  for (auto n = nodes_.rbegin(); n != nodes_.rend(); ++n)
    if (needed.count((*n)->name()))
      for (const auto& in : (*n)->inputs()) needed.insert(in);
  for (auto& n : nodes_) {
    if (!needed.count(n->name())) continue;
    if (n->name() != name && n->trains()) {
      const auto st = n->status(ctx);
      NE_CHECK(st.kind == StageStatus::done, ConfigError, "--only-stage {}: its input stage {} is not done ({}): run it first",
               name, n->name(), st.why);
    }
    run_node(ctx, *n);
  }
  return done_.at(name);
}

void StageGraph::run_in_children(RunContext& ctx, int jobs, int threads,
                                 const std::function<Job(const std::string&, int)>& job) {
  JobPool pool;
  std::set<std::string> started, finished;
  std::vector<std::string> failed;
  int per_child = 0;
  auto complete = [&](const StageNode& n) {
    return done_.count(n.name()) || finished.count(n.name()) ||
           (n.trains() && !started.count(n.name()) && n.status(ctx).kind == StageStatus::done);
  };
  for (;;) {
    std::vector<const StageNode*> ready;
    for (auto& n : nodes_) {
      if (started.count(n->name()) || complete(*n)) continue;
      bool inputs_done = true;
      for (const auto& in : n->inputs()) inputs_done = inputs_done && complete(*find(in));
      if (!inputs_done) continue;
      if (n->trains()) {
        ready.push_back(n.get());
        continue;
      }
      // cheap: here and now, its training inputs read back from their folders
      for (const auto& in : n->inputs()) run_node(ctx, *find_mutable(in));
      run_node(ctx, *n);
    }
    if (pool.running() == 0 && ready.size() <= 1) break;  // the rest: the ordinary pass, every thread
    if (per_child == 0) {
      per_child = std::max(1, threads / std::min<int>(jobs, ready.size()));
      NE_LOG_INFO("[run] {} training stage(s) ready, {} at once with {} thread(s) each", ready.size(), jobs, per_child);
    }
    for (const StageNode* n : ready) {
      if (pool.interrupted() || !failed.empty() || static_cast<int>(pool.running()) >= jobs) break;
      Job j = job(n->name(), per_child);
      pool.start(j);
      started.insert(n->name());
      NE_LOG_INFO("[run] stage {}: started in a child process (log {})", n->name(), j.log.string());
    }
    const auto e = pool.wait_one();
    if (!e) break;
    const std::string stage = e->name;
    if (e->ok()) {
      finished.insert(stage);
      ctx.ran.insert(stage);
      NE_LOG_INFO("[run] stage {}: finished in {:.1f} min", stage, e->wall_s / 60);
    } else {
      failed.push_back(fmt::format("{} ({})", stage, e->describe()));
      if (!pool.interrupted()) NE_LOG_WARN("[run] stage {} failed; waiting for the {} running stage(s)", stage, pool.running());
    }
    if ((pool.interrupted() || !failed.empty()) && pool.running() == 0) break;
  }
  NE_CHECK(!pool.interrupted(), Error, "interrupted during the parallel training stages: rerun the same command to continue");
  NE_CHECK(failed.empty(), Error, "run --jobs: {} stage(s) failed: {}", failed.size(), fmt::format("{}", fmt::join(failed, "; ")));
}

}  // namespace ne::train
