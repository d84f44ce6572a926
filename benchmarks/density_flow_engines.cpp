// The flow's engine, chosen by measuring (docs/choices.md, "The flow's
// engine"): one epoch of the paper's RealNVP trained by calib's own Eigen
// implementation (analytic gradients, calib/density/flow_training.hpp) and
// by libtorch's C++ API (Debian libtorch-dev 1.13.1: autograd and
// torch::optim::Adam), on the same data, batch size and threads, in float64
// (calib's arithmetic) and in float32 (libtorch's usual one). Both run the
// same architecture: per-class standardisation, B affine coupling blocks
// with swap, two-layer MLPs of H hidden units with zero-initialised outputs,
// tanh log-scale, a trainable diagonal Gaussian base.
//
//   calib_density_flow_engines [N] [D] [BLOCKS] [THREADS] [EPOCHS]
//
// prints the median seconds per epoch of each engine and the ratios.
#include <tbb/global_control.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "calib/density/flow_training.hpp"
#include "calib/density/real_nvp.hpp"
#include "calib/rng.hpp"

namespace {

using calib::density::RowMatrixXd;

struct Coupling : torch::nn::Module {
  Coupling(int64_t d1, int64_t d2, int64_t hidden, torch::Dtype dtype)
      : d1(d1), d2(d2),
        inner(register_module("inner", torch::nn::Linear(d1, hidden))),
        outer(register_module("outer", torch::nn::Linear(hidden, 2 * d2))) {
    torch::NoGradGuard no_grad;
    outer->weight.zero_();
    outer->bias.zero_();
    to(dtype);
  }
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& v) {
    auto a = v.narrow(1, 0, d1), b = v.narrow(1, d1, d2);
    auto out = outer->forward(torch::relu(inner->forward(a)));
    auto s = torch::tanh(out.narrow(1, 0, d2));
    auto t = out.narrow(1, d2, d2);
    return {torch::cat({b * torch::exp(s) + t, a}, 1), s.sum(1)};
  }
  int64_t d1, d2;
  torch::nn::Linear inner, outer;
};

struct Flow : torch::nn::Module {
  Flow(int64_t d, int blocks, int64_t hidden, torch::Dtype dtype) {
    for (int k = 0; k < blocks; ++k) {
      couplings.push_back(register_module("c" + std::to_string(k), std::make_shared<Coupling>(d / 2, d - d / 2, hidden, dtype)));
    }
    loc = register_parameter("loc", torch::zeros({d}, dtype));
    log_sd = register_parameter("log_sd", torch::zeros({d}, dtype));
  }
  torch::Tensor log_prob(torch::Tensor v) {
    auto log_det = torch::zeros({v.size(0)}, v.options());
    for (auto& c : couplings) {
      auto [next, ld] = c->forward(v);
      v = next;
      log_det = log_det + ld;
    }
    auto u = (v - loc) * torch::exp(-log_sd);
    return (-0.5 * u * u - log_sd - 0.9189385332046727).sum(1) + log_det;
  }
  std::vector<std::shared_ptr<Coupling>> couplings;
  torch::Tensor loc, log_sd;
};

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double Seconds(std::chrono::steady_clock::time_point from) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - from).count();
}

// Standardised data (what both engines' flows see), [n, d].
RowMatrixXd Data(int n, int d) {
  calib::Rng rng(7);
  RowMatrixXd x(n, d);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < d; ++j) x(i, j) = rng.Normal() + 0.3 * std::sin(static_cast<double>(i * d + j));
  return x;
}

std::vector<double> TorchEpochs(const RowMatrixXd& x, int blocks, int hidden, int batch, int epochs,
                                torch::Dtype dtype) {
  Flow flow(x.cols(), blocks, hidden, dtype);
  torch::optim::Adam adam(flow.parameters(), torch::optim::AdamOptions(1e-3));
  auto data = torch::from_blob(const_cast<double*>(x.data()), {x.rows(), x.cols()}, torch::kFloat64).to(dtype);
  std::vector<double> times;
  for (int e = 0; e < epochs; ++e) {
    const auto start = std::chrono::steady_clock::now();
    auto order = torch::randperm(x.rows(), torch::kLong);
    for (int64_t b = 0; b < x.rows(); b += batch) {
      auto rows = data.index_select(0, order.narrow(0, b, std::min<int64_t>(batch, x.rows() - b)));
      adam.zero_grad();
      auto loss = -flow.log_prob(rows).mean();
      loss.backward();
      adam.step();
    }
    times.push_back(Seconds(start));
  }
  return times;
}

std::vector<double> CalibEpochs(const RowMatrixXd& x, int blocks, int hidden, int batch, int epochs) {
  calib::density::RealNvpShape shape;
  shape.dims = x.cols();
  shape.blocks = blocks;
  shape.hidden = hidden;
  calib::Rng rng(1);
  calib::density::RealNvp flow(shape, Eigen::VectorXd::Zero(x.cols()), Eigen::VectorXd::Ones(x.cols()),
                               calib::density::InitialRealNvpParameters(shape, rng));
  calib::density::FlowTrainingOptions options;
  options.epochs = 1;
  options.batch_size = batch;
  std::vector<double> times;
  for (int e = 0; e < epochs; ++e) {
    const auto start = std::chrono::steady_clock::now();
    calib::density::TrainFlow(flow, x, options, rng, "benchmark");
    times.push_back(Seconds(start));
  }
  return times;
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 5000;
  const int d = argc > 2 ? std::atoi(argv[2]) : 256;
  const int blocks = argc > 3 ? std::atoi(argv[3]) : 32;
  const int threads = argc > 4 ? std::atoi(argv[4]) : 1;
  const int epochs = argc > 5 ? std::atoi(argv[5]) : 3;
  const int hidden = 32, batch = 256;
  torch::set_num_threads(threads);
  torch::manual_seed(0);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
  const RowMatrixXd x = Data(n, d);
  std::printf("RealNVP: %d queries x %d dims, %d blocks, hidden %d, batch %d, %d thread(s), %d epochs each\n",
              n, d, blocks, hidden, batch, threads, epochs);
  // In turn, so that the machine's drift falls on all alike.
  std::vector<double> calib_s, torch64_s, torch32_s;
  for (int round = 0; round < epochs; ++round) {
    calib_s.push_back(CalibEpochs(x, blocks, hidden, batch, 1)[0]);
    torch64_s.push_back(TorchEpochs(x, blocks, hidden, batch, 1, torch::kFloat64)[0]);
    torch32_s.push_back(TorchEpochs(x, blocks, hidden, batch, 1, torch::kFloat32)[0]);
  }
  const double c = Median(calib_s), t64 = Median(torch64_s), t32 = Median(torch32_s);
  std::printf("seconds per epoch (median): calib Eigen float64 %.3f, libtorch float64 %.3f, libtorch float32 %.3f\n",
              c, t64, t32);
  std::printf("libtorch / calib: float64 %.2f, float32 %.2f\n", t64 / c, t32 / c);
  return 0;
}
