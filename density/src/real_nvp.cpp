#include "calib/density/real_nvp.hpp"

#include <cassert>
#include <cmath>
#include <vector>

#include "calib/kernels/density_kernels.hpp"

namespace calib::density {
namespace {

// C = A B (or C += A B) on the dispatched SIMD pass, for row-major Eigen
// matrices, maps and column blocks of them.
template <typename A, typename B, typename C>
void Product(const A& a, const B& b, C&& c, bool accumulate) {
  assert(a.cols() == b.rows() && c.rows() == a.rows() && c.cols() == b.cols());
  kernels::ActiveDensityKernels().matrix_product(
      static_cast<std::size_t>(a.rows()), static_cast<std::size_t>(b.cols()), static_cast<std::size_t>(a.cols()),
      a.data(), static_cast<std::size_t>(a.outerStride()), b.data(), static_cast<std::size_t>(b.outerStride()),
      c.data(), static_cast<std::size_t>(c.outerStride()), accumulate);
}

// `m` transposed into `out` (row-major), for a product that needs it.
template <typename M>
const RowMatrixXd& Transposed(const M& m, RowMatrixXd& out) {
  out = m.transpose();
  return out;
}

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
  RowMatrixXd a, b, hidden_pre, log_scale, scale;
};

struct RealNvpWorkspace::Buffers {
  std::vector<BlockTape> tapes;
  RowMatrixXd z, next, u, dv, dprev, d_out, hidden, d_hidden, out, transposed, transposed_weights;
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
    t.hidden_pre.resize(count, h);
    Product(v.leftCols(d1), Transposed(w1, w.transposed_weights), t.hidden_pre, false);
    t.hidden_pre.rowwise() += b1.transpose();
    w.hidden = t.hidden_pre.cwiseMax(0.0);
    w.out.resize(count, 2 * d2);
    Product(w.hidden, Transposed(w2, w.transposed_weights), w.out, false);
    w.out.rowwise() += b2.transpose();
    t.log_scale = w.out.leftCols(d2);
    t.scale.resize(count, d2);
    kernels::ActiveDensityKernels().log_scales(t.log_scale.data(), static_cast<std::size_t>(t.log_scale.size()),
                                               s.log_scale == LogScaleMap::kTanh, t.scale.data());
    w.next.leftCols(d2) = (v.rightCols(d2).array() * t.scale.array() + w.out.rightCols(d2).array()).matrix();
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
    const auto scale = t.scale.array();
    const auto d_bprime = w.dv.leftCols(d2).array();
    // -log q holds -sum s: each s adds -1 beside b * e^s's derivative.
    if (s.log_scale == LogScaleMap::kTanh) {
      w.d_out.leftCols(d2) = ((d_bprime * t.b.array() * scale - 1.0) * (1.0 - t.log_scale.array().square())).matrix();
    } else {
      w.d_out.leftCols(d2) = (d_bprime * t.b.array() * scale - 1.0).matrix();
    }
    w.d_out.rightCols(d2) = w.dv.leftCols(d2);
    w.hidden = t.hidden_pre.cwiseMax(0.0);
    Product(Transposed(w.d_out, w.transposed), w.hidden, RowMap(g + l.w2, 2 * d2, h), true);
    VecMap(g + l.b2, 2 * d2) += w.d_out.colwise().sum().transpose();
    w.d_hidden.resize(count, h);
    Product(w.d_out, w2, w.d_hidden, false);
    w.d_hidden.array() *= (t.hidden_pre.array() > 0.0).cast<double>();
    Product(Transposed(w.d_hidden, w.transposed), t.a, RowMap(g + l.w1, h, d1), true);
    VecMap(g + l.b1, h) += w.d_hidden.colwise().sum().transpose();
    w.dprev.leftCols(d1) = w.dv.rightCols(d1);
    Product(w.d_hidden, w1, w.dprev.leftCols(d1), true);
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
