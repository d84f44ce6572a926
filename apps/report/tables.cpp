#include "report/tables.hpp"

#include <algorithm>
#include <iomanip>
#include <map>
#include <set>
#include <sstream>

#include "report/rank.hpp"
#include "report/svg.hpp"

namespace calib::report {
namespace {

std::string Fixed(const std::optional<double>& v) {
  if (!v) return "-";
  std::ostringstream s;
  s << std::fixed << std::setprecision(3) << *v;
  return s.str();
}

bool IsBest(const std::vector<std::vector<size_t>>& best, size_t column, size_t row) {
  return std::find(best[column].begin(), best[column].end(), row) != best[column].end();
}

std::string FamilyOfResult(const Result& r) { return r.calibrated ? FamilyOf(r.method) : "uncalibrated"; }

std::optional<double> HalfWidthOf(const Result* r, const std::string& figure) {
  if (r == nullptr) return std::nullopt;
  const auto i = r->bootstrap.Interval(figure);
  return i ? std::optional<double>(i->HalfWidth()) : std::nullopt;
}

std::optional<double> RefitHalfWidthOf(const Result* r, const std::string& figure) {
  if (r == nullptr) return std::nullopt;
  const auto i = r->refit.Interval(figure);
  return i ? std::optional<double>(i->HalfWidth()) : std::nullopt;
}

// A density-aware figure against its naive method's: with the bootstrap,
// better or worse only where the paired interval of a - b excludes 0;
// without, by the figures alone (equal figures: no mark). Lower is better for
// an error, higher for mAP and NDS.
Mark MarkAgainst(const Result& r, const Result& naive, const std::string& metric) {
  const auto a = r.Metric(metric), b = naive.Metric(metric);
  if (!a || !b) return Mark::kNone;
  const bool higher_is_better = HigherIsBetter(metric);
  const auto by_direction = [&](bool lower) { return lower != higher_is_better ? Mark::kBetter : Mark::kWorse; };
  if (!r.bootstrap.present) return *a == *b ? Mark::kNone : by_direction(*a < *b);
  const auto i = r.bootstrap.Against(naive.id, metric);
  if (!i) return Mark::kNone;
  return i->hi < 0 ? by_direction(true) : i->lo > 0 ? by_direction(false) : Mark::kNone;
}

// "7.146" or, with its half-width, "7.146" + pm + "0.474", and with its
// refits' half-width " (refit" + pm + "0.120)".
std::string WithHalfWidth(const Table::Row& row, size_t c, const std::string& pm) {
  std::string text = Fixed(row.values[c]);
  if (row.values[c] && c < row.half_widths.size() && row.half_widths[c]) text += pm + Fixed(row.half_widths[c]);
  if (row.values[c] && c < row.refit_half_widths.size() && row.refit_half_widths[c])
    text += " (refit" + pm + Fixed(row.refit_half_widths[c]) + ")";
  return text;
}

std::string Percent(double confidence) {
  std::ostringstream s;
  s << std::setprecision(6) << 100.0 * confidence << " %";
  return s.str();
}
// Whether a marked figure lies above its naive method's: better means lower
// for an error, higher for mAP and NDS.
bool ValueRose(const std::string& column, Mark mark) { return (mark == Mark::kBetter) == HigherIsBetter(column); }

}  // namespace

void FinishIntervals(const std::vector<Result>& sorted, Table* t) {
  for (Table::Row& row : t->rows) {
    row.half_widths.resize(row.values.size());
    for (const auto& h : row.half_widths) t->intervals = t->intervals || h.has_value();
  }
  for (const Result& r : sorted)
    if (r.bootstrap.present) t->confidence = r.bootstrap.confidence;
  for (Table::Row& row : t->rows) {
    row.refit_half_widths.resize(row.values.size());
    for (const auto& h : row.refit_half_widths) t->refit = t->refit || h.has_value();
  }
  for (const Result& r : sorted)
    if (r.refit.present) t->refit_replicates = r.refit.replicates, t->refit_confidence = r.refit.confidence;
}

bool HigherIsBetter(const std::string& column) { return column == "map" || column == "nds"; }

std::vector<std::vector<size_t>> BestRows(const Table& t) {
  std::vector<std::vector<size_t>> best(t.columns.size());
  for (size_t c = 0; c < t.columns.size(); ++c) {
    const double sign = HigherIsBetter(t.columns[c]) ? -1 : 1;
    std::optional<double> low;
    for (const auto& row : t.rows)
      if (c < row.values.size() && row.values[c] && (!low || sign * *row.values[c] < sign * *low)) low = row.values[c];
    for (size_t r = 0; r < t.rows.size() && low; ++r)
      if (c < t.rows[r].values.size() && t.rows[r].values[c] == low) best[c].push_back(r);
  }
  return best;
}

std::string DisplayName(const std::string& column) {
  static const std::map<std::string, std::string> names = {
      {"dece", "D-ECE %"},     {"laece", "LaECE %"},    {"laace", "LaACE %"},  {"nll", "NLL"},
      {"brier", "Brier"},      {"mca_xyz", "MCA xyz %"}, {"mca_lwh", "MCA lwh %"}, {"mca_yaw", "MCA yaw %"},
      {"ks_xyz", "KS xyz %"},  {"map", "mAP %"},       {"nds", "NDS %"}};
  const auto it = names.find(column);
  return it == names.end() ? column : it->second;
}

Table InDistributionTable(const std::vector<Result>& sorted, const std::string& task,
                          const std::vector<std::string>& metrics) {
  Table t{task, std::string(task == "classification" ? "Classification" : "Regression") +
                    ", in distribution (val test part)",
          metrics, {}};
  t.name = task;
  for (const auto& r : sorted) {
    if (r.split != kInDistributionSplit || (r.calibrated && r.task != task)) continue;
    Table::Row row{RowLabel(r), FamilyOfResult(r), {}, {}, {}, {}};
    const Result* naive = r.calibrated ? Find(sorted, NaiveId(r), kInDistributionSplit) : nullptr;
    for (const auto& m : metrics) {
      row.values.push_back(r.Metric(m));
      row.half_widths.push_back(HalfWidthOf(&r, m));
      row.refit_half_widths.push_back(RefitHalfWidthOf(&r, m));
      row.marks.push_back(naive ? MarkAgainst(r, *naive, m) : Mark::kNone);
    }
    t.rows.push_back(std::move(row));
  }
  FinishIntervals(sorted, &t);
  return t;
}

Table ShiftTable(const std::vector<Result>& sorted, const std::string& task, const std::string& metric) {
  std::map<std::string, std::set<std::string>> corruptions;
  for (const auto& r : sorted)
    if (auto s = ParseShiftSplit(r.split)) corruptions[s->corruption].insert(r.split);
  Table t{"shift-" + task,
          std::string(task == "classification" ? "Classification" : "Regression") + " under shift, " +
              DisplayName(metric) + " (mean over severities)",
          {}, {}};
  for (const auto& [c, splits] : corruptions) t.columns.push_back(c);
  t.columns.push_back("mean");
  std::vector<const Result*> ids;  // one result per id, in ranked order
  for (const auto& r : sorted)
    if (ParseShiftSplit(r.split) && (!r.calibrated || r.task == task) &&
        std::none_of(ids.begin(), ids.end(), [&](const Result* x) { return x->id == r.id; }))
      ids.push_back(&r);
  for (const Result* id : ids) {
    Table::Row row{RowLabel(*id), FamilyOfResult(*id), {}, {}, {}, {}};
    double all = 0;
    int count = 0;
    for (const auto& [c, splits] : corruptions) {
      double sum = 0;
      int n = 0;
      for (const auto& s : splits) {
        const Result* r = Find(sorted, id->id, s);
        if (r && r->Metric(metric)) sum += *r->Metric(metric), ++n;
      }
      row.values.push_back(n ? std::optional<double>(sum / n) : std::nullopt);
      row.marks.push_back(Mark::kNone);
      if (n) all += sum / n, ++count;
    }
    row.values.push_back(count ? std::optional<double>(all / count) : std::nullopt);
    row.marks.push_back(Mark::kNone);
    t.rows.push_back(std::move(row));
  }
  FinishIntervals(sorted, &t);  // means over splits: no interval of their own
  return t;
}

std::optional<Table> GammaTable(const std::vector<Result>& sorted, const std::string& task,
                                const std::string& metric) {
  std::set<double> gammas;
  std::vector<std::pair<std::string, std::string>> keys;  // method, scope in ranked order
  for (const auto& r : sorted) {
    if (!r.calibrated || r.task != task || !r.UsesGamma()) continue;
    gammas.insert(r.gamma);
    if (std::find(keys.begin(), keys.end(), std::make_pair(r.method, r.scope)) == keys.end())
      keys.emplace_back(r.method, r.scope);
  }
  if (gammas.empty()) return std::nullopt;
  Table t{"gamma-" + task,
          std::string(task == "classification" ? "Classification" : "Regression") + " gamma ablation, " +
              DisplayName(metric) + " (val test part / mean over shifted splits)",
          {}, {}};
  for (double g : gammas) {
    std::ostringstream c;
    c << "g=" << g;
    t.columns.push_back(c.str() + " ID");
    t.columns.push_back(c.str() + " shift");
  }
  for (const auto& [method, scope] : keys) {
    Table::Row row{method + " " + scope, FamilyOf(method), {}, {}, {}, {}};
    for (double g : gammas) {
      std::optional<double> in_distribution, shift;
      const Result* in_result = nullptr;
      double sum = 0;
      int n = 0;
      for (const auto& r : sorted) {
        if (!r.calibrated || r.method != method || r.scope != scope || r.gamma != g || r.task != task) continue;
        const auto v = r.Metric(metric);
        if (r.split == kInDistributionSplit) in_distribution = v, in_result = &r;
        else if (v && ParseShiftSplit(r.split)) sum += *v, ++n;
      }
      if (n) shift = sum / n;
      row.values.push_back(in_distribution);
      row.values.push_back(shift);
      row.half_widths.push_back(HalfWidthOf(in_result, metric));
      row.half_widths.push_back(std::nullopt);  // a mean over splits
      row.refit_half_widths.push_back(RefitHalfWidthOf(in_result, metric));
      row.refit_half_widths.push_back(std::nullopt);
      row.marks.push_back(Mark::kNone);
      row.marks.push_back(Mark::kNone);
    }
    t.rows.push_back(std::move(row));
  }
  FinishIntervals(sorted, &t);
  return t;
}

Table ShiftSummaryTable(const std::vector<Result>& sorted, const std::string& task,
                        const std::vector<std::string>& metrics) {
  Table t{"shift-summary-" + task,
          std::string(task == "classification" ? "Classification" : "Regression") +
              " under shift (mean over the shifted splits)",
          metrics, {}};
  std::vector<std::string> ids;  // in ranked order
  for (const auto& r : sorted)
    if (ParseShiftSplit(r.split) && (!r.calibrated || r.task == task) &&
        std::find(ids.begin(), ids.end(), r.id) == ids.end())
      ids.push_back(r.id);
  for (const std::string& id : ids) {
    const Result* first = nullptr;
    std::vector<double> sums(metrics.size(), 0.0);
    std::vector<int> counts(metrics.size(), 0);
    for (const auto& r : sorted) {
      if (r.id != id || !ParseShiftSplit(r.split)) continue;
      if (!first) first = &r;
      for (size_t m = 0; m < metrics.size(); ++m)
        if (const auto v = r.Metric(metrics[m])) sums[m] += *v, ++counts[m];
    }
    Table::Row row{RowLabel(*first), FamilyOfResult(*first), {}, {}, {}, {}};
    for (size_t m = 0; m < metrics.size(); ++m) {
      row.values.push_back(counts[m] ? std::optional<double>(sums[m] / counts[m]) : std::nullopt);
      row.marks.push_back(Mark::kNone);
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

std::vector<Table> AllTables(const std::vector<Result>& sorted) {
  // The paper's columns: calibration error beside detection quality (mAP and
  // NDS, where the splits have ground truth), in distribution and under shift.
  std::vector<Table> tables = {
      InDistributionTable(sorted, "classification", {"dece", "laece", "laace", "map", "nds"}),
      InDistributionTable(sorted, "regression", {"mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz"}),
      ShiftSummaryTable(sorted, "classification", {"dece", "laece", "map", "nds"}),
      ShiftTable(sorted, "classification", "dece"),
      ShiftTable(sorted, "regression", "mca_xyz")};
  for (const auto& [task, metric] : {std::pair<std::string, std::string>{"classification", "dece"},
                                     std::pair<std::string, std::string>{"regression", "mca_xyz"}})
    if (auto g = GammaTable(sorted, task, metric)) tables.push_back(std::move(*g));
  return tables;
}

std::string Legend(const Table& t) {
  std::string text = t.note + (t.note.empty() ? "" : " ") +
                     "Bold: the best figure of the column (the lowest error; the highest mAP and NDS).";
  if (t.intervals)
    text += " ±: half the width of the figure's " + Percent(t.confidence) +
            " bootstrap interval (resamples of the frames); means over splits carry none.";
  if (t.refit)
    text += " (refit ± ...): half the width of the figure's " + Percent(t.refit_confidence) + " interval over " +
            std::to_string(t.refit_replicates) +
            " refits of the calibrator on resamples of the calibration frames (calib sweep --refit-bootstrap): "
            "the spread the calibration split and the optimiser cause; means over splits carry none.";
  const bool marked = std::any_of(t.rows.begin(), t.rows.end(), [](const Table::Row& r) {
    return std::any_of(r.marks.begin(), r.marks.end(), [](Mark m) { return m != Mark::kNone; });
  });
  if (marked || t.name == "classification" || t.name == "regression") {
    text += " (better)/(worse): a density-aware row against its naive method of the same scope";
    text += t.intervals ? ", only where the " + Percent(t.confidence) +
                              " interval of their paired difference excludes 0."
                        : " (figures alone: the sweep ran without --bootstrap).";
  }
  return text;
}

std::string Markdown(const Table& t) {
  const auto best = BestRows(t);
  std::ostringstream s;
  s << "### " << t.title << "\n\n| |";
  for (const auto& c : t.columns) s << " " << c << " |";
  s << "\n|---|";
  for (size_t c = 0; c < t.columns.size(); ++c) s << "---:|";
  s << "\n";
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    s << "| " << row.label << " |";
    for (size_t c = 0; c < row.values.size(); ++c) {
      const bool b = IsBest(best, c, r);
      s << " " << (b ? "**" : "") << WithHalfWidth(row, c, " ± ") << (b ? "**" : "");
      if (row.marks[c] == Mark::kBetter) s << " (better)";
      if (row.marks[c] == Mark::kWorse) s << " (worse)";
      s << " |";
    }
    s << "\n";
  }
  s << "\n" << Legend(t) << "\n";
  return s.str();
}

std::string Csv(const Table& t) {
  const auto best = BestRows(t);
  std::ostringstream s;
  s << "row";
  for (const auto& c : t.columns) s << "," << c;
  if (t.intervals)
    for (const auto& c : t.columns) s << "," << c << "_half_width";
  if (t.refit)
    for (const auto& c : t.columns) s << "," << c << "_refit_half_width";
  s << ",marks\n" << std::setprecision(17);
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    s << row.label;
    std::string marks;
    auto add = [&](const std::string& m) { marks += (marks.empty() ? "" : ";") + m; };
    for (size_t c = 0; c < row.values.size(); ++c) {
      s << ",";
      if (row.values[c]) s << *row.values[c];
      if (row.marks[c] == Mark::kBetter) add(t.columns[c] + ":better");
      if (row.marks[c] == Mark::kWorse) add(t.columns[c] + ":worse");
      if (IsBest(best, c, r)) add(t.columns[c] + ":best");
    }
    for (size_t c = 0; t.intervals && c < row.values.size(); ++c) {
      s << ",";
      if (row.half_widths[c]) s << *row.half_widths[c];
    }
    for (size_t c = 0; t.refit && c < row.values.size(); ++c) {
      s << ",";
      if (row.refit_half_widths[c]) s << *row.refit_half_widths[c];
    }
    s << "," << marks << "\n";
  }
  return s.str();
}

std::string Latex(const Table& t) {
  auto escape = [](const std::string& x) {
    std::string out;
    for (char ch : x) {
      if (ch == '_' || ch == '%' || ch == '&' || ch == '#') out += '\\';
      out += ch;
    }
    return out;
  };
  const auto best = BestRows(t);
  std::ostringstream s;
  s << "% " << t.title << "\n\\begin{tabular}{l" << std::string(t.columns.size(), 'r') << "}\n\\toprule\n";
  for (const auto& c : t.columns) s << " & " << escape(c);
  s << " \\\\\n\\midrule\n";
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    s << escape(row.label);
    for (size_t c = 0; c < row.values.size(); ++c) {
      const bool b = IsBest(best, c, r);
      s << " & " << (b ? "\\textbf{" : "") << WithHalfWidth(row, c, " $\\pm$ ") << (b ? "}" : "");
      if (row.marks[c] != Mark::kNone) s << (ValueRose(t.columns[c], row.marks[c]) ? "$\\uparrow$" : "$\\downarrow$");
    }
    s << " \\\\\n";
  }
  s << "\\bottomrule\n\\end{tabular}\n% " << Legend(t) << "\n";
  return s.str();
}

std::string Html(const Table& t) {
  const auto best = BestRows(t);
  std::ostringstream s;
  s << "<table class='figures' id='table-" << Escape(t.name) << "'><caption>" << Escape(t.title)
    << "</caption><thead><tr><th></th>";
  for (const auto& c : t.columns) s << "<th>" << Escape(DisplayName(c)) << "</th>";
  s << "</tr></thead><tbody>";
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    s << "<tr><th class='label'><span class='swatch' style='background:" << FamilyColour(row.family)
      << "'></span>" << Escape(row.label) << "</th>";
    for (size_t c = 0; c < row.values.size(); ++c) {
      const bool b = IsBest(best, c, r);
      s << "<td" << (b ? " class='best' title='best in the column'" : "") << ">" << Escape(WithHalfWidth(row, c, " ± "));
      // The arrow shows which way the figure moved from its naive method's.
      const char* arrow = ValueRose(t.columns[c], row.marks[c]) ? "&#9650;" : "&#9660;";
      if (row.marks[c] == Mark::kBetter) s << "<span class='better' title='better than its naive method'>" << arrow << "</span>";
      else if (row.marks[c] == Mark::kWorse) s << "<span class='worse' title='worse than its naive method'>" << arrow << "</span>";
      s << "</td>";
    }
    s << "</tr>";
  }
  s << "</tbody></table><p class='table-legend'>" << Escape(Legend(t)) << "</p>";
  return s.str();
}

}  // namespace calib::report
