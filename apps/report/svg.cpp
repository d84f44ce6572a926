#include "report/svg.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace calib::report {
namespace {

std::string Number(double v) {
  std::ostringstream s;
  s << std::setprecision(3) << v;
  return s.str();
}

std::string LineStyle(const Series& s) {
  std::ostringstream out;
  out << "stroke='" << s.colour << "' stroke-width='" << (s.dashed ? 1.6 : 2.0) << "'"
      << (s.dashed ? " stroke-dasharray='5,3'" : "");
  return out.str();
}

}  // namespace

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else if (c == '\'') out += "&#39;";
    else out += c;
  }
  return out;
}

void FitY(Axes& axes, double max) {
  if (!(max > 0) || !std::isfinite(max)) max = 1;
  // The finest round step that needs at most six steps to reach max.
  const double p = std::pow(10.0, std::floor(std::log10(max)) - 1);
  double step = 0;
  for (double scale = p;; scale *= 10) {
    for (double m : {1.0, 2.0, 5.0})
      if (std::ceil(max / (m * scale) * (1 - 1e-9)) <= 6) {
        step = m * scale;
        break;
      }
    if (step > 0) break;
  }
  axes.y0 = 0;
  axes.ystep = step;
  axes.y1 = std::ceil(max / step * (1 - 1e-9)) * step;
}

std::string SvgChart(const Axes& a, const std::vector<Series>& series) {
  const double left = 44, right = 10, top = 24, bottom = 34;
  const double pw = a.width - left - right, ph = a.height - top - bottom;
  const double x_span = a.x1 > a.x0 ? a.x1 - a.x0 : 1, y_span = a.y1 > a.y0 ? a.y1 - a.y0 : 1;
  auto X = [&](double x) { return left + (std::clamp(x, a.x0, a.x1) - a.x0) / x_span * pw; };
  auto Y = [&](double y) { return top + (1 - (std::clamp(y, a.y0, a.y1) - a.y0) / y_span) * ph; };
  const int legend_rows = a.legend ? static_cast<int>((series.size() + 1) / 2) : 0;
  const double height = a.height + legend_rows * 14 + (legend_rows ? 4 : 0);
  std::ostringstream s;
  s << std::fixed << std::setprecision(1);
  s << "<svg class='chart' xmlns='http://www.w3.org/2000/svg' width='" << a.width << "' height='" << height
    << "' viewBox='0 0 " << a.width << " " << height << "' role='img'><title>" << Escape(a.title) << "</title>"
    << "<text x='" << left << "' y='15' font-size='12' font-weight='bold'>" << Escape(a.title) << "</text>"
    << "<rect x='" << left << "' y='" << top << "' width='" << pw << "' height='" << ph
    << "' fill='#fff' stroke='#999'/>";
  std::vector<std::pair<double, std::string>> xticks = a.xticks;
  if (xticks.empty())
    for (int k = 0; k <= 4; ++k) xticks.emplace_back(a.x0 + k / 4.0 * x_span, Number(a.x0 + k / 4.0 * x_span));
  for (const auto& [x, text] : xticks)
    s << "<line x1='" << X(x) << "' y1='" << top + ph << "' x2='" << X(x) << "' y2='" << top + ph + 3
      << "' stroke='#999'/><text x='" << X(x) << "' y='" << top + ph + 13
      << "' font-size='9' text-anchor='middle'>" << Escape(text) << "</text>";
  const int ysteps = a.ystep > 0 ? static_cast<int>(std::lround(y_span / a.ystep)) : 4;
  for (int k = 0; k <= ysteps; ++k) {
    const double y = a.y0 + k * (y_span / ysteps);
    s << "<line x1='" << left << "' y1='" << Y(y) << "' x2='" << left + pw << "' y2='" << Y(y)
      << "' stroke='#eee'/><text x='" << left - 3 << "' y='" << Y(y) + 3
      << "' font-size='9' text-anchor='end'>" << Number(y) << "</text>";
  }
  s << "<text x='" << left + pw / 2 << "' y='" << top + ph + 27 << "' font-size='10' text-anchor='middle'>"
    << Escape(a.xlabel) << "</text><text x='11' y='" << top + ph / 2
    << "' font-size='10' text-anchor='middle' transform='rotate(-90 11 " << top + ph / 2 << ")'>"
    << Escape(a.ylabel) << "</text>";
  if (a.diagonal)
    s << "<line x1='" << X(std::max(a.x0, a.y0)) << "' y1='" << Y(std::max(a.x0, a.y0)) << "' x2='"
      << X(std::min(a.x1, a.y1)) << "' y2='" << Y(std::min(a.x1, a.y1))
      << "' stroke='#aaa' stroke-dasharray='2,2'/>";
  for (const Series& line : series) {
    s << "<polyline fill='none' " << LineStyle(line) << " points='";
    for (const auto& [x, y] : line.points)
      if (std::isfinite(x) && std::isfinite(y)) s << X(x) << "," << Y(y) << " ";
    s << "'><title>" << Escape(line.label) << "</title></polyline>";
    for (const ErrorBar& b : line.bars) {
      if (!std::isfinite(b.x) || !std::isfinite(b.lo) || !std::isfinite(b.hi)) continue;
      const double x = X(b.x), lo = Y(b.lo), hi = Y(b.hi);
      s << "<path class='error-bar' fill='none' stroke='" << line.colour << "' stroke-width='1.2' d='M" << x - 3
        << "," << hi << "H" << x + 3 << "M" << x << "," << hi << "V" << lo << "M" << x - 3 << "," << lo << "H"
        << x + 3 << "'><title>" << Escape(line.label) << ": [" << Number(b.lo) << ", " << Number(b.hi)
        << "]</title></path>";
    }
    if (line.markers)
      for (const auto& [x, y] : line.points)
        if (std::isfinite(x) && std::isfinite(y))
          s << "<circle cx='" << X(x) << "' cy='" << Y(y) << "' r='2.8' fill='" << line.colour << "'><title>"
            << Escape(line.label) << ": " << Number(y) << "</title></circle>";
  }
  for (size_t i = 0; a.legend && i < series.size(); ++i) {
    const double lx = 6 + (i % 2) * (a.width / 2.0), ly = a.height + 4 + (i / 2) * 14.0;
    s << "<line x1='" << lx << "' y1='" << ly << "' x2='" << lx + 18 << "' y2='" << ly << "' "
      << LineStyle(series[i]) << "/><text x='" << lx + 22 << "' y='" << ly + 3 << "' font-size='9'>"
      << Escape(series[i].label) << "</text>";
  }
  s << "</svg>";
  return s.str();
}

std::string HtmlLegend(const std::vector<Series>& series) {
  std::ostringstream s;
  s << "<div class='legend'>";
  for (const Series& line : series)
    s << "<span><svg width='26' height='10'><line x1='1' y1='5' x2='25' y2='5' " << LineStyle(line)
      << "/></svg>" << Escape(line.label) << "</span>";
  s << "</div>";
  return s.str();
}

}  // namespace calib::report
