// Training of one class's RealNVP (the paper's recipe): the mean negative
// log-likelihood of a batch minimised by Adam (PyTorch's update, betas 0.9
// and 0.999, eps 1e-8), epochs over a fresh seeded shuffle each, the last
// batch possibly smaller, the learning rate lr (1 - e / epochs) in epoch e
// (a linear decay to 0). A batch's gradient is summed over fixed chunks of
// rows in chunk order, so the same seed gives the same bits at any thread
// count.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "calib/density/real_nvp.hpp"
#include "calib/rng.hpp"

namespace calib::density {

struct FlowTrainingOptions {
  int epochs = 60;
  int batch_size = 256;
  double learning_rate = 1e-3;
  double beta1 = 0.9, beta2 = 0.999, epsilon = 1e-8;

  bool IsValid(std::string* why) const;
};

// Adam's state for a parameter vector.
class Adam {
 public:
  Adam(Eigen::Index size, const FlowTrainingOptions& options);
  // One step of PyTorch's Adam (torch.optim.Adam, single-tensor form).
  void Step(Eigen::VectorXd& parameters, const Eigen::VectorXd& gradient, double learning_rate);

 private:
  Eigen::VectorXd m_, v_;
  double beta1_, beta2_, epsilon_;
  int steps_ = 0;
};

// The mean negative log-likelihood of `count` rows (row-major) and its
// gradient, the rows split into chunks of kFlowChunkRows summed in order
// (in parallel; the chunks do not depend on the threads). The buffers of
// every chunk are kept from batch to batch.
inline constexpr Eigen::Index kFlowChunkRows = 64;
class BatchLoss {
 public:
  double operator()(const RealNvp& flow, const double* rows, Eigen::Index count, Eigen::VectorXd& gradient);

 private:
  std::vector<RealNvpWorkspace> workspaces_;
  std::vector<Eigen::VectorXd> gradients_;
  std::vector<double> losses_;
};

struct FlowTrainingRecord {
  double last_epoch_nll = 0;  // mean over the last epoch's rows
  int epochs = 0;
};

// Trains `flow` on rows x in place. Throws Error(kFitFailed) naming `what`
// when the loss stops being finite.
FlowTrainingRecord TrainFlow(RealNvp& flow, const RowMatrixXd& x, const FlowTrainingOptions& options,
                             Rng& rng, const std::string& what);

}  // namespace calib::density
