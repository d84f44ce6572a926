#include "commands/match_density.hpp"

#include "calib/error.hpp"

namespace calib::app {

std::string ScoreMatchedQueries(const ScoringModel& model, const std::string& queries_name,
                                const std::optional<QueryArray>& query, Detections* detections) {
  Detections& d = *detections;
  if (!query) {
    ThrowInvalidData(queries_name + " is missing: the predictions carry no query features to score with --density-model "
                     "(an HDF5 predictions file holds them in /predictions/query; a results JSON names rows of "
                     "--query FILE's /query by query_index)");
  }
  CheckModelClasses(model, d.class_names, queries_name);
  const std::vector<int> labels(d.label.data(), d.label.data() + d.size());
  const density::FeatureView view(query->data(), query->rows(), query->cols());
  const density::FeatureSource source{queries_name, queries_name + " (the predicted classes)"};
  const Eigen::ArrayXd density = ScoreQueries(model, view, labels, source);
  std::string replaced;
  if (d.density) replaced = "density";
  if (d.z_dens) replaced += std::string(replaced.empty() ? "" : " and ") + "z_dens";
  d.density = density;
  d.density_model = model.ref;
  d.z_dens.reset();
  return replaced;
}

}  // namespace calib::app
