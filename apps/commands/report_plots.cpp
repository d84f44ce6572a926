// The plots of calib report as inline SVG in one offline HTML page.
#include "commands/report_plots.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>
#include <sstream>

#include "calib/artefact.hpp"
#include "calib/error.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/math.hpp"
#include "calib/metrics.hpp"
#include "calib/split.hpp"
#include "options/flag_text.hpp"  // ParsePart

namespace calib::app {
namespace {

using nlohmann::json;

struct Series {
  std::string label;
  std::vector<std::pair<double, double>> points;
};

const char* kColours[] = {"#000000", "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                          "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else out += c;
  }
  return out;
}

// A line chart on [x0, x1] x [0, 1] with a legend; `diagonal` draws y = x.
std::string Chart(const std::string& title, const std::string& xlabel, const std::string& ylabel,
                  const std::vector<Series>& series, double x0, double x1, bool diagonal) {
  const double w = 520, h = 300, left = 50, top = 30, pw = 250, ph = 220;
  auto X = [&](double x) { return left + (x - x0) / (x1 - x0) * pw; };
  auto Y = [&](double y) { return top + (1 - y) * ph; };
  std::ostringstream s;
  s << std::fixed << std::setprecision(1);
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << w << "' height='" << h << "'>"
    << "<text x='" << left << "' y='18' font-size='13'>" << Escape(title) << "</text>"
    << "<rect x='" << left << "' y='" << top << "' width='" << pw << "' height='" << ph
    << "' fill='none' stroke='#888'/>";
  for (int k = 0; k <= 4; ++k) {
    const double v = k / 4.0;
    s << "<text x='" << left - 30 << "' y='" << Y(v) + 4 << "' font-size='10'>" << std::setprecision(2) << v
      << "</text><text x='" << X(x0 + v * (x1 - x0)) - 8 << "' y='" << top + ph + 14 << "' font-size='10'>"
      << x0 + v * (x1 - x0) << "</text>" << std::setprecision(1);
  }
  s << "<text x='" << left + pw / 2 - 30 << "' y='" << top + ph + 28 << "' font-size='11'>" << Escape(xlabel)
    << "</text><text x='8' y='" << top + ph / 2 << "' font-size='11' transform='rotate(-90 12 " << top + ph / 2
    << ")'>" << Escape(ylabel) << "</text>";
  if (diagonal)
    s << "<line x1='" << X(x0) << "' y1='" << Y(0) << "' x2='" << X(x1) << "' y2='" << Y(1)
      << "' stroke='#bbb' stroke-dasharray='4,3'/>";
  for (size_t i = 0; i < series.size(); ++i) {
    constexpr size_t kCount = sizeof kColours / sizeof *kColours;
    const char* colour = kColours[i % kCount];
    // Past the palette, lines repeat the colours dashed.
    s << "<polyline fill='none' stroke='" << colour << "' stroke-width='1.5'"
      << (i >= kCount ? " stroke-dasharray='5,3'" : "") << " points='";
    for (const auto& [x, y] : series[i].points)
      s << X(std::clamp(x, x0, x1)) << "," << Y(std::clamp(y, 0.0, 1.0)) << " ";
    s << "'/><text x='" << left + pw + 10 << "' y='" << top + 12 + 14 * i << "' font-size='10' fill='" << colour
      << "'>" << Escape(series[i].label) << "</text>";
  }
  s << "</svg>";
  return s.str();
}

// Reliability pooled over classes at one threshold (count-weighted bins).
Series PooledReliability(const std::string& label, const json& metrics_file, size_t threshold_index) {
  std::vector<double> count(25, 0), conf(25, 0), prec(25, 0);
  for (const auto& [name, c] : metrics_file["per_class"].items()) {
    const json& row = c["per_threshold"][threshold_index];
    if (!row.contains("curves") || !row["curves"].contains("reliability")) continue;
    const json& r = row["curves"]["reliability"];
    for (size_t b = 0; b < r["count"].size() && b < 25; ++b) {
      const double n = r["count"][b].get<double>();
      if (n <= 0) continue;
      count[b] += n;
      conf[b] += n * r["mean_confidence"][b].get<double>();
      prec[b] += n * r["precision"][b].get<double>();
    }
  }
  Series s{label, {}};
  for (size_t b = 0; b < 25; ++b)
    if (count[b] > 0) s.points.emplace_back(conf[b] / count[b], prec[b] / count[b]);
  return s;
}

// Coverage of x, y, z pooled over classes (true-positive weighted).
Series PooledCoverage(const std::string& label, const json& metrics_file, size_t threshold_index) {
  std::vector<double> levels, sum;
  double weight = 0;
  for (const auto& [name, c] : metrics_file["per_class"].items()) {
    const json& row = c["per_threshold"][threshold_index];
    if (!row.contains("curves") || !row["curves"].contains("coverage")) continue;
    const json& cov = row["curves"]["coverage"];
    const double n = row["n_true_positives"].get<double>();
    if (levels.empty()) {
      levels = cov["levels"].get<std::vector<double>>();
      sum.assign(levels.size(), 0.0);
    }
    for (const char* out : {"x", "y", "z"})
      for (size_t k = 0; k < levels.size(); ++k) sum[k] += n * cov[out][k].get<double>() / 3.0;
    weight += n;
  }
  Series s{label, {}};
  for (size_t k = 0; k < levels.size() && weight > 0; ++k) s.points.emplace_back(levels[k], sum[k] / weight);
  return s;
}

}  // namespace

std::string ReportHtml(const std::vector<ReportFile>& files, const std::filesystem::path& artefact_dir) {
  std::map<std::string, std::vector<const ReportFile*>> by_split;
  for (const auto& f : files) by_split[f.split].push_back(&f);
  std::ostringstream html;
  html << "<!DOCTYPE html><html><head><meta charset='utf-8'><title>calib report</title>"
       << "<style>body{font-family:sans-serif} svg{margin:4px;border:1px solid #eee}</style></head><body>"
       << "<h1>calib report</h1><p>Curves at the lowest threshold of the grid, pooled over classes.</p>";

  html << "<h2>Reliability diagrams (classification)</h2>";
  for (const auto& [split, list] : by_split) {
    std::vector<Series> series;
    for (const ReportFile* f : list)
      if (!f->calibrated || f->task == "classification") series.push_back(PooledReliability(f->label, f->json, 0));
    html << Chart(split + ": precision by confidence", "confidence", "precision", series, 0, 1, true);
  }
  html << "<h2>Coverage curves (centre x, y, z)</h2>";
  for (const auto& [split, list] : by_split) {
    std::vector<Series> series;
    for (const ReportFile* f : list)
      if (!f->calibrated || f->task == "regression") series.push_back(PooledCoverage(f->label, f->json, 0));
    html << Chart(split + ": empirical by nominal coverage", "nominal", "empirical", series, 0, 1, true);
  }

  // Density histograms and Mahalanobis CDFs need the data themselves.
  std::vector<Series> density;
  html << "<h2>Mahalanobis distance of the centre against chi-square(3)</h2>";
  for (const auto& [split, list] : by_split) {
    const ReportFile* uncal = nullptr;
    for (const ReportFile* f : list)
      if (!f->calibrated) uncal = f;
    if (!uncal) continue;
    const json& input = uncal->json["input"];
    Detections d;
    try {
      d = io::ReadDetections(input["path"].get<std::string>());
    } catch (const Error&) {
      continue;  // moved or removed since the sweep: no data plots for it
    }
    const Part part = ParsePart(input["part"].get<std::string>(), "part");
    const auto rows = SelectPart(d.sample, part, input["calib_fraction"].get<double>());
    const double t = uncal->json["thresholds"][0].get<double>();
    if (d.density) {
      Series h{split, {}};
      std::vector<double> bins(20, 0.0);
      double n = 0;
      for (Eigen::Index i : rows) {
        if (math::Sigmoid(d.logit(i)) < t) continue;
        bins[static_cast<size_t>(std::min(19, static_cast<int>((*d.density)(i) * 20)))] += 1;
        ++n;
      }
      double peak = 0;
      for (double b : bins) peak = std::max(peak, b / std::max(n, 1.0));
      for (size_t b = 0; b < 20; ++b) h.points.emplace_back((b + 0.5) / 20, bins[b] / std::max(n, 1.0) / std::max(peak, 1e-12));
      density.push_back(std::move(h));
    }
    if (!d.has_boxes()) continue;
    std::vector<Series> series;
    Series chi{"chi-square(3)", {}};
    for (int k = 0; k <= 60; ++k) chi.points.emplace_back(k * 0.25, math::ChiSquareCdf(k * 0.25, 3));
    series.push_back(chi);
    std::vector<Eigen::Index> tps;
    for (Eigen::Index i : rows)
      if (d.matched(i) && math::Sigmoid(d.logit(i)) >= t) tps.push_back(i);
    auto ecdf = [&](const std::string& label, const BoxArray& var) {
      std::vector<double> m2;
      for (size_t j = 0; j < tps.size(); ++j) {
        double s = 0;
        for (int k = 0; k < 3; ++k) {
          const double r = StandardisedResidual((*d.gt)(tps[j], k), (*d.mean)(tps[j], k), var(static_cast<Eigen::Index>(j), k), false);
          s += r * r;
        }
        m2.push_back(s);
      }
      std::sort(m2.begin(), m2.end());
      Series e{label, {}};
      for (int k = 0; k <= 60; ++k) {
        const double x = k * 0.25;
        const auto below = std::upper_bound(m2.begin(), m2.end(), x) - m2.begin();
        e.points.emplace_back(x, m2.empty() ? 0.0 : static_cast<double>(below) / m2.size());
      }
      return e;
    };
    BoxArray raw(static_cast<Eigen::Index>(tps.size()), kBoxDims);
    for (size_t j = 0; j < tps.size(); ++j) raw.row(static_cast<Eigen::Index>(j)) = d.var->row(tps[j]);
    series.push_back(ecdf("uncalibrated", raw));
    for (const ReportFile* f : list) {
      if (!f->calibrated || f->task != "regression") continue;
      try {
        const Artefact a = io::ReadArtefact(artefact_dir / (f->label_id + ".json"));
        series.push_back(ecdf(f->label, CalibratedVariances(a, *a.FitAt(t), d, tps, input["path"].get<std::string>())));
      } catch (const Error&) {
      }
    }
    html << Chart(split + ": CDF of M^2 (true positives)", "M^2", "CDF", series, 0, 15, false);
  }
  html << "<h2>Query density by split (normalised histograms)</h2>"
       << Chart("density of detections at the lowest threshold", "normalised log-density", "relative frequency",
                density, 0, 1, false);
  html << "</body></html>\n";
  return html.str();
}

}  // namespace calib::app
