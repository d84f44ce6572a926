#include "calib/calibrators.hpp"

#include <algorithm>
#include <cassert>
#include <cctype>
#include <cmath>
#include <numeric>

#include "calib/math.hpp"
#include "calib/parametric_maps.hpp"

namespace calib {

std::string_view ClsMethodName(ClsMethod m) {
  switch (m) {
    case ClsMethod::kTS: return "TS";
    case ClsMethod::kPS: return "PS";
    case ClsMethod::kIR: return "IR";
    case ClsMethod::kHB: return "HB";
    case ClsMethod::kDATS: return "DA-TS";
    case ClsMethod::kDAPS: return "DA-PS";
    case ClsMethod::kDAIR: return "DA-IR";
  }
  return "?";
}

std::optional<ClsMethod> ParseClsMethod(std::string_view text) {
  std::string key;
  for (char c : text)
    if (c != '-' && c != '_') key += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  for (ClsMethod m : kAllClsMethods) {
    std::string name;
    for (char c : ClsMethodName(m))
      if (c != '-') name += c;
    if (name == key) return m;
  }
  return std::nullopt;
}

bool IsDensityAware(ClsMethod m) {
  return m == ClsMethod::kDATS || m == ClsMethod::kDAPS || m == ClsMethod::kDAIR;
}

bool IsParametric(ClsMethod m) {
  return m == ClsMethod::kTS || m == ClsMethod::kPS || m == ClsMethod::kDATS ||
         m == ClsMethod::kDAPS;
}

const std::vector<std::string>& ParameterNames(ClsMethod m) {
  static const std::vector<std::string> ts = {"T"}, ps = {"a", "b"}, none = {},
                                        dats = {"T", "s_T"}, daps = {"a", "b", "s_a", "s_b"},
                                        dair = {"w_s", "w_d", "b"};
  switch (m) {
    case ClsMethod::kTS: return ts;
    case ClsMethod::kPS: return ps;
    case ClsMethod::kDATS: return dats;
    case ClsMethod::kDAPS: return daps;
    case ClsMethod::kDAIR: return dair;
    case ClsMethod::kIR:
    case ClsMethod::kHB: return none;
  }
  return none;
}

IsotonicMap FitIsotonic(std::span<const double> x, std::span<const double> y) {
  assert(x.size() == y.size() && !x.empty());
  const size_t n = x.size();
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return x[a] < x[b] || (x[a] == x[b] && y[a] < y[b]);
  });
  // Pool ties in x: one point per distinct x with the mean y and a weight.
  // As scikit-learn's _make_unique, a value within 1e-15 (double's
  // resolution) above the first of its group joins the group.
  constexpr double kTieResolution = 1e-15;
  std::vector<double> ux, uy, w;
  for (size_t k = 0; k < n;) {
    size_t j = k;
    double sum = 0.0;
    while (j < n && x[order[j]] - x[order[k]] < kTieResolution) sum += y[order[j++]];
    ux.push_back(x[order[k]]);
    uy.push_back(sum / static_cast<double>(j - k));
    w.push_back(static_cast<double>(j - k));
    k = j;
  }
  // Pool adjacent violators on a stack of blocks (value, weight, length).
  struct Block {
    double value, weight;
    size_t length;
  };
  std::vector<Block> blocks;
  for (size_t i = 0; i < ux.size(); ++i) {
    blocks.push_back({uy[i], w[i], 1});
    // Equal neighbours pool too (scikit-learn pools non-increasing runs).
    while (blocks.size() > 1 && blocks[blocks.size() - 2].value >= blocks.back().value) {
      const Block top = blocks.back();
      blocks.pop_back();
      Block& below = blocks.back();
      const double weight = below.weight + top.weight;
      below.value = (below.value * below.weight + top.value * top.weight) / weight;
      below.weight = weight;
      below.length += top.length;
    }
  }
  IsotonicMap map;
  size_t i = 0;
  for (const Block& b : blocks) {
    const double v = std::clamp(b.value, 0.0, 1.0);
    // Keep the ends of each constant block: the interior points add nothing
    // to a linear interpolation.
    map.x.push_back(ux[i]);
    map.y.push_back(v);
    if (b.length > 1) {
      map.x.push_back(ux[i + b.length - 1]);
      map.y.push_back(v);
    }
    i += b.length;
  }
  return map;
}

double IsotonicMap::Predict(double v) const {
  assert(!x.empty());
  // NaN fails every comparison below and would index before the first knot.
  if (std::isnan(v)) return v;
  if (v <= x.front()) return y.front();
  if (v >= x.back()) return y.back();
  // First fitted point strictly above v; v lies in [x[k-1], x[k]).
  const size_t k = static_cast<size_t>(std::upper_bound(x.begin(), x.end(), v) - x.begin());
  const double x0 = x[k - 1], x1 = x[k];
  if (x1 == x0) return y[k];
  return y[k - 1] + (v - x0) * (y[k] - y[k - 1]) / (x1 - x0);
}

HistogramMap FitHistogram(std::span<const double> p, std::span<const double> y, int bins) {
  assert(!p.empty() && bins >= 1 && p.size() == y.size());
  const size_t n = p.size();
  std::vector<double> sorted(p.begin(), p.end());
  std::sort(sorted.begin(), sorted.end());
  HistogramMap map;
  for (int k = 1; k < bins; ++k) {
    const size_t pos = static_cast<size_t>(
        std::ceil(static_cast<double>(k) * static_cast<double>(n) / bins));
    map.edges.push_back(sorted[std::min(pos, n - 1)]);
  }
  std::vector<double> sum(bins, 0.0), count(bins, 0.0);
  for (size_t i = 0; i < n; ++i) {
    const auto b = static_cast<size_t>(
        std::upper_bound(map.edges.begin(), map.edges.end(), p[i]) - map.edges.begin());
    sum[b] += y[i];
    count[b] += 1.0;
  }
  map.values.assign(bins, 0.0);
  int first_filled = -1;
  for (int b = 0; b < bins; ++b) {
    if (count[b] > 0) {
      map.values[b] = sum[b] / count[b];
      if (first_filled < 0) first_filled = b;
    } else if (first_filled >= 0) {
      map.values[b] = map.values[b - 1];
    }
  }
  for (int b = 0; b < first_filled; ++b) map.values[b] = map.values[first_filled];
  return map;
}

double HistogramMap::Predict(double p) const {
  if (std::isnan(p)) return p;
  const auto b = static_cast<size_t>(std::upper_bound(edges.begin(), edges.end(), p) - edges.begin());
  return values[b];
}

double ClassificationCalibrator::Apply(double l, double z) const {
  switch (method) {
    case ClsMethod::kTS: return math::Sigmoid(TsMap::Logit(params.data(), l, z, gamma));
    case ClsMethod::kPS: return math::Sigmoid(PsMap::Logit(params.data(), l, z, gamma));
    case ClsMethod::kDATS: return math::Sigmoid(DaTsMap::Logit(params.data(), l, z, gamma));
    case ClsMethod::kDAPS: return math::Sigmoid(DaPsMap::Logit(params.data(), l, z, gamma));
    case ClsMethod::kIR: return isotonic.Predict(math::Sigmoid(l));
    case ClsMethod::kHB: return histogram.Predict(math::Sigmoid(l));
    case ClsMethod::kDAIR:
      return isotonic.Predict(DaIrFeature(params.data(), math::Sigmoid(l), z));
  }
  return math::Sigmoid(l);
}

}  // namespace calib
