// Threshold grids and the sequential split (DESIGN sections 4 and 9).
#include <catch2/catch.hpp>

#include "calib/error.hpp"
#include "calib/grid.hpp"
#include "calib/split.hpp"
#include "options/flag_text.hpp"

using namespace calib;

TEST_CASE("grids parse as single values, lists and ranges", "[grid]") {
  CHECK(ParseThresholdGrid("0.3", "--thresholds") == std::vector<double>{0.3});
  CHECK(ParseThresholdGrid("0.1,0.3", "--thresholds") == std::vector<double>{0.1, 0.3});
  const auto range = ParseThresholdGrid("0.05:0.60:0.05", "--thresholds");
  // The same doubles as the decimal literals, 0.60 included.
  const std::vector<double> literal = {0.05, 0.1, 0.15, 0.2, 0.25, 0.3,
                                       0.35, 0.4, 0.45, 0.5, 0.55, 0.6};
  CHECK(range == literal);
  CHECK(DefaultThresholds() == literal);
}

TEST_CASE("bad grids are usage errors naming the flag", "[grid]") {
  for (const char* bad : {"", "abc", "0.1,,0.2", "0.5:0.1:0.1", "0.1:0.5:0", "0.1:0.5", "1.5",
                          "-0.1", "nan"}) {
    try {
      ParseThresholdGrid(bad, "--thresholds");
      FAIL("accepted '" << bad << "'");
    } catch (const Error& e) {
      CHECK(e.code() == ErrorCode::kUsage);
      CHECK(std::string(e.what()).find("--thresholds") != std::string::npos);
    }
  }
}

TEST_CASE("the split takes the first floor(f * S) distinct samples", "[split]") {
  // Samples out of order, repeated and non-contiguous: distinct values are
  // 2, 5, 7, 9, 30 (S = 5); f = 0.4 gives the first 2 (2 and 5).
  Int64Array sample(8);
  sample << 9, 2, 5, 30, 2, 7, 5, 9;
  CHECK(SelectPart(sample, Part::kCalib, 0.4) == std::vector<Eigen::Index>{1, 2, 4, 6});
  CHECK(SelectPart(sample, Part::kTest, 0.4) == std::vector<Eigen::Index>{0, 3, 5, 7});
  CHECK(SelectPart(sample, Part::kAll, 0.4).size() == 8);
  // floor(0.5 * 5) = 2 as well; f = 0.6 gives 3 (2, 5, 7).
  CHECK(SelectPart(sample, Part::kCalib, 0.5).size() == 4);
  CHECK(SelectPart(sample, Part::kCalib, 0.6) == std::vector<Eigen::Index>{1, 2, 4, 5, 6});
  CHECK(SelectPart(sample, Part::kTest, 1.0).empty());
  CHECK(SelectPart(sample, Part::kCalib, 0.0).empty());
}

TEST_CASE("the split of ids in sample order is the same rule without a sort", "[split]") {
  // The ids above in order: 2, 2, 5, 5, 7, 9, 9, 30 (S = 5).
  Int64Array sample(8);
  sample << 2, 2, 5, 5, 7, 9, 9, 30;
  CHECK(SelectPart(sample, Part::kCalib, 0.4) == std::vector<Eigen::Index>{0, 1, 2, 3});
  CHECK(SelectPart(sample, Part::kTest, 0.4) == std::vector<Eigen::Index>{4, 5, 6, 7});
  CHECK(SelectPart(sample, Part::kCalib, 0.6) == std::vector<Eigen::Index>{0, 1, 2, 3, 4});
  CHECK(SelectPart(sample, Part::kCalib, 0.99) == std::vector<Eigen::Index>{0, 1, 2, 3, 4, 5, 6});
  CHECK(SelectPart(sample, Part::kCalib, 1.0).size() == 8);
  CHECK(SelectPart(sample, Part::kTest, 1.0).empty());
  CHECK(SelectPart(sample, Part::kCalib, 0.0).empty());
  CHECK(SelectPart(sample, Part::kTest, 0.0).size() == 8);
  CHECK(SelectPart(Int64Array(0), Part::kCalib, 0.5).empty());
}

TEST_CASE("floor is taken of the double product, as numpy does", "[split]") {
  // 0.29 * 100 is 28.999999999999996 in double: 28 samples, not 29.
  Int64Array sample(100);
  for (int i = 0; i < 100; ++i) sample(i) = i;
  CHECK(SelectPart(sample, Part::kCalib, 0.29).size() == 28);
}

TEST_CASE("parts parse by name", "[split]") {
  CHECK(ParsePart("test", "--part") == Part::kTest);
  CHECK_THROWS_AS(ParsePart("val", "--part"), Error);
}
