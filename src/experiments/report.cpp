#include "experiments/report.h"

#include <algorithm>

#include <fmt/format.h>

#include "common/error.h"
#include "common/fs.h"
#include "common/log.h"
#include "common/python_tool.h"
#include "experiments/report_collect.h"
#include "experiments/report_detail.h"
#include "experiments/report_figures.h"
#include "experiments/report_tables.h"

namespace ne::experiments {
namespace {

namespace sfs = std::filesystem;

std::string runs_csv(const std::vector<RunInfo>& runs) {
  std::string s = "run,dataset,backbone,noise_type,ratio,seed,method,selected,top1,top5\n";
  for (const auto& r : runs)
    for (const auto& x : r.records)
      s += fmt::format("{},{},{},{},{},{},{},\"{}\",{:.6f},{:.6f}\n", x.run, x.dataset, x.backbone, x.noise_type, x.ratio,
                       x.seed, x.method, x.selected, x.top1, x.top5);
  return s;
}

double run_wall_s(const RunInfo& r) {
  double w = 0;
  if (r.summary.contains("wall_s"))
    for (const auto& [k, v] : r.summary["wall_s"].items()) w += v.get<double>();
  return w;
}

std::string runs_markdown(const std::vector<RunInfo>& runs) {
  std::string s = "### Runs\n\n| run | dataset | backbone | noise | seed | methods | wall time |\n|---|---|---|---|---:|---|---:|\n";
  for (const auto& r : runs) {
    std::string m;
    for (const auto& x : r.methods) m += (m.empty() ? "" : ", ") + x;
    s += fmt::format("| {} | {} | {} | {} | {} | {} | {:.1f} min |\n", r.rel, r.dataset, r.backbone,
                     noise_label(r.noise_type, r.ratio), r.seed, m.empty() ? "all in the run" : m, run_wall_s(r) / 60);
  }
  return s + "\nWall time: the sum of the stages' times in the sitting that ran each (summary.json `wall_s`).\n";
}

std::vector<std::string> list_pngs(const sfs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : sfs::directory_iterator(dir, ec))
    if (e.path().extension() == ".png") out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

// Draws the figures from their data with tools/plot_report.py when asked and possible; returns the
// note saying what happened.
std::string draw_figures(const ReportOptions& o) {
  if (!o.draw) return "figures not drawn (--no-draw); their data is in figures/";
  const auto script = tool_script("plot_report.py", o.tools_dir);
  const std::string py = find_python_with("matplotlib");
  if (!sfs::exists(script))
    return fmt::format("figures not drawn: {} not found (set NE_TOOLS_DIR)", script.string());
  if (py.empty())
    return "figures not drawn: no python3 with matplotlib (apt-get install python3-matplotlib, or set NE_PYTHON); "
           "their data is in figures/";
  if (int rc = run_python_script(py, script, {o.out.string()}); rc != 0)
    return fmt::format("figures: {} exited with {} (see its message above)", script.string(), rc);
  return fmt::format("figures drawn by {} ({}, matplotlib)", script.filename().string(), py);
}

// What report.md and index.html show: the title, the runs, their tables, the figures drawn (or why
// not) and the figure data's notes.
struct Page {
  std::string title;
  const std::vector<RunInfo>& runs;
  const std::vector<Table>& tables;
  const ReportResult& res;
  const std::vector<std::string>& notes;  // write_figure_data's
};

std::string report_markdown(const ReportOptions& o, const Page& pg) {
  auto read_part = [](const sfs::path& p) { return p.empty() ? std::string() : fs::read_text(p) + "\n"; };
  const std::string preface = read_part(o.preface), notes = read_part(o.notes);
  std::string md = fmt::format("# {}\n\n", pg.title) + preface +
                   fmt::format("{} run(s) under `{}`. Test top-1 (%) on the clean test labels; where a method "
                               "has several checkpoints the `{}` one is used (column \"model selection\"). Every number's "
                               "seeds and run folders: `sources.csv`.\n\n",
                               pg.runs.size(), o.runs.string(), o.select);
  for (const auto& t : pg.tables) md += table_markdown(t) + "\n";
  md += detail_markdown(pg.runs) + runs_markdown(pg.runs) + "\n### Figures\n\n" + pg.res.draw_note + ".\n\n";
  for (const auto& p : pg.res.pngs) md += fmt::format("![{}](figures/{})\n", p, p);
  for (const auto& n : pg.notes) md += "- " + n + "\n";
  md += notes.empty() ? "" : "\n" + notes;
  return md;
}

// The same page elsewhere (--markdown, e.g. docs/results.md): its links made relative to it.
void write_markdown_copy(const ReportOptions& o, const std::string& md) {
  const auto base = sfs::absolute(o.markdown).parent_path();
  const auto rel = sfs::relative(sfs::absolute(o.out), base).generic_string();
  std::string copy = md, from = "](figures/", to = "](" + rel + "/figures/";
  for (std::size_t at = copy.find(from); at != std::string::npos; at = copy.find(from, at + to.size()))
    copy.replace(at, from.size(), to);
  const std::string src = "`sources.csv`", src_to = "`" + rel + "/sources.csv`";
  if (auto at = copy.find(src); at != std::string::npos) copy.replace(at, src.size(), src_to);
  fs::write_text_atomic(o.markdown, "<!-- generated by `noiseerasar report`; edit the preface/notes files, not this -->\n" + copy);
}

std::string report_html(const ReportOptions& o, const Page& pg) {
  std::string html = "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" + pg.title +
                     "</title>\n<style>body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 1em}"
                     "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:4px 8px;text-align:right}"
                     "td:first-child,td:nth-child(2),th{text-align:left}th{background:#eee}.note{color:#555}"
                     "img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}</style></head><body>\n<h1>" +
                     pg.title + "</h1>\n" +
                     fmt::format("<p>{} run(s) under <code>{}</code>. Test top-1 (%) on the clean test labels; mean ± std "
                                 "over seeds; bold: best per column; hover a number for its run folders "
                                 "(all in <code>sources.csv</code>).</p>\n",
                                 pg.runs.size(), o.runs.string());
  for (const auto& t : pg.tables) html += table_html(t);
  html += "<h2>Figures</h2>\n<p class=\"note\">" + pg.res.draw_note + ".</p>\n";
  for (const auto& p : pg.res.pngs) html += fmt::format("<div><img src=\"figures/{0}\" alt=\"{0}\"></div>\n", p);
  for (const auto& n : pg.notes) html += "<p class=\"note\">" + n + "</p>\n";
  html += "</body></html>\n";
  return html;
}

}  // namespace

ReportResult write_report(const ReportOptions& o) {
  NE_CHECK(o.select == "best-val" || o.select == "last", ConfigError, "--select must be best-val or last, not '{}'",
           o.select);
  const auto runs = collect_runs(o.runs);
  NE_CHECK(!runs.empty(), DataError, "report: no run under {} (a run is a folder with a summary.json)", o.runs.string());
  const auto tables = build_tables(runs, o.select);
  const auto acc = accuracy_points(runs, o.select);
  ReportResult res;
  res.runs = static_cast<int>(runs.size());
  res.tables = static_cast<int>(tables.size());
  fs::ensure_dir(o.out / "tables");

  std::string tex;
  for (const auto& t : tables) {
    fs::write_text_atomic(o.out / "tables" / (t.id + ".csv"), table_csv(t));
    tex += table_latex(t) + "\n";
  }
  fs::write_text_atomic(o.out / "tables.tex", tex);
  fs::write_text_atomic(o.out / "sources.csv", sources_csv(tables));
  fs::write_text_atomic(o.out / "runs.csv", runs_csv(runs));

  const auto fd = write_figure_data(runs, acc, o.out / "figures");
  res.draw_note = draw_figures(o);
  res.pngs = list_pngs(o.out / "figures");

  const Page pg{o.title.empty() ? fmt::format("NoiseEraSAR report: {}", o.runs.string()) : o.title, runs, tables, res,
                fd.notes};
  const std::string md = report_markdown(o, pg);
  fs::write_text_atomic(o.out / "report.md", md);
  if (!o.markdown.empty()) write_markdown_copy(o, md);
  fs::write_text_atomic(o.out / "index.html", report_html(o, pg));
  return res;
}

}  // namespace ne::experiments
