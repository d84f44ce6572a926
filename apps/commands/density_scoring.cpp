#include "commands/density_scoring.hpp"

#include "calib/error.hpp"
#include "calib/io/density_model_file.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/features_file.hpp"
#include "calib/io/sha256.hpp"

namespace calib::app {

ScoringModel ReadScoringModel(const std::string& path) {
  ScoringModel m;
  m.model = io::ReadDensityModel(path);
  m.ref = {io::Sha256OfFile(path), std::string(m.model.estimator->name)};
  m.path = path;
  return m;
}

void CheckModelClasses(const ScoringModel& m, const std::vector<std::string>& class_names,
                       const std::string& data) {
  const density::DensityModel& model = m.model;
  bool numbered = true;
  for (int c = 0; c < model.num_classes(); ++c)
    numbered = numbered && model.class_names[static_cast<size_t>(c)] == std::to_string(c);
  const bool same = numbered ? static_cast<int>(class_names.size()) == model.num_classes()
                             : class_names == model.class_names;
  if (same) return;
  auto list = [](const std::vector<std::string>& names) {
    std::string out;
    for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
    return out;
  };
  ThrowInvalidData(data + ": root attribute 'class_names' (" + list(class_names) + ") is not the classes of " +
                   m.path + " (" + list(model.class_names) +
                   "); score detections of the detector and classes the model was fitted on");
}

Eigen::ArrayXd ScoreQueries(const ScoringModel& m, const density::FeatureView& queries,
                            const std::vector<int>& labels, const density::FeatureSource& source) {
  return density::NormalizedDensity(m.model, queries, labels, source).array();
}

density::DensityModel FitModelOnFile(const std::string& features, const density::EstimatorDefinition& estimator,
                                     const density::Settings& settings, std::uint64_t seed) {
  density::DensityFitRequest request;
  request.estimator = &estimator;
  request.settings = settings;
  request.seed = seed;
  const io::QueryFeatures read = io::ReadTrainingFeatures(features);
  request.class_names = read.class_names;
  request.source = read.source;
  density::DensityModel model = density::FitDensityModel(read.queries, read.labels, request);
  model.input.path = features;
  model.input.sha256 = io::Sha256OfFile(features);
  return model;
}

Eigen::ArrayXd ScoreIntoCopy(const ScoringModel& m, const Detections& d, const std::filesystem::path& data,
                             const std::string& data_name, const std::optional<std::filesystem::path>& features,
                             const std::filesystem::path& out) {
  CheckModelClasses(m, d.class_names, data_name);
  const io::QueryFeatures queries = io::ReadDetectionQueries(data, d.size(), features);
  const std::vector<int> labels(d.label.data(), d.label.data() + d.size());
  Eigen::ArrayXd density = ScoreQueries(m, queries.queries, labels, queries.source);
  io::WriteDensityCopy(data, out, density, d.z_dens.has_value(), m.ref);
  return density;
}

}  // namespace calib::app
