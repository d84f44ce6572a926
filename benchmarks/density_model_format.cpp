// The density model file's format, measured (docs/choices.md, "The density
// model file is HDF5"): a model fitted on 20,000 queries x 256 dimensions x
// 10 classes written and read as calib's HDF5 model file, and its parameter
// arrays at full precision as JSON with nlohmann-json (what a JSON model
// file would at least hold), sizes and seconds.
//
//   calib_density_model_format gda|gmm|flow [DIR]
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "calib/density/model.hpp"
#include "calib/io/density_model_file.hpp"

namespace {

double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace calib::density;
  const std::string estimator = argc > 1 ? argv[1] : "gda";
  const std::filesystem::path dir = argc > 2 ? argv[2] : std::filesystem::temp_directory_path();
  const int d = 256, classes = 10, n = 20000;
  calib::Rng rng(1);
  RowMatrixXf x(n, d);
  std::vector<int> labels(n);
  for (int i = 0; i < n; ++i) {
    labels[static_cast<size_t>(i)] = i % classes;
    for (int j = 0; j < d; ++j) x(i, j) = static_cast<float>(rng.Normal() + labels[static_cast<size_t>(i)]);
  }
  DensityFitRequest request;
  request.estimator = FindEstimator(estimator);
  if (!request.estimator) return 2;
  request.settings = DefaultSettings(*request.estimator);
  if (estimator == "flow") request.settings.Set("epochs", "1", "benchmark");
  const DensityModel model = FitDensityModel(FeatureView(x), labels, request);

  const auto h5 = dir / "calib_density_model_format.h5", json = dir / "calib_density_model_format.json";
  auto t = std::chrono::steady_clock::now();
  calib::io::WriteDensityModel(h5, model);
  const double h5_write = Since(t);
  t = std::chrono::steady_clock::now();
  const DensityModel back = calib::io::ReadDensityModel(h5);
  const double h5_read = Since(t);

  nlohmann::json doc;
  t = std::chrono::steady_clock::now();
  for (int c = 0; c < classes; ++c) {
    for (const NamedArray& a : model.classes[static_cast<size_t>(c)].density->Parameters().arrays) {
      doc["classes"][static_cast<size_t>(c)][a.name] = std::vector<double>(a.values.data(), a.values.data() + a.values.size());
    }
  }
  const std::string text = doc.dump();
  std::ofstream(json) << text;
  const double json_write = Since(t);
  t = std::chrono::steady_clock::now();
  std::stringstream in;
  in << std::ifstream(json).rdbuf();
  const nlohmann::json parsed = nlohmann::json::parse(in.str());
  const double json_read = Since(t);
  std::printf("%s, %d classes x %d dims: HDF5 %.1f MB, write %.3f s, read %.3f s (guarded child and checks "
              "included); JSON %.1f MB, write %.3f s, parse %.3f s\n",
              estimator.c_str(), classes, d, static_cast<double>(std::filesystem::file_size(h5)) / 1e6, h5_write,
              h5_read, static_cast<double>(text.size()) / 1e6, json_write, json_read);
  std::filesystem::remove(h5);
  std::filesystem::remove(json);
  return back.num_classes() == classes && parsed.contains("classes") ? 0 : 1;
}
