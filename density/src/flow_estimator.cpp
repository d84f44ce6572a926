// flow: the paper's RealNVP per class, trained by Adam.
#include <array>

#include "calib/density/flow_training.hpp"
#include "calib/density/real_nvp.hpp"
#include "calib/error.hpp"
#include "estimator_definitions.hpp"

namespace calib::density {
namespace {

const FlowTrainingOptions kTraining;
const RealNvpShape kShape;
constexpr std::array<std::string_view, 2> kLogScaleMaps = {"tanh", "linear"};
constexpr std::array<std::string_view, 2> kStandardizations = {"class", "none"};

const std::array<SettingSpec, 7> kFlowSettings = {{
    {"blocks", SettingKind::kInteger, static_cast<double>(kShape.blocks), 1, 1024, false, {}, {}, "affine coupling blocks"},
    {"hidden", SettingKind::kInteger, static_cast<double>(kShape.hidden), 1, 4096, false, {}, {},
     "hidden units of each block's two-layer MLP"},
    {"epochs", SettingKind::kInteger, static_cast<double>(kTraining.epochs), 1, 1e6, false, {}, {},
     "passes over the class's queries"},
    {"batch_size", SettingKind::kInteger, static_cast<double>(kTraining.batch_size), 1, 1e8, false, {}, {},
     "queries per Adam step"},
    {"learning_rate", SettingKind::kReal, kTraining.learning_rate, 0, 10, true, {}, {},
     "Adam's learning rate in the first epoch, decayed linearly to 0"},
    {"log_scale", SettingKind::kChoice, 0, 0, 0, false, kLogScaleMaps, "tanh",
     "the coupling's log-scale: tanh of the MLP's output (bounded) or the output itself"},
    {"standardize", SettingKind::kChoice, 0, 0, 0, false, kStandardizations, "class",
     "class: the flow sees each feature standardised by the class's mean and standard deviation "
     "(an exact change of variables); none: the raw features"},
}};

class FlowDensity : public ClassDensity {
 public:
  FlowDensity(RealNvp flow, std::vector<FitNote> notes) : flow_(std::move(flow)), notes_(std::move(notes)) {}
  Eigen::Index dims() const override { return flow_.shape().dims; }
  void LogDensity(const double* rows, Eigen::Index count, double* out) const override {
    flow_.LogDensity(rows, count, out);
  }
  ParameterSet Parameters() const override;
  std::vector<FitNote> Notes() const override { return notes_; }

 private:
  RealNvp flow_;
  std::vector<FitNote> notes_;
};

// The flat vector as named, stacked arrays: w1 [K, H, d1], b1 [K, H],
// w2 [K, 2 d2, H], b2 [K, 2 d2], then loc and log_sd [D].
struct ArrayPlan {
  std::string name;
  std::vector<Eigen::Index> shape;
  Eigen::Index offset_in_block;  // -1 for the base's arrays
  Eigen::Index size_per_block;
};

std::vector<ArrayPlan> PlanOf(const RealNvpShape& s) {
  const Eigen::Index k = s.blocks, h = s.hidden, d1 = s.first(), d2 = s.second();
  return {{"w1", {k, h, d1}, 0, h * d1},
          {"b1", {k, h}, h * d1, h},
          {"w2", {k, 2 * d2, h}, h * d1 + h, 2 * d2 * h},
          {"b2", {k, 2 * d2}, h * d1 + h + 2 * d2 * h, 2 * d2},
          {"loc", {s.dims}, -1, 0},
          {"log_sd", {s.dims}, -1, 0}};
}

ParameterSet FlowDensity::Parameters() const {
  const RealNvpShape& s = flow_.shape();
  const Eigen::VectorXd& p = flow_.parameters();
  const Eigen::Index base = s.blocks * s.block_size();
  ParameterSet out;
  out.arrays.push_back({"input_mean", {s.dims}, flow_.input_mean().array()});
  out.arrays.push_back({"input_scale", {s.dims}, flow_.input_scale().array()});
  for (const ArrayPlan& plan : PlanOf(s)) {
    NamedArray a{plan.name, plan.shape, {}};
    if (plan.offset_in_block < 0) {
      a.values = p.segment(plan.name == "loc" ? base : base + s.dims, s.dims).array();
    } else {
      a.values.resize(s.blocks * plan.size_per_block);
      for (int k = 0; k < s.blocks; ++k) {
        a.values.segment(k * plan.size_per_block, plan.size_per_block) =
            p.segment(k * s.block_size() + plan.offset_in_block, plan.size_per_block).array();
      }
    }
    out.arrays.push_back(std::move(a));
  }
  return out;
}

RealNvpShape ShapeOf(const Settings& s, Eigen::Index dims) {
  RealNvpShape shape;
  shape.dims = dims;
  shape.blocks = static_cast<int>(s.Integer("blocks"));
  shape.hidden = static_cast<int>(s.Integer("hidden"));
  shape.log_scale = s.Choice("log_scale") == "tanh" ? LogScaleMap::kTanh : LogScaleMap::kLinear;
  return shape;
}

FlowTrainingOptions TrainingOf(const Settings& s) {
  FlowTrainingOptions o;
  o.epochs = static_cast<int>(s.Integer("epochs"));
  o.batch_size = static_cast<int>(s.Integer("batch_size"));
  o.learning_rate = s.Real("learning_rate");
  return o;
}

Eigen::Index MinSamples(const Settings&, Eigen::Index) { return 2; }

std::unique_ptr<ClassDensity> Fit(const ClassRows& rows, const Settings& s, Rng& rng,
                                  const std::string& what) {
  const RowMatrixXd x = rows.Gather();
  const Eigen::Index d = x.cols();
  if (d < 2) {
    ThrowInvalidData(what + ": the flow needs at least 2 feature dimensions (a coupling block "
                            "splits them in two); use --estimator gda or gmm for 1");
  }
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(d), scale = Eigen::VectorXd::Ones(d);
  if (s.Choice("standardize") == "class") {
    mean = x.colwise().mean().transpose();
    scale = ((x.rowwise() - mean.transpose()).array().square().colwise().mean()).sqrt().transpose();
    // A constant feature is left unscaled (its spread is 0).
    for (Eigen::Index j = 0; j < d; ++j) {
      if (!(scale(j) > 0)) scale(j) = 1;
    }
  }
  const RealNvpShape shape = ShapeOf(s, d);
  RealNvp flow(shape, mean, scale, InitialRealNvpParameters(shape, rng));
  const FlowTrainingRecord record = TrainFlow(flow, x, TrainingOf(s), rng, what);
  return std::make_unique<FlowDensity>(
      std::move(flow), std::vector<FitNote>{{"last_epoch_nll", record.last_epoch_nll},
                                            {"epochs", static_cast<double>(record.epochs)}});
}

std::unique_ptr<ClassDensity> Load(const ParameterSet& p, Eigen::Index dims, const Settings& s,
                                   const std::string& what) {
  if (dims < 2) ThrowInvalidData(what + ": a flow needs at least 2 feature dimensions");
  const RealNvpShape shape = ShapeOf(s, dims);
  const Eigen::VectorXd mean = p.Get("input_mean", {dims}, what).values.matrix();
  const Eigen::VectorXd scale = p.Get("input_scale", {dims}, what).values.matrix();
  if (!mean.allFinite() || !(scale.array() > 0).all() || !scale.allFinite()) {
    ThrowInvalidData(what + ": arrays 'input_mean' and 'input_scale' must be finite, the scales positive");
  }
  Eigen::VectorXd flat(shape.parameter_count());
  const Eigen::Index base = shape.blocks * shape.block_size();
  for (const ArrayPlan& plan : PlanOf(shape)) {
    const NamedArray& a = p.Get(plan.name, plan.shape, what);
    if (!a.values.allFinite()) ThrowInvalidData(what + ": array '" + plan.name + "' holds a value that is not finite");
    if (plan.offset_in_block < 0) {
      flat.segment(plan.name == "loc" ? base : base + dims, dims) = a.values.matrix();
      continue;
    }
    for (int k = 0; k < shape.blocks; ++k) {
      flat.segment(k * shape.block_size() + plan.offset_in_block, plan.size_per_block) =
          a.values.segment(k * plan.size_per_block, plan.size_per_block).matrix();
    }
  }
  return std::make_unique<FlowDensity>(RealNvp(shape, mean, scale, std::move(flat)), std::vector<FitNote>{});
}

}  // namespace

const EstimatorDefinition& FlowEstimator() {
  static const EstimatorDefinition definition{
      "flow", "the paper's RealNVP per class: 32 affine coupling blocks, Adam over 60 epochs",
      kFlowSettings, MinSamples, Fit, Load, nullptr};
  return definition;
}

}  // namespace calib::density
