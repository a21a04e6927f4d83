#pragma once
// The paper's tables from collected runs (report_collect.h), and their Markdown, CSV, LaTeX and
// HTML forms. A table cell is the mean ± sample std of test top-1 over seeds, with the run folders
// it came from; the best mean per column is bold.
//   Table I   methods x noise settings (per dataset; the first backbone, CTR-GCN when present)
//   Table II  backbones x {ce, sop, noiseerasar} at the highest noise ratio (per dataset)
//   Table III component ablation: co-teaching per modality, fixed and validation-chosen ensemble,
//             CM-MoE, x noise settings (per dataset; the first backbone)
#include <optional>
#include <string>
#include <vector>

#include "common/vocabulary.h"
#include "experiments/report_collect.h"

namespace ne::experiments {

struct TableCell {
  double mean = 0, sd = 0;  // percent
  int n = 0;
  std::vector<std::uint64_t> seeds;
  std::vector<std::string> runs;
};

struct Table {
  std::string id;     // table1-<dataset>, ...
  std::string title;
  std::string note;   // what the numbers are
  std::string row_header = "method";
  std::vector<std::string> columns;
  std::vector<std::string> rows;
  std::vector<std::string> rules;  // per row: the model-selection rule(s) of its numbers
  std::vector<std::vector<std::optional<TableCell>>> cells;  // [row][column]
};

struct AccPoint {
  std::string dataset, backbone, method, noise_type;
  double ratio = 0;
  TableCell cell;
};
// Every (dataset, backbone, method, noise setting) with its mean over seeds: accuracy vs noise.
std::vector<AccPoint> accuracy_points(const std::vector<RunInfo>& runs, const std::string& select);

// `select`: the rule preferred where a row has several (best-val or last).
std::vector<Table> build_tables(const std::vector<RunInfo>& runs, const std::string& select);

std::string table_markdown(const Table& t);
std::string table_csv(const Table& t);     // wide: per column mean, std, n
std::string table_latex(const Table& t);
std::string table_html(const Table& t);
// Long form, one line per table cell: table,row,column,mean,std,n,seeds,runs
std::string sources_csv(const std::vector<Table>& tables);
// Mean and sample standard deviation (0 for fewer than two values).
std::pair<double, double> mean_sd(const std::vector<double>& xs);
using vocab::noise_label;  // "symmetric 20%", "clean" (common/vocabulary.h)

}  // namespace ne::experiments
