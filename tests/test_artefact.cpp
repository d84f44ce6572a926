// Artefacts: fit -> write -> read -> apply gives identical probabilities;
// corrupted, truncated, newer-version and malformed artefacts are rejected.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <fstream>

#include "calib/error.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/golden_vectors.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/kernels/kernels.hpp"
#include "calib/math.hpp"
#include "calib/rng.hpp"
#include "support.hpp"

using namespace calib;
using nlohmann::json;

namespace {

Detections Data(int n) {
  Rng rng(12);
  Detections d;
  d.class_names = {"car", "truck", "pedestrian"};
  d.sample.resize(n);
  d.label.resize(n);
  d.logit.resize(n);
  d.matched.resize(n);
  d.center_dist = Eigen::ArrayXd::Constant(n, 0.4);
  d.density = Eigen::ArrayXd(n);
  for (int i = 0; i < n; ++i) {
    d.sample(i) = i / 20;
    d.label(i) = i % 3;
    d.logit(i) = rng.Normal(0.3, 2.0);
    (*d.density)(i) = rng.Uniform();
    d.matched(i) = rng.Uniform() < math::Sigmoid(0.6 * d.logit(i) + (*d.density)(i) - 0.5) ? 1 : 0;
  }
  return d;
}

std::vector<Eigen::Index> Rows(const Detections& d) {
  std::vector<Eigen::Index> r;
  for (Eigen::Index i = 0; i < d.size(); ++i) r.push_back(i);
  return r;
}

std::string Rejection(const std::filesystem::path& path) {
  try {
    io::ReadArtefact(path);
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kInvalidData);
    CHECK(std::string(e.what()).find(path.string()) != std::string::npos);
    return e.what();
  }
  FAIL("accepted " << path);
  return {};
}

}  // namespace

TEST_CASE("every method and scope round-trips to identical probabilities", "[artefact]") {
  const Detections d = Data(3000);
  const auto rows = Rows(d);
  const auto dir = test::TempDir("artefact_roundtrip");
  for (ClsMethod m : kAllClsMethods) {
    for (Scope scope : {Scope::kGlobal, Scope::kClasswise}) {
      DYNAMIC_SECTION(ClsMethodName(m) << " " << ScopeName(scope)) {
        ClassificationFitOptions o;
        o.method = m;
        o.scope = scope;
        o.thresholds = {0.05, 0.4};
        o.fitter = IsParametric(m) ? Fitter::kCeres : Fitter::kDe;
        o.min_class_samples = 600;
        const Artefact a = FitClassificationArtefact(d, rows, o, ArtefactInput{"data.h5", "ab", "calib", 0.4, 3000});
        const auto path = dir / (std::string(ClsMethodName(m)) + "-" + std::string(ScopeName(scope)) + ".json");
        io::WriteArtefact(path, a);
        const Artefact b = io::ReadArtefact(path);
        CHECK(std::get<ClsMethod>(b.method) == m);
        CHECK(b.scope == scope);
        CHECK(b.input.sha256 == "ab");
        REQUIRE(b.fits.size() == 2);
        for (size_t k = 0; k < 2; ++k) {
          const Eigen::ArrayXd pa = CalibratedConfidences(a, a.fits[k], d, rows, "data");
          const Eigen::ArrayXd pb = CalibratedConfidences(b, b.fits[k], d, rows, "data");
          CHECK((pa == pb).all());
          CHECK(b.fits[k].fit.fitter == a.fits[k].fit.fitter);
          CHECK(b.fits[k].fit.evaluations == a.fits[k].fit.evaluations);
          CHECK(b.fits[k].fit.seed == a.fits[k].fit.seed);
          CHECK(b.fits[k].fit.objective_value == a.fits[k].fit.objective_value);
        }
        // The record says what ran.
        const json j = test::LoadJson(path);
        const json& fit = j["fits"][0]["fit"];
        for (const char* key : {"fitter", "objective", "settings", "seed", "evaluations", "generations",
                                "objective_value", "converged", "seconds"})
          CHECK(fit.contains(key));
        if (scope == Scope::kClasswise) {
          CHECK(j["fits"][0]["classes"].size() == 3);
          CHECK(j["fits"][0]["classes"]["car"].contains("fallback"));
        }
        // DESIGN section 8's layout: density per class, classes always present.
        CHECK(j["fits"][0].contains("density"));
        CHECK(j["fits"][0].contains("classes"));
        if (IsDensityAware(m)) {
          CHECK(j["fits"][0]["density"]["truck"].contains("mu"));
          CHECK(j["fits"][0]["density"]["truck"].contains("sigma"));
        } else {
          CHECK(j["fits"][0]["density"].empty());
        }
      }
    }
  }
}

TEST_CASE("broken artefacts are rejected with a clear message", "[artefact][reject]") {
  const Detections d = Data(1000);
  ClassificationFitOptions o;
  o.method = ClsMethod::kDATS;
  o.thresholds = {0.1};
  o.fitter = Fitter::kCeres;
  const Artefact a = FitClassificationArtefact(d, Rows(d), o, ArtefactInput{});
  const auto dir = test::TempDir("artefact_reject");
  const std::string text = io::ArtefactToJson(a).dump(1);
  auto write = [&](const std::string& name, const std::string& content) {
    const auto p = dir / name;
    std::ofstream(p) << content;
    return p;
  };
  CHECK(Rejection(write("truncated.json", text.substr(0, text.size() / 2))).find("truncated") !=
        std::string::npos);
  CHECK(Rejection(write("garbage.json", "\x01\x02 not json")).find("not valid JSON") != std::string::npos);
  auto edited = [&](const std::function<void(json&)>& edit) {
    json j = io::ArtefactToJson(a);
    edit(j);
    return j.dump();
  };
  CHECK(Rejection(write("newer.json", edited([](json& j) { j["schema_version"] = 2; })))
            .find("newer") != std::string::npos);
  CHECK(Rejection(write("schema.json", edited([](json& j) { j["schema"] = "calib.evaluation"; })))
            .find("not a calib artefact") != std::string::npos);
  CHECK(Rejection(write("method.json", edited([](json& j) { j["method"] = "XS"; }))).find("method") !=
        std::string::npos);
  CHECK(Rejection(write("param.json", edited([](json& j) { j["fits"][0]["global"]["params"].erase("s_T"); })))
            .find("fits[0].global.params: missing 's_T'") != std::string::npos);
  CHECK(Rejection(write("temp.json", edited([](json& j) { j["fits"][0]["global"]["params"]["T"] = -1.0; })))
            .find("> 0") != std::string::npos);
  CHECK(Rejection(write("sigma.json", edited([](json& j) { j["fits"][0]["density"]["car"]["sigma"] = 0.0; })))
            .find("sigma") != std::string::npos);
  CHECK(Rejection(write("gamma.json", edited([](json& j) { j["gamma"] = 1.5; }))).find("gamma") !=
        std::string::npos);
  CHECK(Rejection(write("dup.json", edited([](json& j) { j["fits"].push_back(j["fits"][0]); })))
            .find("repeats") != std::string::npos);
  CHECK(Rejection(dir / "absent.json").find("cannot open") != std::string::npos);
}

TEST_CASE("isotonic and histogram values outside [0, 1] are rejected", "[artefact][reject]") {
  const Detections d = Data(1000);
  const auto dir = test::TempDir("artefact_reject_maps");
  for (ClsMethod m : {ClsMethod::kIR, ClsMethod::kHB}) {
    ClassificationFitOptions o;
    o.method = m;
    o.thresholds = {0.1};
    json j = io::ArtefactToJson(FitClassificationArtefact(d, Rows(d), o, ArtefactInput{}));
    if (m == ClsMethod::kIR) j["fits"][0]["global"]["isotonic"]["y"][0] = -3.0;
    else j["fits"][0]["global"]["histogram"]["values"][0] = -0.5;
    const auto p = dir / (std::string(ClsMethodName(m)) + ".json");
    std::ofstream(p) << j.dump();
    CHECK(Rejection(p).find("[0, 1]") != std::string::npos);
  }
}

TEST_CASE("applying to data with other classes is refused", "[artefact]") {
  const Detections d = Data(600);
  ClassificationFitOptions o;
  o.thresholds = {0.1};
  o.fitter = Fitter::kCeres;
  const Artefact a = FitClassificationArtefact(d, Rows(d), o, ArtefactInput{});
  Detections other = d;
  other.class_names = {"car", "truck", "bus"};
  CHECK_THROWS_AS(CalibratedConfidences(a, a.fits[0], other, Rows(other), "other.h5"), Error);
}

TEST_CASE("applying an artefact: each row takes its own class's map, in any row order, and the "
          "first degenerate row is named", "[artefact]") {
  const Detections d = Data(3000);
  // Every second row, in reverse: classes interleaved and out of order.
  std::vector<Eigen::Index> rows;
  for (Eigen::Index i = d.size() - 1; i >= 0; i -= 2) rows.push_back(i);
  for (ClsMethod m : {ClsMethod::kTS, ClsMethod::kDAPS, ClsMethod::kBeta, ClsMethod::kIR}) {
    for (Scope scope : {Scope::kGlobal, Scope::kClasswise}) {
      DYNAMIC_SECTION(ClsMethodName(m) << " " << ScopeName(scope)) {
        ClassificationFitOptions o;
        o.method = m;
        o.scope = scope;
        o.thresholds = {0.1};
        o.fitter = IsParametric(m) ? Fitter::kCeres : Fitter::kDe;
        o.min_class_samples = 50;
        const Artefact a = FitClassificationArtefact(d, Rows(d), o, ArtefactInput{});
        const ThresholdFit& f = a.fits[0];
        const Eigen::ArrayXd p = CalibratedConfidences(a, f, d, rows, "data");
        REQUIRE(p.size() == static_cast<Eigen::Index>(rows.size()));
        double worst = 0.0, other_class = 0.0;
        for (size_t j = 0; j < rows.size(); ++j) {
          const Eigen::Index i = rows[j];
          const auto& own = std::get<ClassificationCalibrator>(f.SetFor(a.scope, d.label(i)));
          const auto& next = std::get<ClassificationCalibrator>(f.SetFor(a.scope, (d.label(i) + 1) % 3));
          const double z = IsDensityAware(m) ? f.density->Z(d.label(i), (*d.density)(i)) : 0.0;
          const double scalar = own.Apply(d.logit(i), z);
          worst = std::max(worst, std::abs(p(static_cast<Eigen::Index>(j)) - scalar) / scalar);
          other_class = std::max(other_class, std::abs(next.Apply(d.logit(i), z) - scalar));
          if (m == ClsMethod::kIR) CHECK(p(static_cast<Eigen::Index>(j)) == scalar);  // a table, row by row
        }
        INFO("largest relative difference from the scalar map " << worst);
        CHECK(worst <= 1e-14);
        // Class-wise, another class's map would be told apart.
        if (scope == Scope::kClasswise) CHECK(other_class > 1e-3);
        // CALIB_APPLY=scalar, or MapPath::kScalar: the scalar definitions'
        // bits, row by row; another value of CALIB_APPLY is refused.
        setenv("CALIB_APPLY", "scalar", 1);
        const Eigen::ArrayXd q = CalibratedConfidences(a, f, d, rows, "data");
        setenv("CALIB_APPLY", "fast", 1);
        try {
          CalibratedConfidences(a, f, d, rows, "data");
          FAIL("CALIB_APPLY=fast accepted");
        } catch (const Error& e) {
          CHECK(e.code() == ErrorCode::kUsage);
          CHECK_THAT(e.what(), Catch::Contains("CALIB_APPLY=fast") && Catch::Contains("scalar"));
        }
        unsetenv("CALIB_APPLY");
        CHECK((CalibratedConfidences(a, f, d, rows, "data", MapPath::kScalar) == q).all());
        // Golden vectors, which the runtime and exported headers reproduce to
        // the bit, come from the scalar definitions.
        const GoldenVectors g = MakeGoldenVectors(a, f);
        for (Eigen::Index i = 0; i < g.size(); ++i) {
          const double z = IsDensityAware(m) ? f.density->Z(g.label(i), g.density(i)) : 0.0;
          CHECK(g.confidence(i) ==
                std::get<ClassificationCalibrator>(f.SetFor(a.scope, g.label(i))).Apply(g.logit(i), z));
        }
        // What the last bits depend on: the instruction set for a smooth map.
        CHECK(MapApplicationOf(a) == (m == ClsMethod::kIR ? "" : std::string(kernels::ActiveKernels().isa)));
        for (size_t j = 0; j < rows.size(); ++j) {
          const Eigen::Index i = rows[j];
          const double z = IsDensityAware(m) ? f.density->Z(d.label(i), (*d.density)(i)) : 0.0;
          CHECK(q(static_cast<Eigen::Index>(j)) ==
                std::get<ClassificationCalibrator>(f.SetFor(a.scope, d.label(i))).Apply(d.logit(i), z));
        }
      }
    }
  }
  // A class whose map gives NaN: the first of its rows in row order is named.
  ClassificationFitOptions o;
  o.scope = Scope::kClasswise;
  o.thresholds = {0.1};
  o.fitter = Fitter::kCeres;
  o.min_class_samples = 50;
  Artefact a = FitClassificationArtefact(d, Rows(d), o, ArtefactInput{});
  std::get<ClassificationCalibrator>(a.fits[0].classes[1].set).params[0] = std::nan("");
  Eigen::Index first = -1;
  for (Eigen::Index i : rows)
    if (d.label(i) == 1) {
      first = i;
      break;
    }
  REQUIRE(first >= 0);
  CHECK_THROWS_WITH(CalibratedConfidences(a, a.fits[0], d, rows, "data.h5"),
                    Catch::Contains("data.h5: row " + std::to_string(first) + ": ") &&
                        Catch::Contains("refit the artefact"));
}
