#include "calib/split.hpp"

#include <algorithm>
#include <optional>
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

namespace {

// The first sample id of the test part: the calibration part is the
// floor(fraction x S) smallest of the S distinct ids. nullopt when every
// sample is a calibration sample.
std::optional<std::int64_t> TestBoundary(const Int64Array& sample, double fraction) {
  const Eigen::Index n = sample.size();
  const auto calib_samples = [&](size_t distinct) {
    return static_cast<size_t>(std::floor(fraction * static_cast<double>(distinct)));
  };
  const std::int64_t* begin = sample.data();
  if (std::is_sorted(begin, begin + n)) {
    // Files hold their detections in sample order as a rule: two passes
    // over the ids, no copy.
    size_t distinct = 0;
    for (Eigen::Index i = 0; i < n; ++i) distinct += (i == 0 || sample(i) != sample(i - 1));
    const size_t num_calib = calib_samples(distinct);
    if (num_calib >= distinct) return std::nullopt;
    size_t seen = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
      if (i == 0 || sample(i) != sample(i - 1)) {
        if (seen == num_calib) return sample(i);
        ++seen;
      }
    }
    return std::nullopt;  // not reached: num_calib < distinct
  }
  std::vector<std::int64_t> distinct(begin, begin + n);
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  const size_t num_calib = calib_samples(distinct.size());
  if (num_calib >= distinct.size()) return std::nullopt;
  return distinct[num_calib];
}

}  // namespace

std::vector<Eigen::Index> SelectPart(const Int64Array& sample, Part part, double fraction) {
  std::vector<Eigen::Index> rows;
  const Eigen::Index n = sample.size();
  if (part == Part::kAll) {
    rows.resize(static_cast<size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) rows[static_cast<size_t>(i)] = i;
    return rows;
  }
  // Samples below the boundary form the calibration part.
  const std::optional<std::int64_t> boundary = TestBoundary(sample, fraction);
  const auto in_part = [&](Eigen::Index i) {
    const bool in_calib = !boundary || sample(i) < *boundary;
    return in_calib == (part == Part::kCalib);
  };
  // Counted first, so that the rows are written once into their final place.
  size_t count = 0;
  for (Eigen::Index i = 0; i < n; ++i) count += in_part(i);
  rows.reserve(count);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (in_part(i)) rows.push_back(i);
  }
  return rows;
}

PartSampleCounts CountPartSamples(const Int64Array& sample, double fraction) {
  std::vector<std::int64_t> distinct(sample.data(), sample.data() + sample.size());
  std::sort(distinct.begin(), distinct.end());
  PartSampleCounts c;
  c.samples = static_cast<size_t>(std::unique(distinct.begin(), distinct.end()) - distinct.begin());
  c.calib_samples = static_cast<size_t>(std::floor(fraction * static_cast<double>(c.samples)));
  return c;
}

std::vector<Eigen::Index> SelectPartByValue(const Int64Array& values, const Int64Array& sample, Part part,
                                            double fraction) {
  std::vector<Eigen::Index> rows;
  const std::optional<std::int64_t> boundary =
      part == Part::kAll ? std::nullopt : TestBoundary(sample, fraction);
  for (Eigen::Index i = 0; i < values.size(); ++i) {
    const bool in_calib = !boundary || values(i) < *boundary;
    if (part == Part::kAll || in_calib == (part == Part::kCalib)) rows.push_back(i);
  }
  return rows;
}

}  // namespace calib
