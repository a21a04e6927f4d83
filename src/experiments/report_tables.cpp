#include "experiments/report_tables.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <tuple>

#include <fmt/format.h>

#include "common/log.h"
#include "common/text_escape.h"

namespace ne::experiments {
namespace {

using Setting = std::pair<std::string, double>;  // noise type, ratio

int type_rank(const std::string& t) {
  static const std::vector<std::string> order = {"clean", "symmetric", "asymmetric", "instance"};
  auto it = std::find(order.begin(), order.end(), t);
  return it == order.end() ? static_cast<int>(order.size()) : static_cast<int>(it - order.begin());
}
bool setting_less(const Setting& a, const Setting& b) {
  return std::make_tuple(type_rank(a.first), a.first, a.second) < std::make_tuple(type_rank(b.first), b.first, b.second);
}

const std::vector<std::string> kTable1Rows = {"ce", "sop", "npc", "coteach-joint", "ensemble", "noiseerasar"};
const std::vector<std::string> kTable3Rows = {"coteach-joint", "coteach-bone", "coteach-motion",
                                              "ensemble",      "ensemble-val", "noiseerasar"};

// One value per (run, method): the row with the preferred rule, else the run's first row of it.
using Key = std::tuple<std::string, std::string, Setting, std::string>;  // dataset, backbone, setting, method
struct Index {
  std::map<Key, std::map<std::uint64_t, const Record*>> at;  // -> seed -> record
  std::map<Key, std::set<std::string>> rules;
};

Index index_records(const std::vector<RunInfo>& runs, const std::string& select) {
  Index ix;
  for (const auto& r : runs) {
    std::map<std::string, std::vector<const Record*>> by_method;
    for (const auto& rec : r.records) by_method[rec.method].push_back(&rec);
    for (const auto& [m, recs] : by_method) {
      const Record* pick = nullptr;
      for (auto* rec : recs)
        if (rec->selected == select) pick = rec;
      if (!pick) pick = recs.front();
      auto key = std::make_tuple(r.dataset, r.backbone, Setting{r.noise_type, r.ratio}, m);
      auto [it, fresh] = ix.at[key].emplace(r.seed, pick);
      if (!fresh)
        NE_LOG_WARN("[report] {} seed {} of {} is in both {} and {}: using {}", m, r.seed, r.dataset, it->second->run, pick->run,
                    it->second->run);
      else
        ix.rules[key].insert(pick->selected);
    }
  }
  return ix;
}

std::optional<TableCell> cell_of(const Index& ix, const Key& key) {
  auto it = ix.at.find(key);
  if (it == ix.at.end() || it->second.empty()) return std::nullopt;
  TableCell c;
  std::vector<double> xs;
  for (const auto& [seed, rec] : it->second) {
    c.seeds.push_back(seed);
    c.runs.push_back(rec->run);
    xs.push_back(100 * rec->top1);
  }
  c.n = static_cast<int>(xs.size());
  std::tie(c.mean, c.sd) = mean_sd(xs);
  return c;
}

std::string join(const std::set<std::string>& s, const char* sep) {
  std::string out;
  for (const auto& x : s) out += (out.empty() ? "" : sep) + x;
  return out;
}

std::string fmt_cell(const TableCell& c) {
  return c.n > 1 ? fmt::format("{:.2f} ± {:.2f}", c.mean, c.sd) : fmt::format("{:.2f}", c.mean);
}

// best mean per column (ties: all)
std::vector<double> column_best(const Table& t) {
  std::vector<double> best(t.columns.size(), -1);
  for (const auto& row : t.cells)
    for (std::size_t j = 0; j < row.size(); ++j)
      if (row[j]) best[j] = std::max(best[j], row[j]->mean);
  return best;
}
bool is_best(const Table& t, const std::vector<double>& best, std::size_t j, const TableCell& c) {
  int filled = 0;
  for (const auto& row : t.cells) filled += row[j].has_value();
  return filled > 1 && std::abs(c.mean - best[j]) < 1e-9;
}

// A table row: one cell per key, and the model-selection rules of its numbers.
void add_row(Table& t, const Index& ix, const std::string& label, const std::vector<Key>& keys) {
  std::set<std::string> rules;
  std::vector<std::optional<TableCell>> line;
  for (const auto& key : keys) {
    line.push_back(cell_of(ix, key));
    if (auto it = ix.rules.find(key); it != ix.rules.end()) rules.insert(it->second.begin(), it->second.end());
  }
  t.rows.push_back(label);
  t.rules.push_back(join(rules, ", "));
  t.cells.push_back(line);
}

void drop_empty_rows(Table& t) {
  Table k = t;
  k.rows.clear(), k.rules.clear(), k.cells.clear();
  for (std::size_t i = 0; i < t.rows.size(); ++i)
    if (std::any_of(t.cells[i].begin(), t.cells[i].end(), [](auto& c) { return c.has_value(); }))
      k.rows.push_back(t.rows[i]), k.rules.push_back(t.rules[i]), k.cells.push_back(t.cells[i]);
  t = k;
}

}  // namespace

std::vector<AccPoint> accuracy_points(const std::vector<RunInfo>& runs, const std::string& select) {
  const Index ix = index_records(runs, select);
  std::vector<AccPoint> out;
  for (const auto& [key, seeds] : ix.at) {
    AccPoint p;
    p.dataset = std::get<0>(key);
    p.backbone = std::get<1>(key);
    p.noise_type = std::get<2>(key).first;
    p.ratio = std::get<2>(key).second;
    p.method = std::get<3>(key);
    p.cell = *cell_of(ix, key);
    out.push_back(p);
  }
  return out;
}

std::pair<double, double> mean_sd(const std::vector<double>& xs) {
  double m = 0, ss = 0;
  for (double x : xs) m += x / xs.size();
  for (double x : xs) ss += (x - m) * (x - m);
  return {m, xs.size() > 1 ? std::sqrt(ss / (xs.size() - 1)) : 0.0};
}

std::vector<Table> build_tables(const std::vector<RunInfo>& runs, const std::string& select) {
  const Index ix = index_records(runs, select);
  std::vector<std::string> datasets, backbones;
  std::map<std::string, std::vector<Setting>> settings;  // per dataset
  for (const auto& r : runs) {
    if (std::find(datasets.begin(), datasets.end(), r.dataset) == datasets.end()) datasets.push_back(r.dataset);
    if (std::find(backbones.begin(), backbones.end(), r.backbone) == backbones.end()) backbones.push_back(r.backbone);
    auto& s = settings[r.dataset];
    Setting st{r.noise_type, r.ratio};
    if (std::find(s.begin(), s.end(), st) == s.end()) s.push_back(st);
  }
  std::sort(datasets.begin(), datasets.end());
  std::sort(backbones.begin(), backbones.end());
  if (auto it = std::find(backbones.begin(), backbones.end(), "ctrgcn"); it != backbones.end())
    std::rotate(backbones.begin(), it, it + 1);  // the paper's main backbone first
  for (auto& [d, s] : settings) std::sort(s.begin(), s.end(), setting_less);

  std::vector<Table> tables;
  auto method_table = [&](const std::string& id, const std::string& title, const std::vector<std::string>& rows,
                          const std::string& dataset, const std::string& backbone) {
    Table t;
    t.id = id;
    t.title = title;
    for (const auto& s : settings[dataset]) t.columns.push_back(noise_label(s.first, s.second));
    for (const auto& m : rows) {
      std::vector<Key> keys;
      for (const auto& s : settings[dataset]) keys.emplace_back(dataset, backbone, s, m);
      add_row(t, ix, m, keys);
    }
    drop_empty_rows(t);
    return t;
  };
  for (const auto& d : datasets) {
    const auto& bb = backbones.front();
    auto t1 = method_table("table1-" + d, fmt::format("Table I: test top-1 (%) on {} ({}), methods x noise", d, bb),
                           kTable1Rows, d, bb);
    t1.note = "co-teaching: the joint expert; ensemble: the fixed-weight ensemble of the three co-taught experts";
    if (!t1.rows.empty()) tables.push_back(t1);
  }
  for (const auto& d : datasets) {
    // the highest ratio present; symmetric noise preferred (the paper's Table II is symmetric 80%)
    std::optional<Setting> top;
    for (const auto& s : settings[d]) {
      if (s.first == "clean") continue;
      const bool sym = s.first == "symmetric", top_sym = top && top->first == "symmetric";
      if (!top || (sym && !top_sym) || (sym == top_sym && s.second > top->second)) top = s;
    }
    if (!top) continue;
    Table t;
    t.id = "table2-" + d;
    t.title = fmt::format("Table II: test top-1 (%) on {} at {}, backbones", d, noise_label(top->first, top->second));
    t.row_header = "backbone";
    t.columns = {"ce", "sop", "noiseerasar"};
    for (const auto& b : backbones) {
      std::vector<Key> keys;
      for (const auto& m : t.columns) keys.emplace_back(d, b, *top, m);
      add_row(t, ix, b, keys);
    }
    drop_empty_rows(t);
    if (!t.rows.empty()) tables.push_back(t);
  }
  for (const auto& d : datasets) {
    const auto& bb = backbones.front();
    auto t3 = method_table("table3-" + d, fmt::format("Table III: component ablation on {} ({}), test top-1 (%)", d, bb),
                           kTable3Rows, d, bb);
    t3.note = "ensemble: fixed weights; ensemble-val: weights chosen on the noisy validation split; noiseerasar: the CM-MoE gate";
    if (!t3.rows.empty()) tables.push_back(t3);
  }
  return tables;
}

std::string table_markdown(const Table& t) {
  const auto best = column_best(t);
  std::string s = fmt::format("### {}\n\n| {} | model selection |", t.title, t.row_header);
  for (const auto& c : t.columns) s += " " + c + " |";
  s += "\n|---|---|";
  for (std::size_t j = 0; j < t.columns.size(); ++j) s += "---:|";
  s += "\n";
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    s += fmt::format("| {} | {} |", t.rows[i], t.rules[i]);
    for (std::size_t j = 0; j < t.columns.size(); ++j) {
      const auto& c = t.cells[i][j];
      if (!c) s += " — |";
      else if (is_best(t, best, j, *c)) s += " **" + fmt_cell(*c) + "** |";
      else s += " " + fmt_cell(*c) + " |";
    }
    s += "\n";
  }
  int nmax = 0;
  for (const auto& row : t.cells)
    for (const auto& c : row)
      if (c) nmax = std::max(nmax, c->n);
  s += fmt::format("\nMean{} over {} seed(s) per cell at most; bold: best per column.{}{}\n", nmax > 1 ? " ± std" : "",
                   nmax, t.note.empty() ? "" : " ", t.note.empty() ? "" : t.note + ".");
  return s;
}

std::string table_csv(const Table& t) {
  std::string s = t.row_header + ",model_selection";
  for (const auto& c : t.columns) s += fmt::format(",{0} mean,{0} std,{0} n", text::csv_field(c));
  s += "\n";
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    s += text::csv_field(t.rows[i]) + "," + text::csv_field(t.rules[i]);
    for (const auto& c : t.cells[i])
      s += c ? fmt::format(",{:.4f},{:.4f},{}", c->mean, c->sd, c->n) : std::string(",,,0");
    s += "\n";
  }
  return s;
}

std::string table_latex(const Table& t) {
  const auto best = column_best(t);
  std::string s = "\\begin{table}[t]\n\\centering\n\\caption{" + text::latex_escape(t.title) + "}\n\\begin{tabular}{ll" +
                  std::string(t.columns.size(), 'r') + "}\n\\toprule\n" + text::latex_escape(t.row_header) + " & selection";
  for (const auto& c : t.columns) s += " & " + text::latex_escape(c);
  s += " \\\\\n\\midrule\n";
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    s += text::latex_escape(t.rows[i]) + " & " + text::latex_escape(t.rules[i]);
    for (std::size_t j = 0; j < t.columns.size(); ++j) {
      const auto& c = t.cells[i][j];
      if (!c) {
        s += " & --";
        continue;
      }
      std::string v = c->n > 1 ? fmt::format("{:.2f} $\\pm$ {:.2f}", c->mean, c->sd) : fmt::format("{:.2f}", c->mean);
      s += is_best(t, best, j, *c) ? " & \\textbf{" + v + "}" : " & " + v;
    }
    s += " \\\\\n";
  }
  s += "\\bottomrule\n\\end{tabular}\n\\label{tab:" + t.id + "}\n\\end{table}\n";
  return s;
}

std::string table_html(const Table& t) {
  const auto best = column_best(t);
  std::string s = "<h3>" + text::html_escape(t.title) + "</h3>\n<table>\n<tr><th>" + text::html_escape(t.row_header) +
                  "</th><th>model selection</th>";
  for (const auto& c : t.columns) s += "<th>" + text::html_escape(c) + "</th>";
  s += "</tr>\n";
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    s += "<tr><td>" + text::html_escape(t.rows[i]) + "</td><td>" + text::html_escape(t.rules[i]) + "</td>";
    for (std::size_t j = 0; j < t.columns.size(); ++j) {
      const auto& c = t.cells[i][j];
      if (!c) {
        s += "<td>—</td>";
        continue;
      }
      std::string title;
      for (const auto& r : c->runs) title += (title.empty() ? "" : " ") + r;
      const std::string v = text::html_escape(fmt_cell(*c));
      s += "<td title=\"" + text::html_escape(title) + "\">" + (is_best(t, best, j, *c) ? "<b>" + v + "</b>" : v) + "</td>";
    }
    s += "</tr>\n";
  }
  s += "</table>\n";
  if (!t.note.empty()) s += "<p class=\"note\">" + text::html_escape(t.note) + ".</p>\n";
  return s;
}

std::string sources_csv(const std::vector<Table>& tables) {
  std::string s = "table,row,column,mean,std,n,seeds,runs\n";
  for (const auto& t : tables)
    for (std::size_t i = 0; i < t.rows.size(); ++i)
      for (std::size_t j = 0; j < t.columns.size(); ++j) {
        const auto& c = t.cells[i][j];
        if (!c) continue;
        std::string seeds, runs;
        for (auto x : c->seeds) seeds += (seeds.empty() ? "" : " ") + std::to_string(x);
        for (const auto& r : c->runs) runs += (runs.empty() ? "" : " ") + r;
        s += fmt::format("{},{},{},{:.4f},{:.4f},{},{},{}\n", t.id, text::csv_field(t.rows[i]), text::csv_field(t.columns[j]), c->mean,
                         c->sd, c->n, seeds, text::csv_field(runs));
      }
  return s;
}

}  // namespace ne::experiments
