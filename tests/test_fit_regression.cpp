// Variance calibrators: the MCA objective against the per-level definition,
// recovery of known variance laws, class-wise against global, Gaussian-NLL
// optima in closed form, and the artefact round trip.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <vector>

#include "calib/error.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/math.hpp"
#include "calib/kernels/kernels.hpp"
#include "calib/objectives/variance_objectives.hpp"
#include "calib/rng.hpp"
#include "simulated_slices.hpp"
#include "support.hpp"

using namespace calib;

namespace {

// MCA in percent by the direct definition of DESIGN section 5: one pass over
// the residuals per level, then the trapezoid rule.
double DirectMca(const std::vector<double>& r) {
  std::vector<double> c;
  for (int k = 0; k <= 100; ++k) {
    const double p = k / 100.0;
    const double q = k == 100 ? INFINITY : (k == 0 ? 0.0 : math::NormalQuantile(0.5 + p / 2));
    double count = 0;
    for (double v : r) count += std::abs(v) <= q;
    c.push_back(count / r.size());
  }
  double area = 0;
  for (int k = 0; k < 100; ++k) area += 0.005 * (std::abs(c[k] - k / 100.0) + std::abs(c[k + 1] - (k + 1) / 100.0));
  return 100 * area;
}

RegressionFitOptions Options(RegMethod m, VarianceLoss loss = VarianceLoss::kMca) {
  RegressionFitOptions o;
  o.method = m;
  o.loss = loss;
  return o;
}

}  // namespace

TEST_CASE("the MCA objective equals the direct definition", "[reg][mca]") {
  const VarianceSlice s = test::SimulateVariances(5000, false, 1, [](double v, double, double) { return 1.7 * v; });
  for (RegMethod m : kAllRegMethods) {
    const auto f = MakeVarianceObjective(m, VarianceLoss::kMca, s, 0.3);
    const std::map<RegMethod, std::vector<double>> params = {
        {RegMethod::kDepth, {0.004, 0.02}}, {RegMethod::kTS, {1.3}}, {RegMethod::kDATS, {0.8, 0.01, 0.5}}};
    const auto& p = params.at(m);
    std::vector<double> r;
    for (Eigen::Index i = 0; i < s.size(); ++i) {
      RegressionCalibrator c;
      c.method = m;
      c.gamma = 0.3;
      c.params[0] = p;
      r.push_back(s.residual(i) / std::sqrt(c.Apply(0, s.v(i), s.ego_dist(i), s.z(i))));
    }
    CHECK(std::abs(f->Value(p.data()) - DirectMca(r)) <= 1e-12);
  }
  // Yaw: r = residual * sqrt(kappa').
  const VarianceSlice y = test::SimulateVariances(3000, true, 2, [](double k, double, double) { return 2.0 / k; });
  const auto f = MakeVarianceObjective(RegMethod::kTS, VarianceLoss::kMca, y, 0.3);
  const double T = 0.7;
  std::vector<double> r;
  for (Eigen::Index i = 0; i < y.size(); ++i) r.push_back(y.residual(i) * std::sqrt(y.v(i) / T));
  CHECK(std::abs(f->Value(&T) - DirectMca(r)) <= 1e-12);
}

// The MCA objective's value by the double pass alone: every row's residual
// and cell by the active instruction set's double kernel, its bucket by
// CoverageBucketInCell, the area from the bucket counts.
double DoublePassMca(RegMethod m, const VarianceSlice& s, double gamma, const double* p) {
  const kernels::KernelTable& table = kernels::ActiveKernels();
  const size_t n = static_cast<size_t>(s.size());
  const kernels::VarianceColumns rows{s.v.data(), s.ego_dist.data(), s.z.data(),
                                      s.residual.data(), n, s.yaw};
  std::vector<double> standardised(n);
  std::vector<std::int64_t> cells(n);
  table.standardised_residual_cells[static_cast<size_t>(m)](
      rows, 0, n, gamma, p, standardised.data(), CoverageLevels::kCellsPerUnit,
      CoverageLevels::kCells, cells.data());
  const CoverageLevels& levels = LevelsOf(McaVariant::kDesign);
  std::vector<std::int64_t> buckets(levels.levels.size(), 0);
  for (size_t i = 0; i < n; ++i) ++buckets[static_cast<size_t>(CoverageBucketInCell(standardised[i], cells[i], levels))];
  return 100.0 * MiscalibrationAreaFromBuckets(buckets.data(), s.size(), McaVariant::kDesign);
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

TEST_CASE("the MCA objective's float32 pass gives the double pass's value bit for bit, with "
          "rows on every level boundary", "[reg][mca]") {
  const CoverageLevels& levels = LevelsOf(McaVariant::kDesign);
  const double gamma = 0.3;
  for (bool yaw : {false, true}) {
    // 9,000 rows: chunks of 4,096 in parallel, and more than 128 undecided
    // rows in a block of 1,024 (a third of the rows sit on a half-width).
    VarianceSlice s = test::SimulateVariances(9000, yaw, 41, [](double v, double, double z) {
      return 1.3 * v * (1 + 0.3 * std::tanh(0.8 * z));
    });
    for (RegMethod m : {RegMethod::kTS, RegMethod::kDATS}) {
      const std::vector<std::vector<double>> params =
          m == RegMethod::kTS ? std::vector<std::vector<double>>{{1.3}, {0.7}, {0.01}}
                              : std::vector<std::vector<double>>{{1.2, 0.01, 0.8}, {0.9, 0.0, -3.0}, {100.0, 0.5, 10.0}};
      for (const auto& p : params) {
        INFO(maps::TraitsOf(m).name << " yaw=" << yaw << " p0=" << p[0]);
        // A third of the rows moved onto a half-width, a third onto a cell
        // edge of the fine table (to within the libm's rounding).
        VarianceSlice near = s;
        RegressionCalibrator c;
        c.method = m;
        c.gamma = gamma;
        c.params[0] = p;
        Rng rng(7);
        for (Eigen::Index i = 0; i < near.size(); ++i) {
          const double w = c.Apply(0, near.v(i), near.ego_dist(i), near.z(i));
          const double target =
              i % 3 == 0 ? levels.half_widths[static_cast<size_t>(1 + rng.Uniform() * 98)]
              : i % 3 == 1 ? std::floor(rng.Uniform(0.0, 4.0 * CoverageLevels::kCellsPerUnit)) /
                                 CoverageLevels::kCellsPerUnit
                           : -1.0;
          if (target >= 0.0) near.residual(i) = yaw ? target / std::sqrt(w) : target * std::sqrt(w);
        }
        for (const VarianceSlice* slice : {&s, &near}) {
          // The float32 pass is what is under test here.
          REQUIRE(McaFloatPassTakesRows(m, *slice));
          REQUIRE(McaFloatPassTakesParams(m, p.data(), gamma));
          const auto f = MakeVarianceObjective(m, VarianceLoss::kMca, *slice, gamma);
          const double value = f->Value(p.data());
          CHECK(SameBits(value, DoublePassMca(m, *slice, gamma, p.data())));
          CHECK(std::abs(value - [&] {
                  std::vector<double> r;
                  for (Eigen::Index i = 0; i < slice->size(); ++i) {
                    const double w = c.Apply(0, slice->v(i), slice->ego_dist(i), slice->z(i));
                    r.push_back(yaw ? slice->residual(i) * std::sqrt(w) : slice->residual(i) / std::sqrt(w));
                  }
                  return DirectMca(r);
                }()) < (slice == &s ? 1e-12 : 0.05));
        }
      }
    }
  }
  // Outside the float pass's range (a row's v above 1e15, a parameter above
  // 1e6) the double pass runs alone: the same definition.
  VarianceSlice wide = test::SimulateVariances(3000, false, 43, [](double v, double, double) { return v; });
  wide.v(17) = 1e16;
  const double T = 1.1;
  CHECK_FALSE(McaFloatPassTakesRows(RegMethod::kTS, wide));
  CHECK(SameBits(MakeVarianceObjective(RegMethod::kTS, VarianceLoss::kMca, wide, gamma)->Value(&T),
                 DoublePassMca(RegMethod::kTS, wide, gamma, &T)));
  const VarianceSlice plain = test::SimulateVariances(3000, false, 44, [](double v, double, double) { return v; });
  const double huge = 2e6;
  REQUIRE(McaFloatPassTakesRows(RegMethod::kTS, plain));
  CHECK_FALSE(McaFloatPassTakesParams(RegMethod::kTS, &huge, gamma));
  CHECK_FALSE(McaFloatPassTakesRows(RegMethod::kDepth, plain));
  CHECK(SameBits(MakeVarianceObjective(RegMethod::kTS, VarianceLoss::kMca, plain, gamma)->Value(&huge),
                 DoublePassMca(RegMethod::kTS, plain, gamma, &huge)));
}

TEST_CASE("MCA is near zero when calibrated and grows away from the truth", "[reg][mca]") {
  const VarianceSlice s = test::SimulateVariances(40000, false, 3, [](double v, double, double) { return v; });
  const auto f = MakeVarianceObjective(RegMethod::kTS, VarianceLoss::kMca, s, 0.3);
  auto at = [&](double t) { return f->Value(&t); };
  CHECK(at(1.0) < 1.0);  // percent; sampling error about 0.25
  CHECK(at(0.8) > at(0.9));
  CHECK(at(0.9) > at(1.0));
  CHECK(at(1.25) > at(1.1));
  CHECK(at(1.1) > at(1.0));
}

TEST_CASE("TS recovers a known variance scale", "[reg][recovery]") {
  for (bool yaw : {false, true}) {
    DYNAMIC_SECTION((yaw ? "yaw" : "linear")) {
      // The truth is v / T0 for variances, and a concentration v / T0 (a
      // variance T0 / v) for yaw.
      const double T0 = yaw ? 0.6 : 2.5;
      const VarianceSlice s = test::SimulateVariances(50000, yaw, 4, [&](double v, double, double) {
        return yaw ? T0 / v : v / T0;
      });
      for (VarianceLoss loss : {VarianceLoss::kMca, VarianceLoss::kGaussianNll}) {
        for (Fitter fitter : {Fitter::kDe, Fitter::kNlopt, Fitter::kAuto}) {
          RegressionFitOptions o = Options(RegMethod::kTS, loss);
          o.fitter = fitter;  // NLopt: derivative-free CRS2 for MCA
          const FitResult r = FitVarianceMap(o, s, 7);
          INFO(r.BriefReport());
          // MCA coverage errors are O(1/sqrt(n)) = 0.5 %, i.e. about 1 % in scale.
          CHECK(r.x[0] == Approx(T0).epsilon(0.03));
        }
      }
    }
  }
}

TEST_CASE("Gaussian-NLL TS has its closed-form optimum by every route", "[reg][golden]") {
  // d/dT of mean(0.5 log(v/T) + 0.5 r^2 T / v) = 0 gives T = 1 / mean(r^2 / v);
  // for a concentration, T = mean(kappa r^2).
  for (bool yaw : {false, true}) {
    const VarianceSlice s = test::SimulateVariances(8000, yaw, 5, [&](double v, double, double) { return yaw ? 1.4 / v : 0.6 * v; });
    double acc = 0;
    for (Eigen::Index i = 0; i < s.size(); ++i)
      acc += yaw ? s.v(i) * s.residual(i) * s.residual(i) : s.residual(i) * s.residual(i) / s.v(i);
    const double closed = yaw ? acc / s.size() : s.size() / acc;
    for (Fitter fitter : {Fitter::kDe, Fitter::kNlopt, Fitter::kCeres, Fitter::kAuto}) {
      RegressionFitOptions o = Options(RegMethod::kTS, VarianceLoss::kGaussianNll);
      o.fitter = fitter;
      const FitResult r = FitVarianceMap(o, s, 3);
      INFO(r.BriefReport());
      CHECK(r.x[0] == Approx(closed).epsilon(1e-6));
    }
  }
}

TEST_CASE("DA-TS recovers a density-dependent scale", "[reg][recovery]") {
  // True variance (1.6 v) phi(0.9 z), gamma 0.3.
  const VarianceSlice s = test::SimulateVariances(30000, false, 6, [](double v, double, double z) {
    return 1.6 * v * (1 + 0.3 * std::tanh(0.9 * z));
  });
  const FitResult ts = FitVarianceMap(Options(RegMethod::kTS), s, 8);
  for (VarianceLoss loss : {VarianceLoss::kGaussianNll, VarianceLoss::kMca}) {
    DYNAMIC_SECTION(VarianceLossName(loss)) {
      const FitResult r = FitVarianceMap(Options(RegMethod::kDATS, loss), s, 8);
      INFO(r.BriefReport() << " s=" << r.x[0] << " b=" << r.x[1] << " s_sigma=" << r.x[2]);
      RegressionCalibrator c;
      c.method = RegMethod::kDATS;
      c.gamma = 0.3;
      c.params[0] = r.x;
      // The likelihood pins the law down; MCA sees only the marginal
      // coverage, in which a scale mixture shows as mildly heavy tails, so
      // it identifies the density sensitivity more loosely.
      const double tolerance = loss == VarianceLoss::kGaussianNll ? 0.03 : 0.12;
      for (double z : {-2.0, -1.0, 0.0, 1.0, 2.0}) {
        const double v = 0.09;
        const double truth = 1.6 * v * (1 + 0.3 * std::tanh(0.9 * z));
        CHECK(c.Apply(0, v, 10, z) == Approx(truth).epsilon(tolerance));
      }
      if (loss == VarianceLoss::kGaussianNll) CHECK(r.x[2] == Approx(0.9).epsilon(0.1));
      CHECK(r.x[2] > 0.2);
      // TS can be calibrated on average (MCA is marginal) but not among the
      // low-density detections, whose variance it overestimates.
      std::vector<double> r_dats, r_ts;
      for (Eigen::Index i = 0; i < s.size(); ++i) {
        if (s.z(i) > -1.0) continue;
        r_dats.push_back(s.residual(i) / std::sqrt(c.Apply(0, s.v(i), 0, s.z(i))));
        r_ts.push_back(s.residual(i) * std::sqrt(ts.x[0] / s.v(i)));
      }
      INFO("low-density MCA: DA-TS " << DirectMca(r_dats) << ", TS " << DirectMca(r_ts));
      CHECK(DirectMca(r_dats) < 0.6 * DirectMca(r_ts));
    }
  }
}

TEST_CASE("Depth recovers an affine variance-distance law", "[reg][recovery]") {
  const double a0 = 0.004, b0 = 0.02;
  const VarianceSlice s = test::SimulateVariances(60000, false, 7, [&](double, double d, double) { return a0 * d + b0; });
  for (VarianceLoss loss : {VarianceLoss::kMca, VarianceLoss::kGaussianNll}) {
    const FitResult r = FitVarianceMap(Options(RegMethod::kDepth, loss), s, 9);
    INFO(r.BriefReport() << " a=" << r.x[0] << " b=" << r.x[1]);
    // Checked where the data are: the law at 10, 30 and 50 m.
    for (double d : {10.0, 30.0, 50.0}) CHECK(r.x[0] * d + r.x[1] == Approx(a0 * d + b0).epsilon(0.05));
  }
}

namespace {

// Two classes whose variances are off in opposite directions.
Detections TwoClassBoxes(int n, std::uint64_t seed) {
  Rng rng(seed);
  Detections d;
  d.class_names = {"car", "pedestrian"};
  d.sample.resize(n);
  d.label.resize(n);
  d.logit.resize(n);
  d.matched = ByteArray::Ones(n);
  d.center_dist = Eigen::ArrayXd::Constant(n, 0.3);
  d.ego_dist = Eigen::ArrayXd(n);
  d.density = Eigen::ArrayXd(n);
  d.mean = BoxArray::Zero(n, kBoxDims);
  d.var = BoxArray(n, kBoxDims);
  d.gt = BoxArray(n, kBoxDims);
  for (int i = 0; i < n; ++i) {
    d.sample(i) = i / 10;
    d.label(i) = i % 2;
    d.logit(i) = rng.Normal(1, 1);
    (*d.ego_dist)(i) = rng.Uniform(2, 50);
    (*d.density)(i) = rng.Uniform();
    const double scale = d.label(i) == 0 ? 0.4 : 2.5;  // true variance / predicted
    for (int k = 0; k < kBoxDims; ++k) {
      const double sd = 0.2 * std::exp(rng.Normal(0, 0.3));
      (*d.var)(i, k) = k == kYawColumn ? 1 / (sd * sd) : sd * sd;
      (*d.gt)(i, k) = rng.Normal(0, sd * std::sqrt(scale));
    }
  }
  return d;
}

std::vector<Eigen::Index> Rows(const Detections& d, bool first_half) {
  std::vector<Eigen::Index> r;
  for (Eigen::Index i = 0; i < d.size(); ++i)
    if ((i < d.size() / 2) == first_half) r.push_back(i);
  return r;
}

double MeanMcaOn(const Detections& d, const std::vector<Eigen::Index>& rows, const BoxArray& var) {
  // Class-averaged MCA over the seven outputs.
  double total = 0;
  for (int c = 0; c < 2; ++c) {
    for (int k = 0; k < kBoxDims; ++k) {
      std::vector<double> r;
      for (size_t j = 0; j < rows.size(); ++j) {
        const Eigen::Index i = rows[j];
        if (d.label(i) != c) continue;
        r.push_back(StandardisedResidual((*d.gt)(i, k), (*d.mean)(i, k), var(static_cast<Eigen::Index>(j), k), k == kYawColumn));
      }
      total += MiscalibrationArea(ComputeCoverage(r, McaVariant::kDesign), McaVariant::kDesign);
    }
  }
  return 100 * total / 14;
}

}  // namespace

TEST_CASE("class-wise fits beat global ones when classes differ", "[reg]") {
  const Detections d = TwoClassBoxes(40000, 10);
  const auto calib_rows = Rows(d, true), test_rows = Rows(d, false);
  RegressionFitOptions o = Options(RegMethod::kTS);
  o.thresholds = {0.0};
  const Artefact global = FitRegressionArtefact(d, calib_rows, o, ArtefactInput{});
  o.scope = Scope::kClasswise;
  const Artefact classwise = FitRegressionArtefact(d, calib_rows, o, ArtefactInput{});
  const double g = MeanMcaOn(d, test_rows, CalibratedVariances(global, global.fits[0], d, test_rows, "d"));
  const double c = MeanMcaOn(d, test_rows, CalibratedVariances(classwise, classwise.fits[0], d, test_rows, "d"));
  INFO("global " << g << " classwise " << c);
  CHECK(c < 0.5 * g);
  // The variances given (an evaluation's own) in place of the detections',
  // and float32 ones, give the same bits.
  BoxArray given(static_cast<Eigen::Index>(test_rows.size()), kBoxDims);
  for (size_t j = 0; j < test_rows.size(); ++j) given.row(static_cast<Eigen::Index>(j)) = d.var->row(test_rows[j]);
  const BoxArray from_d = CalibratedVariances(classwise, classwise.fits[0], d, test_rows, "d");
  CHECK((CalibratedVariances(classwise, classwise.fits[0], d, test_rows, given, "d") == from_d).all());
  Detections single = d;
  single.f32.var = d.var->cast<float>();
  single.var.reset();
  Detections rounded = d;
  *rounded.var = d.var->cast<float>().cast<double>();
  CHECK((CalibratedVariances(classwise, classwise.fits[0], single, test_rows, "d") ==
         CalibratedVariances(classwise, classwise.fits[0], rounded, test_rows, "d")).all());
  // The class temperatures are the inverse scales (v' = v / T, truth 0.4 v and 2.5 v).
  CHECK(std::get<RegressionCalibrator>(classwise.fits[0].classes[0].set).params[0][0] == Approx(1 / 0.4).epsilon(0.05));
  CHECK(std::get<RegressionCalibrator>(classwise.fits[0].classes[1].set).params[0][0] == Approx(1 / 2.5).epsilon(0.05));
  // Yaw is a concentration: kappa' = kappa / T with truth kappa / 0.4.
  CHECK(std::get<RegressionCalibrator>(classwise.fits[0].classes[0].set).params[6][0] == Approx(0.4).epsilon(0.05));
}

TEST_CASE("applying a regression artefact: each row and output takes its class's map, in any "
          "row order", "[reg][artefact]") {
  const Detections d = TwoClassBoxes(3000, 12);
  // Every third row, in reverse: the two classes interleaved and out of order.
  std::vector<Eigen::Index> rows;
  for (Eigen::Index i = d.size() - 1; i >= 0; i -= 3) rows.push_back(i);
  for (RegMethod m : kAllRegMethods) {
    DYNAMIC_SECTION(RegMethodName(m)) {
      RegressionFitOptions o = Options(m);
      o.scope = Scope::kClasswise;
      o.thresholds = {0.0};
      const Artefact a = FitRegressionArtefact(d, Rows(d, true), o, ArtefactInput{});
      const ThresholdFit& f = a.fits[0];
      const BoxArray w = CalibratedVariances(a, f, d, rows, "d");
      double worst = 0.0, other_class = 0.0;
      for (size_t j = 0; j < rows.size(); ++j) {
        const Eigen::Index i = rows[j];
        const auto& own = std::get<RegressionCalibrator>(f.SetFor(a.scope, d.label(i)));
        const auto& other = std::get<RegressionCalibrator>(f.SetFor(a.scope, 1 - d.label(i)));
        const double z = m == RegMethod::kDATS ? f.density->Z(d.label(i), (*d.density)(i)) : 0.0;
        for (int k = 0; k < kBoxDims; ++k) {
          const double scalar = own.Apply(k, (*d.var)(i, k), (*d.ego_dist)(i), z);
          const double x = w(static_cast<Eigen::Index>(j), k);
          worst = std::max(worst, std::abs(x - scalar) / scalar);
          other_class = std::max(other_class, std::abs(other.Apply(k, (*d.var)(i, k), (*d.ego_dist)(i), z) - scalar) / scalar);
          // TS's v / T and Depth's a d + b take no transcendental function: the same bits.
          if (m != RegMethod::kDATS) CHECK(x == scalar);
        }
      }
      INFO("largest relative difference from the scalar map " << worst);
      CHECK(worst <= 1e-14);
      CHECK(other_class > 0.1);  // the classes' maps differ (truth 0.4 v and 2.5 v)
      // CALIB_APPLY=scalar: the scalar definitions' bits, row by row.
      setenv("CALIB_APPLY", "scalar", 1);
      const BoxArray q = CalibratedVariances(a, f, d, rows, "d");
      unsetenv("CALIB_APPLY");
      CHECK((CalibratedVariances(a, f, d, rows, "d", MapPath::kScalar) == q).all());
      // Only DA-TS's last bits depend on the instruction set.
      CHECK(MapApplicationOf(a).empty() == (m != RegMethod::kDATS));
      for (size_t j = 0; j < rows.size(); ++j) {
        const Eigen::Index i = rows[j];
        const double z = m == RegMethod::kDATS ? f.density->Z(d.label(i), (*d.density)(i)) : 0.0;
        for (int k = 0; k < kBoxDims; ++k)
          CHECK(q(static_cast<Eigen::Index>(j), k) ==
                std::get<RegressionCalibrator>(f.SetFor(a.scope, d.label(i))).Apply(k, (*d.var)(i, k), (*d.ego_dist)(i), z));
      }
    }
  }
}

TEST_CASE("regression artefacts round-trip to identical variances", "[reg][artefact]") {
  const Detections d = TwoClassBoxes(3000, 11);
  const auto rows = Rows(d, true);
  const auto dir = test::TempDir("reg_artefact");
  for (RegMethod m : kAllRegMethods) {
    for (Scope scope : {Scope::kGlobal, Scope::kClasswise}) {
      DYNAMIC_SECTION(RegMethodName(m) << " " << ScopeName(scope)) {
        RegressionFitOptions o = Options(m);
        o.scope = scope;
        o.thresholds = {0.1, 0.5};
        const Artefact a = FitRegressionArtefact(d, rows, o, ArtefactInput{});
        const auto path = dir / (std::string(RegMethodName(m)) + std::string(ScopeName(scope)) + ".json");
        io::WriteArtefact(path, a);
        const Artefact b = io::ReadArtefact(path);
        CHECK(b.task() == Task::kRegression);
        CHECK(std::get<RegMethod>(b.method) == m);
        for (size_t k = 0; k < 2; ++k) {
          CHECK((CalibratedVariances(a, a.fits[k], d, rows, "d") == CalibratedVariances(b, b.fits[k], d, rows, "d")).all());
          CHECK(b.fits[k].fit.output_values == a.fits[k].fit.output_values);
        }
        const auto j = test::LoadJson(path);
        CHECK(j["fits"][0]["global"]["params"].contains("yaw"));
        CHECK(j["task"] == "regression");
      }
    }
  }
}

TEST_CASE("regression fits that cannot run fail clearly", "[reg]") {
  Detections d = TwoClassBoxes(400, 12);
  RegressionFitOptions o = Options(RegMethod::kTS);
  o.fitter = Fitter::kCeres;  // with MCA
  std::string why;
  CHECK_FALSE(o.IsValid(&why));
  o.fitter = Fitter::kDe;
  o.method = RegMethod::kDepth;
  d.ego_dist.reset();
  CHECK_THROWS_AS(FitRegressionArtefact(d, Rows(d, true), o, ArtefactInput{}), Error);
  d = TwoClassBoxes(400, 12);
  d.gt.reset();
  try {
    FitRegressionArtefact(d, Rows(d, true), Options(RegMethod::kTS), ArtefactInput{"f.h5", "", "", 0.4, 0});
    FAIL("fitted without gt");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kInvalidData);
    CHECK(std::string(e.what()).find("gt") != std::string::npos);
  }
}
