#include "report/plots.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "report/rank.hpp"
#include "report/tables.hpp"

namespace calib::report {
namespace {

using nlohmann::json;

std::string PrimaryMetric(const std::string& task) { return task == "classification" ? "dece" : "mca_xyz"; }

Series Line(const Result& r, bool naive_style) {
  Series s;
  s.label = RowLabel(r);
  s.colour = r.calibrated ? FamilyColour(FamilyOf(r.method)) : kUncalibratedColour;
  s.dashed = naive_style;
  return s;
}

// Index of `t` in r's grid, or -1.
int ThresholdIndex(const Result& r, double t) {
  for (size_t k = 0; k < r.thresholds.size(); ++k)
    if (std::abs(r.thresholds[k] - t) < 1e-9) return static_cast<int>(k);
  return -1;
}

std::string Caption(const std::string& text) { return "<p class='caption'>" + Escape(text) + "</p>"; }

// The captions' sentence on error bars, where a chart's series has some.
std::string ErrorBarsNote(bool any_bars) {
  return any_bars ? " Error bars: each figure's bootstrap interval (calib sweep --bootstrap; docs/sweep.md)." : "";
}

bool HasBars(const std::vector<Series>& lines) {
  return std::any_of(lines.begin(), lines.end(), [](const Series& l) { return !l.bars.empty(); });
}

}  // namespace

std::string SummaryScope(const std::vector<Result>& sorted, const std::string& task) {
  for (const auto& r : sorted)
    if (r.calibrated && r.task == task && r.scope == "classwise") return "classwise";
  return "global";
}

Lineup ChooseLineup(const std::vector<Result>& sorted, const std::string& task, const std::string& scope,
                    const std::string& metric) {
  Lineup l;
  l.scope = scope;
  std::map<std::string, double> best;  // by density-aware family
  for (const auto& r : sorted) {
    if (!r.calibrated || r.task != task || r.scope != scope || r.split != kInDistributionSplit) continue;
    const std::string family = FamilyOf(r.method);
    if (std::find(l.families.begin(), l.families.end(), family) == l.families.end()) l.families.push_back(family);
    if (!r.DensityAware()) {
      l.naive_id[family] = r.id;
      continue;
    }
    const double v = r.Metric(metric).value_or(INFINITY);
    if (!l.density_aware_id.count(family) || v < best[family]) {
      l.density_aware_id[family] = r.id;
      best[family] = v;
    }
  }
  return l;
}

std::vector<std::string> OrderedSplits(const std::vector<Result>& sorted) {
  std::set<std::pair<std::string, int>> shifted;
  bool in_distribution = false;
  std::set<std::string> other;
  for (const auto& r : sorted) {
    if (r.split == kInDistributionSplit) in_distribution = true;
    else if (auto s = ParseShiftSplit(r.split)) shifted.insert({s->corruption, s->severity});
    else other.insert(r.split);
  }
  std::vector<std::string> out;
  if (in_distribution) out.push_back(kInDistributionSplit);
  for (const auto& [c, s] : shifted) out.push_back(c + "-" + std::to_string(s));
  out.insert(out.end(), other.begin(), other.end());
  return out;
}

double PlotThreshold(const std::vector<Result>& sorted) {
  double t = INFINITY;
  for (const auto& r : sorted)
    if (!r.calibrated && !r.thresholds.empty()) t = std::min(t, r.thresholds.front());
  if (!std::isfinite(t))
    for (const auto& r : sorted) t = std::min(t, r.thresholds.front());
  return t;
}

std::string ShiftCharts(const std::vector<Result>& sorted, const std::string& task, const std::string& metric) {
  const Lineup lineup = ChooseLineup(sorted, task, SummaryScope(sorted, task), metric);
  std::vector<std::pair<std::string, bool>> ids = {{"uncalibrated", false}};  // id, dashed
  for (const auto& f : lineup.families) {
    if (lineup.naive_id.count(f)) ids.emplace_back(lineup.naive_id.at(f), true);
    if (lineup.density_aware_id.count(f)) ids.emplace_back(lineup.density_aware_id.at(f), false);
  }
  std::map<std::string, std::set<int>> corruptions;
  for (const auto& r : sorted)
    if (auto s = ParseShiftSplit(r.split)) corruptions[s->corruption].insert(s->severity);
  if (corruptions.empty()) return Caption("No shifted splits in this sweep.");
  double top = 0;
  std::vector<std::vector<Series>> charts;
  std::vector<Series> legend;
  for (const auto& [corruption, severities] : corruptions) {
    std::vector<Series> lines;
    for (const auto& [id, dashed] : ids) {
      const Result* clean = Find(sorted, id, kInDistributionSplit);
      const Result* any = clean;
      Series line;
      // Each point with its interval where the sweep ran with --bootstrap.
      const auto add = [&](const Result& r, double x) {
        if (!r.Metric(metric)) return;
        line.points.emplace_back(x, *r.Metric(metric));
        if (const auto i = r.bootstrap.Interval(metric)) {
          line.bars.push_back({x, i->lo, i->hi});
          top = std::max(top, i->hi);
        }
      };
      if (clean) add(*clean, 0);
      for (int s : severities) {
        const Result* r = Find(sorted, id, corruption + "-" + std::to_string(s));
        if (!r) continue;
        any = r;
        add(*r, s);
      }
      if (!any || line.points.empty()) continue;
      const Series style = Line(*any, dashed);
      line.label = style.label;
      line.colour = style.colour;
      line.dashed = style.dashed;
      line.markers = true;
      for (const auto& p : line.points) top = std::max(top, p.second);
      lines.push_back(std::move(line));
    }
    if (lines.size() > legend.size()) legend = lines;
    charts.push_back(std::move(lines));
  }
  std::ostringstream html;
  html << HtmlLegend(legend) << "<div class='grid'>";
  bool any_bars = false;
  for (const auto& lines : charts) any_bars = any_bars || HasBars(lines);
  size_t k = 0;
  for (const auto& [corruption, severities] : corruptions) {
    Axes a;
    a.title = corruption;
    a.xlabel = "severity";
    a.ylabel = DisplayName(metric);
    a.x0 = 0;
    a.x1 = *severities.rbegin();
    FitY(a, top);
    a.legend = false;
    a.width = 250;
    a.height = 190;
    a.xticks.emplace_back(0, "clean");
    for (int s : severities) a.xticks.emplace_back(s, std::to_string(s));
    html << SvgChart(a, charts[k++]);
  }
  html << "</div>"
       << Caption(DisplayName(metric) + " of the " + lineup.scope +
                  " calibrators against corruption severity (clean = the val test part); naive methods dashed, "
                  "density-aware solid, one colour per family. Density-aware lines use the gamma with the lowest "
                  "in-distribution figure; the other scope is in the table below." +
                  ErrorBarsNote(any_bars));
  return html.str();
}

std::string GammaCharts(const std::vector<Result>& sorted, const std::string& task, const std::string& metric) {
  std::set<double> gammas;
  for (const auto& r : sorted)
    if (r.calibrated && r.task == task && r.UsesGamma()) gammas.insert(r.gamma);
  if (gammas.empty()) return Caption("No density-aware " + task + " results in this sweep.");
  double g0 = *gammas.begin(), g1 = *gammas.rbegin();
  if (g1 - g0 < 1e-12) g0 -= 0.1, g1 += 0.1;  // one gamma: a point in the middle
  else {
    const double pad = (g1 - g0) * 0.05;
    g0 -= pad, g1 += pad;
  }
  std::ostringstream html;
  std::vector<Series> legend;
  std::vector<std::pair<Axes, std::vector<Series>>> charts;
  double top = 0;
  for (const bool shifted : {false, true}) {
    for (const std::string scope : {"global", "classwise"}) {
      std::vector<Series> lines;
      // The figure of one result id: in distribution, or its mean over shifted splits.
      auto figure = [&](const std::string& id) -> std::optional<double> {
        if (!shifted) {
          const Result* r = Find(sorted, id, kInDistributionSplit);
          return r ? r->Metric(metric) : std::nullopt;
        }
        double sum = 0;
        int n = 0;
        for (const auto& r : sorted)
          if (r.id == id && ParseShiftSplit(r.split) && r.Metric(metric)) sum += *r.Metric(metric), ++n;
        return n ? std::optional<double>(sum / n) : std::nullopt;
      };
      std::vector<std::string> methods;  // density-aware, ranked order
      for (const auto& r : sorted)
        if (r.calibrated && r.task == task && r.scope == scope && r.UsesGamma() &&
            std::find(methods.begin(), methods.end(), r.method) == methods.end())
          methods.push_back(r.method);
      for (const auto& method : methods) {
        const Result* any = nullptr;
        Series line;
        for (const auto& r : sorted) {
          if (!r.calibrated || r.task != task || r.scope != scope || r.method != method) continue;
          if (r.split != kInDistributionSplit) continue;
          any = &r;
          if (auto v = figure(r.id)) line.points.emplace_back(r.gamma, *v);
          if (const auto i = shifted ? std::nullopt : r.bootstrap.Interval(metric)) {
            line.bars.push_back({r.gamma, i->lo, i->hi});
            top = std::max(top, i->hi);
          }
        }
        if (!any) continue;
        std::sort(line.points.begin(), line.points.end());
        line.label = method + " " + scope;
        line.colour = FamilyColour(FamilyOf(method));
        line.markers = true;
        const std::string naive_id = NaiveId(*any);
        if (auto v = figure(naive_id)) {
          Series ref{NaiveOf(method) + " " + scope + " (no density)", line.colour, true, false, {{g0, *v}, {g1, *v}}, {}};
          top = std::max(top, *v);
          lines.push_back(ref);
        }
        for (const auto& p : line.points) top = std::max(top, p.second);
        lines.push_back(std::move(line));
      }
      if (lines.empty()) continue;
      Axes a;
      a.title = std::string(shifted ? "shifted splits (mean)" : "in distribution") + ", " + scope;
      a.xlabel = "gamma";
      a.ylabel = DisplayName(metric);
      a.x0 = g0;
      a.x1 = g1;
      a.width = 300;
      a.height = 200;
      a.legend = false;
      for (double g : gammas) {
        std::ostringstream t;
        t << g;
        a.xticks.emplace_back(g, t.str());
      }
      for (const auto& l : lines)
        if (std::none_of(legend.begin(), legend.end(), [&](const Series& s) { return s.label == l.label; }))
          legend.push_back(l);
      charts.emplace_back(a, std::move(lines));
    }
  }
  html << HtmlLegend(legend) << "<div class='grid'>";
  bool any_bars = false;
  for (auto& [a, lines] : charts) {
    FitY(a, top);
    html << SvgChart(a, lines);
    any_bars = any_bars || HasBars(lines);
  }
  html << "</div>"
       << Caption(DisplayName(metric) + " against the density weight gamma, per density-aware method (solid, "
                  "dots at the gammas swept); dashed: its naive method, which ignores the density." +
                  ErrorBarsNote(any_bars));
  return html.str();
}

std::string SplitBlocks(const std::vector<std::string>& splits, const ChartsBySplit& charts) {
  std::ostringstream html;
  std::string open_corruption;
  for (const auto& split : splits) {
    const auto it = charts.find(split);
    if (it == charts.end() || it->second.empty()) continue;
    const auto shift = ParseShiftSplit(split);
    const std::string corruption = shift ? shift->corruption : "";
    if (corruption != open_corruption) {
      if (!open_corruption.empty()) html << "</details>";
      if (!corruption.empty()) html << "<details><summary>" << Escape(corruption) << "</summary>";
      open_corruption = corruption;
    }
    html << "<h4>" << Escape(split) << "</h4><div class='grid'>";
    for (const auto& c : it->second) html << c;
    html << "</div>";
  }
  if (!open_corruption.empty()) html << "</details>";
  return html.str();
}

std::string CurveGrids(const std::vector<Result>& sorted, const std::string& task, std::vector<std::string>& notes) {
  const bool cls = task == "classification";
  const double t = PlotThreshold(sorted);
  // The curve of one result at threshold t, from its pooled curves.
  auto curve = [&](const Result& r, Series s) -> std::optional<Series> {
    const int k = ThresholdIndex(r, t);
    const json& pc = r.pooled_curves;
    if (k < 0 || !pc.is_object()) return std::nullopt;
    try {
      if (cls) {
        const json& rel = pc.at("reliability").at(static_cast<size_t>(k));
        for (size_t b = 0; b < rel.at("count").size(); ++b)
          if (rel["count"][b].get<double>() > 0 && rel["mean_confidence"][b].is_number() &&
              rel["precision"][b].is_number())
            s.points.emplace_back(rel["mean_confidence"][b].get<double>(), rel["precision"][b].get<double>());
      } else {
        const json& levels = pc.at("coverage_levels");
        const json& cov = pc.at("coverage_xyz").at(static_cast<size_t>(k));
        if (!cov.is_array()) return std::nullopt;
        for (size_t j = 0; j < levels.size() && j < cov.size(); ++j)
          if (cov[j].is_number()) s.points.emplace_back(levels[j].get<double>(), cov[j].get<double>());
      }
    } catch (const json::exception&) {
      notes.push_back(r.file.string() + ": pooled_curves is malformed; its curve is left out");
      return std::nullopt;
    }
    return s;
  };
  ChartsBySplit charts;
  const std::vector<std::string> splits = OrderedSplits(sorted);
  // Family-major, so that a family's two scopes sit side by side.
  std::vector<Lineup> lineups;
  std::vector<std::string> families;
  for (const std::string scope : {"global", "classwise"}) {
    lineups.push_back(ChooseLineup(sorted, task, scope, PrimaryMetric(task)));
    for (const auto& f : lineups.back().families)
      if (std::find(families.begin(), families.end(), f) == families.end()) families.push_back(f);
  }
  for (const auto& family : families) {
    for (const Lineup& lineup : lineups) {
      const std::string& scope = lineup.scope;
      for (const auto& split : splits) {
        std::vector<Series> lines;
        if (const Result* u = Find(sorted, "uncalibrated", split))
          if (auto s = curve(*u, Line(*u, false))) lines.push_back(*s);
        for (const auto& [ids, dashed] : {std::pair{&lineup.naive_id, true}, std::pair{&lineup.density_aware_id, false}})
          if (ids->count(family))
            if (const Result* r = Find(sorted, ids->at(family), split))
              if (auto s = curve(*r, Line(*r, dashed))) lines.push_back(*s);
        if (lines.size() < 2) continue;  // nothing calibrated to compare
        Axes a;
        a.title = family + " " + scope;
        a.xlabel = cls ? "confidence" : "nominal coverage";
        a.ylabel = cls ? "precision" : "empirical coverage";
        a.diagonal = true;
        a.width = 230;
        a.height = 200;
        charts[split].push_back(SvgChart(a, lines));
      }
    }
  }
  std::ostringstream caption;
  caption << (cls ? "Reliability diagrams: precision against confidence in 25 bins, detections of all classes "
                    "pooled"
                  : "Coverage of the centre (x, y, z averaged) against the nominal level, true positives of all "
                    "classes pooled")
          << ", at threshold " << t
          << ". Dashed: naive; solid: density-aware (best gamma in distribution); dotted grey: ideal.";
  return Caption(caption.str()) + SplitBlocks(splits, charts);
}

}  // namespace calib::report
