// Every method x scope of both tasks, fitted and exported at build time by
// generate.cmake: the exported header, the runtime on the full artefact and
// the runtime on the minimal JSON export all reproduce the golden vectors
// (the outputs of the code path of `calib apply`; test_export_apply.cpp in
// the main suite checks those against `calib apply` itself) to 1e-12.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "all_exports.hpp"
#include "calib/runtime.hpp"

namespace {

using calib::runtime::ConfidenceCalibrator;
using calib::runtime::LoadOptions;
using calib::runtime::VarianceCalibrator;
using nlohmann::json;

constexpr double kTolerance = 1e-12;
constexpr double kThreshold = 0.3;  // the threshold generate.cmake exports

std::string Path(const std::string& id, const char* suffix) {
  return std::string(CALIB_DEPLOY_DIR) + "/" + id + suffix;
}

// The golden block of the minimal export's only fit.
json GoldenOf(const std::string& id) {
  const json doc = calib::runtime::ReadArtefactFile(Path(id, ".min.json"));
  REQUIRE(doc["fits"].size() == 1);
  return doc["fits"][0]["golden"];
}

// Largest |a - b|, infinity when exactly one is NaN.
struct MaxError {
  double worst = 0.0;
  int bit_identical = 0, count = 0;
  void Add(double a, double b) {
    ++count;
    if (std::memcmp(&a, &b, sizeof a) == 0) ++bit_identical;
    const double e = std::fabs(a - b);
    worst = std::isnan(e) ? INFINITY : std::max(worst, e);
  }
};

const char* DensityInputName(calib::runtime::DensityInput d) {
  switch (d) {
    case calib::runtime::DensityInput::kIgnored: return "ignored";
    case calib::runtime::DensityInput::kRaw: return "raw";
    case calib::runtime::DensityInput::kStandardised: return "z_dens";
  }
  return "?";
}

template <typename Calibrator, typename Header>
void CheckMetadata(const Calibrator& c, const Header&) {
  CHECK(std::string(c.method_name()) == Header::kMethod);
  CHECK(c.num_classes() == Header::kNumClasses);
  CHECK(c.threshold() == Header::kThreshold);
  CHECK(c.gamma() == Header::kGamma);
  CHECK(std::string(DensityInputName(c.density_input())) == Header::kDensityInput);
  CHECK(std::string(c.classwise() ? "classwise" : "global") == Header::kScope);
  for (int k = 0; k < c.num_classes(); ++k) CHECK(c.class_names()[static_cast<size_t>(k)] == Header::kClassNames[k]);
}

// Classification: one header's golden vectors against everything else.
template <typename Header, size_t N, typename Case>
void CheckConfidence(const std::string& id, const Case (&golden)[N]) {
  LoadOptions at;
  at.threshold = kThreshold;
  const auto full = ConfidenceCalibrator::FromFile(Path(id, ".json"), at);
  const auto minimal = ConfidenceCalibrator::FromFile(Path(id, ".min.json"));
  CheckMetadata(full, Header{});
  CheckMetadata(minimal, Header{});
  const json g = GoldenOf(id);
  REQUIRE(g["n"].get<size_t>() == N);
  MaxError header, runtime_full, runtime_min;
  for (size_t i = 0; i < N; ++i) {
    const Case& c = golden[i];
    // The two exports carry the same vectors, to the bit.
    REQUIRE(g["inputs"]["label"][i].get<int>() == c.label);
    REQUIRE(g["inputs"]["logit"][i].get<double>() == c.logit);
    REQUIRE(g["inputs"]["density"][i].get<double>() == c.density);
    REQUIRE(g["expected"]["confidence"][i].get<double>() == c.expected);
    header.Add(Header::Calibrate(c.logit, c.label, c.density), c.expected);
    runtime_full.Add(full.Calibrate(c.logit, c.label, c.density), c.expected);
    runtime_min.Add(minimal.Calibrate(c.logit, c.label, c.density), c.expected);
  }
  INFO(id << ": " << N << " golden vectors; bit-identical: header " << header.bit_identical
          << ", runtime " << runtime_full.bit_identical << ", runtime on the minimal export "
          << runtime_min.bit_identical);
  CHECK(Header::GoldenMaxError() <= kTolerance);
  CHECK(header.worst <= kTolerance);
  CHECK(runtime_full.worst <= kTolerance);
  CHECK(runtime_min.worst <= kTolerance);
  // Not vacuous: the map moves the confidences away from sigmoid(logit).
  double moved = 0.0;
  for (const Case& c : golden) moved = std::max(moved, std::fabs(c.expected - 1.0 / (1.0 + std::exp(-c.logit))));
  CHECK(moved > 1e-3);
}

template <typename Header, size_t N, typename Case>
void CheckVariance(const std::string& id, const Case (&golden)[N]) {
  LoadOptions at;
  at.threshold = kThreshold;
  const auto full = VarianceCalibrator::FromFile(Path(id, ".json"), at);
  const auto minimal = VarianceCalibrator::FromFile(Path(id, ".min.json"));
  CheckMetadata(full, Header{});
  CheckMetadata(minimal, Header{});
  const json g = GoldenOf(id);
  REQUIRE(g["n"].get<size_t>() == N);
  MaxError header, runtime_full, runtime_min;
  double moved = 0.0;
  for (size_t i = 0; i < N; ++i) {
    const Case& c = golden[i];
    REQUIRE(g["inputs"]["label"][i].get<int>() == c.label);
    REQUIRE(g["inputs"]["ego_dist"][i].get<double>() == c.ego_dist);
    REQUIRE(g["inputs"]["density"][i].get<double>() == c.density);
    double h[7], f[7], m[7];
    Header::Calibrate(c.var, c.label, c.ego_dist, c.density, h);
    full.Calibrate(c.var, c.label, c.ego_dist, c.density, f);
    minimal.Calibrate(c.var, c.label, c.ego_dist, c.density, m);
    for (int k = 0; k < 7; ++k) {
      REQUIRE(g["inputs"]["var"][i][k].get<double>() == c.var[k]);
      REQUIRE(g["expected"]["var_calibrated"][i][k].get<double>() == c.expected[k]);
      header.Add(h[k], c.expected[k]);
      runtime_full.Add(f[k], c.expected[k]);
      runtime_min.Add(m[k], c.expected[k]);
      moved = std::max(moved, std::fabs(c.expected[k] / c.var[k] - 1.0));
    }
  }
  INFO(id << ": " << N << " golden vectors x 7 outputs; bit-identical: header "
          << header.bit_identical << ", runtime " << runtime_full.bit_identical
          << ", runtime on the minimal export " << runtime_min.bit_identical << " of " << header.count);
  CHECK(Header::GoldenMaxError() <= kTolerance);
  CHECK(header.worst <= kTolerance);
  CHECK(runtime_full.worst <= kTolerance);
  CHECK(runtime_min.worst <= kTolerance);
  CHECK(moved > 1e-3);
}

// The header's namespace as a type, so that the checks can be templates.
#define CALIB_DEPLOY_CASE(id, task)                                              \
  struct id##_header {                                                           \
    static constexpr const char* kMethod = id::kMethod;                          \
    static constexpr const char* kScope = id::kScope;                            \
    static constexpr const char* kDensityInput = id::kDensityInput;              \
    static constexpr int kNumClasses = id::kNumClasses;                          \
    static constexpr double kThreshold = id::kThreshold;                         \
    static constexpr double kGamma = id::kGamma;                                 \
    static constexpr const char* const* kClassNames = id::kClassNames;           \
    template <typename... A>                                                     \
    static auto Calibrate(A... a) {                                              \
      return id::Calibrate(a...);                                                \
    }                                                                            \
    static double GoldenMaxError() { return id::GoldenMaxError(); }              \
  };
#include "cases.inc"
#undef CALIB_DEPLOY_CASE

}  // namespace

#define CALIB_DEPLOY_CHECK_cls(id) CheckConfidence<id##_header>(#id, id::kGolden)
#define CALIB_DEPLOY_CHECK_reg(id) CheckVariance<id##_header>(#id, id::kGolden)
#define CALIB_DEPLOY_CASE(id, task)                                                 \
  TEST_CASE("exports: " #id " header and runtime reproduce calib's golden vectors") { \
    CALIB_DEPLOY_CHECK_##task(id);                                                  \
  }
#include "cases.inc"
#undef CALIB_DEPLOY_CASE

TEST_CASE("exports: every method x scope of both tasks is exported") {
  int cls = 0, reg = 0;
#define CALIB_DEPLOY_CASE(id, task) (std::strcmp(#task, "cls") == 0 ? cls : reg) += 1;
#include "cases.inc"
#undef CALIB_DEPLOY_CASE
  // Both scopes of every method of the table, + a z_dens copy of each task.
  CHECK(cls == static_cast<int>(calib::maps::AllMethods<calib::maps::ClsMethod>().size()) * 2 + 1);
  CHECK(reg == static_cast<int>(calib::maps::AllMethods<calib::maps::RegMethod>().size()) * 2 + 1);
}
