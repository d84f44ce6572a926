#include "calib/calibrators.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numeric>


namespace calib {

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

}  // namespace calib
