#pragma once
// The data behind the report's figures, written as CSV/JSON into REPORT_DIR/figures/ for
// tools/plot_report.py (matplotlib) to draw:
//   acc_vs_noise.csv   dataset,backbone,method,noise_type,ratio,mean,std,n
//   curves.csv         run,stage,epoch,train_loss,val_acc,kept_precision (every stage's metrics.jsonl)
//   selection.csv      run,set,precision,recall (per modality and the union, select_report.json)
//   confusion.json     [{title, name, csv}]: the CM-MoE's test confusion matrix, one per setting
//   qualitative.json   {title, samples: [{index, true, true_name, top5: [[class, name, score]]}]}:
//                      top-5 CM-MoE scores of 3 correctly and 3 wrongly classified test samples
#include <filesystem>
#include <string>
#include <vector>

#include "experiments/report_collect.h"
#include "experiments/report_tables.h"

namespace ne::experiments {

struct FigureData {
  std::vector<std::string> files;  // written, relative to the figures folder
  std::vector<std::string> notes;  // figures left out, and why
};

FigureData write_figure_data(const std::vector<RunInfo>& runs, const std::vector<AccPoint>& acc,
                             const std::filesystem::path& fig_dir);

}  // namespace ne::experiments
