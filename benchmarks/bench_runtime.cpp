// The deployment runtime per detection: calib/runtime.hpp's Calibrate on a
// frame of 5000 detections, for every confidence method (class-wise) and the
// variance methods, beside libcalib's ApplyClassification (the code path of
// calib apply) on the same frame.
#include <benchmark/benchmark.h>

#include <map>

#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/math.hpp"
#include "calib/runtime.hpp"
#include "calib/simulate.hpp"

using namespace calib;

namespace {

constexpr int kFrame = 5000;
constexpr double kThreshold = 0.3;

const Detections& Data() {
  static const Detections d = [] {
    SimulationOptions o;
    o.seed = 5;
    o.samples = 400;
    return SimulateSplit(o, -1, 0);
  }();
  return d;
}

// The first kFrame detections above the threshold.
const std::vector<Eigen::Index>& Frame() {
  static const std::vector<Eigen::Index> rows = [] {
    std::vector<Eigen::Index> r;
    const Detections& d = Data();
    for (Eigen::Index i = 0; i < d.size() && r.size() < kFrame; ++i)
      if (math::Sigmoid(d.logit(i)) >= kThreshold) r.push_back(i);
    return r;
  }();
  return rows;
}

std::vector<Eigen::Index> AllRows() {
  std::vector<Eigen::Index> rows(static_cast<size_t>(Data().size()));
  for (size_t i = 0; i < rows.size(); ++i) rows[i] = static_cast<Eigen::Index>(i);
  return rows;
}

const Artefact& ClassificationArtefact(ClsMethod m) {
  static std::map<ClsMethod, Artefact> cache;
  auto it = cache.find(m);
  if (it == cache.end()) {
    ClassificationFitOptions o;
    o.method = m;
    o.scope = Scope::kClasswise;
    o.thresholds = {kThreshold};
    o.fitter = m == ClsMethod::kDAIR ? Fitter::kDe : Fitter::kCeres;
    it = cache.emplace(m, FitClassificationArtefact(Data(), AllRows(), o, {})).first;
  }
  return it->second;
}

const Artefact& RegressionArtefact(RegMethod m) {
  static std::map<RegMethod, Artefact> cache;
  auto it = cache.find(m);
  if (it == cache.end()) {
    RegressionFitOptions o;
    o.method = m;
    o.scope = Scope::kClasswise;
    o.thresholds = {kThreshold};
    o.fitter = Fitter::kCeres;
    o.loss = VarianceLoss::kGaussianNll;
    it = cache.emplace(m, FitRegressionArtefact(Data(), AllRows(), o, {})).first;
  }
  return it->second;
}

struct FrameInputs {
  std::vector<double> logit, density, ego, var, out;
  std::vector<int> label;
};

const FrameInputs& Inputs() {
  static const FrameInputs in = [] {
    FrameInputs f;
    const Detections& d = Data();
    for (Eigen::Index i : Frame()) {
      f.logit.push_back(d.logit(i));
      f.label.push_back(d.label(i));
      f.density.push_back((*d.density)(i));
      f.ego.push_back((*d.ego_dist)(i));
      for (int k = 0; k < kBoxDims; ++k) f.var.push_back((*d.var)(i, k));
    }
    f.out.resize(f.var.size());
    return f;
  }();
  return in;
}

void BM_RuntimeConfidence(benchmark::State& state) {
  const auto m = kAllClsMethods[state.range(0)];
  runtime::LoadOptions at;
  at.threshold = kThreshold;
  const auto c = runtime::ConfidenceCalibrator::FromJson(io::ArtefactToJson(ClassificationArtefact(m)), at);
  const FrameInputs& in = Inputs();
  std::vector<double> out(in.logit.size());
  for (auto _ : state) {
    c.CalibrateBatch(in.logit.size(), in.logit.data(), in.label.data(), in.density.data(), out.data());
    benchmark::DoNotOptimize(out.data());
  }
  state.SetLabel(std::string(ClsMethodName(m)));
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(in.logit.size()));
}
BENCHMARK(BM_RuntimeConfidence)->DenseRange(0, static_cast<int>(kAllClsMethods.size()) - 1);

void BM_LibcalibConfidence(benchmark::State& state) {
  const auto m = kAllClsMethods[state.range(0)];
  const Artefact& a = ClassificationArtefact(m);
  const ThresholdFit& f = *a.FitAt(kThreshold);
  const Detections& d = Data();
  const auto& rows = Frame();
  for (auto _ : state) {
    benchmark::DoNotOptimize(CalibratedConfidences(a, f, d, rows, "bench").data());
  }
  state.SetLabel(std::string(ClsMethodName(m)));
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(rows.size()));
}
BENCHMARK(BM_LibcalibConfidence)->DenseRange(0, static_cast<int>(kAllClsMethods.size()) - 1);

void BM_RuntimeVariance(benchmark::State& state) {
  const auto m = kAllRegMethods[state.range(0)];
  runtime::LoadOptions at;
  at.threshold = kThreshold;
  const auto c = runtime::VarianceCalibrator::FromJson(io::ArtefactToJson(RegressionArtefact(m)), at);
  FrameInputs in = Inputs();
  for (auto _ : state) {
    c.CalibrateBatch(in.label.size(), in.var.data(), in.label.data(), in.ego.data(), in.density.data(),
                     in.out.data());
    benchmark::DoNotOptimize(in.out.data());
  }
  state.SetLabel(std::string(RegMethodName(m)));
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(in.label.size()));
}
BENCHMARK(BM_RuntimeVariance)->DenseRange(0, static_cast<int>(kAllRegMethods.size()) - 1);

}  // namespace
