#include "report/write.hpp"

#include <set>
#include <sstream>

#include "calib/error.hpp"
#include "calib/io/atomic_file.hpp"
#include "calib/version.hpp"
#include "report/estimator_table.hpp"
#include "report/plots.hpp"
#include "report/rank.hpp"
#include "report/svg.hpp"

namespace calib::report {
namespace fs = std::filesystem;

namespace {

constexpr const char* kStyle =
    "body{font:13px/1.35 system-ui,sans-serif;margin:14px 22px;color:#222;max-width:1500px}"
    "h1{font-size:19px;margin:0 0 2px}h2{font-size:16px;margin:18px 0 6px;border-bottom:1px solid #ddd}"
    "h3{font-size:14px;margin:10px 0 4px}h4{font-size:12px;margin:8px 0 2px;color:#555}"
    "p{margin:3px 0}.meta{color:#555}nav a{margin-right:12px}"
    ".tables{display:flex;flex-wrap:wrap;gap:18px;align-items:flex-start}"
    "table.figures{border-collapse:collapse;font-variant-numeric:tabular-nums}"
    "table.figures caption{text-align:left;font-weight:bold;padding-bottom:3px}"
    "table.figures th,table.figures td{padding:1px 7px;border-bottom:1px solid #eee;text-align:right;white-space:nowrap}"
    "table.figures th.label{text-align:left;font-weight:normal}table.figures thead th{border-bottom:1px solid #999}"
    "td.best{font-weight:bold;background:#e8f3e8}.better{color:#1a7f37;font-size:9px;margin-left:2px}"
    ".worse{color:#c0392b;font-size:9px;margin-left:2px}"
    ".table-legend{color:#555;font-size:12px;max-width:1100px;margin:2px 0 10px}"
    ".swatch{display:inline-block;width:9px;height:9px;border-radius:2px;margin-right:5px}"
    ".grid{display:flex;flex-wrap:wrap;gap:4px}.caption{color:#555;font-size:12px;max-width:1100px}"
    ".legend{display:flex;flex-wrap:wrap;gap:4px 14px;font-size:12px;margin:4px 0}"
    ".legend svg{vertical-align:middle;margin-right:3px}summary{cursor:pointer;font-weight:bold;margin-top:6px}"
    "svg.chart{background:#fafafa;border:1px solid #eee}";

const Table* Named(const std::vector<Table>& tables, const std::string& name) {
  for (const auto& t : tables)
    if (t.name == name) return &t;
  return nullptr;
}

std::string Key() {
  return "<p class='meta'><b>Bold</b> on green: the best figure of the column (the lowest error, the highest "
         "mAP or NDS). <span class='better'>green</span> / <span class='worse'>red</span> triangle: a density-aware "
         "calibrator better / worse than its naive method of the same scope, pointing the way the figure moved "
         "(after calib sweep --bootstrap: only where the paired interval excludes 0, and each figure reads "
         "x ± half its interval). Figures in percent: the errors are the mean over the threshold grid of the class "
         "average; mAP and NDS (nuScenes detection quality, every detection of the part) are \"-\" for a split "
         "without ground truth.</p>";
}

}  // namespace

std::string Page(const std::string& title, const std::vector<Result>& sorted, const std::vector<Table>& tables,
                 const fs::path& artefact_dir, std::vector<std::string> notes) {
  std::set<std::string> splits;
  for (const auto& r : sorted) splits.insert(r.split);
  const Result* first = &sorted.front();
  std::ostringstream html;
  html << "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>calib report: " << Escape(title)
       << "</title><style>" << kStyle << "</style></head><body>"
       << "<header><h1>calib report</h1><p class='meta'>" << Escape(title) << ": " << sorted.size()
       << " evaluations on " << splits.size() << " splits, " << first->thresholds.size()
       << " thresholds from " << first->thresholds.front() << " to " << first->thresholds.back() << "; calib "
       << Version() << ".</p><nav><a href='#headline'>In distribution</a><a href='#shift'>Shift</a>"
       << "<a href='#gamma'>Gamma</a><a href='#reliability'>Reliability</a><a href='#coverage'>Coverage</a>"
       << "<a href='#mahalanobis'>Mahalanobis</a><a href='#density'>Density</a>"
       << "<a href='#notes'>Notes</a></nav></header>";

  html << "<section id='headline'><h2>In distribution (val test part)</h2><div class='tables'>";
  for (const char* name : {"classification", "regression"})
    if (const Table* t = Named(tables, name)) html << Html(*t);
  html << "</div>" << Key() << "</section>";

  html << "<section id='shift'><h2>Under distribution shift</h2><h3>Classification: D-ECE against severity</h3>"
       << ShiftCharts(sorted, "classification", "dece")
       << "<h3>Regression: MCA of the centre against severity</h3>" << ShiftCharts(sorted, "regression", "mca_xyz")
       << "<details><summary>Tables: mean over severities per corruption, all scopes</summary><div class='tables'>";
  for (const char* name : {"shift-summary-classification", "shift-classification", "shift-regression"})
    if (const Table* t = Named(tables, name)) html << Html(*t);
  html << "</div></details></section>";

  html << "<section id='gamma'><h2>Gamma ablation</h2><h3>Classification (D-ECE)</h3>"
       << GammaCharts(sorted, "classification", "dece") << "<h3>Regression (MCA of the centre)</h3>"
       << GammaCharts(sorted, "regression", "mca_xyz")
       << "<details><summary>Tables</summary><div class='tables'>";
  for (const char* name : {"gamma-classification", "gamma-regression"})
    if (const Table* t = Named(tables, name)) html << Html(*t);
  html << "</div></details></section>";
  // The estimator ablation (calib sweep --density-estimators), where the sweep ran one.
  const Table* by_estimator[] = {Named(tables, "density-estimators-classification"),
                                 Named(tables, "density-estimators-regression")};
  if (by_estimator[0] || by_estimator[1]) {
    html << "<section id='estimators'><h2>Density estimator ablation</h2><div class='tables'>";
    for (const Table* t : by_estimator)
      if (t) html << Html(*t);
    html << "</div></section>";
  }

  html << "<section id='reliability'><h2>Detail: reliability diagrams</h2>"
       << CurveGrids(sorted, "classification", notes) << "</section>";
  html << "<section id='coverage'><h2>Detail: coverage curves</h2>" << CurveGrids(sorted, "regression", notes)
       << "</section>";
  const DataCharts data = DrawDataCharts(sorted, artefact_dir, notes);
  std::ostringstream t;
  t << PlotThreshold(sorted);
  html << "<section id='mahalanobis'><h2>Detail: Mahalanobis distance of the centre</h2><p class='caption'>"
       << "CDF of M^2 = r_x^2 + r_y^2 + r_z^2 over the true positives at threshold " << t.str()
       << ", against chi-square(3) (dashed grey): a curve left of it means variances too large, right of it too "
          "small.</p>"
       << SplitBlocks(OrderedSplits(sorted), data.mahalanobis) << "</section>";
  html << "<section id='density'><h2>Detail: query density by corruption</h2><p class='caption'>"
       << "Share of detections (score at or above " << t.str()
       << ") per bin of the normalised query log-density; the density drops as severity grows.</p>"
       << (data.density.empty() ? "<p>No split with a density in this sweep.</p>" : data.density) << "</section>";
  html << "<section id='notes'><h2>Notes</h2>";
  if (notes.empty()) html << "<p>Nothing was left out.</p>";
  else {
    html << "<ul>";
    for (const auto& n : notes) html << "<li>" << Escape(n) << "</li>";
    html << "</ul>";
  }
  html << "</section></body></html>\n";
  return html.str();
}

std::string WriteReport(const fs::path& dir) {
  Scan scan = ScanResults(dir);
  SortResults(scan.results);
  std::vector<Table> tables = AllTables(scan.results);
  for (Table& t : DensityEstimatorTables(dir, scan.results, &scan.notes)) tables.push_back(std::move(t));
  const std::string page = Page(dir.string(), scan.results, tables, dir / "artefacts", scan.notes);
  const fs::path out = dir / "report";
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw Error(ErrorCode::kOther, out.string() + ": cannot create the folder (" + ec.message() + ")");
  std::string markdown = "# calib report: " + dir.string() + "\n\n";
  for (const auto& t : tables) {
    markdown += Markdown(t) + "\n";
    io::WriteTextAtomically(out / (t.name + ".csv"), Csv(t));
    io::WriteTextAtomically(out / (t.name + ".tex"), Latex(t));
  }
  if (!scan.notes.empty()) {
    markdown += "## Left out\n\n";
    for (const auto& n : scan.notes) markdown += "- " + n + "\n";
    markdown += "\n";
  }
  io::WriteTextAtomically(out / "tables.md", markdown);
  io::WriteTextAtomically(out / "index.html", page);
  return markdown;
}

}  // namespace calib::report
