#include "calib/calibrators.hpp"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cassert>
#include <cmath>
#include <numeric>
#include <tuple>
#include <utility>


namespace calib {

namespace {

// As scikit-learn's _make_unique, a value within 1e-15 (double's resolution)
// above the first of its group of ties joins the group.
constexpr double kTieResolution = 1e-15;

// Below this size a comparison sort beats the radix passes' fixed cost.
constexpr size_t kRadixMinSize = 256;
constexpr int kDigitBits = 11;
constexpr int kDigits = 6;  // 6 x 11 bits cover the 64 bits of a double
constexpr size_t kBuckets = size_t{1} << kDigitBits;

// An unsigned key in the order of the doubles: negative values flipped whole,
// positive ones with the sign bit set; -0 as +0 (they compare equal).
std::uint64_t SortKey(double v) {
  const std::uint64_t bits = v == 0.0 ? 0 : std::bit_cast<std::uint64_t>(v);
  return (bits >> 63) != 0 ? ~bits : bits | (std::uint64_t{1} << 63);
}

double FromKey(std::uint64_t k) {
  return std::bit_cast<double>((k >> 63) != 0 ? k & ~(std::uint64_t{1} << 63) : ~k);
}

// Sorts w->keys ascending, carrying w->order along; equal keys keep their
// order (LSD radix passes are stable; the small-size sort compares the
// payload next, which is the input position where SortOrder uses it).
void SortKeys(IsotonicWorkspace* w) {
  auto& keys = w->keys;
  auto& order = w->order;
  const size_t n = keys.size();
  if (n < kRadixMinSize) {
    std::vector<std::pair<std::uint64_t, std::uint32_t>> pairs(n);
    for (size_t i = 0; i < n; ++i) pairs[i] = {keys[i], order[i]};
    std::sort(pairs.begin(), pairs.end());
    for (size_t i = 0; i < n; ++i) std::tie(keys[i], order[i]) = pairs[i];
    return;
  }
  auto& counts = w->digit_counts;
  counts.assign(kBuckets * kDigits, 0);
  for (size_t i = 0; i < n; ++i) {
    const std::uint64_t k = keys[i];
    for (int d = 0; d < kDigits; ++d) ++counts[d * kBuckets + ((k >> (d * kDigitBits)) & (kBuckets - 1))];
  }
  w->keys_tmp.resize(n);
  w->order_tmp.resize(n);
  // Stable counting passes from the lowest digit; a digit all keys share
  // (the high exponent bits, often) moves nothing and is skipped.
  for (int d = 0; d < kDigits; ++d) {
    std::uint32_t* c = counts.data() + d * kBuckets;
    const int shift = d * kDigitBits;
    if (c[(keys[0] >> shift) & (kBuckets - 1)] == n) continue;
    std::uint32_t total = 0;
    for (size_t b = 0; b < kBuckets; ++b) {
      const std::uint32_t here = c[b];
      c[b] = total;
      total += here;
    }
    for (size_t i = 0; i < n; ++i) {
      const std::uint64_t k = keys[i];
      const std::uint32_t to = c[(k >> shift) & (kBuckets - 1)]++;
      w->keys_tmp[to] = k;
      w->order_tmp[to] = order[i];
    }
    keys.swap(w->keys_tmp);
    order.swap(w->order_tmp);
  }
}

// Pools ties of w->sorted_x (groups: first x, mean and sum of y, count), then
// adjacent violators (blocks of groups), in one pass, with the arithmetic
// FitIsotonic always had. With `track_inexact`, the groups that hold a value
// other than their first are listed.
void PoolSorted(IsotonicWorkspace* w, bool track_inexact) {
  const size_t n = w->sorted_x.size();
  const double* x = w->sorted_x.data();
  const double* y = w->sorted_y.data();
  w->group_x.resize(n);
  w->group_start.resize(n);
  w->blocks.resize(n);
  w->inexact_groups.clear();
  IsotonicWorkspace::Block* blocks = w->blocks.data();
  size_t groups = 0, top = 0;  // blocks[0, top) is the stack
  for (size_t k = 0; k < n;) {
    size_t j = k;
    double sum = 0.0;
    while (j < n && x[j] - x[k] < kTieResolution) sum += y[j++];
    if (track_inexact && x[j - 1] != x[k]) w->inexact_groups.push_back(static_cast<std::uint32_t>(groups));
    w->group_start[groups] = static_cast<std::uint32_t>(k);
    w->group_x[groups] = x[k];
    ++groups;
    const double weight = static_cast<double>(j - k);
    blocks[top++] = {sum / weight, weight, sum, 1};
    // Pool adjacent violators; equal neighbours pool too (scikit-learn
    // pools non-increasing runs).
    while (top > 1 && blocks[top - 2].value >= blocks[top - 1].value) {
      const IsotonicWorkspace::Block t = blocks[--top];
      IsotonicWorkspace::Block& below = blocks[top - 1];
      const double pooled = below.weight + t.weight;
      below.value = (below.value * below.weight + t.value * t.weight) / pooled;
      below.weight = pooled;
      below.sum += t.sum;
      below.length += t.length;
    }
    k = j;
  }
  w->group_x.resize(groups);
  w->group_start.resize(groups);
  w->blocks.resize(top);
}

}  // namespace

void SortOrder(std::span<const double> x, IsotonicWorkspace* w) {
  const size_t n = x.size();
  w->keys.resize(n);
  w->order.resize(n);
  for (size_t i = 0; i < n; ++i) w->keys[i] = SortKey(x[i]);
  std::iota(w->order.begin(), w->order.end(), std::uint32_t{0});
  SortKeys(w);
}

IsotonicMap FitIsotonic(std::span<const double> x, std::span<const double> y) {
  IsotonicWorkspace w;
  return FitIsotonic(x, y, &w);
}

IsotonicMap FitIsotonic(std::span<const double> x, std::span<const double> y, IsotonicWorkspace* w) {
  assert(x.size() == y.size() && !x.empty());
  const size_t n = x.size();
  SortOrder(x, w);
  // Exact ties in x by y, as a sort by (x, y) leaves them: the order the
  // group sums add in, so that the map does not depend on the input order.
  auto& order = w->order;
  for (size_t k = 0; k < n;) {
    size_t j = k + 1;
    while (j < n && x[order[j]] == x[order[k]]) ++j;
    if (j - k > 1)
      std::sort(order.begin() + static_cast<std::ptrdiff_t>(k), order.begin() + static_cast<std::ptrdiff_t>(j),
                [&](std::uint32_t a, std::uint32_t b) { return y[a] < y[b] || (y[a] == y[b] && a < b); });
    k = j;
  }
  w->sorted_x.resize(n);
  w->sorted_y.resize(n);
  for (size_t i = 0; i < n; ++i) {
    w->sorted_x[i] = x[order[i]];
    w->sorted_y[i] = y[order[i]];
  }
  PoolSorted(w, false);
  IsotonicMap map;
  size_t i = 0;
  for (const IsotonicWorkspace::Block& b : w->blocks) {
    const double v = std::clamp(b.value, 0.0, 1.0);
    // Keep the ends of each constant block: the interior points add nothing
    // to a linear interpolation.
    map.x.push_back(w->group_x[i]);
    map.y.push_back(v);
    if (b.length > 1) {
      map.x.push_back(w->group_x[i + b.length - 1]);
      map.y.push_back(v);
    }
    i += b.length;
  }
  return map;
}

double IsotonicInSampleLoss(std::span<const double> x, std::span<const double> y,
                            ConfidenceLossFunction loss, IsotonicWorkspace* w) {
  assert(x.size() == y.size() && !x.empty());
  // The outcome rides along as the payload and x comes back from its key:
  // no gather. Ties may leave in any order: with y in {0, 1} their sums are
  // exact in any order.
  const size_t n = x.size();
  w->keys.resize(n);
  w->order.resize(n);
  for (size_t i = 0; i < n; ++i) {
    w->keys[i] = SortKey(x[i]);
    w->order[i] = y[i] != 0.0 ? 1 : 0;
  }
  SortKeys(w);
  w->sorted_x.resize(n);
  w->sorted_y.resize(n);
  for (size_t i = 0; i < n; ++i) {
    w->sorted_x[i] = FromKey(w->keys[i]);
    w->sorted_y[i] = static_cast<double>(w->order[i]);
  }
  PoolSorted(w, true);
  const auto& blocks = w->blocks;
  const size_t groups = w->group_x.size();
  double total = 0.0;
  size_t g = 0, next_inexact = 0;
  for (size_t b = 0; b < blocks.size(); ++b) {
    const double v = std::clamp(blocks[b].value, 0.0, 1.0);
    const double ones = blocks[b].sum, zeros = blocks[b].weight - blocks[b].sum;
    if (ones > 0.0) total += ones * loss(v, 1.0);
    if (zeros > 0.0) total += zeros * loss(v, 0.0);
    const size_t last = g + blocks[b].length - 1;
    g += blocks[b].length;
    while (next_inexact < w->inexact_groups.size() && w->inexact_groups[next_inexact] < last) ++next_inexact;
    if (b + 1 == blocks.size() || next_inexact == w->inexact_groups.size() ||
        w->inexact_groups[next_inexact] != last)
      continue;
    // Rows above the first value of the block's top group lie beyond the
    // block's last knot: the map interpolates them towards the next block.
    const double knot_x[2] = {w->group_x[last], w->group_x[g]};
    const double knot_y[2] = {v, std::clamp(blocks[b + 1].value, 0.0, 1.0)};
    const size_t end = last + 1 < groups ? w->group_start[last + 1] : n;
    for (size_t r = w->group_start[last]; r < end; ++r) {
      if (w->sorted_x[r] == knot_x[0]) continue;
      const double yr = w->sorted_y[r];
      total += loss(maps::Interpolate(knot_x, knot_y, 2, w->sorted_x[r]), yr) - loss(v, yr);
    }
  }
  return total;
}

HistogramMap FitHistogram(std::span<const double> p, std::span<const double> y, int bins) {
  assert(!p.empty() && bins >= 1 && p.size() == y.size());
  const size_t n = p.size();
  // The edges are order statistics of p: each is selected in place
  // (nth_element, from the previous edge's position on, since positions
  // increase), which gives the values a full sort would, in a few passes
  // instead of log2(n).
  std::vector<double> values(p.begin(), p.end());
  HistogramMap map;
  size_t from = 0;
  for (int k = 1; k < bins; ++k) {
    const size_t pos = std::min(
        static_cast<size_t>(std::ceil(static_cast<double>(k) * static_cast<double>(n) / bins)),
        n - 1);
    if (pos >= from) {
      std::nth_element(values.begin() + static_cast<std::ptrdiff_t>(from),
                       values.begin() + static_cast<std::ptrdiff_t>(pos), values.end());
      from = pos + 1;
    }
    map.edges.push_back(values[pos]);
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
