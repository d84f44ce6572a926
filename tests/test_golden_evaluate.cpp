// `calib evaluate` end to end on h5py-written files, against the figures of
// the independent numpy / scipy reference (tests/golden/reference.py).
#include <catch2/catch.hpp>
#include <sstream>

#include "support.hpp"

using nlohmann::json;

namespace {

// Runs `calib evaluate` on a golden file with its settings and extra flags.
json RunEvaluate(const std::string& base, const json& settings, const std::filesystem::path& out,
                 const std::string& extra) {
  std::ostringstream grid;
  for (size_t k = 0; k < settings["thresholds"].size(); ++k) {
    grid << (k ? "," : "") << settings["thresholds"][k].dump();
  }
  const auto run = calib::test::RunCalib(
      "evaluate --data '" + base + ".h5' --part " + settings["part"].get<std::string>() +
      " --calib-fraction " + settings["calib_fraction"].dump() + " --thresholds " + grid.str() +
      " --json '" + out.string() + "' " + extra);
  INFO(run.output);
  REQUIRE(run.exit_status == 0);
  return calib::test::LoadJson(out);
}

void CheckMetrics(const json& actual, const json& expected, const std::string& where) {
  for (const auto& [name, value] : expected.items()) {
    INFO(where << " " << name << ": calib " << actual[name] << ", reference " << value);
    if (value.is_null()) {
      CHECK(actual[name].is_null());
    } else {
      REQUIRE(actual[name].is_number());
      CHECK(calib::test::Close(actual[name].get<double>(), value));
    }
  }
}

}  // namespace

TEST_CASE("evaluate reproduces the reference on every golden file", "[evaluate][golden][cli]") {
  const auto dir = calib::test::TempDir("golden_evaluate");
  for (const char* name : {"val_f32", "val_f64", "noreg", "calibrated", "sparse_classes"}) {
    DYNAMIC_SECTION(name) {
      const std::string base = std::string(CALIB_GOLDEN_DIR) + "/" + name;
      const json golden = calib::test::LoadJson(base + ".expected.json");
      const json& settings = golden["settings"];
      const json actual = RunEvaluate(base, settings, dir / (std::string(name) + ".json"), "");
      const json& expected = golden["expected"];
      CheckMetrics(actual["metrics"], expected["metrics"], "headline");
      REQUIRE(actual["per_threshold"].size() == expected["per_threshold"].size());
      for (size_t k = 0; k < expected["per_threshold"].size(); ++k) {
        const json& a = actual["per_threshold"][k];
        const json& e = expected["per_threshold"][k];
        const std::string where = "threshold " + e["threshold"].dump();
        CHECK(a["threshold"].get<double>() == e["threshold"].get<double>());
        CHECK(a["n_detections"] == e["n_detections"]);
        CHECK(a["n_true_positives"] == e["n_true_positives"]);
        CheckMetrics(a["metrics"], e["metrics"], where);
      }
      for (const auto& [cls, e] : expected["per_class"].items()) {
        const json& a = actual["per_class"][cls];
        CheckMetrics(a["metrics"], e["metrics"], cls);
        REQUIRE(a["per_threshold"].size() == e["per_threshold"].size());
        for (size_t k = 0; k < e["per_threshold"].size(); ++k) {
          const json& at = a["per_threshold"][k];
          const json& et = e["per_threshold"][k];
          CHECK(at["n_detections"] == et["n_detections"]);
          CHECK(at["n_true_positives"] == et["n_true_positives"]);
          CheckMetrics(at["metrics"], et["metrics"], cls + " at " + et["threshold"].dump());
        }
      }
    }
  }
}

TEST_CASE("the uncertainty-toolbox MCA variant reproduces the reference", "[evaluate][golden][cli]") {
  const auto dir = calib::test::TempDir("golden_evaluate_toolbox");
  for (const char* name : {"val_f32", "val_f64", "calibrated", "sparse_classes"}) {
    DYNAMIC_SECTION(name) {
      const std::string base = std::string(CALIB_GOLDEN_DIR) + "/" + name;
      const json golden = calib::test::LoadJson(base + ".expected.json");
      REQUIRE(golden.contains("expected_mca_toolbox"));
      const json actual = RunEvaluate(base, golden["settings"], dir / (std::string(name) + ".json"),
                                      "--mca-variant uncertainty-toolbox --no-curves");
      const json& expected = golden["expected_mca_toolbox"];
      CheckMetrics(actual["metrics"], expected["metrics"], "headline");
      for (size_t k = 0; k < expected["per_threshold"].size(); ++k) {
        CheckMetrics(actual["per_threshold"][k]["metrics"], expected["per_threshold"][k]["metrics"],
                     "threshold " + expected["per_threshold"][k]["threshold"].dump());
      }
      for (const auto& [cls, e] : expected["per_class"].items()) {
        CheckMetrics(actual["per_class"][cls]["metrics"], e["metrics"], cls);
      }
    }
  }
}
