// Calibration metrics of DESIGN section 5 on one slice of detections. These
// functions return fractions (0.031, not 3.1); the evaluation layer reports
// percentages. Inputs are contiguous arrays of equal length.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

namespace calib {

// Per-bin data of a reliability diagram; empty bins hold NaN means.
struct ReliabilityBins {
  std::vector<std::int64_t> count;
  std::vector<double> mean_confidence;
  std::vector<double> precision;  // mean of matched
  std::vector<double> mean_lq;    // mean localisation quality
};

struct ClassificationOptions {
  // Equal-width bins on [0, 1]; the paper uses 25 for D-ECE and LaECE.
  int bins = 25;
  // Localisation threshold tau (metres): lq = 1 - min(d, tau) / tau.
  double tau = 2.0;
  // NLL and Brier clip confidences to [clip, 1 - clip] so that a confident
  // mistake costs a finite amount.
  double clip = 1e-6;
};

struct ClassificationMetrics {
  double dece = 0, laece = 0, laace = 0, nll = 0, brier = 0;
  ReliabilityBins reliability;
};

// Localisation quality of one detection: 1 - min(d, tau) / tau for a true
// positive, 0 for a false positive.
double LocalisationQuality(bool matched, double center_dist, double tau);

// D-ECE, LaECE, LaACE, NLL and Brier of confidences `s` against `matched`.
// `center_dist` is read only where matched. Requires n >= 1.
ClassificationMetrics ComputeClassificationMetrics(std::span<const double> s,
                                                   std::span<const std::uint8_t> matched,
                                                   std::span<const double> center_dist,
                                                   const ClassificationOptions& options);

enum class McaVariant {
  // DESIGN: levels k/100, k = 0..100; trapezoid integral of |c_k - p_k|.
  kDesign,
  // uncertainty-toolbox's miscalibration_area: 100 levels linspace(0, 1, 100),
  // exact area between the piecewise-linear curve and the diagonal, with
  // crossings split at the intersection.
  kUncertaintyToolbox,
};

// Empirical coverage of centred normal intervals at the variant's nominal
// levels: coverage[k] = fraction of |r| <= Phi^-1(0.5 + level[k] / 2).
struct CoverageCurve {
  std::vector<double> levels;
  std::vector<double> coverage;
};

// The nominal levels of a variant and their interval half-widths
// Phi^-1(0.5 + p / 2) (0 at p = 0, +inf at p = 1).
struct CoverageLevels {
  std::vector<double> levels;
  std::vector<double> half_widths;
  // bucket_at[j] is the first level holding |r| = j * kBucketStep: a lower
  // bound of the bucket of every |r| in [j, j + 1) steps, since buckets grow
  // with |r|. Filled by LevelsOf.
  static constexpr double kBucketStep = 1.0 / 512;
  static constexpr int kBucketTable = 4 * 512;  // |r| up to 4
  std::vector<int> bucket_at;
  // The most level boundaries one table cell spans (1 for both variants'
  // levels: the narrowest level interval is wider than a cell), so that
  // settling a bucket takes that many branch-free steps. Filled by LevelsOf.
  int max_steps = 0;
  // A finer table for the MCA objective's hot loop, indexed by CoverageCell:
  // cell_bucket[c] is the bucket of every |r| of cell c, or kMixedCell when
  // the cell holds a level boundary (about one cell in 480 over the levels'
  // range), whose rows CoverageBucket settles. Filled by LevelsOf.
  static constexpr double kCellsPerUnit = 16384;
  static constexpr std::int64_t kCells = 4 * 16384;  // cells of [0, 4); kCells: [4, +inf]
  static constexpr std::uint8_t kMixedCell = 255;
  std::vector<std::uint8_t> cell_bucket;  // kCells + 2 entries
};
const CoverageLevels& LevelsOf(McaVariant variant);

// The cell of |r| in CoverageLevels::cell_bucket: floor(|r| kCellsPerUnit) on
// [0, 4), kCells on [4, +inf], kCells + 1 otherwise: NaN, which
// CoverageBucket settles (a negative value, outside CoverageBucket's domain,
// gets that cell too). The SIMD passes compute the same index (the
// scaling by a power of two is exact, so a cell is exactly
// [c / kCellsPerUnit, (c + 1) / kCellsPerUnit)).
inline std::int64_t CoverageCell(double abs_r) {
  const double scaled = abs_r * CoverageLevels::kCellsPerUnit;
  if (scaled >= 0.0 && scaled < static_cast<double>(CoverageLevels::kCells))
    return static_cast<std::int64_t>(scaled);
  return scaled >= static_cast<double>(CoverageLevels::kCells) ? CoverageLevels::kCells
                                                                : CoverageLevels::kCells + 1;
}

// Index of the first level whose interval holds a residual of absolute value
// `abs_r` (|r| <= half_widths[k]): a table lookup gives a lower bound, and
// max_steps comparisons with the half-widths settle it without a branch, so
// it equals the per-level definition (the last half-width is +inf: k stops
// there; NaN stays at the lower bound, as before).
inline int CoverageBucket(double abs_r, const CoverageLevels& levels) {
  const double* q = levels.half_widths.data();
  const double cell = abs_r / CoverageLevels::kBucketStep;
  int k = cell < CoverageLevels::kBucketTable ? levels.bucket_at[static_cast<size_t>(cell)]
                                              : levels.bucket_at.back();
  for (int step = 0; step < levels.max_steps; ++step) k += abs_r > q[k] ? 1 : 0;
  return k;
}

// CoverageBucket(abs_r, levels) given abs_r's cell (CoverageCell): the
// cell's bucket when it holds no boundary, else the comparisons.
inline int CoverageBucketInCell(double abs_r, std::int64_t cell, const CoverageLevels& levels) {
  const std::uint8_t bucket = levels.cell_bucket[static_cast<std::size_t>(cell)];
  return bucket != CoverageLevels::kMixedCell ? bucket : CoverageBucket(abs_r, levels);
}

// Area between the coverage curve and the diagonal over one segment of
// width h whose ends lie d0 and d1 off it: the trapezoid of |d|, or, for the
// toolbox variant where the curve crosses the diagonal, the two triangles.
inline double MiscalibrationSegment(double h, double d0, double d1, McaVariant variant) {
  if (variant == McaVariant::kDesign || d0 * d1 >= 0.0) return 0.5 * h * (std::abs(d0) + std::abs(d1));
  return 0.5 * h * (d0 * d0 + d1 * d1) / (std::abs(d0) + std::abs(d1));
}

// Miscalibration area from per-bucket counts (bucket k: residuals first
// covered at level k) of n residuals: the cumulative counts are the coverage.
double MiscalibrationAreaFromBuckets(const std::int64_t* buckets, std::int64_t n,
                                     McaVariant variant);

// Coverage curve of standardised residuals in O(n + levels): each residual is
// placed in the first level whose interval holds it, found from its normal
// CDF and confirmed against the exact half-widths, then counts accumulate.
// Requires n >= 1.
CoverageCurve ComputeCoverage(std::span<const double> residuals, McaVariant variant);

// Miscalibration area of a coverage curve under the variant's integration rule.
double MiscalibrationArea(const CoverageCurve& curve, McaVariant variant);

// Standardised residual (gt - mu) / sqrt(v); for yaw the residual is wrapped
// to [-pi, pi) and v is the concentration kappa, so sigma^2 = 1 / kappa.
double StandardisedResidual(double gt, double mu, double v, bool yaw);

// One-sample Kolmogorov-Smirnov statistic sup |F_n - F| of `sample` against
// the chi-square CDF with `dof` degrees of freedom. Requires n >= 1.
double KsChiSquare(std::span<const double> sample, double dof);

}  // namespace calib
