// Micro-benchmarks of the fit objectives and of whole DE fits.
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <array>
#include <numeric>
#include <string>
#include <vector>

#include "calib/calibrators.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/fitters/mca_scale_search.hpp"
#include "calib/math.hpp"
#include "calib/kernels/kernels.hpp"
#include "calib/rng.hpp"

using namespace calib;

namespace {

ConfidenceSlice Confidences(int n) {
  Rng rng(1);
  ConfidenceSlice s;
  s.logit.resize(n);
  s.z.resize(n);
  s.y.resize(n);
  for (int i = 0; i < n; ++i) {
    s.logit(i) = rng.Normal(0.3, 2.0);
    s.z(i) = rng.Normal();
    s.y(i) = rng.Uniform() < math::Sigmoid(0.6 * s.logit(i) - 0.3 + 0.3 * s.z(i)) ? 1.0 : 0.0;
  }
  return s;
}

VarianceSlice Variances(int n) {
  Rng rng(2);
  VarianceSlice s;
  s.v.resize(n);
  s.ego_dist.resize(n);
  s.z.resize(n);
  s.residual.resize(n);
  for (int i = 0; i < n; ++i) {
    s.v(i) = 0.05 * std::exp(rng.Normal(0, 0.4));
    s.ego_dist(i) = rng.Uniform(2, 60);
    s.z(i) = rng.Normal();
    s.residual(i) = rng.Normal(0, std::sqrt(1.5 * s.v(i)));
  }
  return s;
}

void BM_NllValue_DAPS(benchmark::State& state) {
  const ConfidenceSlice s = Confidences(static_cast<int>(state.range(0)));
  const auto f = MakeConfidenceObjective(ClsMethod::kDAPS, ConfidenceLoss::kNll, s, 0.2);
  const double x[4] = {0.6, -0.3, 0.5, -0.5};
  for (auto _ : state) benchmark::DoNotOptimize(f->Value(x));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_NllValue_DAPS)->Arg(84000);

void BM_NllGradient_DAPS(benchmark::State& state) {
  const ConfidenceSlice s = Confidences(static_cast<int>(state.range(0)));
  const auto f = MakeConfidenceObjective(ClsMethod::kDAPS, ConfidenceLoss::kNll, s, 0.2);
  const double x[4] = {0.6, -0.3, 0.5, -0.5};
  double g[4];
  for (auto _ : state) benchmark::DoNotOptimize(f->ValueAndGradient(x, g));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_NllGradient_DAPS)->Arg(84000);

void BM_McaObjective_DATS(benchmark::State& state) {
  const VarianceSlice s = Variances(static_cast<int>(state.range(0)));
  const auto f = MakeVarianceObjective(RegMethod::kDATS, VarianceLoss::kMca, s, 0.3);
  const double x[3] = {1.2, 0.001, 0.4};
  for (auto _ : state) benchmark::DoNotOptimize(f->Value(x));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_McaObjective_DATS)->Arg(36000);

// The same MCA by the metric path: residual array, O(N) coverage curve, area.
void BM_McaViaCoverageCurve_DATS(benchmark::State& state) {
  const VarianceSlice s = Variances(static_cast<int>(state.range(0)));
  RegressionCalibrator c;
  c.method = RegMethod::kDATS;
  c.gamma = 0.3;
  c.params[0] = {1.2, 0.001, 0.4};
  std::vector<double> r(static_cast<size_t>(s.size()));
  for (auto _ : state) {
    for (Eigen::Index i = 0; i < s.size(); ++i)
      r[static_cast<size_t>(i)] = s.residual(i) / std::sqrt(c.Apply(0, s.v(i), s.ego_dist(i), s.z(i)));
    benchmark::DoNotOptimize(MiscalibrationArea(ComputeCoverage(r, McaVariant::kDesign), McaVariant::kDesign));
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_McaViaCoverageCurve_DATS)->Arg(36000);

// DA-IR's objective: one isotonic fit of the feature and its in-sample
// clipped NLL per evaluation.
void BM_NllValue_DAIR(benchmark::State& state) {
  const ConfidenceSlice s = Confidences(static_cast<int>(state.range(0)));
  const auto f = MakeConfidenceObjective(ClsMethod::kDAIR, ConfidenceLoss::kNll, s, 0.2);
  const double x[3] = {0.8, 0.3, 0.1};
  for (auto _ : state) benchmark::DoNotOptimize(f->Value(x));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_NllValue_DAIR)->Arg(84000);

// The sorts of one DA-IR evaluation, u = 0.8 p + 0.3 z at 84,000 rows: the
// radix sort calib uses; the comparison sort of an index it replaced; the
// same comparison sort started from the rows' order by p (the order at
// theta = 0, the reuse a search over the angle might hope for).
std::vector<double> Feature(const ConfidenceSlice& s) {
  std::vector<double> u(static_cast<size_t>(s.size()));
  for (Eigen::Index i = 0; i < s.size(); ++i) u[static_cast<size_t>(i)] = 0.8 * math::Sigmoid(s.logit(i)) + 0.3 * s.z(i);
  return u;
}

void BM_IsotonicSort_Radix(benchmark::State& state) {
  const std::vector<double> u = Feature(Confidences(static_cast<int>(state.range(0))));
  IsotonicWorkspace w;
  for (auto _ : state) {
    SortOrder(u, &w);
    benchmark::DoNotOptimize(w.order.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_IsotonicSort_Radix)->Arg(84000)->Arg(2000);

void SortIndex(benchmark::State& state, bool from_p_order) {
  const ConfidenceSlice s = Confidences(static_cast<int>(state.range(0)));
  const std::vector<double> u = Feature(s);
  std::vector<size_t> start(u.size());
  std::iota(start.begin(), start.end(), size_t{0});
  if (from_p_order)
    std::sort(start.begin(), start.end(), [&](size_t a, size_t b) { return s.logit(a) < s.logit(b); });
  std::vector<size_t> order;
  for (auto _ : state) {
    order = start;
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return u[a] < u[b]; });
    benchmark::DoNotOptimize(order.data());
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
void BM_IsotonicSort_Comparison(benchmark::State& state) { SortIndex(state, false); }
BENCHMARK(BM_IsotonicSort_Comparison)->Arg(84000)->Arg(2000);
void BM_IsotonicSort_ComparisonFromPOrder(benchmark::State& state) { SortIndex(state, true); }
BENCHMARK(BM_IsotonicSort_ComparisonFromPOrder)->Arg(84000);

// A whole DA-IR fit by DE: the angle search (default) and the full
// three-parameter search.
void DeFitDair(benchmark::State& state, FeatureSearch search) {
  const ConfidenceSlice s = Confidences(static_cast<int>(state.range(0)));
  ClassificationFitOptions o;
  o.method = ClsMethod::kDAIR;
  o.feature_search = search;
  for (auto _ : state) benchmark::DoNotOptimize(FitConfidenceMap(o, s, 1));
}
void BM_DeFit_DAIR_Angle(benchmark::State& state) { DeFitDair(state, FeatureSearch::kAngle); }
BENCHMARK(BM_DeFit_DAIR_Angle)->Arg(20000)->Unit(benchmark::kMillisecond)->UseRealTime();
void BM_DeFit_DAIR_Full(benchmark::State& state) { DeFitDair(state, FeatureSearch::kFull); }
BENCHMARK(BM_DeFit_DAIR_Full)->Arg(20000)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_DeFit_DATS_Nll(benchmark::State& state) {
  const ConfidenceSlice s = Confidences(static_cast<int>(state.range(0)));
  ClassificationFitOptions o;
  o.method = ClsMethod::kDATS;
  for (auto _ : state) benchmark::DoNotOptimize(FitConfidenceMap(o, s, 1));
}
BENCHMARK(BM_DeFit_DATS_Nll)->Arg(20000)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_DeFit_DATS_Mca(benchmark::State& state) {
  const VarianceSlice s = Variances(static_cast<int>(state.range(0)));
  RegressionFitOptions o;
  o.method = RegMethod::kDATS;
  for (auto _ : state) benchmark::DoNotOptimize(FitVarianceMap(o, s, 1));
}
BENCHMARK(BM_DeFit_DATS_Mca)->Arg(20000)->Unit(benchmark::kMillisecond)->UseRealTime();

// Objective throughput per core on 1e5 rows through the objectives the fits
// call, by the instruction set chosen at run time (the label says which; run
// with CALIB_SIMD=avx2 or sse2 for a narrower one).
// Parameters as a fit ends with them: the default data's global fit at
// threshold 0.3 (calib sweep, 2026-12-16), not the identity. The identity's
// s_T = s_a = s_b = 0 puts every tanh argument at 0, where xsimd's tanh
// takes its polynomial branch for whole batches and skips the exponential
// one; fitted (and DE's candidate) parameters mix both branches in a batch,
// which costs about 1.8 times as much (docs/benchmarks.md).
std::vector<double> FittedParameters(ClsMethod m) {
  switch (m) {
    case ClsMethod::kTS: return {2.378};
    case ClsMethod::kPS: return {0.565, -0.411};
    case ClsMethod::kDATS: return {2.415, -1.747};
    case ClsMethod::kDAPS: return {0.586, -0.460, 0.796, -5.837};
    case ClsMethod::kBeta: return {0.588, 0.558, -0.391};
    default: return IdentityParameters(m);
  }
}

// Identity (arg 1 = 0) or fitted parameters (arg 1 = 1).
std::vector<double> BenchParameters(ClsMethod m, benchmark::State& state) {
  return state.range(1) == 0 ? IdentityParameters(m) : FittedParameters(m);
}

void BM_Objective_NllValue(benchmark::State& state) {
  const auto m = static_cast<ClsMethod>(state.range(0));
  static const ConfidenceSlice s = Confidences(100000);
  const auto f = MakeConfidenceObjective(m, ConfidenceLoss::kNll, s, 0.2);
  const std::vector<double> p = BenchParameters(m, state);
  for (auto _ : state) benchmark::DoNotOptimize(f->Value(p.data()));
  state.SetItemsProcessed(state.iterations() * s.size());
  state.SetLabel(std::string(maps::TraitsOf(m).name) + " " + std::string(kernels::ActiveKernels().isa) +
                 (state.range(1) == 0 ? " identity" : " fitted"));
}
BENCHMARK(BM_Objective_NllValue)
    ->ArgsProduct({{static_cast<int>(ClsMethod::kTS), static_cast<int>(ClsMethod::kPS),
                    static_cast<int>(ClsMethod::kDATS), static_cast<int>(ClsMethod::kDAPS),
                    static_cast<int>(ClsMethod::kBeta)},
                   {0, 1}});

void BM_Objective_NllValueAndGradient(benchmark::State& state) {
  const auto m = static_cast<ClsMethod>(state.range(0));
  static const ConfidenceSlice s = Confidences(100000);
  const auto f = MakeConfidenceObjective(m, ConfidenceLoss::kNll, s, 0.2);
  const std::vector<double> p = BenchParameters(m, state);
  double g[maps::kMaxParameters];
  for (auto _ : state) benchmark::DoNotOptimize(f->ValueAndGradient(p.data(), g));
  state.SetItemsProcessed(state.iterations() * s.size());
  state.SetLabel(std::string(maps::TraitsOf(m).name) + " " + std::string(kernels::ActiveKernels().isa) +
                 (state.range(1) == 0 ? " identity" : " fitted"));
}
BENCHMARK(BM_Objective_NllValueAndGradient)
    ->ArgsProduct({{static_cast<int>(ClsMethod::kTS), static_cast<int>(ClsMethod::kPS),
                    static_cast<int>(ClsMethod::kDATS), static_cast<int>(ClsMethod::kDAPS)},
                   {0, 1}});

// The auto route's pass: value, gradient and Hessian.
void BM_Objective_NllValueGradientHessian(benchmark::State& state) {
  const auto m = static_cast<ClsMethod>(state.range(0));
  static const ConfidenceSlice s = Confidences(100000);
  const auto f = MakeConfidenceObjective(m, ConfidenceLoss::kNll, s, 0.2);
  const std::vector<double> p = BenchParameters(m, state);
  double g[maps::kMaxParameters], h[maps::kMaxParameters * maps::kMaxParameters];
  for (auto _ : state) benchmark::DoNotOptimize(f->ValueGradientHessian(p.data(), g, h));
  state.SetItemsProcessed(state.iterations() * s.size());
  state.SetLabel(std::string(maps::TraitsOf(m).name) + " " + std::string(kernels::ActiveKernels().isa) +
                 (state.range(1) == 0 ? " identity" : " fitted"));
}
BENCHMARK(BM_Objective_NllValueGradientHessian)
    ->ArgsProduct({{static_cast<int>(ClsMethod::kTS), static_cast<int>(ClsMethod::kPS),
                    static_cast<int>(ClsMethod::kDATS), static_cast<int>(ClsMethod::kDAPS),
                    static_cast<int>(ClsMethod::kBeta)},
                   {1}});

// The exact search over one scale of the outputs (auto's regression TS on
// MCA), on n rows of squared standardised residuals.
void BM_BestOutputScale(benchmark::State& state) {
  const VarianceSlice s = Variances(static_cast<int>(state.range(0)));
  std::vector<double> squared(static_cast<size_t>(s.size()));
  for (Eigen::Index i = 0; i < s.size(); ++i) squared[static_cast<size_t>(i)] = s.residual(i) * s.residual(i) / s.v(i);
  std::int64_t breakpoints = 0;
  for (auto _ : state) {
    const OutputScale best = BestOutputScale(squared, false, 0.01, 100.0, McaVariant::kDesign);
    breakpoints = best.breakpoints;
    benchmark::DoNotOptimize(best.value);
  }
  state.SetItemsProcessed(state.iterations() * s.size());
  state.counters["breakpoints_per_row"] = static_cast<double>(breakpoints) / static_cast<double>(s.size());
}
BENCHMARK(BM_BestOutputScale)->Arg(3000)->Arg(36000);

void BM_Objective_Mca(benchmark::State& state) {
  const auto m = static_cast<RegMethod>(state.range(0));
  static const VarianceSlice s = Variances(100000);
  const auto f = MakeVarianceObjective(m, VarianceLoss::kMca, s, 0.3);
  // Arg 1: s_sigma 0.4 (most tanh arguments in the polynomial branch) or
  // -1.02, the default data's global fit of x at threshold 0.3 (both mixed).
  const double p[3] = {1.2, 0.001, state.range(1) == 0 ? 0.4 : -1.02};
  // Per core: the objective counts its chunks of rows in parallel otherwise.
  tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
  for (auto _ : state) benchmark::DoNotOptimize(f->Value(p));
  state.SetItemsProcessed(state.iterations() * s.size());
  // (Depth reads p as a = 1.2, b = 0.001: a d + b; it has no float32 pass.)
  std::string label = std::string(maps::TraitsOf(m).name) + " " + std::string(kernels::ActiveKernels().isa);
  if (m == RegMethod::kDATS) label += std::string(" s_sigma ") + (state.range(1) == 0 ? "0.4" : "-1.02");
  state.SetLabel(label);
}
BENCHMARK(BM_Objective_Mca)
    ->Args({static_cast<int>(RegMethod::kTS), 0})
    ->Args({static_cast<int>(RegMethod::kDepth), 0})
    ->ArgsProduct({{static_cast<int>(RegMethod::kDATS)}, {0, 1}});

}  // namespace
