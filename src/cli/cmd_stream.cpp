// noiseerasar stream --checkpoint CKPT | --moe RUN_DIR [--input FILE|-] [--window 64] [--hop 8]:
// online predictions over a skeleton stream, one JSON frame per input line, one JSON prediction
// per --hop frames on stdout (docs/stream.md). Parses and wires only: src/stream/.
#include <torch/torch.h>

#include <fstream>
#include <iostream>

#include "cli/command.h"
#include "common/error.h"
#include "common/log.h"
#include "common/precision.h"
#include "models/autocast.h"
#include "stream/model_source.h"
#include "stream/session.h"

namespace ne::cli {
namespace {

stream::SourceOverrides overrides_from(const cxxopts::ParseResult& r) {
  stream::SourceOverrides o;
  if (r.count("feeder")) o.feeder = data::parse_feeder(r["feeder"].as<std::string>());
  if (r.count("frames")) o.frames = r["frames"].as<int>();
  if (r.count("modality")) o.modality = data::parse_modality(r["modality"].as<std::string>());
  if (r.count("dataset")) o.dataset = r["dataset"].as<std::string>();
  return o;
}

void add_stream_options(cxxopts::Options& opts) {
  opts.add_options("stream")("checkpoint", "classifier checkpoint (a run's expert.pt; its config.json beside it)",
                             cxxopts::value<std::string>())("ckpt", "the same as --checkpoint", cxxopts::value<std::string>())(
      "moe", "a finished CM-MoE run directory (expert.pt, expert_{joint,bone,motion}.pt, moe_config.json)",
      cxxopts::value<std::string>())("input", "frames, one JSON object per line: a file, a FIFO, or - (stdin)",
                                     cxxopts::value<std::string>()->default_value("-"))(
      "window", "frames kept in the sliding window", cxxopts::value<int>()->default_value("64"))(
      "hop", "frames between two predictions", cxxopts::value<int>()->default_value("8"))(
      "min-frames", "frames before the first prediction (0 = --window)", cxxopts::value<int>()->default_value("0"))(
      "top-k", "entries of top5", cxxopts::value<int>()->default_value("5"))(
      "scores", "add \"scores\": the K logits (as eval's scores.npy; a CM-MoE's fused logits)")(
      "precision", "fp32 | bf16 (autocast; fp32 with a warning on a CPU without bf16 instructions)",
      cxxopts::value<std::string>()->default_value("fp32"))(
      "dataset", "dataset folder for the class names (default: the run config's dataset)", cxxopts::value<std::string>())(
      "feeder", "ntu | ucla (default: the run config's data.feeder)", cxxopts::value<std::string>())(
      "frames", "model input frames T (default: the run config's data.window)", cxxopts::value<int>())(
      "modality", "joint | bone | motion | bone_motion (default: the run config's; not with --moe)",
      cxxopts::value<std::string>());
}

int run_stream(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Online action recognition over a skeleton stream: JSON frames in, JSON predictions "
                                 "out (docs/stream.md)");
  add_stream_options(opts);
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  if (!r.count("threads")) torch::set_num_threads(1);  // one core per stream unless told
  const int sources = static_cast<int>(r.count("checkpoint") + r.count("ckpt") + r.count("moe"));
  NE_CHECK(sources == 1, ConfigError, "give exactly one of --checkpoint (or --ckpt) and --moe");
  models::apply_precision(parse_precision(r["precision"].as<std::string>()), torch::kCPU);
  const auto ov = overrides_from(r);
  auto loaded = r.count("moe") ? stream::load_moe_predictor(r["moe"].as<std::string>(), ov)
                               : stream::load_checkpoint_predictor(
                                     r[r.count("ckpt") ? "ckpt" : "checkpoint"].as<std::string>(), ov);
  stream::SessionOptions so;
  so.shape = loaded.predictor.shape();
  so.plan = {r["window"].as<int>(), r["hop"].as<int>(), r["min-frames"].as<int>()};
  so.plan.validate();
  so.class_names = loaded.class_names;
  so.top_k = r["top-k"].as<int>();
  so.scores = r.count("scores") > 0;
  NE_CHECK(so.top_k >= 1, ConfigError, "--top-k must be >= 1");
  const auto& v = loaded.predictor.view();
  NE_LOG_INFO("[stream] {} | {} joints x {} channels x {} persons | feeder {}, {} model frames | window {}, hop {}",
              loaded.predictor.is_moe() ? "CM-MoE" : "classifier", so.shape.joints, so.shape.channels, so.shape.persons,
              data::feeder_name(v.feeder), v.frames, so.plan.window, so.plan.hop);
  const std::string in = r["input"].as<std::string>();
  std::ifstream file;
  if (in != "-") {
    file.open(in, std::ios::binary);
    NE_CHECK(file.is_open(), DataError, "{}: cannot open", in);
  }
  auto model = [&](const float* ctvm, int window, int valid) { return loaded.predictor.scores(ctvm, window, valid); };
  const auto st = stream::run_session(in == "-" ? std::cin : file, std::cout, std::cerr, so, model);
  NE_LOG_INFO("[stream] {} lines, {} frames, {} bad lines skipped, {} windows", st.lines, st.frames, st.bad, st.windows);
  return 0;
}

NE_COMMAND("stream", "online predictions over a JSON-lines skeleton stream (sliding window, one line per hop)",
           run_stream);

}  // namespace
}  // namespace ne::cli
