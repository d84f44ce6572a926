// The frame bootstrap's parts, each against what can be worked out by hand:
// resamples (counts, order, counts past 255, given resamples' errors), the
// identity resample (every frame once) giving the point figures, a
// resample's figures not depending on the others, the same bits at 1 and 2
// threads, the quantile rule and which pairs are compared.
#include <tbb/global_control.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <numeric>

#include "calib/bootstrap.hpp"
#include "calib/bootstrap_intervals.hpp"
#include "calib/error.hpp"
#include "calib/evaluate_artefact.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/kernels/kernels.hpp"
#include "calib/rng.hpp"
#include "calib/resamples.hpp"
#include "calib/simulate.hpp"
#include "calib/split.hpp"
#include "support.hpp"

using namespace calib;

namespace {

const std::vector<double> kGrid = {0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6};

// Every figure of `a` has the bits of `b`'s (NaN where b is NaN).
bool SameBits(const ReplicateFigures& a, const ReplicateFigures& b, int replicates) {
  for (int r = 0; r < replicates; ++r) {
    for (int m = 0; m < kNumMetrics; ++m) {
      const double x = a.Headline(r, m), y = b.Headline(r, m);
      if (std::memcmp(&x, &y, sizeof x) != 0) return false;
      for (size_t t = 0; t < a.thresholds(); ++t) {
        const double u = a.PerThreshold(r, t, m), v = b.PerThreshold(r, t, m);
        if (std::memcmp(&u, &v, sizeof u) != 0) return false;
      }
    }
  }
  return true;
}

std::vector<std::vector<std::int64_t>> Identity(std::int64_t frames, int resamples) {
  std::vector<std::int64_t> all(static_cast<size_t>(frames));
  std::iota(all.begin(), all.end(), std::int64_t{0});
  return std::vector<std::vector<std::int64_t>>(static_cast<size_t>(resamples), all);
}

}  // namespace

TEST_CASE("a resample draws as many frames as there are, and does not depend on the others", "[bootstrap]") {
  const Resamples few = Resamples::Draw(37, 20, 5);
  const Resamples many = Resamples::Draw(37, 100, 5);
  const Resamples other = Resamples::Draw(37, 20, 6);
  bool differs = false;
  for (int r = 0; r < 20; ++r) {
    std::int64_t drawn = 0;
    for (std::int64_t f = 0; f < 37; ++f) {
      drawn += few.Count(r, f);
      CHECK(few.Count(r, f) == many.Count(r, f));
      differs |= few.Count(r, f) != other.Count(r, f);
    }
    CHECK(drawn == 37);
  }
  CHECK(differs);
  // Weights of a block: the counts, zero in the lanes past the resamples.
  std::vector<double> w(37 * 8);
  many.Weights(96, 4, 8, w.data());
  for (std::int64_t f = 0; f < 37; ++f) {
    for (int j = 0; j < 8; ++j) CHECK(w[static_cast<size_t>(f * 8 + j)] == (j < 4 ? many.Count(96 + j, f) : 0));
  }
}

TEST_CASE("frames are drawn uniformly", "[bootstrap]") {
  // 4000 resamples of 10 frames: a frame's count is Binomial(10, 1/10), so
  // P(0) = 0.9^10 = 0.34868 and the mean count is 1; tolerances are about
  // five standard errors of 40000 counts (sd 0.0024 and 0.0047).
  const Resamples r = Resamples::Draw(10, 4000, 1);
  double zeros = 0, sum = 0;
  for (int k = 0; k < 4000; ++k)
    for (std::int64_t f = 0; f < 10; ++f) {
      zeros += r.Count(k, f) == 0;
      sum += static_cast<double>(r.Count(k, f));
    }
  CHECK(std::abs(zeros / 40000 - 0.348678) < 0.012);
  CHECK(sum == 40000);
}

TEST_CASE("given resamples: counts of 256 and more, and errors naming the entry", "[bootstrap]") {
  std::vector<std::vector<std::int64_t>> draws(2, std::vector<std::int64_t>(300, 7));
  for (size_t k = 0; k < 256; ++k) draws[1][k] = 1;
  for (size_t k = 256; k < 300; ++k) draws[1][k] = 299;
  const Resamples r = Resamples::FromDraws(300, draws, "test");
  CHECK(r.Count(0, 7) == 300);
  CHECK(r.Count(0, 1) == 0);
  CHECK(r.Count(1, 1) == 256);
  CHECK(r.Count(1, 299) == 44);
  std::vector<double> w(300 * 8);
  r.Weights(0, 2, 8, w.data());
  CHECK(w[7 * 8] == 300.0);
  CHECK(w[1 * 8 + 1] == 256.0);
  CHECK(w[299 * 8 + 1] == 44.0);

  draws[1].pop_back();
  CHECK_THROWS_WITH(Resamples::FromDraws(300, draws, "given"),
                    Catch::Contains("given: resample 1 draws 299 frames; each draws as many as there are frames, 300"));
  draws[1].push_back(300);
  try {
    Resamples::FromDraws(300, draws, "given");
    FAIL("accepted frame 300 of 300");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kUsage);
    CHECK_THAT(e.what(), Catch::Contains("resample 1, entry 299 is frame 300; frames are numbered 0 to 299"));
  }
}

TEST_CASE("the identity resample gives the point figures", "[bootstrap]") {
  // Every frame drawn once: the resample is the data, so each figure is the
  // evaluation's (to rounding: the bootstrap sums per frame first).
  for (const char* name : {"val_f32", "calibrated", "sparse_classes", "noreg"}) {
    DYNAMIC_SECTION(name) {
      const std::string path = std::string(CALIB_GOLDEN_DIR) + "/" + name + ".h5";
      const Detections d = io::ReadDetections(path);
      const auto rows = SelectPart(d.sample, std::string(name) == "sparse_classes" ? Part::kAll : Part::kTest, 0.4);
      const FrameIndex frames = IndexFrames(d.sample, rows);
      const Resamples once = Resamples::FromDraws(frames.size(), Identity(frames.size(), 3), "identity");
      std::vector<double> grid = kGrid;
      grid.push_back(0.99);  // nothing selected in sparse_classes
      for (const McaVariant variant : {McaVariant::kDesign, McaVariant::kUncertaintyToolbox}) {
        EvaluationOptions options;
        options.mca_variant = variant;
        const EvaluationInput in = MakeEvaluationInput(d, rows);
        const Evaluation point = Evaluate(in, grid, options);
        const ReplicateFigures reps = BootstrapEvaluate(in, frames, once, grid, options);
        for (int m = 0; m < kNumMetrics; ++m) {
          INFO(kMetricNames[m]);
          for (int r = 0; r < 3; ++r) {
            CHECK(calib::test::Close(std::isnan(reps.Headline(r, m)) ? std::nullopt : std::optional(reps.Headline(r, m)),
                                     point.metrics[m] ? nlohmann::json(*point.metrics[m]) : nlohmann::json(nullptr), 1e-12));
            for (size_t t = 0; t < grid.size(); ++t) {
              const double v = reps.PerThreshold(r, t, m);
              const auto& p = point.per_threshold[t].metrics[m];
              INFO("threshold " << grid[t]);
              CHECK(calib::test::Close(std::isnan(v) ? std::nullopt : std::optional(v),
                                       p ? nlohmann::json(*p) : nlohmann::json(nullptr), 1e-12));
            }
          }
        }
      }
    }
  }
}

TEST_CASE("same seed, same bits at 1 and 2 threads, and a resample's figures do not depend on the others",
          "[bootstrap]") {
  SimulationOptions sim;
  sim.samples = 300;
  const Detections d = SimulateSplit(sim, -1, 0);
  const auto rows = SelectPart(d.sample, Part::kAll, 0.4);
  const FrameIndex frames = IndexFrames(d.sample, rows);
  const EvaluationInput in = MakeEvaluationInput(d, rows);
  // An artefact's path as well: a TS map per threshold (tests/golden/bootstrap).
  const Artefact ts = io::ReadArtefact(std::string(CALIB_GOLDEN_DIR) + "/../bootstrap/cls_ts.json");
  const EvaluationRows evaluated{d, "simulated", rows};
  const auto run = [&](int threads, int replicates) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
    const Resamples resamples = Resamples::Draw(frames.size(), replicates, 42);
    std::pair<ReplicateFigures, ReplicateFigures> out;
    GridBootstrap own{frames, resamples, nullptr, &out.first};
    const Evaluation e = EvaluateOnGrid(in, evaluated, nullptr, "", kGrid, EvaluationOptions{}, nullptr, &own);
    GridBootstrap with{frames, resamples, &out.first, &out.second};
    EvaluateOnGrid(in, evaluated, &ts, "cls_ts.json", kGrid, EvaluationOptions{}, &e, &with);
    return out;
  };
  const auto one = run(1, 45), two = run(2, 45), fewer = run(2, 13);
  CHECK(SameBits(one.first, two.first, 45));
  CHECK(SameBits(one.second, two.second, 45));
  CHECK(SameBits(fewer.first, one.first, 13));
  CHECK(SameBits(fewer.second, one.second, 13));
  // The artefact changes the classification figures only.
  bool changed = false;
  for (int r = 0; r < 45; ++r) {
    changed |= one.first.Headline(r, int(Metric::kDece)) != one.second.Headline(r, int(Metric::kDece));
    CHECK(one.first.Headline(r, int(Metric::kKsXyz)) == one.second.Headline(r, int(Metric::kKsXyz)));
  }
  CHECK(changed);
}

TEST_CASE("the quantile rule by hand, and intervals where a resample is undefined", "[bootstrap]") {
  const std::vector<double> four = {1.0, 2.0, 3.0, 4.0};
  CHECK(Quantile(four, 0.0) == 1.0);
  CHECK(Quantile(four, 1.0) == 4.0);
  CHECK(Quantile(four, 0.25) == 1.75);  // h = 3 * 0.25 = 0.75
  CHECK(Quantile(four, 0.5) == 2.5);    // h = 1.5: from the upper neighbour, 3 - 1 * 0.5
  CHECK(Quantile(std::vector<double>{7.0}, 0.975) == 7.0);
  // 1000 values 0..999: h = 999 * 0.025 = 24.975 and 999 * 0.975 = 974.025.
  std::vector<double> thousand(1000);
  std::iota(thousand.begin(), thousand.end(), 0.0);
  const auto interval = PercentileInterval(thousand, 0.95);
  REQUIRE(interval);
  CHECK(interval->lo == Approx(24.975).epsilon(1e-13));
  CHECK(interval->hi == Approx(974.025).epsilon(1e-13));
  thousand[500] = std::nan("");
  CHECK(!PercentileInterval(thousand, 0.95));
}

TEST_CASE("a basic interval is the percentile interval reflected about the figure", "[bootstrap]") {
  const Detections d = io::ReadDetections(std::string(CALIB_GOLDEN_DIR) + "/val_f32.h5");
  const auto rows = SelectPart(d.sample, Part::kTest, 0.4);
  const FrameIndex frames = IndexFrames(d.sample, rows);
  const Resamples resamples = Resamples::Draw(frames.size(), 50, 3);
  const EvaluationInput in = MakeEvaluationInput(d, rows);
  const Evaluation point = Evaluate(in, kGrid, EvaluationOptions{});
  const ReplicateFigures reps = BootstrapEvaluate(in, frames, resamples, kGrid, EvaluationOptions{});
  const EvaluationIntervals percentile = IntervalsOf(point, reps, 0.9, IntervalKind::kPercentile);
  const EvaluationIntervals basic = IntervalsOf(point, reps, 0.9, IntervalKind::kBasic);
  for (int m = 0; m < kNumMetrics; ++m) {
    INFO(kMetricNames[m]);
    REQUIRE(percentile.headline[m].has_value() == basic.headline[m].has_value());
    if (!basic.headline[m]) continue;
    const double x = *point.metrics[m];
    CHECK(basic.headline[m]->lo == 2.0 * x - percentile.headline[m]->hi);
    CHECK(basic.headline[m]->hi == 2.0 * x - percentile.headline[m]->lo);
  }
  CHECK(IntervalKindName(IntervalKind::kBasic) == "basic");
}

TEST_CASE("which pairs are compared", "[bootstrap]") {
  const auto make = [](std::variant<ClsMethod, RegMethod> method, Scope scope, std::vector<double> grid) {
    Artefact a;
    a.method = method;
    a.scope = scope;
    for (double t : grid) {
      ThresholdFit f;
      f.threshold = t;
      a.fits.push_back(f);
    }
    return a;
  };
  const Artefact ts = make(ClsMethod::kTS, Scope::kGlobal, {0.1, 0.3});
  const Artefact dats = make(ClsMethod::kDATS, Scope::kGlobal, {0.1, 0.3});
  const Artefact dats_classwise = make(ClsMethod::kDATS, Scope::kClasswise, {0.1, 0.3});
  const Artefact dats_other_grid = make(ClsMethod::kDATS, Scope::kGlobal, {0.3});
  const Artefact daps = make(ClsMethod::kDAPS, Scope::kGlobal, {0.1, 0.3});
  const Artefact reg_ts = make(RegMethod::kTS, Scope::kGlobal, {0.1, 0.3});
  const Artefact reg_dats = make(RegMethod::kDATS, Scope::kGlobal, {0.1, 0.3});
  const std::vector<ComparedPair> pairs =
      PairsToCompare({&ts, &dats, &dats_classwise, &dats_other_grid, &daps, &reg_ts, &reg_dats});
  std::vector<std::tuple<size_t, size_t, bool>> got;
  for (const ComparedPair& p : pairs) got.emplace_back(p.a, p.b, p.classification);
  // Each artefact against the detector (0); DA-TS global against TS global
  // (same grid); regression DA-TS against regression TS. No TS classwise,
  // no PS: the classwise DA-TS and DA-PS have no naive method here.
  const std::vector<std::tuple<size_t, size_t, bool>> want = {
      {1, 0, true}, {2, 0, true}, {3, 0, true}, {4, 0, true}, {5, 0, true}, {6, 0, false}, {7, 0, false},
      {2, 1, true}, {7, 6, false}};
  CHECK(got == want);
}

TEST_CASE("calib evaluate --bootstrap: DESIGN 14's members, the terminal's intervals, usage errors",
          "[bootstrap][cli]") {
  const std::string dir = std::string(CALIB_GOLDEN_DIR) + "/../bootstrap/";
  const auto out = calib::test::TempDir("bootstrap_cli") / "e.json";
  const auto run = calib::test::RunCalib("evaluate --data '" + dir + "boot.h5' --part test --artefact '" + dir +
                                         "cls_ts.json' --bootstrap 30 --bootstrap-seed 9 --confidence 0.9 "
                                         "--thresholds 0.1,0.6 --json '" + out.string() + "'");
  INFO(run.output);
  REQUIRE(run.exit_status == 0);
  CHECK_THAT(run.output, Catch::Contains("90 % percentile intervals (frame bootstrap: 30 resamples of the 72 frames, seed 9"));
  CHECK_THAT(run.output, Catch::Contains("paired comparisons on the same resamples"));
  const nlohmann::json doc = calib::test::LoadJson(out);
  CHECK(doc["bootstrap"] == nlohmann::json({{"replicates", 30}, {"confidence", 0.9}, {"interval", "percentile"},
                                            {"seed", 9}, {"unit", "sample"}, {"frames", 72}}));
  for (const char* metric : {"dece", "laece", "laace", "nll", "brier", "mca_xyz", "mca_lwh", "mca_yaw", "ks_xyz"}) {
    INFO(metric);
    const auto& interval = doc["intervals"][metric];
    REQUIRE(interval.size() == 2);
    CHECK(interval[0].get<double>() <= interval[1].get<double>());
    CHECK(doc["per_threshold"][1]["intervals"][metric].size() == 2);
  }
  // 0.99 selects no detection (the highest score is 0.985): the figure and its interval are null.
  const auto sparse = calib::test::RunCalib("evaluate --data '" + dir +
                                            "boot.h5' --part test --thresholds 0.1,0.99 --bootstrap 5 --json -");
  REQUIRE(sparse.exit_status == 0);
  const nlohmann::json top = nlohmann::json::parse(sparse.output)["per_threshold"][1];
  CHECK(top["metrics"]["dece"].is_null());
  CHECK(top["intervals"]["dece"].is_null());
  // One artefact against the detector, on its (classification) metrics.
  REQUIRE(doc["comparisons"].size() == 5);
  CHECK(doc["comparisons"][0]["a"] == "cls TS global");
  CHECK(doc["comparisons"][0]["b"] == "uncalibrated");
  CHECK(doc["comparisons"][0]["metric"] == "dece");
  const auto plain = calib::test::RunCalib("evaluate --data '" + dir + "boot.h5' --part test --thresholds 0.1,0.6 --json -");
  REQUIRE(plain.exit_status == 0);
  const double uncalibrated = nlohmann::json::parse(plain.output)["metrics"]["dece"].get<double>();
  CHECK(doc["comparisons"][0]["difference"].get<double>() == doc["metrics"]["dece"].get<double>() - uncalibrated);

  for (const char* bad : {"--confidence 0.9", "--bootstrap-seed 1", "--interval basic", "--bootstrap 0",
                          "--bootstrap 10 --confidence 1", "--bootstrap 100001", "--bootstrap 10 --interval bca"}) {
    INFO(bad);
    CHECK(calib::test::RunCalib("evaluate --data '" + dir + "boot.h5' " + bad).exit_status == 2);
  }
}

TEST_CASE("the bootstrap's passes give the same bits on every instruction set", "[bootstrap][kernels]") {
  // A table of 50 cells over 40 frames, runs of 0 to 9 entries; weights are
  // counts 0..4; values and CDFs random doubles.
  Rng rng(3);
  constexpr size_t kLanes = kernels::kRunLanes;
  const std::int64_t cells = 50, frames = 40;
  std::vector<std::int64_t> start = {0};
  std::vector<std::int32_t> frame;
  for (std::int64_t c = 0; c < cells; ++c) {
    const auto n = static_cast<std::int64_t>(rng.UniformInt(10));
    for (std::int64_t e = 0; e < n; ++e) frame.push_back(static_cast<std::int32_t>(rng.UniformInt(frames)));
    start.push_back(static_cast<std::int64_t>(frame.size()));
  }
  std::vector<double> value(frame.size() * 4), weights(static_cast<size_t>(frames) * kLanes);
  std::vector<float> counts(weights.size());
  for (double& v : value) v = rng.Normal();
  for (size_t k = 0; k < weights.size(); ++k) counts[k] = static_cast<float>(weights[k] = static_cast<double>(rng.UniformInt(5)));
  std::vector<std::int32_t> band(frame.size());
  std::vector<double> cdf(frame.size()), n(kLanes, 0.0), before(kLanes, 0.0);
  for (size_t e = 0; e < frame.size(); ++e) {
    band[e] = 1 + static_cast<std::int32_t>(rng.UniformInt(3));
    cdf[e] = (static_cast<double>(e) + rng.Uniform()) / static_cast<double>(frame.size());
  }
  for (size_t e = 0; e < frame.size(); ++e)
    for (size_t j = 0; j < kLanes; ++j) n[j] += band[e] > 1 ? weights[static_cast<size_t>(frame[e]) * kLanes + j] : 0.0;
  const std::vector<double> levels = {0.0, 0.1, 0.35, 0.5, 1.0};
  std::vector<double> coverage(levels.size() * kLanes);
  for (double& c : coverage) c = static_cast<double>(rng.UniformInt(20));

  // Every pass's output on one instruction set, as bytes.
  const auto outputs = [&](const kernels::KernelTable& t) {
    std::vector<double> out;
    for (int width : {0, 2, 4}) {
      std::vector<double> sums(static_cast<size_t>(cells) * static_cast<size_t>(std::max(width, 1)) * kLanes);
      t.weighted_run_sums[static_cast<size_t>(width)](
          kernels::WeightedRuns{start.data(), cells, frame.data(), value.data(), width}, weights.data(), sums.data());
      out.insert(out.end(), sums.begin(), sums.end());
    }
    std::vector<double> f32(static_cast<size_t>(cells) * kLanes);
    t.weight_counts_f32(kernels::WeightedRuns{start.data(), cells, frame.data(), nullptr, 0}, counts.data(), f32.data());
    // The float pass gives the double pass's counts (width 0, first in out).
    CHECK(std::equal(f32.begin(), f32.end(), out.begin()));
    std::vector<double> best(kLanes, 0.0), bound(static_cast<size_t>(cells) * kLanes);
    std::vector<double> cumulative(static_cast<size_t>(cells + 1) * kLanes);
    for (std::int64_t k = 0; k < cells; ++k)
      for (size_t j = 0; j < kLanes; ++j)
        cumulative[static_cast<size_t>(k + 1) * kLanes + j] = cumulative[static_cast<size_t>(k) * kLanes + j] + out[static_cast<size_t>(k) * kLanes + j];
    std::vector<double> first(static_cast<size_t>(cells)), last(static_cast<size_t>(cells));
    for (std::int64_t k = 0; k < cells; ++k) {
      first[static_cast<size_t>(k)] = static_cast<double>(k) / cells;
      last[static_cast<size_t>(k)] = static_cast<double>(k + 1) / cells;
    }
    t.ks_bounds(cumulative.data(), kLanes, cells, first.data(), last.data(), n.data(), best.data(), bound.data());
    out.insert(out.end(), bound.begin(), bound.end());
    t.ks_walk(kernels::KsRows{frame.data(), band.data(), cdf.data()}, 0, static_cast<std::int64_t>(frame.size()), 1,
              weights.data(), before.data(), n.data(), best.data());
    out.insert(out.end(), best.begin(), best.end());
    for (bool toolbox : {false, true}) {
      std::vector<double> area(kLanes);
      t.coverage_area(coverage.data(), levels.data(), levels.size(), toolbox, n.data(), area.data());
      out.insert(out.end(), area.begin(), area.end());
    }
    return out;
  };
  const std::vector<const kernels::KernelTable*> tables = kernels::AvailableKernels();
  const std::vector<double> widest = outputs(*tables.front());
  for (const kernels::KernelTable* t : tables) {
    INFO(t->isa);
    const std::vector<double> here = outputs(*t);
    REQUIRE(here.size() == widest.size());
    CHECK(std::memcmp(here.data(), widest.data(), here.size() * sizeof(double)) == 0);
  }
  // The width-2 sums by hand for one cell.
  const auto c = static_cast<size_t>(std::find_if(start.begin() + 1, start.end(), [&](std::int64_t s) { return s > 0; }) - start.begin() - 1);
  double sum = 0.0;
  for (std::int64_t e = start[c]; e < start[c + 1]; ++e)
    sum += value[static_cast<size_t>(e) * 2] * weights[static_cast<size_t>(frame[static_cast<size_t>(e)]) * kLanes];
  std::vector<double> sums(static_cast<size_t>(cells) * 2 * kLanes);
  kernels::ActiveKernels().weighted_run_sums[2](kernels::WeightedRuns{start.data(), cells, frame.data(), value.data(), 2},
                                                 weights.data(), sums.data());
  CHECK(sums[c * 2 * kLanes] == sum);
}
