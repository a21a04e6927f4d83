#include "train/pipeline/pipeline.h"
#include "train/pipeline/verdict.h"

#include "data/per_modality.h"

#include <fmt/format.h>

namespace ne::train {

std::string format_summary_md(const nlohmann::json& s) {
  std::string out = fmt::format("# NoiseEraSAR run: {}\n\nNoise: {} {:.0f}% (labels `{}`); test split, clean labels.\n\n",
                                s["dataset"].get<std::string>(), s["noise"]["type"].get<std::string>(),
                                100 * s["noise"]["ratio"].get<double>(), s["noise"]["labels"].get<std::string>());
  out += "| method | modality | top-1 (%) | top-5 (%) | model selection |\n|---|---|---:|---:|---|\n";
  for (const auto& r : s["rows"])
    out += fmt::format("| {} | {} | {:.2f} | {:.2f} | {} |\n", r["method"].get<std::string>(), r["modality"].get<std::string>(),
                       100 * r["top1"].get<double>(), 100 * r["top5"].get<double>(), r["selected"].get<std::string>());
  if (s.contains("selection"))
    out += fmt::format("\nGlobal selection kept {} samples ({:.1f}% of the training split): precision {:.3f}, recall {:.3f} "
                       "against the true labels.\n",
                       s["selection"]["size"].get<std::int64_t>(), 100 * s["selection"]["fraction"].get<double>(),
                       s["selection"]["precision"].get<double>(), s["selection"]["recall"].get<double>());
  if (s.contains("forget_rate"))
    out += fmt::format("Co-teaching forget rate and selection keep fraction per modality: tau = {:.3f} ({}); keep = {:.3f}{}.\n",
                       s["forget_rate"]["value"].get<double>(), s["forget_rate"]["source"].get<std::string>(),
                       s["selection"].value("keep_per_modality", 0.0),
                       s["selection"].value("per_class", false) ? " of each noisy label's samples" : "");
  if (s.contains("gate_weights_test")) {
    std::string w;
    for (const auto m : data::kStreams)
      if (s["gate_weights_test"].contains(data::modality_name(m)))
        w += fmt::format("{}{} {:.3f}", w.empty() ? "" : ", ", data::modality_name(m),
                         s["gate_weights_test"][data::modality_name(m)].get<double>());
    out += "Mean CM-MoE gate weights on test: " + w + ".\n";
  }
  if (s.contains("wall_s") && !s["wall_s"].empty()) {
    std::string w;
    for (auto it = s["wall_s"].begin(); it != s["wall_s"].end(); ++it)
      w += fmt::format("{}{} {:.1f} min", w.empty() ? "" : ", ", it.key(), it.value().get<double>() / 60);
    out += "Wall time per stage (of the sitting that ran it; a resumed stage counts from the resume): " + w + ".\n";
  }
  if (s.contains("verdict")) out += format_verdict_md(s["verdict"]);
  out += "\n`best-val`: the epoch with the best accuracy on the held-out (noisy) validation split; `last`: the final epoch.\n";
  return out;
}

}  // namespace ne::train
