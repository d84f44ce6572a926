#include "calib/metrics.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "calib/math.hpp"

namespace calib {

double LocalisationQuality(bool matched, double center_dist, double tau) {
  if (!matched) return 0.0;
  return 1.0 - std::min(center_dist, tau) / tau;
}

ClassificationMetrics ComputeClassificationMetrics(std::span<const double> s,
                                                   std::span<const std::uint8_t> matched,
                                                   std::span<const double> center_dist,
                                                   const ClassificationOptions& options) {
  const size_t n = s.size();
  assert(n >= 1 && matched.size() == n && center_dist.size() == n);
  const int num_bins = options.bins;
  ClassificationMetrics out;
  std::vector<double> sum_s(num_bins, 0.0), sum_y(num_bins, 0.0), sum_lq(num_bins, 0.0);
  std::vector<std::int64_t> count(num_bins, 0);
  double sum_abs_lq = 0.0, sum_nll = 0.0, sum_brier = 0.0;
  const double lo = options.clip, hi = 1.0 - options.clip;
  for (size_t i = 0; i < n; ++i) {
    const double si = s[i];
    const bool yi = matched[i] != 0;
    const double lq = LocalisationQuality(yi, center_dist[i], options.tau);
    // Confidences lie in [0, 1] (the reader and the artefact reader enforce
    // it); the clamp keeps a bin index in range whatever the input.
    const int b = std::clamp(static_cast<int>(std::floor(si * num_bins)), 0, num_bins - 1);
    ++count[b];
    sum_s[b] += si;
    sum_y[b] += yi ? 1.0 : 0.0;
    sum_lq[b] += lq;
    sum_abs_lq += std::abs(si - lq);
    const double c = std::clamp(si, lo, hi);
    sum_nll -= yi ? std::log(c) : std::log1p(-c);
    sum_brier += (c - (yi ? 1.0 : 0.0)) * (c - (yi ? 1.0 : 0.0));
  }
  const double nd = static_cast<double>(n);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.reliability.count = count;
  out.reliability.mean_confidence.assign(num_bins, nan);
  out.reliability.precision.assign(num_bins, nan);
  out.reliability.mean_lq.assign(num_bins, nan);
  for (int b = 0; b < num_bins; ++b) {
    if (count[b] == 0) continue;
    const double cb = static_cast<double>(count[b]);
    const double ms = sum_s[b] / cb, my = sum_y[b] / cb, mlq = sum_lq[b] / cb;
    out.reliability.mean_confidence[b] = ms;
    out.reliability.precision[b] = my;
    out.reliability.mean_lq[b] = mlq;
    out.dece += cb / nd * std::abs(ms - my);
    out.laece += cb / nd * std::abs(ms - mlq);
  }
  out.laace = sum_abs_lq / nd;
  out.nll = sum_nll / nd;
  out.brier = sum_brier / nd;
  return out;
}

namespace {

CoverageLevels MakeLevels(McaVariant variant) {
  CoverageLevels l;
  const int count = variant == McaVariant::kDesign ? 101 : 100;
  for (int k = 0; k < count; ++k) {
    // Design: k / 100. Toolbox: numpy's linspace(0, 1, 100), which computes
    // k * (1 / 99) and sets the last level to exactly 1.
    const double p = variant == McaVariant::kDesign ? k / 100.0
                     : k == count - 1                ? 1.0
                                                     : static_cast<double>(k) * (1.0 / (count - 1));
    l.levels.push_back(p);
    l.half_widths.push_back(k == 0 ? 0.0 : math::NormalQuantile(0.5 + p / 2.0));
  }
  l.half_widths.back() = std::numeric_limits<double>::infinity();
  // First level holding |r| = j * step, by direct comparison.
  for (int j = 0; j <= CoverageLevels::kBucketTable; ++j) {
    const double a = j * CoverageLevels::kBucketStep;
    int k = 0;
    while (a > l.half_widths[static_cast<size_t>(k)]) ++k;
    l.bucket_at.push_back(k);
  }
  // A residual in cell j lies in a bucket from bucket_at[j] to bucket_at[j + 1];
  // beyond the table every residual is in bucket_at.back() or later, which
  // the +inf last half-width bounds.
  const int last = count - 1;
  l.max_steps = last - l.bucket_at.back();
  for (int j = 0; j < CoverageLevels::kBucketTable; ++j)
    l.max_steps = std::max(l.max_steps, l.bucket_at[static_cast<size_t>(j + 1)] -
                                            l.bucket_at[static_cast<size_t>(j)]);
  // A cell holds no boundary when its lowest |r| and its highest (the
  // double below the next cell's start) fall in one bucket: buckets grow
  // with |r|. The cell of [4, +inf] checks its ends; the last cell (NaN)
  // always compares.
  const auto bucket_of = [&l](double a) { return CoverageBucket(a, l); };
  for (std::int64_t c = 0; c < CoverageLevels::kCells; ++c) {
    const double lo = static_cast<double>(c) / CoverageLevels::kCellsPerUnit;
    const double hi = std::nextafter(static_cast<double>(c + 1) / CoverageLevels::kCellsPerUnit, 0.0);
    const int b = bucket_of(lo);
    l.cell_bucket.push_back(b == bucket_of(hi) && b < CoverageLevels::kMixedCell
                                ? static_cast<std::uint8_t>(b)
                                : CoverageLevels::kMixedCell);
  }
  const int beyond = bucket_of(4.0);
  l.cell_bucket.push_back(beyond == bucket_of(std::numeric_limits<double>::infinity()) &&
                                  beyond < CoverageLevels::kMixedCell
                              ? static_cast<std::uint8_t>(beyond)
                              : CoverageLevels::kMixedCell);
  l.cell_bucket.push_back(CoverageLevels::kMixedCell);
  return l;
}

}  // namespace

const CoverageLevels& LevelsOf(McaVariant variant) {
  static const CoverageLevels design = MakeLevels(McaVariant::kDesign);
  static const CoverageLevels toolbox = MakeLevels(McaVariant::kUncertaintyToolbox);
  return variant == McaVariant::kDesign ? design : toolbox;
}

CoverageCurve ComputeCoverage(std::span<const double> residuals, McaVariant variant) {
  const CoverageLevels& levels = LevelsOf(variant);
  std::vector<std::int64_t> first_holding(levels.levels.size(), 0);
  for (double r : residuals) ++first_holding[static_cast<size_t>(CoverageBucket(std::abs(r), levels))];
  CoverageCurve curve;
  curve.levels = levels.levels;
  curve.coverage.resize(levels.levels.size());
  const double n = static_cast<double>(residuals.size());
  std::int64_t cumulative = 0;
  for (size_t k = 0; k < levels.levels.size(); ++k) {
    cumulative += first_holding[k];
    curve.coverage[k] = static_cast<double>(cumulative) / n;
  }
  return curve;
}

double MiscalibrationAreaFromBuckets(const std::int64_t* buckets, std::int64_t n,
                                     McaVariant variant) {
  const CoverageLevels& levels = LevelsOf(variant);
  const size_t count = levels.levels.size();
  double area = 0.0, previous = 0.0;
  std::int64_t cumulative = 0;
  for (size_t k = 0; k < count; ++k) {
    cumulative += buckets[k];
    const double d = static_cast<double>(cumulative) / static_cast<double>(n) - levels.levels[k];
    if (k > 0) area += MiscalibrationSegment(levels.levels[k] - levels.levels[k - 1], previous, d, variant);
    previous = d;
  }
  return area;
}

double MiscalibrationArea(const CoverageCurve& curve, McaVariant variant) {
  double area = 0.0;
  for (size_t k = 0; k + 1 < curve.levels.size(); ++k) {
    area += MiscalibrationSegment(curve.levels[k + 1] - curve.levels[k], curve.coverage[k] - curve.levels[k],
                        curve.coverage[k + 1] - curve.levels[k + 1], variant);
  }
  return area;
}

double StandardisedResidual(double gt, double mu, double v, bool yaw) {
  if (yaw) return math::WrapAngle(gt - mu) * std::sqrt(v);
  return (gt - mu) / std::sqrt(v);
}

namespace {

// Sorts `v` ascending. Values that are all non-negative and not NaN (sign bit
// clear, below +inf's bits or +inf) order as their bit patterns do, and a
// long run of them is radix-sorted on those bits (least significant digit
// first, 11-bit digits, a digit that every value shares skipped): the same
// array std::sort gives. Measured on chi-square(3) samples, KsChiSquare's
// whole time (the CDF at every value included): 300,000 values 37.1 ->
// 28.5 ms, 30,000 3.10 -> 2.23 ms, 20,000 2.04 -> 1.51 ms, 10,000 0.91 ms
// either way, 3,000 0.13 -> 0.14 ms; so shorter runs, and the others, go to
// std::sort. (The five-gamma sweep's classes are mostly shorter: no change
// there beyond noise.)
void SortAscending(std::vector<double>* v) {
  constexpr size_t kDigitBits = 11, kBuckets = size_t{1} << kDigitBits, kDigits = 6;
  const size_t n = v->size();
  // (Counts are 32-bit: longer runs go to std::sort too.)
  if (n < 16384 || n > UINT32_MAX) {
    std::sort(v->begin(), v->end());
    return;
  }
  std::vector<std::uint64_t> keys(n), other(n);
  constexpr std::uint64_t kInfinity = 0x7ff0000000000000ULL;
  std::vector<std::uint32_t> counts(kDigits * kBuckets, 0);
  for (size_t i = 0; i < n; ++i) {
    std::uint64_t bits;
    std::memcpy(&bits, &(*v)[i], sizeof bits);
    if (bits > kInfinity) {  // a negative value (sign bit) or a NaN
      std::sort(v->begin(), v->end());
      return;
    }
    keys[i] = bits;
    for (size_t d = 0; d < kDigits; ++d) ++counts[d * kBuckets + ((bits >> (d * kDigitBits)) & (kBuckets - 1))];
  }
  for (size_t d = 0; d < kDigits; ++d) {
    std::uint32_t* count = counts.data() + d * kBuckets;
    const size_t shift = d * kDigitBits;
    if (count[(keys[0] >> shift) & (kBuckets - 1)] == n) continue;  // one digit for all
    std::uint32_t offset = 0;
    for (size_t b = 0; b < kBuckets; ++b) {
      const std::uint32_t c = count[b];
      count[b] = offset;
      offset += c;
    }
    for (size_t i = 0; i < n; ++i) other[count[(keys[i] >> shift) & (kBuckets - 1)]++] = keys[i];
    keys.swap(other);
  }
  for (size_t i = 0; i < n; ++i) std::memcpy(&(*v)[i], &keys[i], sizeof(double));
}

}  // namespace

double KsChiSquare(std::span<const double> sample, double dof) {
  std::vector<double> sorted(sample.begin(), sample.end());
  SortAscending(&sorted);
  const double n = static_cast<double>(sorted.size());
  double d = 0.0;
  for (size_t i = 0; i < sorted.size(); ++i) {
    const double f = math::ChiSquareCdf(sorted[i], dof);
    d = std::max({d, static_cast<double>(i + 1) / n - f, f - static_cast<double>(i) / n});
  }
  return d;
}

}  // namespace calib
