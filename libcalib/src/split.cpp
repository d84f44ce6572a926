#include "calib/split.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "calib/error.hpp"

namespace calib {

std::string_view PartName(Part part) {
  switch (part) {
    case Part::kCalib: return "calib";
    case Part::kTest: return "test";
    case Part::kAll: return "all";
  }
  return "all";
}

std::vector<Eigen::Index> SelectPart(const Int64Array& sample, Part part, double fraction) {
  std::vector<Eigen::Index> rows;
  const Eigen::Index n = sample.size();
  if (part == Part::kAll) {
    rows.resize(static_cast<size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) rows[static_cast<size_t>(i)] = i;
    return rows;
  }
  std::vector<std::int64_t> distinct(sample.data(), sample.data() + n);
  // Files hold their detections in sample order as a rule: then no sort.
  if (!std::is_sorted(distinct.begin(), distinct.end())) std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  const auto num_calib = static_cast<size_t>(
      std::floor(fraction * static_cast<double>(distinct.size())));
  // Samples below `boundary` form the calibration part.
  const bool all_calib = num_calib >= distinct.size();
  const std::int64_t boundary = all_calib ? 0 : distinct[num_calib];
  for (Eigen::Index i = 0; i < n; ++i) {
    const bool in_calib = all_calib || sample(i) < boundary;
    if (in_calib == (part == Part::kCalib)) rows.push_back(i);
  }
  return rows;
}

}  // namespace calib
