// Micro-benchmarks of the metric kernels and the reader. Run with
// build/bin/calib_benchmarks --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <vector>

#include "calib/evaluate.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/math.hpp"
#include "calib/metrics.hpp"
#include "calib/rng.hpp"
#include "calib/simulate.hpp"
#include "calib/split.hpp"

using namespace calib;

namespace {

std::vector<double> Residuals(size_t n) {
  Rng rng(1);
  std::vector<double> r(n);
  for (auto& v : r) v = 1.3 * rng.Normal();
  return r;
}

// The coverage curve as the definition reads: one pass per nominal level.
std::vector<double> CoveragePerLevel(const std::vector<double>& r) {
  const auto& levels = LevelsOf(McaVariant::kDesign);
  std::vector<double> c(levels.levels.size());
  for (size_t k = 0; k < c.size(); ++k) {
    size_t count = 0;
    for (double v : r) count += std::abs(v) <= levels.half_widths[k];
    c[k] = static_cast<double>(count) / static_cast<double>(r.size());
  }
  return c;
}

void BM_CoverageLinear(benchmark::State& state) {
  const auto r = Residuals(static_cast<size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(ComputeCoverage(r, McaVariant::kDesign));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_CoverageLinear)->Arg(1000)->Arg(100000);

void BM_CoveragePerLevel(benchmark::State& state) {
  const auto r = Residuals(static_cast<size_t>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(CoveragePerLevel(r));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_CoveragePerLevel)->Arg(1000)->Arg(100000);

void BM_ClassificationMetrics(benchmark::State& state) {
  const auto n = static_cast<size_t>(state.range(0));
  Rng rng(2);
  std::vector<double> s(n), d(n);
  std::vector<std::uint8_t> y(n);
  for (size_t i = 0; i < n; ++i) {
    s[i] = rng.Uniform();
    y[i] = rng.Uniform() < s[i];
    d[i] = 2 * rng.Uniform();
  }
  for (auto _ : state) benchmark::DoNotOptimize(ComputeClassificationMetrics(s, y, d, {}));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_ClassificationMetrics)->Arg(100000);

void BM_KsChiSquare(benchmark::State& state) {
  auto r = Residuals(static_cast<size_t>(state.range(0)));
  for (auto& v : r) v = v * v * 3;
  for (auto _ : state) benchmark::DoNotOptimize(KsChiSquare(r, 3.0));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_KsChiSquare)->Arg(100000);

// The whole evaluation of a simulated validation split's test part at the
// paper's 12 thresholds (about 150k detections for 6000 samples).
void BM_EvaluateValTest(benchmark::State& state) {
  SimulationOptions sim;
  sim.samples = static_cast<int>(state.range(0));
  const Detections d = SimulateSplit(sim, -1, 0);
  const EvaluationInput in = MakeEvaluationInput(d, SelectPart(d.sample, Part::kTest, 0.4));
  EvaluationOptions options;
  options.keep_curves = false;
  const std::vector<double> grid = {0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6};
  for (auto _ : state) benchmark::DoNotOptimize(Evaluate(in, grid, options));
  state.SetItemsProcessed(state.iterations() * in.label.size());
}
BENCHMARK(BM_EvaluateValTest)->Arg(6000)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ReadDetections(benchmark::State& state) {
  SimulationOptions sim;
  sim.samples = 6000;
  const auto path = std::filesystem::temp_directory_path() / "calib_bench_read.h5";
  io::WriteOptions write;
  write.floats = io::FloatStorage::kFloat32;
  io::WriteDetections(path, SimulateSplit(sim, -1, 0), write);
  Eigen::Index rows = 0;
  for (auto _ : state) {
    const Detections d = io::ReadDetections(path);
    rows = d.size();
    benchmark::DoNotOptimize(d.logit.data());
  }
  state.SetItemsProcessed(state.iterations() * rows);
  std::filesystem::remove(path);
}
BENCHMARK(BM_ReadDetections)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
