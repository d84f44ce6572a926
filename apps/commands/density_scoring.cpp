#include "commands/density_scoring.hpp"

#include "calib/error.hpp"
#include "calib/io/density_model_file.hpp"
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

}  // namespace calib::app
