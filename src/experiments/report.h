#pragma once
// `noiseerasar report RUNS_DIR --out REPORT_DIR`: the paper's tables and figures from finished runs
// (report_collect.h, report_tables.h, report_figures.h):
//   report.md, index.html        the tables (and the figures embedded in the page)
//   tables/<id>.csv, tables.tex  each table as CSV (mean, std, n per column) and LaTeX (booktabs)
//   sources.csv                  every table number with its seeds and run folders
//   runs.csv                     every row of every run summary
//   figures/*.csv|json, *.png    figure data; PNGs drawn by tools/plot_report.py when a python3
//                                with matplotlib is found (the report says so when not)
#include <filesystem>
#include <string>
#include <vector>

namespace ne::experiments {

struct ReportOptions {
  std::filesystem::path runs, out;
  std::string select = "best-val";  // preferred model-selection rule where a method has several
  bool draw = true;
  std::string tools_dir;            // where plot_report.py is (NE_TOOLS_DIR overrides)
  std::string title;                // page title (default: from RUNS_DIR)
  std::filesystem::path preface;    // hand-written Markdown put before the tables (optional)
  std::filesystem::path notes;      // hand-written Markdown put after the tables and figures (optional)
  std::filesystem::path markdown;   // also write report.md here, its links made relative to it (optional)
};

struct ReportResult {
  int runs = 0, tables = 0;
  std::string draw_note;           // how the figures were drawn, or why not
  std::vector<std::string> pngs;   // figures/<name>.png written
};

ReportResult write_report(const ReportOptions& o);

}  // namespace ne::experiments
