// noiseerasar report RUNS_DIR [--out REPORT_DIR] [--select best-val|last] [--no-draw]: the paper's
// tables (Markdown, CSV, LaTeX), figures and an index.html from finished runs (experiments/report.h).
#include <iostream>

#include "cli/command.h"
#include "common/error.h"
#include "experiments/report.h"

namespace ne::cli {
namespace {

int run_report(int argc, char** argv) {
  cxxopts::Options opts(argv[0], "Tables and figures from finished runs: REPORT_DIR/report.md, index.html, tables/, "
                                 "tables.tex, sources.csv, figures/");
  opts.add_options("report")("runs-dir", "a folder of runs (a grid folder, runs/, results/...)",
                             cxxopts::value<std::string>())(
      "out", "report folder (default: RUNS_DIR/report)", cxxopts::value<std::string>())(
      "select", "model selection where a method has several: best-val | last",
      cxxopts::value<std::string>()->default_value("best-val"))(
      "title", "page title", cxxopts::value<std::string>())("no-draw", "write the figure data only")(
      "preface", "Markdown file put before the tables", cxxopts::value<std::string>())(
      "notes", "Markdown file put after the tables and figures", cxxopts::value<std::string>())(
      "markdown", "also write the report's Markdown to this file (links relative to it)", cxxopts::value<std::string>());
  opts.parse_positional({"runs-dir"});
  opts.positional_help("RUNS_DIR");
  add_common(opts);
  cxxopts::ParseResult r;
  if (!parse(opts, argc, argv, r)) return 0;
  NE_CHECK(r.count("runs-dir"), ConfigError, "RUNS_DIR is required (noiseerasar report RUNS_DIR [--out DIR])");
  experiments::ReportOptions o;
  o.runs = r["runs-dir"].as<std::string>();
  o.out = r.count("out") ? std::filesystem::path(r["out"].as<std::string>()) : o.runs / "report";
  o.select = r["select"].as<std::string>();
  o.draw = r.count("no-draw") == 0;
  o.tools_dir = NE_TOOLS_DIR;
  if (r.count("title")) o.title = r["title"].as<std::string>();
  if (r.count("preface")) o.preface = r["preface"].as<std::string>();
  if (r.count("notes")) o.notes = r["notes"].as<std::string>();
  if (r.count("markdown")) o.markdown = r["markdown"].as<std::string>();
  const auto res = experiments::write_report(o);
  std::cout << fmt::format("report: {} run(s), {} table(s) -> {}/report.md, {}/index.html; {}; {} PNG figure(s)\n", res.runs,
                           res.tables, o.out.string(), o.out.string(), res.draw_note, res.pngs.size());
  return 0;
}

NE_COMMAND("report", "the paper's tables and figures from finished runs (Markdown, CSV, LaTeX, PNG, HTML)", run_report);

}  // namespace
}  // namespace ne::cli
