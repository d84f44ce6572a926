// The C++ runtime (calib/runtime.hpp) over N detections held in raw files,
// the peer of onnxruntime on the ONNX export in benchmarks/onnx_compare.sh:
//   calib_runtime_throughput ARTEFACT.json THRESHOLD REPEATS N DIR
// DIR holds the inputs as the ONNX models take them (float32 logit, density,
// z_dens, ego_dist, var [N,7]; int64 label), named INPUT.bin; they are widened
// to the runtime's doubles once, outside the timing. Prints one JSON line:
// each repeat's seconds of CalibrateBatch over the N rows, and a checksum.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "calib/runtime.hpp"

namespace {

template <typename T>
std::vector<double> Widened(const std::string& path, std::size_t n) {
  std::vector<T> raw(n);
  std::ifstream in(path, std::ios::binary);
  if (!in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(n * sizeof(T))))
    throw std::runtime_error(path + ": cannot read " + std::to_string(n) + " values");
  return std::vector<double>(raw.begin(), raw.end());
}

std::vector<double> Optional(const std::string& dir, const char* name, std::size_t n) {
  std::ifstream probe(dir + "/" + name + ".bin");
  return probe ? Widened<float>(dir + "/" + name + ".bin", n) : std::vector<double>{};
}

// Prints the opening of the JSON line and each repeat's seconds.
template <typename Run>
void Time(int repeats, Run run) {
  std::cout << "{\"seconds\": [";
  for (int r = 0; r < repeats; ++r) {
    const auto start = std::chrono::steady_clock::now();
    run();
    const std::chrono::duration<double> took = std::chrono::steady_clock::now() - start;
    std::cout << (r ? ", " : "") << took.count();
  }
  std::cout.flush();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 6) {
    std::cerr << "usage: calib_runtime_throughput ARTEFACT.json THRESHOLD REPEATS N DIR\n";
    return 2;
  }
  try {
    const std::string artefact = argv[1], dir = argv[5];
    calib::runtime::LoadOptions at;
    at.threshold = std::stod(argv[2]);
    const int repeats = std::stoi(argv[3]);
    const auto n = static_cast<std::size_t>(std::stoll(argv[4]));
    const std::vector<double> labels64 = Widened<std::int64_t>(dir + "/label.bin", n);
    const std::vector<int> label(labels64.begin(), labels64.end());
    std::vector<double> density = Optional(dir, "density", n);
    const std::vector<double> z_dens = Optional(dir, "z_dens", n);
    double checksum = 0.0;
    std::ifstream text(artefact);
    const nlohmann::json doc = nlohmann::json::parse(text);
    if (calib::runtime::ArtefactTask(doc) == calib::runtime::Task::kClassification) {
      const auto c = calib::runtime::ConfidenceCalibrator::FromJson(doc, at, artefact);
      if (c.density_input() == calib::runtime::DensityInput::kStandardised) density = z_dens;
      const std::vector<double> logit = Widened<float>(dir + "/logit.bin", n);
      std::vector<double> out(n);
      const double* d = density.empty() ? nullptr : density.data();
      Time(repeats, [&] { c.CalibrateBatch(n, logit.data(), label.data(), d, out.data()); });
      for (double v : out) checksum += v;
    } else {
      const auto c = calib::runtime::VarianceCalibrator::FromJson(doc, at, artefact);
      if (c.density_input() == calib::runtime::DensityInput::kStandardised) density = z_dens;
      const std::vector<double> var = Widened<float>(dir + "/var.bin", n * calib::kNumOutputs);
      const std::vector<double> ego = Optional(dir, "ego_dist", n);
      std::vector<double> out(n * calib::kNumOutputs);
      const double* d = density.empty() ? nullptr : density.data();
      const double* e = ego.empty() ? nullptr : ego.data();
      Time(repeats, [&] { c.CalibrateBatch(n, var.data(), label.data(), e, d, out.data()); });
      for (double v : out) checksum += v;
    }
    std::printf("], \"checksum\": %.17g}\n", checksum);
  } catch (const std::exception& e) {
    std::cerr << "calib_runtime_throughput: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
