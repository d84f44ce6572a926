// The charts that need the detections: Mahalanobis CDFs of the centre and
// density histograms. Each split's file is read once, then released.
#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "calib/artefact.hpp"
#include "calib/error.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/math.hpp"
#include "calib/metrics.hpp"
#include "calib/split.hpp"
#include "options/flag_text.hpp"
#include "report/density_histogram.hpp"
#include "report/plots.hpp"
#include "report/rank.hpp"
#include "report/split_data.hpp"

namespace calib::report {
namespace {

constexpr int kCdfPoints = 61;    // M^2 at 0, 0.25, ..., 15
constexpr double kCdfStep = 0.25;

// Share of the detections at or above `t` in each density bin of [0, 1].
std::vector<double> DensityHistogram(const Detections& d, const std::vector<Eigen::Index>& rows, double t) {
  std::vector<double> bins = DensityCounts(d, rows, t);
  double n = 0;
  for (double b : bins) n += b;
  for (double& b : bins) b /= std::max(n, 1.0);
  return bins;
}

// Empirical CDF of M^2 = r_x^2 + r_y^2 + r_z^2 over the true positives `tps`,
// `var` holding their variances row by row.
Series MahalanobisCdf(const Detections& d, const std::vector<Eigen::Index>& tps, const BoxArray& var, Series s) {
  std::vector<double> m2;
  for (size_t j = 0; j < tps.size(); ++j) {
    double sum = 0;
    for (int k = 0; k < 3; ++k) {
      const double r = StandardisedResidual((*d.gt)(tps[j], k), (*d.mean)(tps[j], k),
                                            var(static_cast<Eigen::Index>(j), k), false);
      sum += r * r;
    }
    m2.push_back(sum);
  }
  std::sort(m2.begin(), m2.end());
  for (int k = 0; k < kCdfPoints; ++k) {
    const double x = k * kCdfStep;
    const auto below = std::upper_bound(m2.begin(), m2.end(), x) - m2.begin();
    s.points.emplace_back(x, m2.empty() ? 0.0 : static_cast<double>(below) / static_cast<double>(m2.size()));
  }
  return s;
}

Series ChiSquare3() {
  Series s{"chi-square(3) (ideal)", "#aaaaaa", true, false, {}, {}};
  for (int k = 0; k < kCdfPoints; ++k) s.points.emplace_back(k * kCdfStep, math::ChiSquareCdf(k * kCdfStep, 3));
  return s;
}

// Light to dark with severity, so that the eye reads the order.
std::string SeverityColour(int severity, int max_severity) {
  static const char* ramp[] = {"#fdae6b", "#f16913", "#d94801", "#a63603", "#7f2704"};
  const int k = max_severity <= 1 ? 2 : (severity - 1) * 4 / std::max(1, max_severity - 1);
  return ramp[std::clamp(k, 0, 4)];
}

}  // namespace

DataCharts DrawDataCharts(const std::vector<Result>& sorted, const std::filesystem::path& artefact_dir,
                          std::vector<std::string>& notes) {
  DataCharts out;
  const double t = PlotThreshold(sorted);
  std::map<std::string, std::vector<double>> histograms;
  std::vector<std::pair<std::string, Lineup>> lineups;
  for (const std::string scope : {"global", "classwise"})
    lineups.emplace_back(scope, ChooseLineup(sorted, "regression", scope, "mca_xyz"));
  std::vector<std::string> families;  // family-major order, as the other detail charts
  for (const auto& [scope, lineup] : lineups)
    for (const auto& f : lineup.families)
      if (std::find(families.begin(), families.end(), f) == families.end()) families.push_back(f);
  std::map<std::string, Artefact> artefacts;  // by id, read once
  std::set<std::string> unusable;             // ids already noted
  auto artefact = [&](const std::string& id) -> const Artefact* {
    if (unusable.count(id)) return nullptr;
    if (auto it = artefacts.find(id); it != artefacts.end()) return &it->second;
    try {
      Artefact a = io::ReadArtefact(artefact_dir / (id + ".json"));
      if (!a.FitAt(t)) {
        std::ostringstream s;
        s << id << ": the artefact has no fit at threshold " << t
          << " (its grid differs from the metrics files'); its Mahalanobis CDFs are left out";
        notes.push_back(s.str());
        unusable.insert(id);
        return nullptr;
      }
      return &artefacts.emplace(id, std::move(a)).first->second;
    } catch (const Error& e) {
      notes.push_back(std::string(e.what()) + "; its Mahalanobis CDFs are left out");
      unusable.insert(id);
      return nullptr;
    }
  };
  for (const std::string& split : OrderedSplits(sorted)) {
    const Result* u = Find(sorted, "uncalibrated", split);
    if (!u || u->data_path.empty()) continue;
    Detections d;
    std::vector<Eigen::Index> rows;
    try {
      std::string why;
      std::optional<Detections> loaded = LoadSplitDetections(*u, artefact_dir.parent_path(), &why);
      if (!loaded) throw Error(ErrorCode::kInvalidData, why);
      d = std::move(*loaded);
      rows = SelectPart(d.sample, ParsePart(u->data_part, "input.part"), u->calib_fraction);
    } catch (const Error& e) {
      notes.push_back(split + ": " + e.what() + "; its Mahalanobis CDF and density histogram are left out");
      continue;
    }
    if (d.density) histograms[split] = DensityHistogram(d, rows, t);
    if (!d.has_boxes()) continue;
    std::vector<Eigen::Index> tps;
    for (Eigen::Index i : rows)
      if (d.matched(i) && math::Sigmoid(d.logit(i)) >= t) tps.push_back(i);
    BoxArray raw(static_cast<Eigen::Index>(tps.size()), kBoxDims);
    for (size_t j = 0; j < tps.size(); ++j) raw.row(static_cast<Eigen::Index>(j)) = d.var->row(tps[j]);
    const Series uncalibrated = MahalanobisCdf(d, tps, raw, Styled("uncalibrated", kUncalibratedColour));
    for (const auto& family : families) {
      for (const auto& [scope, lineup] : lineups) {
        if (std::find(lineup.families.begin(), lineup.families.end(), family) == lineup.families.end()) continue;
        std::vector<Series> lines = {uncalibrated};
        for (const auto& [ids, dashed] :
             {std::pair{&lineup.naive_id, true}, std::pair{&lineup.density_aware_id, false}}) {
          if (!ids->count(family)) continue;
          const std::string& id = ids->at(family);
          const Result* r = Find(sorted, id, split);
          const Artefact* a = r ? artefact(id) : nullptr;
          if (!a) continue;
          try {
            CheckSameClasses(*a, d, u->data_path);
            Series s{RowLabel(*r), FamilyColour(family), dashed, false, {}, {}};
            lines.push_back(MahalanobisCdf(d, tps, CalibratedVariances(*a, *a->FitAt(t), d, tps, u->data_path), s));
          } catch (const Error& e) {
            notes.push_back(split + ", " + id + ": " + e.what() + "; its Mahalanobis CDF is left out");
          }
        }
        if (lines.size() < 2) continue;
        lines.push_back(ChiSquare3());
        Axes a;
        a.title = family + " " + scope;
        a.xlabel = "M^2 of the centre";
        a.ylabel = "CDF";
        a.x1 = kCdfStep * (kCdfPoints - 1);
        a.width = 230;
        a.height = 200;
        out.mahalanobis[split].push_back(SvgChart(a, lines));
      }
    }
  }
  // Density histograms: per corruption the clean split and its severities.
  std::map<std::string, std::vector<std::pair<int, std::string>>> by_corruption;
  for (const auto& [split, h] : histograms)
    if (auto s = ParseShiftSplit(split)) by_corruption[s->corruption].emplace_back(s->severity, split);
  double top = 0;
  for (const auto& [split, h] : histograms)
    for (double v : h) top = std::max(top, v);
  std::ostringstream html;
  html << "<div class='grid'>";
  auto bars = [&](const std::vector<double>& h, Series s) {
    for (int b = 0; b < kDensityBins; ++b) s.points.emplace_back((b + 0.5) / kDensityBins, h[static_cast<size_t>(b)]);
    return s;
  };
  const auto clean = histograms.find(kInDistributionSplit);
  for (auto& [corruption, severities] : by_corruption) {
    std::sort(severities.begin(), severities.end());
    std::vector<Series> lines;
    if (clean != histograms.end()) lines.push_back(bars(clean->second, Styled("clean", kUncalibratedColour)));
    for (const auto& [severity, split] : severities)
      lines.push_back(bars(histograms.at(split), Styled("severity " + std::to_string(severity),
                                                        SeverityColour(severity, severities.back().first))));
    Axes a;
    a.title = corruption;
    a.xlabel = "normalised log-density";
    a.ylabel = "share of detections";
    FitY(a, top);
    a.width = 250;
    a.height = 190;
    html << SvgChart(a, lines);
  }
  if (by_corruption.empty() && clean != histograms.end()) {
    Axes a;
    a.title = kInDistributionSplit;
    a.xlabel = "normalised log-density";
    a.ylabel = "share of detections";
    FitY(a, top);
    html << SvgChart(a, {bars(clean->second, Styled("clean", kUncalibratedColour))});
  }
  html << "</div>";
  out.density = histograms.empty() ? std::string() : html.str();
  return out;
}

}  // namespace calib::report
