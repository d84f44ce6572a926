// The frame bootstrap on the terminal: each headline figure with its
// percentile interval, and the paired comparisons with their verdicts.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "calib/bootstrap_intervals.hpp"
#include "calib/io/bootstrap_json.hpp"

namespace calib::app {

// One column an evaluation (labels[k], points[k], intervals[k]), one row a
// metric: "7.263 [6.912, 7.601]", "-" where the figure is absent, "[-]"
// after it where a resample leaves it undefined.
void PrintIntervalTable(std::ostream& out, const std::vector<std::string>& labels,
                        const std::vector<const Evaluation*>& points,
                        const std::vector<EvaluationIntervals>& intervals, const io::BootstrapRecord& record);

// a - b, its interval, the share of resamples in which a is lower, and the
// verdict: better or worse only where the interval excludes 0.
void PrintPairedComparisons(std::ostream& out, const std::vector<PairedComparison>& comparisons,
                            const std::vector<std::string>& labels, double confidence);

}  // namespace calib::app
