// The artefacts of shared/repro/artefact (copied into tests/hostile/artefact):
// each is refused when read, by every command and by the runtime, with exit
// status 3 and a message naming the file and the member.
#include <catch2/catch.hpp>

#include <filesystem>
#include <string>

#include "calib/error.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/runtime.hpp"
#include "support.hpp"

using namespace calib;
namespace fs = std::filesystem;

namespace {

const fs::path kHostile = fs::path(CALIB_GOLDEN_DIR).parent_path().parent_path() / "hostile" / "artefact";

struct Case {
  const char* file;
  const char* member;  // what the message must name
};
const Case kCases[] = {
    {"number_overflow.json", "not valid JSON"},
    {"dats_nan.json", "fits[0].density_pooled"},
    {"regdats_nan.json", "fits[0].density_pooled"},
    {"regts_inf.json", "fits[0].global.params.x.T: is 4.9406564584124654e-324, outside the bounds [0.01, 100]"},
    {"regdats_s_negative.json", "fits[0].global.params.x.s: is -1, outside the bounds [0.01, 100] of s of DA-TS"},
};

}  // namespace

TEST_CASE("hostile artefacts: the reader refuses each, naming the file and the member",
          "[artefact][reject][hostile]") {
  for (const Case& c : kCases) {
    const fs::path path = kHostile / c.file;
    INFO(path);
    REQUIRE(fs::exists(path));
    try {
      io::ReadArtefact(path);
      FAIL("accepted");
    } catch (const Error& e) {
      CHECK(e.code() == ErrorCode::kInvalidData);
      const std::string what = e.what();
      CHECK(what.find(path.string()) != std::string::npos);
      CHECK(what.find(c.member) != std::string::npos);
    }
  }
}

TEST_CASE("hostile artefacts: the runtime refuses each with a LoadError", "[runtime][hostile]") {
  for (const Case& c : kCases) {
    const std::string path = (kHostile / c.file).string();
    INFO(path);
    const bool regression = std::string(c.file).rfind("reg", 0) == 0;
    if (regression) {
      CHECK_THROWS_AS(runtime::VarianceCalibrator::FromFile(path, {0.3}), runtime::LoadError);
    } else {
      CHECK_THROWS_AS(runtime::ConfidenceCalibrator::FromFile(path, {0.3}), runtime::LoadError);
    }
  }
}

TEST_CASE("hostile artefacts: evaluate, apply and export exit 3 and write nothing",
          "[cli][hostile]") {
  const fs::path dir = test::TempDir("hostile_artefacts");
  REQUIRE(test::RunCalib("synth --out " + dir.string() + " --samples 150 --no-shift --seed 5")
              .exit_status == 0);
  const std::string data = (dir / "val.h5").string();
  for (const Case& c : kCases) {
    const std::string artefact = (kHostile / c.file).string();
    INFO(artefact);
    const fs::path out = dir / (std::string(c.file) + ".h5");
    const auto apply = test::RunCalib("apply --data " + data + " --artefact " + artefact +
                                      " --threshold 0.3 --out " + out.string());
    CHECK(apply.exit_status == 3);
    CHECK(apply.output.find(artefact) != std::string::npos);
    CHECK_FALSE(fs::exists(out));
    const auto evaluate = test::RunCalib("evaluate --data " + data + " --artefact " + artefact +
                                         " --thresholds 0.3 --json -");
    CHECK(evaluate.exit_status == 3);
    const auto exported = test::RunCalib("export --artefact " + artefact +
                                         " --format json --threshold 0.3 --out " +
                                         (dir / "x.json").string());
    CHECK(exported.exit_status == 3);
  }
}
