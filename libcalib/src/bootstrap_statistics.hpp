// The per-frame sufficient statistics a bootstrap replicate sums (issue 29,
// item 4): every calibration figure of a class at a threshold is a function
// of sums over its detections, so a resample's figure is a function of the
// frames' sums weighted by how often each frame is drawn. Private to
// libcalib (bootstrap.cpp builds and sums them).
//
// The statistics are kept for a group of thresholds whose detections share
// their confidences and variances (the detector's own at every threshold of
// the grid, an artefact's at one threshold): a row's band is the number of
// the group's thresholds that select it, and a threshold's sums are those of
// the bands at and above its place, so one set of statistics serves the
// whole grid.
#pragma once

#include <cstdint>
#include <vector>

#include "calib/evaluate.hpp"
#include "calib/resamples.hpp"

namespace calib::bootstrap_detail {

// A sparse cells x frames table, cell by cell: entry e of cell c (start[c] <=
// e < start[c + 1]) holds frame[e]'s sums value[e * width .. + width - 1],
// frames ascending within a cell. Width 0: no values, an entry counts once
// (a frame with several rows in the cell has as many entries), so that its
// sum is additions only.
struct CellRuns {
  int width = 0;
  std::vector<std::int64_t> start;  // cells + 1
  std::vector<std::int32_t> frame;
  std::vector<double> value;
  std::int64_t cells() const { return static_cast<std::int64_t>(start.size()) - 1; }
};

struct ClassStatistics {
  // Cell (band - 1) * bins + bin: sum (s - y), sum (s - lq) of the bin's
  // rows. D-ECE = sum_b |sum_b (s - y)| / n, LaECE likewise.
  CellRuns bins;
  // Cell band - 1: count, sum |s - lq|, sum NLL, sum Brier of the rows.
  CellRuns totals;
  // Cell ((band - 1) * 7 + output) * levels + bucket, width 0: the true
  // positives whose |r| is first covered at that level (CoverageBucket):
  // the coverage counts.
  CellRuns coverage;
  // The true positives ordered by M^2 (ascending; ties by position): their
  // frame, band and chi-square(3) CDF at M^2. A resample's KS statistic is
  // read off this one order with its weights.
  std::vector<std::int32_t> ks_frame;
  std::vector<std::int32_t> ks_band;
  std::vector<double> ks_cdf;
  // Rows a block of that order: a resample's KS sums the weights block by
  // block, then walks only the blocks whose bounds reach its supremum.
  std::int64_t ks_block = 32;
  // Cell block * bands + band - 1, width 0: the block's rows of that band.
  CellRuns ks_blocks;
  // The CDF at each block's first and last row.
  std::vector<double> ks_first_cdf, ks_last_cdf;
};

struct GroupStatistics {
  int bands = 0;  // the group's thresholds
  bool classification = false, regression = false;
  int levels = 0;  // coverage levels of the MCA variant
  std::vector<ClassStatistics> classes;
};

// What the group's rows are measured with: the input's own confidences and
// variances, or an artefact's (EvaluationOverrides, of the group's single
// threshold).
GroupStatistics BuildGroupStatistics(const EvaluationInput& in, const FrameIndex& frames,
                                     const std::vector<double>& ascending_thresholds,
                                     const EvaluationOptions& options,
                                     const EvaluationOverrides& overrides);

}  // namespace calib::bootstrap_detail
