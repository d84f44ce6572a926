// calib report DIR: the paper's tables from a sweep's results folder (all
// shards' files in it), in Markdown, CSV and LaTeX. Plots are not written yet.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <tuple>
#include <sstream>

#include "calib/error.hpp"
#include "calib/io/atomic_file.hpp"
#include "commands/commands.hpp"
#include "commands/report_plots.hpp"

namespace calib::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Result {
  std::string id, split, task, method, scope;
  double gamma = 0;
  bool calibrated = false;
  json metrics;
  json file;
};

// One table: a title, column names, and rows of a label, cells and marks.
struct Table {
  std::string name, title;
  std::vector<std::string> columns;
  struct Row {
    std::string label;
    std::vector<std::optional<double>> values;
    std::vector<std::string> marks;  // "", "better", "worse"
  };
  std::vector<Row> rows;
};

std::string Fixed(const std::optional<double>& v) {
  if (!v) return "-";
  std::ostringstream s;
  s << std::fixed << std::setprecision(3) << *v;
  return s.str();
}

std::string Markdown(const Table& t) {
  std::ostringstream s;
  s << "### " << t.title << "\n\n| |";
  for (const auto& c : t.columns) s << " " << c << " |";
  s << "\n|---|";
  for (size_t c = 0; c < t.columns.size(); ++c) s << "---|";
  s << "\n";
  for (const auto& r : t.rows) {
    s << "| " << r.label << " |";
    for (size_t c = 0; c < r.values.size(); ++c) {
      s << " " << Fixed(r.values[c]);
      if (r.marks[c] == "better") s << " (better)";
      if (r.marks[c] == "worse") s << " (worse)";
      s << " |";
    }
    s << "\n";
  }
  return s.str();
}

std::string Csv(const Table& t) {
  std::ostringstream s;
  s << "row";
  for (const auto& c : t.columns) s << "," << c;
  s << ",marks\n";
  s << std::setprecision(17);
  for (const auto& r : t.rows) {
    s << r.label;
    std::string marks;
    for (size_t c = 0; c < r.values.size(); ++c) {
      s << ",";
      if (r.values[c]) s << *r.values[c];
      if (!r.marks[c].empty()) marks += (marks.empty() ? "" : ";") + t.columns[c] + ":" + r.marks[c];
    }
    s << "," << marks << "\n";
  }
  return s.str();
}

std::string Latex(const Table& t) {
  auto escape = [](std::string x) {
    std::string out;
    for (char ch : x) {
      if (ch == '_' || ch == '%' || ch == '&' || ch == '#') out += '\\';
      out += ch;
    }
    return out;
  };
  std::ostringstream s;
  s << "% " << t.title << "\n\\begin{tabular}{l" << std::string(t.columns.size(), 'r') << "}\n\\toprule\n";
  for (const auto& c : t.columns) s << " & " << escape(c);
  s << " \\\\\n\\midrule\n";
  for (const auto& r : t.rows) {
    s << escape(r.label);
    for (size_t c = 0; c < r.values.size(); ++c) {
      s << " & " << Fixed(r.values[c]);
      if (r.marks[c] == "better") s << "$\\downarrow$";
      if (r.marks[c] == "worse") s << "$\\uparrow$";
    }
    s << " \\\\\n";
  }
  s << "\\bottomrule\n\\end{tabular}\n";
  return s.str();
}

std::optional<double> Metric(const json& metrics, const std::string& name) {
  if (!metrics.contains(name) || metrics[name].is_null()) return std::nullopt;
  return metrics[name].get<double>();
}

std::string RowLabel(const Result& r) {
  if (!r.calibrated) return "uncalibrated";
  std::ostringstream s;
  s << r.method << " " << r.scope;
  if (r.method.rfind("DA-", 0) == 0) s << " g=" << r.gamma;
  return s.str();
}

// The naive counterpart of a density-aware method.
std::string Naive(const std::string& method) { return method.rfind("DA-", 0) == 0 ? method.substr(3) : ""; }

int RunReport(const std::string& dir_text) {
  const fs::path dir(dir_text);
  if (!fs::is_directory(dir / "metrics")) {
    ThrowInvalidData(dir_text + ": no metrics/ folder; give the --out folder of calib sweep");
  }
  std::vector<Result> results;
  for (const auto& e : fs::directory_iterator(dir / "metrics")) {
    if (e.path().extension() != ".json") continue;  // temporary files of killed runs
    std::ifstream in(e.path());
    json j;
    try {
      j = json::parse(in);
    } catch (const std::exception&) {
      ThrowInvalidData(e.path().string() + ": not valid JSON; re-run calib sweep to redo it");
    }
    Result r;
    r.id = j.value("label", std::string());
    r.split = j.value("split", std::string());
    r.metrics = j["metrics"];
    r.file = j;
    if (j.contains("artefact")) {
      r.calibrated = true;
      r.task = j["artefact"].value("task", std::string());
      r.method = j["artefact"].value("method", std::string());
      r.scope = j["artefact"].value("scope", std::string());
      r.gamma = j["artefact"].value("gamma", 0.0);
    }
    results.push_back(std::move(r));
  }
  if (results.empty()) ThrowInvalidData(dir_text + ": metrics/ holds no results yet; run calib sweep");
  // Rows in the paper's order: uncalibrated, then the methods, global before
  // class-wise, gammas ascending.
  auto rank = [](const Result& r) {
    static const std::vector<std::string> order = {"TS", "PS", "IR", "HB", "Depth", "DA-TS", "DA-PS", "DA-IR"};
    const auto it = std::find(order.begin(), order.end(), r.method);
    return std::make_tuple(r.calibrated, r.task, static_cast<int>(it - order.begin()), r.scope != "global", r.gamma, r.id);
  };
  std::sort(results.begin(), results.end(), [&](const Result& a, const Result& b) { return rank(a) < rank(b); });

  // Shift splits are named <corruption>-<severity>.
  std::map<std::string, std::set<std::string>> corruptions;
  for (const auto& r : results) {
    if (r.split == "val-test") continue;
    const auto dash = r.split.rfind('-');
    corruptions[dash == std::string::npos ? r.split : r.split.substr(0, dash)].insert(r.split);
  }
  auto find = [&](const std::string& id, const std::string& split) -> const Result* {
    for (const auto& r : results)
      if (r.id == id && r.split == split) return &r;
    return nullptr;
  };
  auto naive_id = [&](const Result& r) -> std::string {
    const std::string n = Naive(r.method);
    if (n.empty()) return {};
    return std::string(r.task == "classification" ? "cls-" : "reg-") + n + "-" + r.scope;
  };
  // Rows of one task on one split with marks against the naive method.
  auto id_table = [&](const std::string& name, const std::string& title, const std::string& task,
                      const std::vector<std::string>& metrics) {
    Table t{name, title, metrics, {}};
    for (const auto& r : results) {
      if (r.split != "val-test" || (r.calibrated && r.task != task)) continue;
      Table::Row row{RowLabel(r), {}, {}};
      const Result* naive = r.calibrated ? find(naive_id(r), "val-test") : nullptr;
      for (const auto& m : metrics) {
        row.values.push_back(Metric(r.metrics, m));
        std::string mark;
        if (naive && row.values.back() && Metric(naive->metrics, m))
          mark = *row.values.back() < *Metric(naive->metrics, m) ? "better" : "worse";
        row.marks.push_back(mark);
      }
      t.rows.push_back(std::move(row));
    }
    return t;
  };
  std::vector<Table> tables = {
      id_table("classification", "Classification, in distribution (val test part); DA rows marked against the naive method",
               "classification", {"dece", "laece", "laace"}),
      id_table("regression", "Regression, in distribution (val test part); DA rows marked against the naive method",
               "regression", {"mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz"})};
  // Distribution shift: mean over severities per corruption, and overall.
  for (const auto& [task, metric] : {std::pair<std::string, std::string>{"classification", "dece"},
                                     std::pair<std::string, std::string>{"regression", "mca_xyz"}}) {
    Table t{"shift-" + task, "Distribution shift, " + metric + " (mean over severities)", {}, {}};
    for (const auto& [c, splits] : corruptions) t.columns.push_back(c);
    t.columns.push_back("mean");
    // Rows in the ranked order of `results`, each id once.
    std::vector<std::string> ids;
    for (const auto& r : results)
      if (r.split != "val-test" && (!r.calibrated || r.task == task) &&
          std::find(ids.begin(), ids.end(), r.id) == ids.end())
        ids.push_back(r.id);
    for (const auto& id : ids) {
      Table::Row row;
      double all = 0;
      int count = 0;
      for (const auto& [c, splits] : corruptions) {
        double sum = 0;
        int n = 0;
        for (const auto& s : splits) {
          const Result* r = find(id, s);
          if (r && Metric(r->metrics, metric)) {
            sum += *Metric(r->metrics, metric);
            ++n;
          }
        }
        row.values.push_back(n ? std::optional<double>(sum / n) : std::nullopt);
        row.marks.emplace_back();
        if (n) {
          all += sum / n;
          ++count;
        }
      }
      row.values.push_back(count ? std::optional<double>(all / count) : std::nullopt);
      row.marks.emplace_back();
      for (const auto& r : results)
        if (r.id == id) row.label = RowLabel(r);
      t.rows.push_back(std::move(row));
    }
    tables.push_back(std::move(t));
  }

  // Gamma ablation: each density-aware method and scope over the gammas swept.
  for (const auto& [task, metric] : {std::pair<std::string, std::string>{"classification", "dece"},
                                     std::pair<std::string, std::string>{"regression", "mca_xyz"}}) {
    std::set<double> gammas;
    std::set<std::pair<std::string, std::string>> keys;
    for (const auto& r : results) {
      if (!r.calibrated || r.task != task || Naive(r.method).empty()) continue;
      gammas.insert(r.gamma);
      keys.insert({r.method, r.scope});
    }
    if (gammas.empty()) continue;
    Table t{"gamma-" + task, "Gamma ablation, " + metric + " (val test part / mean over shifted splits)", {}, {}};
    for (double g : gammas) {
      std::ostringstream c;
      c << "g=" << g;
      t.columns.push_back(c.str() + " ID");
      t.columns.push_back(c.str() + " shift");
    }
    for (const auto& [method, scope] : keys) {
      Table::Row row{method + " " + scope, {}, {}};
      for (double g : gammas) {
        std::optional<double> id_value, shift_value;
        double sum = 0;
        int n = 0;
        for (const auto& r : results) {
          if (r.method != method || r.scope != scope || r.gamma != g || r.task != task) continue;
          const auto v = Metric(r.metrics, metric);
          if (r.split == "val-test") id_value = v;
          else if (v) sum += *v, ++n;
        }
        if (n) shift_value = sum / n;
        row.values.push_back(id_value);
        row.values.push_back(shift_value);
        row.marks.emplace_back();
        row.marks.emplace_back();
      }
      t.rows.push_back(std::move(row));
    }
    tables.push_back(std::move(t));
  }

  const fs::path out = dir / "report";
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw Error(ErrorCode::kOther, (out).string() + ": cannot create the folder (" + ec.message() + ")");
  std::string markdown = "# calib report: " + dir_text + "\n\n";
  for (const auto& t : tables) {
    markdown += Markdown(t) + "\n";
    io::WriteTextAtomically(out / (t.name + ".csv"), Csv(t));
    io::WriteTextAtomically(out / (t.name + ".tex"), Latex(t));
  }
  io::WriteTextAtomically(out / "tables.md", markdown);
  std::vector<ReportFile> files;
  for (const auto& r : results)
    files.push_back({r.split, RowLabel(r), r.id, r.task, r.calibrated, r.file});
  io::WriteTextAtomically(out / "index.html", ReportHtml(files, dir / "artefacts"));
  std::cout << markdown << "wrote " << out.string() << "/tables.md, one .csv and .tex per table, and "
            << out.string() << "/index.html (plots)\n";
  return 0;
}

}  // namespace

Command RegisterReport(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  app.add_option("dir", *dir, "results folder of calib sweep")->required();
  return [dir]() { return RunReport(*dir); };
}

}  // namespace calib::app
