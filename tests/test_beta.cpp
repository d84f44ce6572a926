// Beta calibration (DESIGN section 6) against an independent reference:
// tests/golden/beta_reference.py fitted it by scipy on the same NLL and
// bounds on a small simulated split (the file below, made by `calib synth
// --samples 400 --no-shift --seed 11`), and wrote the class-averaged D-ECE
// and LaECE on the test part and the global parameters of each threshold to
// golden/data/beta_reference.json. Every route must land there.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "calib/definitions/maps.hpp"
#include "calib/io/artefact_json.hpp"
#include "support.hpp"

using namespace calib;
using nlohmann::json;

TEST_CASE("Beta: every route lands on scipy's fit, D-ECE and LaECE", "[fit][beta][golden]") {
  const json expected = test::LoadJson(std::string(CALIB_GOLDEN_DIR) + "/beta_reference.json");
  const auto dir = test::TempDir("beta_reference");
  REQUIRE(test::RunCalib("synth --out '" + dir.string() + "' --samples 400 --no-shift --seed 11")
              .exit_status == 0);
  const std::string data = (dir / "val.h5").string();
  for (const char* scope : {"global", "classwise"}) {
    for (const char* fitter : {"ceres", "de", "nlopt"}) {
      DYNAMIC_SECTION(scope << " by " << fitter) {
        const std::string artefact = (dir / (std::string(scope) + "-" + fitter + ".json")).string();
        const auto fit = test::RunCalib("fit --data '" + data + "' --task cls --method Beta --scope " +
                                        scope + " --fitter " + fitter + " --thresholds 0.1,0.3,0.5" +
                                        (std::string(fitter) == "nlopt" ? " --nlopt-maxeval 3000" : "") +
                                        " --seed 3 --quiet --out '" +
                                        artefact + "'");
        REQUIRE(fit.exit_status == 0);
        const Artefact a = io::ReadArtefact(artefact);
        const json& ref = expected[scope];
        REQUIRE(a.fits.size() == ref["per_threshold"].size());
        for (size_t k = 0; k < a.fits.size(); ++k) {
          const json& t = ref["per_threshold"][k];
          REQUIRE(a.fits[k].threshold == Approx(t["threshold"].get<double>()));
          const auto& p = std::get<ClassificationCalibrator>(a.fits[k].global).params;
          // The NLL is convex: the optimum is unique, and every route's NLL
          // reaches scipy's; the parameters agree to the optimisers' tolerance.
          // (Class-wise, the record holds the mean over the class fits instead.)
          if (std::string(scope) == "global")
            CHECK(a.fits[k].fit.objective_value ==
                  Approx(t["global_nll"].get<double>()).epsilon(1e-7));
          for (size_t j = 0; j < 3; ++j)
            CHECK(p[j] == Approx(t["global_params"][j].get<double>()).margin(2e-3));
        }
        const auto eval = test::RunCalib("evaluate --data '" + data + "' --part test --artefact '" +
                                         artefact + "' --no-curves --json -");
        REQUIRE(eval.exit_status == 0);
        const json metrics = json::parse(eval.output)["metrics"];
        CHECK(metrics["dece"].get<double>() == Approx(ref["dece"].get<double>()).margin(1e-3));
        CHECK(metrics["laece"].get<double>() == Approx(ref["laece"].get<double>()).margin(1e-3));
      }
    }
  }
}

TEST_CASE("Beta: the identity and the formula", "[calibrators][beta]") {
  ClassificationCalibrator c;
  c.method = ClsMethod::kBeta;
  c.params = {1.0, 1.0, 0.0};  // a = b = 1, c = 0: sigmoid(ln(p / (1 - p))) = p
  for (double l : {-5.0, -0.5, 0.0, 2.0}) CHECK(c.Apply(l, 0.0) == Approx(maps::Sigmoid(l)).epsilon(1e-12));
  // a = 2, b = 0.5, c = 0.3 at l = 1: p = 0.7310585786300049,
  // 2 ln p - 0.5 ln(1 - p) + 0.3 = -0.626523 + 0.656630 + 0.3 = 0.330107 (by hand).
  c.params = {2.0, 0.5, 0.3};
  const double p = 1.0 / (1.0 + std::exp(-1.0));
  const double m = 2.0 * std::log(p) - 0.5 * std::log(1.0 - p) + 0.3;
  CHECK(m == Approx(0.3301075).epsilon(1e-6));
  CHECK(c.Apply(1.0, 0.0) == Approx(1.0 / (1.0 + std::exp(-m))).epsilon(1e-12));
  // p is clipped to [1e-6, 1 - 1e-6]: at l = -40, ln p = ln 1e-6.
  const double low = 2.0 * std::log(1e-6) - 0.5 * std::log1p(-1e-6) + 0.3;
  CHECK(c.Apply(-40.0, 0.0) == Approx(1.0 / (1.0 + std::exp(-low))).epsilon(1e-12));
}
