// Line charts as inline SVG (the report opens offline: nothing is fetched).
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace calib::report {

// A figure's interval at x (calib sweep --bootstrap), drawn as an error bar.
struct ErrorBar {
  double x = 0, lo = 0, hi = 0;
};

struct Series {
  std::string label;
  std::string colour;
  bool dashed = false;   // naive methods and references are dashed
  bool markers = false;  // dots at the points (e.g. few gamma values)
  std::vector<std::pair<double, double>> points;  // non-finite points are skipped
  std::vector<ErrorBar> bars;                      // in the series' colour
};

inline Series Styled(std::string label, std::string colour, bool dashed = false) {
  Series s;
  s.label = std::move(label);
  s.colour = std::move(colour);
  s.dashed = dashed;
  return s;
}

struct Axes {
  std::string title, xlabel, ylabel;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  bool diagonal = false;  // the ideal y = x, dashed grey
  bool legend = true;     // a legend under the plot
  int width = 260, height = 210;  // plot area plus margins, without the legend
  std::vector<std::pair<double, std::string>> xticks;  // empty: five even ticks
  double ystep = 0;                                     // 0: four even steps
};

// Sets y0 = 0 and y1, ystep to round numbers covering [0, max]: the finest
// step of 1, 2 or 5 x 10^k that reaches max in at most six steps.
void FitY(Axes& axes, double max);

std::string SvgChart(const Axes& axes, const std::vector<Series>& series);

// A legend of line samples as HTML, for a row of charts that share one.
std::string HtmlLegend(const std::vector<Series>& series);

std::string Escape(const std::string& s);

}  // namespace calib::report
