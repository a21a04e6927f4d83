// noiseerasar suspects RUN_DIR [--write-labels NAME] [--threshold P] [--top-k K]
// The training samples whose label is most likely wrong (train/select/suspects.h).
#include <cstdlib>
#include <iostream>

#include "cli/command.h"
#include "common/error.h"
#include "common/log.h"
#include "common/python_tool.h"
#include "train/select/suspects.h"

namespace ne::cli {
namespace {

// tools/draw_suspects.py draws the keyframe strips with matplotlib when a python3 has it.
void draw(const std::filesystem::path& run_dir) {
  const auto script = tool_script("draw_suspects.py", NE_TOOLS_DIR);
  if (!std::filesystem::exists(script)) {
    NE_LOG_WARN("[suspects] {} not found (set NE_TOOLS_DIR): suspects.html has no keyframe images", script.string());
    return;
  }
  const std::string py = find_python_with("matplotlib");
  if (py.empty() || run_python_script(py, script, {run_dir.string()}) != 0)
    NE_LOG_WARN("[suspects] {} (python3 with matplotlib needed: apt-get install python3-matplotlib, or set NE_PYTHON); "
                "suspects.csv and suspects.html are written without images",
                py.empty() ? "no python3 with matplotlib found" : "drawing the keyframes failed");
}

int run_suspects(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Rank the training samples of a run by the evidence that their label is wrong: "
                                 "RUN_DIR/suspects.csv, suspects.json, suspects.html");
  opts.add_options("suspects")("run-dir", "a `run` pipeline directory or a `train` run directory",
                               cxxopts::value<std::string>())(
      "write-labels", "also write labels/NAME.npy with the proposed labels of confident suspects",
      cxxopts::value<std::string>())("threshold", "p(proposed) needed to relabel (--write-labels)",
                                     cxxopts::value<double>()->default_value("0.5"))(
      "top-k", "sequences drawn in suspects.html", cxxopts::value<int>()->default_value("24"))(
      "batch-size", "scoring batch size", cxxopts::value<int>()->default_value("64"))(
      "device", "cpu | cuda | cuda:N", cxxopts::value<std::string>()->default_value("cpu"))(
      "no-draw", "do not call tools/draw_suspects.py");
  opts.parse_positional({"run-dir"});
  opts.positional_help("RUN_DIR");
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(r.count("run-dir"), ConfigError, "give the run directory: noiseerasar suspects RUN_DIR");
  train::SuspectsOptions o;
  o.run_dir = r["run-dir"].as<std::string>();
  NE_CHECK(std::filesystem::is_directory(o.run_dir), ConfigError, "{} is not a directory", o.run_dir.string());
  if (r.count("write-labels")) o.write_labels = r["write-labels"].as<std::string>();
  o.relabel_threshold = r["threshold"].as<double>();
  NE_CHECK(o.relabel_threshold >= 0 && o.relabel_threshold <= 1, ConfigError, "--threshold must be in [0, 1]");
  o.top_k = r["top-k"].as<int>();
  NE_CHECK(o.top_k >= 0, ConfigError, "--top-k must be >= 0");
  o.batch_size = r["batch-size"].as<int>();
  o.device = r["device"].as<std::string>();
  auto rep = train::find_suspects(o);
  if (!r.count("no-draw") && o.top_k > 0) draw(o.run_dir);
  std::cout << (o.run_dir / "suspects.csv").string() << "\n";
  return 0;
}

NE_COMMAND("suspects", "rank training samples by the evidence that their label is wrong -> suspects.csv", run_suspects);

}  // namespace
}  // namespace ne::cli
