#include "calib/density/flow_training.hpp"

#include <tbb/parallel_for.h>

#include <cmath>
#include <numeric>
#include <vector>

#include "calib/error.hpp"

namespace calib::density {

bool FlowTrainingOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* text) {
    if (why) *why = text;
    return false;
  };
  if (epochs < 1) return fail("epochs must be at least 1");
  if (batch_size < 1) return fail("batch_size must be at least 1");
  if (!(learning_rate > 0) || !std::isfinite(learning_rate)) return fail("learning_rate must be positive");
  if (!(beta1 >= 0 && beta1 < 1) || !(beta2 >= 0 && beta2 < 1)) return fail("Adam's betas must be in [0, 1)");
  if (!(epsilon > 0)) return fail("Adam's epsilon must be positive");
  return true;
}

Adam::Adam(Eigen::Index size, const FlowTrainingOptions& options)
    : m_(Eigen::VectorXd::Zero(size)),
      v_(Eigen::VectorXd::Zero(size)),
      beta1_(options.beta1),
      beta2_(options.beta2),
      epsilon_(options.epsilon) {}

void Adam::Step(Eigen::VectorXd& parameters, const Eigen::VectorXd& gradient, double learning_rate) {
  ++steps_;
  m_ = m_ * beta1_ + gradient * (1 - beta1_);
  // addcmul's order: v + ((1 - beta2) g) g.
  v_ = v_ * beta2_ + ((1 - beta2_) * gradient).cwiseProduct(gradient);
  const double correction1 = 1 - std::pow(beta1_, steps_);
  const double correction2_sqrt = std::sqrt(1 - std::pow(beta2_, steps_));
  const double step_size = learning_rate / correction1;
  parameters.array() -= step_size * m_.array() / (v_.array().sqrt() / correction2_sqrt + epsilon_);
}

double BatchLoss::operator()(const RealNvp& flow, const double* rows, Eigen::Index count,
                             Eigen::VectorXd& gradient) {
  const Eigen::Index d = flow.shape().dims, size = flow.parameters().size();
  const auto chunks = static_cast<size_t>((count + kFlowChunkRows - 1) / kFlowChunkRows);
  if (workspaces_.size() < chunks) workspaces_.resize(chunks);
  gradients_.resize(std::max(gradients_.size(), chunks));
  losses_.resize(chunks);
  tbb::parallel_for(size_t{0}, chunks, [&](size_t c) {
    const Eigen::Index begin = static_cast<Eigen::Index>(c) * kFlowChunkRows;
    const Eigen::Index n = std::min(kFlowChunkRows, count - begin);
    gradients_[c].setZero(size);
    losses_[c] = flow.NegativeLogLikelihood(rows + begin * d, n, &gradients_[c], workspaces_[c]);
  });
  gradient.setZero(size);
  double loss = 0;
  for (size_t c = 0; c < chunks; ++c) {
    gradient += gradients_[c];
    loss += losses_[c];
  }
  const double scale = 1.0 / static_cast<double>(count);
  gradient *= scale;
  return loss * scale;
}

FlowTrainingRecord TrainFlow(RealNvp& flow, const RowMatrixXd& x, const FlowTrainingOptions& options,
                             Rng& rng, const std::string& what) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage(what + ": flow training options: " + why);
  if (x.cols() != flow.shape().dims || x.rows() < 1) ThrowUsage(what + ": the rows do not fit the flow's dimension");
  const Eigen::Index n = x.rows(), d = x.cols();
  Adam adam(flow.parameters().size(), options);
  std::vector<Eigen::Index> order(static_cast<size_t>(n));
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  RowMatrixXd batch(std::min<Eigen::Index>(options.batch_size, n), d);
  Eigen::VectorXd gradient;
  BatchLoss batch_loss;
  FlowTrainingRecord record;
  for (int epoch = 0; epoch < options.epochs; ++epoch) {
    // Fisher-Yates from the back, with calib's generator.
    for (Eigen::Index i = n - 1; i > 0; --i) {
      const auto j = static_cast<Eigen::Index>(rng.UniformInt(static_cast<std::uint64_t>(i + 1)));
      std::swap(order[static_cast<size_t>(i)], order[static_cast<size_t>(j)]);
    }
    const double lr = options.learning_rate * (1.0 - static_cast<double>(epoch) / options.epochs);
    double epoch_loss = 0;
    for (Eigen::Index begin = 0; begin < n; begin += options.batch_size) {
      const Eigen::Index count = std::min<Eigen::Index>(options.batch_size, n - begin);
      for (Eigen::Index i = 0; i < count; ++i) batch.row(i) = x.row(order[static_cast<size_t>(begin + i)]);
      const double loss = batch_loss(flow, batch.data(), count, gradient);
      if (!std::isfinite(loss) || !gradient.allFinite()) {
        throw Error(ErrorCode::kFitFailed,
                    what + ": the flow's training diverged in epoch " + std::to_string(epoch + 1) +
                        " (the loss is no longer finite); use a smaller --learning-rate");
      }
      epoch_loss += loss * static_cast<double>(count);
      adam.Step(flow.mutable_parameters(), gradient, lr);
    }
    record.last_epoch_nll = epoch_loss / static_cast<double>(n);
    record.epochs = epoch + 1;
  }
  return record;
}

}  // namespace calib::density
