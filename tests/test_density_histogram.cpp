// calib report's density histogram (the paper's density figure, per
// corruption and severity): the counts per bin equal numpy.histogram's on a
// file whose densities sit on and beside every bin edge
// (tests/golden/density_histogram/make_density_histogram.py made both).
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "calib/io/detections_file.hpp"
#include "report/density_histogram.hpp"
#include "support.hpp"

using namespace calib;

TEST_CASE("density histogram: numpy.histogram's counts, edges included", "[report][density]") {
  const std::string dir = std::string(CALIB_GOLDEN_DIR) + "/../density_histogram";
  const Detections d = io::ReadDetections(dir + "/dets.h5");
  const nlohmann::json expected = test::LoadJson(dir + "/expected.json");
  REQUIRE(expected.at("bins").get<int>() == report::kDensityBins);
  const std::vector<Eigen::Index> rows = test::AllRows(d);
  for (const auto& [threshold, counts] : expected.at("counts").items()) {
    INFO("threshold " << threshold);
    const std::vector<double> got = report::DensityCounts(d, rows, std::stod(threshold));
    REQUIRE(got.size() == counts.size());
    for (size_t b = 0; b < got.size(); ++b) CHECK(got[b] == counts[b].get<double>());
  }
  // Only the rows given are counted.
  const std::vector<double> first = report::DensityCounts(d, {0, 1}, 0.0);  // densities 0 and 1
  CHECK(first.front() == 1);
  CHECK(first.back() == 1);
}
