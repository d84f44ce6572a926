// The paper's RealNVP flow for one class: the features standardised per
// dimension (a fixed affine map, counted in the density), then K affine
// coupling blocks, each followed by a swap of the two halves, then a
// diagonal Gaussian base with a trainable mean and log standard deviation.
//
// Block k maps v = [a, b] (a the first floor(D/2) entries, b the rest) to
// [b * exp(s) + t, a], where (raw, t) = W2 relu(W1 a + b1) + b2 (a
// two-layer MLP of H hidden units, its output layer zero-initialised) and
// s = tanh(raw) (log_scale "tanh") or s = raw ("linear"); its log-Jacobian
// is sum s. So log q(x) = log N(z; loc, exp(log_sd)) + sum_k sum s_k
// - sum_j log scale_j, z the last block's output.
//
// Parameters are one flat vector, block after block: W1 [H, d1] row-major,
// b1 [H], W2 [2 d2, H] row-major (the first d2 rows give raw, the rest t),
// b2 [2 d2]; then loc [D] and log_sd [D].
#pragma once

#include <Eigen/Core>
#include <memory>

#include "calib/density/features.hpp"
#include "calib/rng.hpp"

namespace calib::density {

enum class LogScaleMap { kTanh, kLinear };

struct RealNvpShape {
  Eigen::Index dims = 2;
  int blocks = 32;
  int hidden = 32;
  LogScaleMap log_scale = LogScaleMap::kTanh;

  Eigen::Index first() const { return dims / 2; }      // d1: what the MLP reads
  Eigen::Index second() const { return dims - dims / 2; }  // d2: what it moves
  Eigen::Index block_size() const {
    return hidden * first() + hidden + 2 * second() * hidden + 2 * second();
  }
  Eigen::Index parameter_count() const { return blocks * block_size() + 2 * dims; }
};

// Buffers of one forward and backward pass, reused from batch to batch (a
// fresh buffer's pages cost a fault each on first touch). One per thread.
class RealNvpWorkspace {
 public:
  RealNvpWorkspace();
  ~RealNvpWorkspace();
  RealNvpWorkspace(RealNvpWorkspace&&) noexcept;
  RealNvpWorkspace& operator=(RealNvpWorkspace&&) noexcept;
  struct Buffers;
  Buffers& buffers() { return *buffers_; }

 private:
  std::unique_ptr<Buffers> buffers_;
};

class RealNvp {
 public:
  RealNvp(RealNvpShape shape, Eigen::VectorXd input_mean, Eigen::VectorXd input_scale,
          Eigen::VectorXd parameters);

  const RealNvpShape& shape() const { return shape_; }
  const Eigen::VectorXd& parameters() const { return parameters_; }
  Eigen::VectorXd& mutable_parameters() { return parameters_; }
  const Eigen::VectorXd& input_mean() const { return input_mean_; }
  const Eigen::VectorXd& input_scale() const { return input_scale_; }

  // log q of `count` rows (row-major, count x D).
  void LogDensity(const double* rows, Eigen::Index count, double* out) const;

  // The sum over the rows of -log q, and, added into `gradient` (parameter
  // layout), its derivative by every parameter.
  double NegativeLogLikelihood(const double* rows, Eigen::Index count,
                               Eigen::VectorXd* gradient) const;
  double NegativeLogLikelihood(const double* rows, Eigen::Index count, Eigen::VectorXd* gradient,
                               RealNvpWorkspace& workspace) const;

 private:
  RealNvpShape shape_;
  Eigen::VectorXd input_mean_, input_scale_;
  Eigen::VectorXd parameters_;
};

// Fresh parameters as PyTorch initialises nn.Linear (weights and biases
// uniform on +-1/sqrt(fan_in)), the output layers zero, the base standard
// normal.
Eigen::VectorXd InitialRealNvpParameters(const RealNvpShape& shape, Rng& rng);

}  // namespace calib::density
