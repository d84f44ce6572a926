// The sequential calibration/test split of DESIGN section 4.
#pragma once

#include <string_view>
#include <vector>

#include "calib/detections.hpp"

namespace calib {

enum class Part { kCalib, kTest, kAll };

// "calib", "test", "all" (the CLI's ParsePart, apps/options/flag_text.hpp,
// reads them).
std::string_view PartName(Part part);

// Rows (in file order) of `part`: of the S distinct sample values in
// ascending order, the first floor(fraction * S) are the calibration part and
// the rest the test part. floor is taken of the double product, exactly as
// numpy would compute it.
std::vector<Eigen::Index> SelectPart(const Int64Array& sample, Part part, double fraction);

// S, the number of distinct sample values, and floor(fraction * S), the
// calibration part's share of them.
struct PartSampleCounts {
  size_t samples = 0;
  size_t calib_samples = 0;
};
PartSampleCounts CountPartSamples(const Int64Array& sample, double fraction);
// The rows of `values` (the sample values of other rows of the same split,
// such as its ground truth) that fall in the part `sample`'s split defines:
// below the test part's first sample value for the calibration part, at or
// above it for the test part, every row for all.
std::vector<Eigen::Index> SelectPartByValue(const Int64Array& values, const Int64Array& sample, Part part,
                                            double fraction);

}  // namespace calib
