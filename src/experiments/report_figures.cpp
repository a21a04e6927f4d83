#include "experiments/report_figures.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include <fmt/format.h>

#include "common/error.h"
#include "common/fs.h"
#include "common/json_util.h"
#include "common/npy.h"
#include "common/text_escape.h"
#include "common/vocabulary.h"

namespace ne::experiments {
namespace {

namespace sfs = std::filesystem;
using nlohmann::json;

std::string num(const json& v) {
  if (v.is_number()) return fmt::format("{:.6g}", v.get<double>());
  if (v.is_array() && !v.empty()) {  // one value per network (co-teaching): the mean
    double s = 0;
    for (const auto& x : v) s += x.get<double>();
    return fmt::format("{:.6g}", s / v.size());
  }
  return "";
}

std::string safe(const std::string& s) {
  std::string o;
  for (char c : s) o += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.' ? c : '_';
  return o;
}

std::string curves_csv(const std::vector<RunInfo>& runs) {
  std::string s = "run,stage,epoch,train_loss,val_acc,kept_precision\n";
  for (const auto& r : runs) {
    std::vector<sfs::path> stages;
    std::error_code ec;
    for (const auto& e : sfs::directory_iterator(r.dir, ec))
      if (e.is_directory() && sfs::exists(e.path() / "metrics.jsonl")) stages.push_back(e.path());
    std::sort(stages.begin(), stages.end());
    for (const auto& st : stages) {
      std::ifstream f(st / "metrics.jsonl");
      std::string line;
      int lineno = 0;
      while (std::getline(f, line)) {
        ++lineno;
        if (line.empty()) continue;
        json j;
        try {
          j = json::parse(line);
        } catch (const json::exception& e) {
          throw DataError(fmt::format("{}:{}: malformed metrics line ({})", (st / "metrics.jsonl").string(), lineno, e.what()));
        }
        if (!j.contains("epoch")) continue;
        s += fmt::format("{},{},{},{},{},{}\n", text::csv_field(r.rel), st.filename().string(), j["epoch"].get<int>(),
                         num(j.value("train_loss", json())), num(j.value("val_acc", json())),
                         num(j.value("kept_precision", json())));
      }
    }
  }
  return s;
}

std::string selection_csv(const std::vector<RunInfo>& runs, int& count) {
  std::string s = "run,set,precision,recall\n";
  for (const auto& r : runs) {
    sfs::path p = r.dir / "select" / "select_report.json";
    if (!sfs::exists(p)) p = r.dir / "select_report.json";
    if (!sfs::exists(p)) continue;
    const auto j = ne::json::read_file(p);
    if (!j.contains("per_modality") || !j.contains("union")) continue;
    for (const auto& m : vocab::stream_names())
      if (j["per_modality"].contains(m))
        s += fmt::format("{},{},{:.6f},{:.6f}\n", text::csv_field(r.rel), m, j["per_modality"][m]["precision"].get<double>(),
                         j["per_modality"][m]["recall"].get<double>());
    s += fmt::format("{},union,{:.6f},{:.6f}\n", text::csv_field(r.rel), j["union"]["precision"].get<double>(),
                     j["union"]["recall"].get<double>());
    if (j.value("min_votes", 1) != 1 && j.contains("clean"))  // the clean set is not the union
      s += fmt::format("{},kept by {}+,{:.6f},{:.6f}\n", text::csv_field(r.rel), j["min_votes"].get<int>(),
                       j["clean"]["precision"].get<double>(), j["clean"]["recall"].get<double>());
    ++count;
  }
  return s;
}

// top-5 CM-MoE test scores of 3 right and 3 wrong samples of the first run that has them
json qualitative(const std::vector<RunInfo>& runs, std::string& note) {
  for (const auto& r : runs) {
    const auto scores_path = r.dir / "moe" / "test_scores.npy";
    if (!sfs::exists(scores_path)) continue;
    const sfs::path ds = r.summary.value("dataset_dir", std::string());
    if (ds.empty() || !sfs::exists(ds / "test_label.npy") || !sfs::exists(ds / "meta.json")) {
      note = fmt::format("qualitative figure: the dataset {} of {} is not here", ds.string(), r.rel);
      continue;
    }
    std::vector<std::int64_t> shape;
    const auto scores = npy::load<float>(scores_path, &shape);
    const auto labels = npy::load<std::int64_t>(ds / "test_label.npy");
    NE_CHECK(shape.size() == 2 && shape[0] == static_cast<std::int64_t>(labels.size()), DataError,
             "{}: {} scores for {} test labels in {}", scores_path.string(), shape.empty() ? 0 : shape[0], labels.size(),
             (ds / "test_label.npy").string());
    const auto meta = ne::json::read_file(ds / "meta.json");
    const auto names = meta.value("class_names", std::vector<std::string>());
    const auto C = shape[1];
    auto name_of = [&](std::int64_t c) { return c < static_cast<std::int64_t>(names.size()) ? names[c] : std::to_string(c); };
    json samples = json::array();
    int right = 0, wrong = 0;
    for (std::size_t i = 0; i < labels.size() && (right < 3 || wrong < 3); ++i) {
      const float* row = scores.data() + i * C;
      std::vector<std::int64_t> order(C);
      for (std::int64_t c = 0; c < C; ++c) order[c] = c;
      std::partial_sort(order.begin(), order.begin() + std::min<std::int64_t>(5, C), order.end(),
                        [&](auto a, auto b) { return row[a] > row[b]; });
      const bool ok = order[0] == labels[i];
      if ((ok && right >= 3) || (!ok && wrong >= 3)) continue;
      (ok ? right : wrong)++;
      // probabilities as they are; logits through a softmax
      double sum = 0, mn = row[0];
      for (std::int64_t c = 0; c < C; ++c) sum += row[c], mn = std::min<double>(mn, row[c]);
      const bool probs = mn >= 0 && std::abs(sum - 1) < 1e-3;
      double mx = row[order[0]], z = 0;
      for (std::int64_t c = 0; c < C; ++c) z += std::exp(row[c] - mx);
      json top = json::array();
      for (std::int64_t k = 0; k < std::min<std::int64_t>(5, C); ++k)
        top.push_back({order[k], name_of(order[k]), probs ? row[order[k]] : std::exp(row[order[k]] - mx) / z});
      samples.push_back({{"index", i}, {"true", labels[i]}, {"true_name", name_of(labels[i])}, {"top5", top}});
    }
    return {{"title", fmt::format("CM-MoE top-5 test scores, {} (true class in green)", r.rel)}, {"samples", samples}};
  }
  if (note.empty()) note = "qualitative figure: no run with moe/test_scores.npy";
  return nullptr;
}

}  // namespace

FigureData write_figure_data(const std::vector<RunInfo>& runs, const std::vector<AccPoint>& acc, const sfs::path& dir) {
  fs::ensure_dir(dir);
  FigureData fd;
  // accuracy vs noise: the clean point (ratio 0) joins every noise type's line of its dataset
  std::map<std::string, std::set<std::string>> types;
  for (const auto& p : acc)
    if (p.noise_type != "clean") types[p.dataset].insert(p.noise_type);
  std::string a = "dataset,backbone,method,noise_type,ratio,mean,std,n\n";
  for (const auto& p : acc) {
    std::set<std::string> as = {p.noise_type};
    if (p.noise_type == "clean" && !types[p.dataset].empty()) as = types[p.dataset];
    for (const auto& t : as)
      a += fmt::format("{},{},{},{},{:.4f},{:.4f},{:.4f},{}\n", p.dataset, p.backbone, p.method, t, p.ratio, p.cell.mean,
                       p.cell.sd, p.cell.n);
  }
  fs::write_text_atomic(dir / "acc_vs_noise.csv", a);
  fd.files.push_back("acc_vs_noise.csv");
  fs::write_text_atomic(dir / "curves.csv", curves_csv(runs));
  fd.files.push_back("curves.csv");
  int nsel = 0;
  const auto sel = selection_csv(runs, nsel);
  if (nsel > 0) {
    fs::write_text_atomic(dir / "selection.csv", sel);
    fd.files.push_back("selection.csv");
  } else {
    fd.notes.push_back("selection figure: no run has a select_report.json");
  }
  // one confusion matrix per (dataset, backbone, noise setting): its first run with a CM-MoE
  json conf = json::array();
  std::set<std::string> seen;
  for (const auto& r : runs) {
    const auto key = fmt::format("{}/{}/{}/{}", r.dataset, r.backbone, r.noise_type, r.ratio);
    const auto csv = r.dir / "moe" / "confusion.csv";
    if (seen.count(key) || !sfs::exists(csv)) continue;
    seen.insert(key);
    conf.push_back({{"title", fmt::format("CM-MoE test confusion, {} (row-normalised)", r.rel)},
                    {"name", safe(r.rel)},
                    // relative to the report folder (what plot_report.py resolves against): the report can move
                    {"csv", sfs::relative(sfs::absolute(csv), sfs::absolute(dir).parent_path()).generic_string()}});
  }
  if (!conf.empty()) {
    ne::json::write_file(dir / "confusion.json", conf);
    fd.files.push_back("confusion.json");
  } else {
    fd.notes.push_back("confusion matrix: no run has moe/confusion.csv (results folders keep only small files)");
  }
  std::string note;
  const auto q = qualitative(runs, note);
  if (!q.is_null()) {
    ne::json::write_file(dir / "qualitative.json", q);
    fd.files.push_back("qualitative.json");
  } else {
    fd.notes.push_back(note);
  }
  return fd;
}

}  // namespace ne::experiments
