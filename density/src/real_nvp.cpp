#include "calib/density/real_nvp.hpp"

#include <cassert>
#include <cmath>
#include <vector>

namespace calib::density {
namespace {

constexpr double kLog2Pi = 1.8378770664093454835606594728112;

using ConstRowMap = Eigen::Map<const RowMatrixXd>;
using RowMap = Eigen::Map<RowMatrixXd>;
using ConstVecMap = Eigen::Map<const Eigen::VectorXd>;
using VecMap = Eigen::Map<Eigen::VectorXd>;

// Offsets of one block's tensors in the flat parameter vector.
struct BlockLayout {
  Eigen::Index w1, b1, w2, b2;
};

BlockLayout LayoutOf(const RealNvpShape& s, int block) {
  BlockLayout l;
  l.w1 = block * s.block_size();
  l.b1 = l.w1 + s.hidden * s.first();
  l.w2 = l.b1 + s.hidden;
  l.b2 = l.w2 + 2 * s.second() * s.hidden;
  return l;
}

// What the backward pass needs of one block's forward pass.
struct BlockTape {
  RowMatrixXd a, b, hidden_pre, log_scale;
};

// The forward pass over `count` rows: the base's input z (count x D) and
// each row's log-Jacobian (the blocks' and the standardisation's), with
// the tapes when `tapes` is not null.
void Forward(const RealNvpShape& s, const Eigen::VectorXd& mean, const Eigen::VectorXd& scale,
             const double* p, const double* rows, Eigen::Index count, RowMatrixXd& v,
             Eigen::VectorXd& log_jacobian, std::vector<BlockTape>* tapes) {
  const Eigen::Index d1 = s.first(), d2 = s.second(), h = s.hidden;
  v = (ConstRowMap(rows, count, s.dims).rowwise() - mean.transpose()).array().rowwise() /
      scale.transpose().array();
  log_jacobian = Eigen::VectorXd::Constant(count, -scale.array().log().sum());
  RowMatrixXd next(count, s.dims);
  for (int k = 0; k < s.blocks; ++k) {
    const BlockLayout l = LayoutOf(s, k);
    const ConstRowMap w1(p + l.w1, h, d1), w2(p + l.w2, 2 * d2, h);
    const ConstVecMap b1(p + l.b1, h), b2(p + l.b2, 2 * d2);
    RowMatrixXd hidden_pre = (v.leftCols(d1) * w1.transpose()).rowwise() + b1.transpose();
    const RowMatrixXd out = (hidden_pre.cwiseMax(0.0) * w2.transpose()).rowwise() + b2.transpose();
    RowMatrixXd log_scale = out.leftCols(d2);
    if (s.log_scale == LogScaleMap::kTanh) log_scale = log_scale.array().tanh();
    next.leftCols(d2) = (v.rightCols(d2).array() * log_scale.array().exp() + out.rightCols(d2).array()).matrix();
    next.rightCols(d1) = v.leftCols(d1);
    log_jacobian += log_scale.rowwise().sum();
    if (tapes) {
      BlockTape& t = (*tapes)[static_cast<size_t>(k)];
      t.a = v.leftCols(d1);
      t.b = v.rightCols(d2);
      t.hidden_pre = std::move(hidden_pre);
      t.log_scale = std::move(log_scale);
    }
    v.swap(next);
  }
}

}  // namespace

RealNvp::RealNvp(RealNvpShape shape, Eigen::VectorXd input_mean, Eigen::VectorXd input_scale,
                 Eigen::VectorXd parameters)
    : shape_(shape),
      input_mean_(std::move(input_mean)),
      input_scale_(std::move(input_scale)),
      parameters_(std::move(parameters)) {
  assert(parameters_.size() == shape_.parameter_count());
}

void RealNvp::LogDensity(const double* rows, Eigen::Index count, double* out) const {
  RowMatrixXd z;
  Eigen::VectorXd log_jacobian;
  const double* p = parameters_.data();
  Forward(shape_, input_mean_, input_scale_, p, rows, count, z, log_jacobian, nullptr);
  const Eigen::Index base = shape_.blocks * shape_.block_size(), d = shape_.dims;
  const ConstVecMap loc(p + base, d), log_sd(p + base + d, d);
  const Eigen::ArrayXd inv_sd = (-log_sd.array()).exp();
  const double constant = -0.5 * static_cast<double>(d) * kLog2Pi - log_sd.sum();
  for (Eigen::Index i = 0; i < count; ++i) {
    const double quad = ((z.row(i).transpose() - loc).array() * inv_sd).square().sum();
    out[i] = constant - 0.5 * quad + log_jacobian(i);
  }
}

double RealNvp::NegativeLogLikelihood(const double* rows, Eigen::Index count,
                                      Eigen::VectorXd* gradient) const {
  const RealNvpShape& s = shape_;
  const Eigen::Index d1 = s.first(), d2 = s.second(), h = s.hidden, d = s.dims;
  const double* p = parameters_.data();
  std::vector<BlockTape> tapes(gradient ? static_cast<size_t>(s.blocks) : 0);
  RowMatrixXd z;
  Eigen::VectorXd log_jacobian;
  Forward(s, input_mean_, input_scale_, p, rows, count, z, log_jacobian, gradient ? &tapes : nullptr);
  const Eigen::Index base = s.blocks * s.block_size();
  const ConstVecMap loc(p + base, d), log_sd(p + base + d, d);
  const Eigen::ArrayXd inv_sd = (-log_sd.array()).exp();
  // standardised base coordinates (z - loc) / sd
  const RowMatrixXd u = (z.rowwise() - loc.transpose()).array().rowwise() * inv_sd.transpose();
  const double constant = -0.5 * static_cast<double>(d) * kLog2Pi - log_sd.sum();
  double nll = 0;
  for (Eigen::Index i = 0; i < count; ++i) {
    nll -= constant - 0.5 * u.row(i).squaredNorm() + log_jacobian(i);
  }
  if (!gradient) return nll;

  double* g = gradient->data();
  // d(-log N)/d loc = -sum u / sd; d/d log_sd = sum (1 - u^2).
  VecMap(g + base, d) -= (u.colwise().sum().transpose().array() * inv_sd).matrix();
  VecMap(g + base + d, d) += (static_cast<double>(count) - u.array().square().colwise().sum()).matrix().transpose();
  // dv: the loss's derivative by the current block output, (z - loc) / sd^2.
  RowMatrixXd dv = u.array().rowwise() * inv_sd.transpose();
  RowMatrixXd dprev(count, d), d_out(count, 2 * d2);
  for (int k = s.blocks - 1; k >= 0; --k) {
    const BlockLayout l = LayoutOf(s, k);
    const ConstRowMap w1(p + l.w1, h, d1), w2(p + l.w2, 2 * d2, h);
    const BlockTape& t = tapes[static_cast<size_t>(k)];
    // output [b * e^s + t, a]: the first d2 columns of dv belong to b', the rest to a.
    const Eigen::ArrayXXd scale = t.log_scale.array().exp();
    const auto d_bprime = dv.leftCols(d2).array();
    // -log q holds -sum s: each s adds -1 beside b * e^s's derivative.
    Eigen::ArrayXXd d_log_scale = d_bprime * t.b.array() * scale - 1.0;
    if (s.log_scale == LogScaleMap::kTanh) d_log_scale *= 1.0 - t.log_scale.array().square();
    d_out.leftCols(d2) = d_log_scale.matrix();
    d_out.rightCols(d2) = dv.leftCols(d2);
    const RowMatrixXd hidden = t.hidden_pre.cwiseMax(0.0);
    RowMap(g + l.w2, 2 * d2, h) += d_out.transpose() * hidden;
    VecMap(g + l.b2, 2 * d2) += d_out.colwise().sum().transpose();
    const RowMatrixXd d_hidden =
        ((d_out * w2).array() * (t.hidden_pre.array() > 0.0).cast<double>()).matrix();
    RowMap(g + l.w1, h, d1) += d_hidden.transpose() * t.a;
    VecMap(g + l.b1, h) += d_hidden.colwise().sum().transpose();
    dprev.leftCols(d1) = dv.rightCols(d1) + d_hidden * w1;
    dprev.rightCols(d2) = (d_bprime * scale).matrix();
    dv.swap(dprev);
  }
  return nll;
}

Eigen::VectorXd InitialRealNvpParameters(const RealNvpShape& s, Rng& rng) {
  Eigen::VectorXd p = Eigen::VectorXd::Zero(s.parameter_count());
  const double bound = 1.0 / std::sqrt(static_cast<double>(s.first()));
  for (int k = 0; k < s.blocks; ++k) {
    const BlockLayout l = LayoutOf(s, k);
    for (Eigen::Index j = l.w1; j < l.w2; ++j) p(j) = rng.Uniform(-bound, bound);  // W1 and b1
  }
  return p;
}

}  // namespace calib::density
