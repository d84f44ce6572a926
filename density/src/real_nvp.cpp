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

}  // namespace

// What the backward pass needs of one block's forward pass.
struct BlockTape {
  RowMatrixXd a, b, hidden_pre, log_scale;
};

struct RealNvpWorkspace::Buffers {
  std::vector<BlockTape> tapes;
  RowMatrixXd z, next, u, dv, dprev, d_out, hidden, d_hidden, out;
  Eigen::VectorXd log_jacobian;
};

RealNvpWorkspace::RealNvpWorkspace() : buffers_(std::make_unique<Buffers>()) {}
RealNvpWorkspace::~RealNvpWorkspace() = default;
RealNvpWorkspace::RealNvpWorkspace(RealNvpWorkspace&&) noexcept = default;
RealNvpWorkspace& RealNvpWorkspace::operator=(RealNvpWorkspace&&) noexcept = default;

namespace {

// The forward pass over `count` rows: the base's input w.z (count x D) and
// each row's log-Jacobian w.log_jacobian (the blocks' and the
// standardisation's), with the tapes when `tape` is set.
void Forward(const RealNvpShape& s, const Eigen::VectorXd& mean, const Eigen::VectorXd& scale,
             const double* p, const double* rows, Eigen::Index count, RealNvpWorkspace::Buffers& w,
             bool tape) {
  const Eigen::Index d1 = s.first(), d2 = s.second(), h = s.hidden;
  RowMatrixXd& v = w.z;
  v = (ConstRowMap(rows, count, s.dims).rowwise() - mean.transpose()).array().rowwise() /
      scale.transpose().array();
  w.log_jacobian.setConstant(count, -scale.array().log().sum());
  w.next.resize(count, s.dims);
  if (tape) w.tapes.resize(static_cast<size_t>(s.blocks));
  BlockTape scratch;
  for (int k = 0; k < s.blocks; ++k) {
    const BlockLayout l = LayoutOf(s, k);
    const ConstRowMap w1(p + l.w1, h, d1), w2(p + l.w2, 2 * d2, h);
    const ConstVecMap b1(p + l.b1, h), b2(p + l.b2, 2 * d2);
    BlockTape& t = tape ? w.tapes[static_cast<size_t>(k)] : scratch;
    t.hidden_pre.noalias() = v.leftCols(d1) * w1.transpose();
    t.hidden_pre.rowwise() += b1.transpose();
    w.hidden = t.hidden_pre.cwiseMax(0.0);
    w.out.noalias() = w.hidden * w2.transpose();
    w.out.rowwise() += b2.transpose();
    t.log_scale = w.out.leftCols(d2);
    if (s.log_scale == LogScaleMap::kTanh) t.log_scale = t.log_scale.array().tanh();
    w.next.leftCols(d2) = (v.rightCols(d2).array() * t.log_scale.array().exp() + w.out.rightCols(d2).array()).matrix();
    w.next.rightCols(d1) = v.leftCols(d1);
    w.log_jacobian += t.log_scale.rowwise().sum();
    if (tape) {
      t.a = v.leftCols(d1);
      t.b = v.rightCols(d2);
    }
    v.swap(w.next);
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
  RealNvpWorkspace workspace;
  RealNvpWorkspace::Buffers& w = workspace.buffers();
  const double* p = parameters_.data();
  Forward(shape_, input_mean_, input_scale_, p, rows, count, w, false);
  const Eigen::Index base = shape_.blocks * shape_.block_size(), d = shape_.dims;
  const ConstVecMap loc(p + base, d), log_sd(p + base + d, d);
  const Eigen::ArrayXd inv_sd = (-log_sd.array()).exp();
  const double constant = -0.5 * static_cast<double>(d) * kLog2Pi - log_sd.sum();
  for (Eigen::Index i = 0; i < count; ++i) {
    const double quad = ((w.z.row(i).transpose() - loc).array() * inv_sd).square().sum();
    out[i] = constant - 0.5 * quad + w.log_jacobian(i);
  }
}

double RealNvp::NegativeLogLikelihood(const double* rows, Eigen::Index count,
                                      Eigen::VectorXd* gradient) const {
  RealNvpWorkspace workspace;
  return NegativeLogLikelihood(rows, count, gradient, workspace);
}

double RealNvp::NegativeLogLikelihood(const double* rows, Eigen::Index count, Eigen::VectorXd* gradient,
                                      RealNvpWorkspace& workspace) const {
  const RealNvpShape& s = shape_;
  const Eigen::Index d1 = s.first(), d2 = s.second(), h = s.hidden, d = s.dims;
  const double* p = parameters_.data();
  RealNvpWorkspace::Buffers& w = workspace.buffers();
  Forward(s, input_mean_, input_scale_, p, rows, count, w, gradient != nullptr);
  const Eigen::Index base = s.blocks * s.block_size();
  const ConstVecMap loc(p + base, d), log_sd(p + base + d, d);
  const Eigen::ArrayXd inv_sd = (-log_sd.array()).exp();
  // standardised base coordinates (z - loc) / sd
  w.u = (w.z.rowwise() - loc.transpose()).array().rowwise() * inv_sd.transpose();
  const double constant = -0.5 * static_cast<double>(d) * kLog2Pi - log_sd.sum();
  double nll = 0;
  for (Eigen::Index i = 0; i < count; ++i) {
    nll -= constant - 0.5 * w.u.row(i).squaredNorm() + w.log_jacobian(i);
  }
  if (!gradient) return nll;

  double* g = gradient->data();
  // d(-log N)/d loc = -sum u / sd; d/d log_sd = sum (1 - u^2).
  VecMap(g + base, d) -= (w.u.colwise().sum().transpose().array() * inv_sd).matrix();
  VecMap(g + base + d, d) += (static_cast<double>(count) - w.u.array().square().colwise().sum()).matrix().transpose();
  // dv: the loss's derivative by the current block output, (z - loc) / sd^2.
  w.dv = w.u.array().rowwise() * inv_sd.transpose();
  w.dprev.resize(count, d);
  w.d_out.resize(count, 2 * d2);
  for (int k = s.blocks - 1; k >= 0; --k) {
    const BlockLayout l = LayoutOf(s, k);
    const ConstRowMap w1(p + l.w1, h, d1), w2(p + l.w2, 2 * d2, h);
    const BlockTape& t = w.tapes[static_cast<size_t>(k)];
    // output [b * e^s + t, a]: the first d2 columns of dv belong to b', the rest to a.
    const auto scale = t.log_scale.array().exp();
    const auto d_bprime = w.dv.leftCols(d2).array();
    // -log q holds -sum s: each s adds -1 beside b * e^s's derivative.
    if (s.log_scale == LogScaleMap::kTanh) {
      w.d_out.leftCols(d2) = ((d_bprime * t.b.array() * scale - 1.0) * (1.0 - t.log_scale.array().square())).matrix();
    } else {
      w.d_out.leftCols(d2) = (d_bprime * t.b.array() * scale - 1.0).matrix();
    }
    w.d_out.rightCols(d2) = w.dv.leftCols(d2);
    w.hidden = t.hidden_pre.cwiseMax(0.0);
    RowMap(g + l.w2, 2 * d2, h).noalias() += w.d_out.transpose() * w.hidden;
    VecMap(g + l.b2, 2 * d2) += w.d_out.colwise().sum().transpose();
    w.d_hidden.noalias() = w.d_out * w2;
    w.d_hidden.array() *= (t.hidden_pre.array() > 0.0).cast<double>();
    RowMap(g + l.w1, h, d1).noalias() += w.d_hidden.transpose() * t.a;
    VecMap(g + l.b1, h) += w.d_hidden.colwise().sum().transpose();
    w.dprev.leftCols(d1) = w.dv.rightCols(d1);
    w.dprev.leftCols(d1).noalias() += w.d_hidden * w1;
    w.dprev.rightCols(d2) = (d_bprime * scale).matrix();
    w.dv.swap(w.dprev);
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
