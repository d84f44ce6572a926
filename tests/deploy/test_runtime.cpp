// calib/runtime.hpp on small artefacts written here, against values worked
// out by hand (the Python expressions in the comments), and its load errors.
// Built as C++17, the standard the runtime promises.
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>

#include "calib/runtime.hpp"

namespace {

using calib::runtime::ConfidenceCalibrator;
using calib::runtime::DensityInput;
using calib::runtime::LoadError;
using calib::runtime::LoadOptions;
using calib::runtime::VarianceCalibrator;
using nlohmann::json;

bool Near(double actual, double expected) { return std::fabs(actual - expected) <= 1e-12; }

// A classification artefact of classes a and b with one fit at `threshold`.
json Artefact(const std::string& method, const std::string& scope, json fit,
              const std::string& task = "classification", double gamma = 0.2) {
  return {{"schema", "calib.artefact"},
          {"schema_version", 1},
          {"task", task},
          {"method", method},
          {"scope", scope},
          {"gamma", gamma},
          {"class_names", {"a", "b"}},
          {"fits", json::array({fit})}};
}

json Fit(double threshold, json global, json classes = json::object()) {
  return {{"threshold", threshold},
          {"global", std::move(global)},
          {"classes", std::move(classes)},
          {"fit", {{"fitter", "de"}, {"objective", "nll"}}}};
}

std::string LoadMessage(const json& doc) {
  try {
    ConfidenceCalibrator::FromJson(doc, {}, "test.json");
  } catch (const LoadError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("runtime: TS global divides the logit by T for every class") {
  const auto c = ConfidenceCalibrator::FromJson(
      Artefact("TS", "global", Fit(0.3, {{"params", {{"T", 2.0}}}})));
  CHECK(Near(c.Calibrate(1.0, 0), 0.6224593312018546));    // 1/(1+exp(-0.5))
  CHECK(Near(c.Calibrate(-3.0, 1), 0.18242552380635635));  // 1/(1+exp(1.5))
  CHECK(std::isnan(c.Calibrate(1.0, 2)));
  CHECK(std::isnan(c.Calibrate(1.0, -1)));
  CHECK(c.density_input() == DensityInput::kIgnored);
  CHECK(c.threshold() == 0.3);
  CHECK(c.LabelOf("b") == 1);
  CHECK(c.LabelOf("c") == -1);
  CHECK(std::string(c.method_name()) == "TS");
}

TEST_CASE("runtime: PS class-wise uses each class's own a and b") {
  const json classes = {{"a", {{"params", {{"a", 2.0}, {"b", -1.0}}}, {"fallback", nullptr}}},
                        {"b", {{"params", {{"a", 0.5}, {"b", 0.5}}}, {"fallback", nullptr}}}};
  const auto c = ConfidenceCalibrator::FromJson(
      Artefact("PS", "classwise", Fit(0.3, {{"params", {{"a", 1.0}, {"b", 0.0}}}}, classes)));
  CHECK(c.classwise());
  CHECK(Near(c.Calibrate(1.0, 0), 0.7310585786300049));  // sigmoid(2*1-1)
  CHECK(Near(c.Calibrate(2.0, 1), 0.8175744761936437));  // sigmoid(0.5*2+0.5)
}

TEST_CASE("runtime: DA-TS standardises raw density per class, pooled statistics included") {
  json fit = Fit(0.3, {{"params", {{"T", 1.5}, {"s_T", 0.5}}}});
  fit["density_source"] = "density";
  fit["density"] = {{"a", {{"mu", 0.5}, {"sigma", 0.1}}},
                    {"b", {{"mu", 0.4}, {"sigma", 0.2}, {"pooled", true}}}};
  fit["density_pooled"] = {{"mu", 0.4}, {"sigma", 0.2}};
  const auto c = ConfidenceCalibrator::FromJson(Artefact("DA-TS", "global", fit));
  CHECK(c.density_input() == DensityInput::kRaw);
  // z = (0.7-0.5)/0.1; sigmoid(3/(1.5*(1+0.2*tanh(0.5*z))))
  CHECK(Near(c.Calibrate(3.0, 0, 0.7), 0.8501312390613166));
  // z = (0.1-0.4)/0.2
  CHECK(Near(c.Calibrate(3.0, 1, 0.1), 0.9081313280574107));
  CHECK(std::isnan(c.Calibrate(3.0, 0, std::nan(""))));
}

TEST_CASE("runtime: a class marked pooled uses density_pooled, whatever its own entry holds") {
  json fit = Fit(0.3, {{"params", {{"T", 1.5}, {"s_T", 0.5}}}});
  fit["density_source"] = "density";
  fit["density"] = {{"a", {{"mu", 0.5}, {"sigma", 0.1}}},
                    {"b", {{"mu", 0.9}, {"sigma", 0.9}, {"pooled", true}}}};
  fit["density_pooled"] = {{"mu", 0.4}, {"sigma", 0.2}};
  const auto c = ConfidenceCalibrator::FromJson(Artefact("DA-TS", "global", fit));
  CHECK(Near(c.Calibrate(3.0, 1, 0.1), 0.9081313280574107));  // z = (0.1-0.4)/0.2, as above
  fit["density"]["b"] = {{"pooled", true}};  // no statistics of its own at all
  const auto d = ConfidenceCalibrator::FromJson(Artefact("DA-TS", "global", fit));
  CHECK(Near(d.Calibrate(3.0, 1, 0.1), 0.9081313280574107));
}

TEST_CASE("runtime: every fit is checked, not only the one loaded") {
  json doc = Artefact("TS", "global", Fit(0.1, {{"params", {{"T", -2.0}}}}));
  doc["fits"].push_back(Fit(0.3, {{"params", {{"T", 4.0}}}}));
  LoadOptions at;
  at.threshold = 0.3;
  CHECK_THROWS_WITH(ConfidenceCalibrator::FromJson(doc, at, "a.json"),
                    "a.json: fits[0].global.params.T: must be > 0 (T of TS)");
  doc["fits"][0] = Fit(0.3, {{"params", {{"T", 2.0}}}});
  CHECK_THROWS_WITH(ConfidenceCalibrator::FromJson(doc, at, "a.json"),
                    "a.json: fits[1].threshold: repeats an earlier threshold");
  // Class-wise: the global set must be there and valid too.
  const json classes = {{"a", {{"params", {{"T", 2.0}}}}}, {"b", {{"params", {{"T", 3.0}}}}}};
  json cw = Artefact("TS", "classwise", Fit(0.3, {{"params", {{"T", 0.0}}}}, classes));
  CHECK_THROWS_WITH(ConfidenceCalibrator::FromJson(cw, {}, "a.json"),
                    "a.json: fits[0].global.params.T: must be > 0 (T of TS)");
  cw["fits"][0].erase("global");
  CHECK_THROWS_WITH(ConfidenceCalibrator::FromJson(cw, {}, "a.json"), "a.json: fits[0]: missing 'global'");
}

TEST_CASE("runtime: extreme thresholds still give a LoadError with the grid") {
  json doc = Artefact("TS", "global", Fit(1e-310, {{"params", {{"T", 2.0}}}}));
  doc["fits"].push_back(Fit(1.0, {{"params", {{"T", 2.0}}}}));
  LoadOptions at;
  at.threshold = 1e-320;
  at.threshold_tolerance = 0.0;
  CHECK_THROWS_AS(ConfidenceCalibrator::FromJson(doc, at, "a.json"), LoadError);
  CHECK_THROWS_WITH(ConfidenceCalibrator::FromJson(doc, at, "a.json"),
                    "a.json: fits: has no fit at threshold 1e-320; its grid is 1e-310,1");
  // A grid threshold outside [0, 1] is refused whatever threshold is asked for.
  doc["fits"].push_back(Fit(1.7976931348623157e308, {{"params", {{"T", 2.0}}}}));
  at.threshold = 1.0;
  CHECK_THROWS_WITH(ConfidenceCalibrator::FromJson(doc, at, "a.json"),
                    "a.json: fits[2].threshold: must lie in [0, 1]: thresholds select on sigmoid(logit)");
}

TEST_CASE("runtime: density_source z_dens takes the density argument as z") {
  json fit = Fit(0.3, {{"params", {{"T", 1.5}, {"s_T", 0.5}}}});
  fit["density_source"] = "z_dens";
  const auto c = ConfidenceCalibrator::FromJson(Artefact("DA-TS", "global", fit));
  CHECK(c.density_input() == DensityInput::kStandardised);
  // sigmoid(-2/(1.5*(1+0.2*tanh(-0.5))))
  CHECK(Near(c.Calibrate(-2.0, 1, -1.0), 0.18707733732095122));

  json daps = Fit(0.3, {{"params", {{"a", 1.2}, {"b", -0.3}, {"s_a", 0.4}, {"s_b", -0.8}}}});
  daps["density_source"] = "z_dens";
  const auto d = ConfidenceCalibrator::FromJson(Artefact("DA-PS", "global", daps));
  // sigmoid(1.2*1.1*phi(0.4*1.5) - 0.3*phi(-0.8*1.5)), phi(x) = 1 + 0.2 tanh(x)
  CHECK(Near(d.Calibrate(1.1, 0, 1.5), 0.770617347348064));
}

TEST_CASE("runtime: IR interpolates between knots and clips outside them") {
  const json iso = {{"params", json::object()},
                    {"isotonic", {{"x", {0.2, 0.6}}, {"y", {0.1, 0.5}}}}};
  const auto c = ConfidenceCalibrator::FromJson(Artefact("IR", "global", Fit(0.3, iso)));
  CHECK(Near(c.Calibrate(std::log(0.4 / 0.6), 0), 0.3));  // halfway: 0.1 + 0.5*(0.5-0.1)
  CHECK(c.Calibrate(-5.0, 1) == 0.1);
  CHECK(c.Calibrate(5.0, 1) == 0.5);
  // A repeated knot: values just above it interpolate from the right-hand one.
  const json ties = {{"params", json::object()},
                     {"isotonic", {{"x", {0.2, 0.5, 0.5, 0.8}}, {"y", {0.0, 0.2, 0.6, 1.0}}}}};
  const auto t = ConfidenceCalibrator::FromJson(Artefact("IR", "global", Fit(0.3, ties)));
  CHECK(t.Calibrate(0.0, 0) == 0.6);                              // p = 0.5 exactly
  CHECK(Near(t.Calibrate(std::log(0.65 / 0.35), 0), 0.8));        // 0.6 + 0.5*0.4
  CHECK(Near(t.Calibrate(std::log(0.35 / 0.65), 0), 0.1));        // 0.0 + 0.5*0.2
}

TEST_CASE("runtime: HB puts p on an edge in the upper bin") {
  const json hb = {{"params", json::object()},
                   {"histogram", {{"edges", {0.5}}, {"values", {0.2, 0.8}}}}};
  const auto c = ConfidenceCalibrator::FromJson(Artefact("HB", "global", Fit(0.3, hb)));
  CHECK(c.Calibrate(0.0, 0) == 0.8);  // p = 0.5
  CHECK(c.Calibrate(-0.1, 0) == 0.2);
  CHECK(c.Calibrate(3.0, 1) == 0.8);
  const json one_bin = {{"params", json::object()},
                        {"histogram", {{"edges", json::array()}, {"values", {0.4}}}}};
  const auto o = ConfidenceCalibrator::FromJson(Artefact("HB", "global", Fit(0.3, one_bin)));
  CHECK(o.Calibrate(-7.0, 0) == 0.4);
  CHECK(o.Calibrate(7.0, 1) == 0.4);
}

TEST_CASE("runtime: DA-IR maps u = w_s p + w_d z + b through its knots") {
  json fit = Fit(0.3, {{"params", {{"w_s", 1.0}, {"w_d", 0.1}, {"b", 0.0}}},
                       {"isotonic", {{"x", {0.0, 1.0}}, {"y", {0.0, 1.0}}}}});
  fit["density_source"] = "z_dens";
  const auto c = ConfidenceCalibrator::FromJson(Artefact("DA-IR", "global", fit));
  CHECK(Near(c.Calibrate(0.0, 0, 1.0), 0.6));  // u = 0.5 + 0.1
  CHECK(c.Calibrate(0.0, 0, 9.0) == 1.0);      // u = 1.4, clipped
}

TEST_CASE("runtime: regression maps each output, floored at 1e-12") {
  json depth_params = json::object(), ts_params = json::object(), da_params = json::object();
  for (const std::string_view name : calib::runtime::kOutputNames) {
    const std::string o(name);
    depth_params[o] = {{"a", 0.01}, {"b", -0.1}};
    ts_params[o] = {{"T", 2.0}};
    da_params[o] = {{"s", 0.8}, {"b", 0.01}, {"s_sigma", 0.5}};
  }
  const double var[7] = {0.04, 0.04, 0.01, 0.02, 0.01, 0.01, 10.0};
  double out[7];

  const auto depth = VarianceCalibrator::FromJson(
      Artefact("Depth", "global", Fit(0.1, {{"params", depth_params}}), "regression", 0.3));
  depth.Calibrate(var, 0, 20.0, 0.0, out);
  for (double v : out) CHECK(Near(v, 0.1));  // 0.01*20 - 0.1
  depth.Calibrate(var, 1, 5.0, 0.0, out);
  for (double v : out) CHECK(v == 1e-12);  // 0.05 - 0.1 < 0

  const auto ts = VarianceCalibrator::FromJson(
      Artefact("TS", "global", Fit(0.1, {{"params", ts_params}}), "regression", 0.3));
  ts.Calibrate(var, 0, 0.0, 0.0, out);
  for (int k = 0; k < 7; ++k) CHECK(Near(out[k], var[k] / 2.0));

  json fit = Fit(0.1, {{"params", da_params}});
  fit["density_source"] = "density";
  fit["density"] = {{"a", {{"mu", 0.5}, {"sigma", 0.1}}}, {"b", {{"mu", 0.5}, {"sigma", 0.1}}}};
  fit["density_pooled"] = {{"mu", 0.5}, {"sigma", 0.1}};
  const auto da = VarianceCalibrator::FromJson(Artefact("DA-TS", "global", fit, "regression", 0.3));
  da.Calibrate(var, 1, 0.0, 0.6, out);  // z = 1
  CHECK(Near(out[0], 0.04782267618147613));  // (0.8*0.04+0.01)*(1+0.3*tanh(0.5))
  CHECK(Near(out[6], 9.120467528895803));    // (0.8*10+0.01)*(1+0.3*tanh(0.5))
  da.Calibrate(var, 2, 0.0, 0.6, out);
  for (double v : out) CHECK(std::isnan(v));
}

TEST_CASE("runtime: the threshold picks the fit, within the tolerance") {
  json doc = Artefact("TS", "global", Fit(0.1, {{"params", {{"T", 2.0}}}}));
  doc["fits"].push_back(Fit(0.3, {{"params", {{"T", 4.0}}}}));
  LoadOptions options;
  options.threshold = 0.1 + 0.2;  // 0.30000000000000004
  const auto c = ConfidenceCalibrator::FromJson(doc, options);
  CHECK(c.threshold() == 0.3);
  CHECK(Near(c.Calibrate(4.0, 0), 0.7310585786300049));  // sigmoid(4/4)
  options.threshold_tolerance = 0.0;
  CHECK_THROWS_WITH(ConfidenceCalibrator::FromJson(doc, options, "a.json"),
                    "a.json: fits: has no fit at threshold 0.30000000000000004; its grid is 0.1,0.3");
  CHECK_THROWS_WITH(ConfidenceCalibrator::FromJson(doc, {}, "a.json"),
                    Catch::Contains("holds 2 thresholds; choose one with LoadOptions::threshold (grid 0.1,0.3)"));
  options.threshold_tolerance = -1.0;
  CHECK_THROWS_WITH(ConfidenceCalibrator::FromJson(doc, options, "a.json"),
                    Catch::Contains("threshold_tolerance must be finite and >= 0"));
}

TEST_CASE("runtime: bad artefacts are rejected with the member and the fix") {
  const json good = Artefact("TS", "global", Fit(0.3, {{"params", {{"T", 2.0}}}}));
  CHECK(LoadMessage(good).empty());
  json doc = good;
  doc["schema"] = "calib.metrics";
  CHECK(LoadMessage(doc) ==
        "test.json: schema: is 'calib.metrics', not 'calib.artefact': this is not a calib artefact");
  doc = good;
  doc["schema_version"] = 2;
  CHECK_THAT(LoadMessage(doc), Catch::Contains("newer than this reader reads (1)"));
  doc = good;
  doc["task"] = "regression";
  CHECK_THAT(LoadMessage(doc), Catch::Contains("task: is regression; load it with VarianceCalibrator"));
  doc = good;
  doc["method"] = "XX";
  CHECK_THAT(LoadMessage(doc), Catch::Contains("method: 'XX' is not a classification method"));
  doc = good;
  doc["fits"][0]["global"]["params"]["T"] = -1.0;
  CHECK(LoadMessage(doc) == "test.json: fits[0].global.params.T: must be > 0 (T of TS)");
  doc = good;
  doc["fits"][0]["global"]["params"].erase("T");
  CHECK(LoadMessage(doc) == "test.json: fits[0].global.params: missing 'T'");
  doc = Artefact("IR", "global", Fit(0.3, {{"params", json::object()},
                                          {"isotonic", {{"x", {0.5, 0.2}}, {"y", {0.1, 0.2}}}}}));
  CHECK_THAT(LoadMessage(doc), Catch::Contains("isotonic: x and y must be non-decreasing"));
  doc = Artefact("PS", "classwise", Fit(0.3, {{"params", {{"a", 1.0}, {"b", 0.0}}}}));
  CHECK(LoadMessage(doc) == "test.json: fits[0].classes: missing class 'a'");
  doc = Artefact("DA-TS", "global", Fit(0.3, {{"params", {{"T", 1.0}, {"s_T", 0.0}}}}));
  CHECK(LoadMessage(doc) == "test.json: fits[0]: missing 'density_pooled'");
  doc["fits"][0]["density_pooled"] = {{"mu", 0.5}, {"sigma", 0.1}};
  CHECK(LoadMessage(doc) == "test.json: fits[0]: missing 'density'");
  doc["fits"][0]["density"] = {{"a", {{"pooled", 1}}}, {"b", {{"pooled", true}}}};
  CHECK(LoadMessage(doc) == "test.json: fits[0].density.a.pooled: must be true or false");
  doc = good;
  doc["fits"][0].erase("fit");
  CHECK(LoadMessage(doc) == "test.json: fits[0]: missing 'fit'");
  CHECK_THAT(LoadMessage(json::array()), Catch::Contains("is not a JSON object"));
  CHECK_THROWS_WITH(VarianceCalibrator::FromJson(good, {}, "test.json"),
                    Catch::Contains("task: is classification; load it with ConfidenceCalibrator"));
}

TEST_CASE("runtime: unreadable files name the file") {
  CHECK_THROWS_WITH(ConfidenceCalibrator::FromFile("/nonexistent/a.json"),
                    "/nonexistent/a.json: cannot open the artefact (does it exist?)");
  const std::string path = std::string(CALIB_DEPLOY_TMP) + "/truncated.json";
  std::ofstream(path) << "{\"schema\": \"calib.art";
  CHECK_THROWS_WITH(ConfidenceCalibrator::FromFile(path),
                    Catch::Contains(path + ": not valid JSON") &&
                        Catch::Contains("the artefact is corrupted or truncated"));
}
