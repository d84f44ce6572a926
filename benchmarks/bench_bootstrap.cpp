// The frame bootstrap's cost against a fresh evaluation (issue 29, item 4):
// on the whole simulated validation split (the default `calib synth` file,
// --part all) at the paper's 12 thresholds, one fresh evaluation, the
// bootstrap's fixed cost (its per-frame statistics and 8 resamples, one
// block) and 1000 resamples. The cost of a replicate is
// (BM_BootstrapEvaluate/1000 - BM_BootstrapEvaluate/8) / 992. Run with
//   build/bin/calib_benchmarks --benchmark_filter=Bootstrap --benchmark_repetitions=5
//     --benchmark_report_aggregates_only=true
// (benchmarks/bootstrap_cost.sh times the whole command beside the Python peer.)
// Each runs on one thread (the CPU time is then the work, which a shared
// machine disturbs less than the wall time of a parallel run).
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <vector>

#include "calib/bootstrap.hpp"
#include "calib/evaluate.hpp"
#include "calib/resamples.hpp"
#include "calib/simulate.hpp"
#include "calib/split.hpp"

using namespace calib;

namespace {

struct Split {
  Detections d;
  std::vector<Eigen::Index> rows;
  EvaluationInput in;
  FrameIndex frames;
};

const Split& DefaultSplit() {
  static const Split split = [] {
    Split s;
    s.d = SimulateSplit(SimulationOptions{}, -1, 0);
    s.rows = SelectPart(s.d.sample, Part::kAll, 0.4);
    s.in = MakeEvaluationInput(s.d, s.rows);
    s.frames = IndexFrames(s.d.sample, s.rows);
    return s;
  }();
  return split;
}

const std::vector<double> kGrid = {0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6};

EvaluationOptions NoCurves() {
  EvaluationOptions options;
  options.keep_curves = false;
  return options;
}

void BM_BootstrapFreshEvaluation(benchmark::State& state) {
  const tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
  const Split& s = DefaultSplit();
  for (auto _ : state) benchmark::DoNotOptimize(Evaluate(s.in, kGrid, NoCurves()));
  state.SetItemsProcessed(state.iterations() * s.in.label.size());
}
BENCHMARK(BM_BootstrapFreshEvaluation)->Unit(benchmark::kMillisecond);

void BM_BootstrapDraw(benchmark::State& state) {
  const tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
  const Split& s = DefaultSplit();
  for (auto _ : state)
    benchmark::DoNotOptimize(Resamples::Draw(s.frames.size(), static_cast<int>(state.range(0)), 0));
}
BENCHMARK(BM_BootstrapDraw)->Arg(1000)->Unit(benchmark::kMillisecond);

void BM_BootstrapEvaluate(benchmark::State& state) {
  const tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
  const Split& s = DefaultSplit();
  const Resamples resamples = Resamples::Draw(s.frames.size(), static_cast<int>(state.range(0)), 0);
  for (auto _ : state) benchmark::DoNotOptimize(BootstrapEvaluate(s.in, s.frames, resamples, kGrid, NoCurves()));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_BootstrapEvaluate)->Arg(8)->Arg(1000)->Unit(benchmark::kMillisecond);

}  // namespace
