// calib fit / apply / evaluate --artefact end to end on simulated data.
#include <catch2/catch.hpp>

#include "calib/io/detections_file.hpp"
#include "support.hpp"

using calib::test::RunCalib;
using nlohmann::json;

namespace {

// A simulated validation split in a folder of the test's own (ctest runs
// test cases as concurrent processes).
std::filesystem::path SimulatedVal(const std::string& name, int samples = 2500) {
  const auto d = calib::test::TempDir(name + "_data");
  const auto r = RunCalib("synth --out '" + d.string() + "' --samples " + std::to_string(samples) +
                          " --no-shift --seed 5");
  REQUIRE(r.exit_status == 0);
  return d;
}

}  // namespace

TEST_CASE("class-wise calibration lowers the test D-ECE", "[cli][fit]") {
  const auto data = SimulatedVal("cli_fit_classwise");
  const auto val = (data / "val.h5").string();
  const auto dir = calib::test::TempDir("cli_fit_classwise");
  std::string artefacts;
  for (const char* method : {"PS", "DA-PS", "IR", "HB", "DA-IR", "TS", "DA-TS"}) {
    const auto out = dir / (std::string(method) + ".json");
    const auto fit = RunCalib("fit --data '" + val + "' --task cls --method " + method +
                              " --scope classwise --thresholds 0.1,0.3 --min-class-samples 30 --out '" +
                              out.string() + "' --quiet");
    INFO(fit.output);
    REQUIRE(fit.exit_status == 0);
    artefacts += " --artefact '" + out.string() + "'";
  }
  const auto eval = RunCalib("evaluate --data '" + val + "' --part test --json -" + artefacts + " --no-curves");
  INFO(eval.output.substr(0, 2000));
  REQUIRE(eval.exit_status == 0);
  const json j = json::parse(eval.output);
  REQUIRE(j["results"].size() == 8);
  CHECK(j["results"][0]["label"] == "uncalibrated");
  const double raw = j["results"][0]["metrics"]["dece"].get<double>();
  for (size_t k = 1; k < 8; ++k) {
    INFO(j["results"][k]["label"]);
    // Each class-wise calibrator removes at least a fifth of the
    // miscalibration, the Platt-type ones (PS, DA-PS) at least 40 %; what
    // remains is largely the sampling noise of 25 bins on the rare classes.
    const double limit = k <= 2 ? 0.6 : 0.8;
    CHECK(j["results"][k]["metrics"]["dece"].get<double>() < limit * raw);
  }
  // metrics is the first artefact's.
  CHECK(j["metrics"] == j["results"][1]["metrics"]);
  // The variance figures are untouched by a confidence calibrator.
  CHECK(j["results"][1]["metrics"]["mca_xyz"] == j["results"][0]["metrics"]["mca_xyz"]);
}

TEST_CASE("apply writes the calibrated confidences evaluate measures", "[cli][fit]") {
  const auto data = SimulatedVal("cli_apply", 800);
  const auto val = (data / "val.h5").string();
  const auto dir = calib::test::TempDir("cli_apply");
  const auto art = (dir / "dats.json").string();
  REQUIRE(RunCalib("fit --data '" + val + "' --task cls --method DA-TS --scope global --thresholds 0.2 --fitter ceres --out '" + art + "' --quiet").exit_status == 0);
  const auto out = (dir / "calibrated.h5").string();
  const auto apply = RunCalib("apply --data '" + val + "' --artefact '" + art + "' --threshold 0.2 --out '" + out + "'");
  INFO(apply.output);
  REQUIRE(apply.exit_status == 0);
  const calib::Detections d = calib::io::ReadDetections(out);
  REQUIRE(d.score_calibrated);
  CHECK(d.ego_dist);  // the rest of the file is kept
  // Evaluating the applied file equals evaluating with the artefact.
  const auto a = json::parse(RunCalib("evaluate --data '" + out + "' --thresholds 0.2 --part test --json - --no-curves").output);
  const auto b = json::parse(RunCalib("evaluate --data '" + val + "' --artefact '" + art + "' --part test --json - --no-curves").output);
  CHECK(a["sources"]["confidence"] == "score_calibrated");
  for (const char* m : {"dece", "laece", "laace", "nll", "brier"})
    CHECK(a["metrics"][m].get<double>() == Approx(b["metrics"][m].get<double>()).epsilon(1e-12));
  // An output folder that does not exist is named, and nothing is written.
  const auto missing = RunCalib("apply --data '" + val + "' --artefact '" + art + "' --threshold 0.2 --out '" + (dir / "no" / "x.h5").string() + "'");
  CHECK(missing.exit_status == 1);
  CHECK(missing.output.find("does not exist") != std::string::npos);
  // A threshold outside the grid is a usage error.
  CHECK(RunCalib("apply --data '" + val + "' --artefact '" + art + "' --threshold 0.3 --out '" + out + "x'").exit_status == 2);
}

TEST_CASE("fit is deterministic across thread counts", "[cli][fit][determinism]") {
  const auto val = (SimulatedVal("cli_fit_threads", 800) / "val.h5").string();
  const auto dir = calib::test::TempDir("cli_fit_threads");
  auto fit = [&](int threads) {
    const auto out = dir / ("t" + std::to_string(threads) + ".json");
    const auto r = RunCalib("fit --data '" + val + "' --task cls --method DA-PS --scope classwise --thresholds 0.1 --fitter de --de-updating deferred --threads " + std::to_string(threads) + " --seed 4 --out '" + out.string() + "' --quiet");
    REQUIRE(r.exit_status == 0);
    json j = calib::test::LoadJson(out);
    return j["fits"][0];
  };
  const json a = fit(1), b = fit(2);
  CHECK(a["global"] == b["global"]);
  CHECK(a["fit"]["evaluations"] == b["fit"]["evaluations"]);
  for (const auto& [name, c] : a["classes"].items()) CHECK(c["params"] == b["classes"][name]["params"]);
}

TEST_CASE("fit reports bad flags and inputs with their exit status", "[cli][fit]") {
  const auto val = (SimulatedVal("cli_fit_errors", 300) / "val.h5").string();
  const auto out = (calib::test::TempDir("cli_fit_errors") / "x.json").string();
  auto status = [&](const std::string& args) { return RunCalib(args).exit_status; };
  const std::string base = "fit --data '" + val + "' --task cls --out '" + out + "' ";
  CHECK(status(base + "--method XS --scope global") == 2);
  CHECK(status(base + "--method TS --scope sideways") == 2);
  CHECK(status(base + "--method DA-IR --scope global --fitter ceres") == 2);
  CHECK(status(base + "--method TS --scope global --de-strategy best9bin") == 2);
  CHECK(status(base + "--method TS --scope global --bounds Q=0:1") == 2);
  CHECK(status(base + "--method TS --scope global --thresholds 0.999999") == 4);
  CHECK_FALSE(std::filesystem::exists(out));
  // A density-aware method on a file without density or z_dens: invalid data.
  calib::Detections d = calib::io::ReadDetections(val);
  d.density.reset();
  const auto no_density = (calib::test::TempDir("cli_fit_nodensity") / "nodensity.h5").string();
  calib::io::WriteDetections(no_density, d);
  const auto r = RunCalib("fit --data '" + no_density + "' --task cls --method DA-TS --scope global --out '" + out + "'");
  CHECK(r.exit_status == 3);
  CHECK(r.output.find("density") != std::string::npos);
  CHECK(r.output.find(no_density) != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(out));
}

TEST_CASE("class-wise variance calibration lowers the test MCA_xyz", "[cli][fit][reg]") {
  const auto val = (SimulatedVal("cli_fit_reg", 1500) / "val.h5").string();
  const auto dir = calib::test::TempDir("cli_fit_reg");
  std::string artefacts;
  for (const char* method : {"TS", "DA-TS", "Depth"}) {
    const auto out = dir / (std::string(method) + ".json");
    const auto fit = RunCalib("fit --data '" + val + "' --task reg --method " + method +
                              " --scope classwise --thresholds 0.1,0.4 --out '" + out.string() + "' --quiet");
    INFO(fit.output);
    REQUIRE(fit.exit_status == 0);
    artefacts += " --artefact '" + out.string() + "'";
  }
  const auto eval = RunCalib("evaluate --data '" + val + "' --part test --json - --no-curves" + artefacts);
  REQUIRE(eval.exit_status == 0);
  const json j = json::parse(eval.output);
  const json& raw = j["results"][0]["metrics"];
  for (size_t k = 1; k <= 3; ++k) {
    const json& m = j["results"][k]["metrics"];
    INFO(j["results"][k]["label"] << ": " << m.dump());
    CHECK(m["mca_xyz"].get<double>() < 0.6 * raw["mca_xyz"].get<double>());
    CHECK(m["ks_xyz"].get<double>() < raw["ks_xyz"].get<double>());
    CHECK(m["dece"] == raw["dece"]);  // confidences untouched
    CHECK(j["results"][k]["sources"]["variance"].get<std::string>().find("artefact") == 0);
  }
  // The terminal shows both tasks' figures side by side.
  const auto table = RunCalib("evaluate --data '" + val + "' --part test" + artefacts);
  CHECK(table.output.find("reg DA-TS classwise g=0.3") != std::string::npos);
  CHECK(table.output.find("MCAxyz% by class") != std::string::npos);
  // apply writes var_calibrated, which evaluate then measures.
  const auto applied = (dir / "applied.h5").string();
  REQUIRE(RunCalib("apply --data '" + val + "' --artefact '" + (dir / "DA-TS.json").string() +
                   "' --threshold 0.4 --out '" + applied + "'").exit_status == 0);
  const auto a = json::parse(RunCalib("evaluate --data '" + applied + "' --part test --thresholds 0.4 --json - --no-curves").output);
  const auto b = json::parse(RunCalib("evaluate --data '" + val + "' --part test --thresholds 0.4 --json - --no-curves --artefact '" + (dir / "DA-TS.json").string() + "'").output);
  CHECK(a["sources"]["variance"] == "var_calibrated");
  for (const char* m : {"mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz"})
    CHECK(a["metrics"][m].get<double>() == Approx(b["metrics"][m].get<double>()).epsilon(1e-12));
  // An artefact evaluated on that file calibrates its var, not its
  // var_calibrated: the same bits as on the file without it.
  const auto c = json::parse(RunCalib("evaluate --data '" + applied + "' --part test --thresholds 0.4 --json - --no-curves --artefact '" + (dir / "DA-TS.json").string() + "'").output);
  REQUIRE(c["sources"]["variance"].get<std::string>().find("artefact") == 0);
  for (const char* m : {"mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz"}) {
    INFO(m);
    CHECK(c["metrics"][m].get<double>() == b["metrics"][m].get<double>());
  }
  // MCA is not smooth: ceres does not apply to it.
  CHECK(RunCalib("fit --data '" + val + "' --task reg --method TS --scope global --fitter ceres --out '" +
                 (dir / "x.json").string() + "'").exit_status == 2);
  CHECK(RunCalib("fit --data '" + val + "' --task reg --method PS --scope global --out '" +
                 (dir / "x.json").string() + "'").exit_status == 2);
}

TEST_CASE("CALIB_SIMD asks for an instruction set; every set reaches the same optimum",
          "[cli][fit][kernels]") {
  const auto data = SimulatedVal("cli_fit_simd", 600);
  const auto val = (data / "val.h5").string();
  const auto dir = calib::test::TempDir("cli_fit_simd");
  const std::string fit_args = "fit --data '" + val +
                               "' --task cls --method DA-PS --scope global --thresholds 0.3 --quiet";
  // The child inherits this process's environment (ctest runs each test
  // case in a process of its own).
  setenv("CALIB_SIMD", "avx1024", 1);
  const auto bad = RunCalib(fit_args + " --out '" + (dir / "bad.json").string() + "'");
  INFO(bad.output);
  CHECK(bad.exit_status == 2);
  CHECK(bad.output.find("CALIB_SIMD=avx1024 names no instruction set") != std::string::npos);
  CHECK(!std::filesystem::exists(dir / "bad.json"));
  std::optional<double> first;
  json first_params;
  for (const char* isa : {"sse2", "avx2", "avx512"}) {
    setenv("CALIB_SIMD", isa, 1);
    const auto out = dir / (std::string(isa) + ".json");
    const auto r = RunCalib(fit_args + " --out '" + out.string() + "'");
    if (r.exit_status == 2) continue;  // a set this CPU does not run
    INFO(isa << ": " << r.output);
    REQUIRE(r.exit_status == 0);
    const json a = calib::test::LoadJson(out);
    CHECK(a["fits"][0]["fit"]["settings"]["simd"] == isa);
    const double value = a["fits"][0]["fit"]["objective_value"].get<double>();
    if (!first) {
      first = value;
      first_params = a["fits"][0]["global"]["params"];
      continue;
    }
    // The same optimum to the optimiser's tolerance; the sums differ in
    // their last bits between sets.
    CHECK(std::abs(value - *first) <= 1e-9 * std::abs(*first));
    for (const auto& [name, v] : first_params.items())
      CHECK(std::abs(a["fits"][0]["global"]["params"][name].get<double>() - v.get<double>()) <=
            1e-4 * std::max(1.0, std::abs(v.get<double>())));
  }
  unsetenv("CALIB_SIMD");
  REQUIRE(first.has_value());
}

// Ceres is a module loaded at the first refinement (fitters/src/ceres_module.hpp):
// without it the fits that refine with Ceres fail before any work with a
// message naming where it was looked for; every other fit runs.
TEST_CASE("without the Ceres module only the fits that refine with Ceres fail", "[cli][fit]") {
  const auto data = SimulatedVal("cli_fit_no_ceres", 400);
  const auto val = (data / "val.h5").string();
  const auto dir = calib::test::TempDir("cli_fit_no_ceres");
  const std::string missing = (dir / "absent" / "libcalib_ceres.so").string();
  REQUIRE(setenv("CALIB_CERES_MODULE", missing.c_str(), 1) == 0);
  const auto fit = [&](const std::string& method, const std::string& extra) {
    return RunCalib("fit --data '" + val + "' --task cls --method " + method +
                    " --scope global --thresholds 0.3 --quiet --out '" + (dir / "a.json").string() +
                    "' " + extra);
  };
  const auto ceres = fit("TS", "--fitter ceres");
  const auto polish = fit("PS", "--fitter de");  // de polishes with Ceres by default
  const auto closed_form = fit("HB", "");
  const auto unpolished = fit("TS", "--fitter de --de-polish none");
  const auto nlopt = fit("DA-TS", "--fitter nlopt");
  const auto automatic = fit("DA-PS", "");  // auto (the default) never uses Ceres
  unsetenv("CALIB_CERES_MODULE");
  for (const auto* r : {&ceres, &polish}) {
    INFO(r->output);
    CHECK(r->exit_status == 1);
    CHECK(r->output.find(missing + " (absent)") != std::string::npos);
    CHECK(r->output.find("--de-polish none") != std::string::npos);
  }
  for (const auto* r : {&closed_form, &unpolished, &nlopt, &automatic}) {
    INFO(r->output);
    CHECK(r->exit_status == 0);
  }
  // And with the module (found beside the build tree's program) the Ceres fit runs.
  const auto found = fit("TS", "--fitter ceres");
  INFO(found.output);
  CHECK(found.exit_status == 0);
}

TEST_CASE("fit runs auto by default, and DE's flags name --fitter de", "[cli][fit][auto]") {
  const auto val = (SimulatedVal("cli_fit_auto", 600) / "val.h5").string();
  const auto dir = calib::test::TempDir("cli_fit_auto");
  const std::string base = "fit --data '" + val + "' --task cls --method DA-TS --scope classwise --thresholds 0.1,0.3 --quiet";
  const auto implicit = RunCalib(base + " --out '" + (dir / "a.json").string() + "'");
  const auto named = RunCalib(base + " --fitter auto --out '" + (dir / "b.json").string() + "'");
  REQUIRE(implicit.exit_status == 0);
  REQUIRE(named.exit_status == 0);
  const json a = calib::test::LoadJson(dir / "a.json"), b = calib::test::LoadJson(dir / "b.json");
  CHECK(a["fits"][0]["fit"]["fitter"] == "auto");
  CHECK(a["fits"][0]["fit"]["settings"]["local"] == "newton");
  for (size_t k = 0; k < 2; ++k) {
    CHECK(a["fits"][k]["global"] == b["fits"][k]["global"]);
    for (const auto& [name, c] : a["fits"][k]["classes"].items()) {
      CHECK(c["params"] == b["fits"][k]["classes"][name]["params"]);
      if (c["fallback"].is_null()) CHECK_FALSE(c["fit"]["starts"].empty());
    }
  }
  const auto refused = RunCalib(base + " --de-popsize 20 --out '" + (dir / "c.json").string() + "'");
  CHECK(refused.exit_status == 2);
  CHECK(refused.output.find("--de-popsize does not apply here: it sets differential evolution (--fitter de)") !=
        std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dir / "c.json"));
  // The regression default too: TS's exact search.
  const auto reg = RunCalib("fit --data '" + val + "' --task reg --method TS --scope global --thresholds 0.3 --quiet --out '" +
                            (dir / "r.json").string() + "'");
  REQUIRE(reg.exit_status == 0);
  const json r = calib::test::LoadJson(dir / "r.json");
  CHECK(r["fits"][0]["fit"]["fitter"] == "auto");
  CHECK(r["fits"][0]["fit"]["settings"]["search"] == "exact scale");
}
