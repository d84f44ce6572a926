#include <algorithm>
#include <iostream>
#include <optional>
#include <vector>

#include "calib/io/detections_source.hpp"
#include "calib/io/features_file.hpp"
#include "commands/commands.hpp"

namespace calib::app {
namespace {

struct ValidateFlags {
  std::string file, ground_truth, query;
};

void PrintDatasets(const Detections& d, const std::optional<io::QueryFeatures>& query) {
  std::cout << "\n  optional datasets:";
  const std::pair<const char*, bool> optional[] = {
      {"ego_dist", d.ego_dist.has_value()}, {"density", d.density.has_value()},
      {"z_dens", d.z_dens.has_value()},
      {"mean", d.mean || d.f32.mean},
      {"var", d.var || d.f32.var},
      {"gt", d.gt || d.f32.gt},
      {"score_calibrated", d.score_calibrated.has_value()},
      {"var_calibrated", d.var_calibrated.has_value()}};
  bool any = false;
  for (auto [name, has] : optional) {
    if (has) {
      std::cout << " " << name;
      any = true;
    }
  }
  if (query) {
    std::cout << " query [" << query->queries.rows() << ", " << query->queries.cols() << "]";
    any = true;
  }
  if (!any) std::cout << " none";
  std::cout << "\n";
  if (d.density_model) {
    std::cout << "  density scored by the " << d.density_model->estimator << " density model "
              << d.density_model->sha256 << "\n";
  }
  const std::string missing = DescribeMissingBoxes(d);
  if (!missing.empty() && (d.mean || d.var || d.gt || d.f32.mean || d.f32.var || d.f32.gt)) {
    std::cout << "  note: regression metrics and fits " << missing << "\n";
  }
}

int RunValidate(const ValidateFlags& f) {
  io::DetectionsSource source;
  source.data = f.file;
  source.data_flag = "FILE";
  source.ground_truth = f.ground_truth;
  source.query = f.query;
  // Every dataset is read and checked; float32 boxes stay float32. Raw
  // predictions are checked by their readers, then matched, and the matched
  // rows checked as a detections file's.
  io::DetectionsRequest request;
  request.float32_boxes = true;
  const io::LoadedDetections loaded = io::LoadDetections(source, request);
  const Detections& d = loaded.detections;
  // A detections file's queries too, where it has them: every feature finite
  // (raw predictions' are checked by their readers).
  std::optional<io::QueryFeatures> query;
  if (!loaded.raw()) query = io::ReadOwnQueries(f.file, d.size());
  // Distinct samples by sorting a copy: a std::set costs a node per row.
  std::vector<std::int64_t> samples(d.sample.data(), d.sample.data() + d.size());
  std::sort(samples.begin(), samples.end());
  samples.erase(std::unique(samples.begin(), samples.end()), samples.end());
  if (loaded.raw()) {
    std::cout << f.file << ": valid raw predictions ("
              << (loaded.form == io::SourceForm::kNuScenesJson ? "nuScenes results JSON" : "calib.predictions")
              << ")" << (f.ground_truth.empty() ? "" : " with ground truth " + f.ground_truth) << "\n  "
              << loaded.raw_predictions << " predictions, " << loaded.raw_ground_truth << " ground-truth boxes\n"
              << "  matched (DESIGN section 11's defaults): ";
  } else {
    std::cout << f.file << ": valid detections file (schema_version 1)\n  ";
  }
  std::cout << d.size() << " detections, " << samples.size() << " samples, " << d.num_classes() << " classes";
  if (!d.split.empty()) std::cout << ", split " << d.split;
  if (!d.corruption.empty()) {
    std::cout << ", corruption " << d.corruption;
    if (d.severity) std::cout << " severity " << *d.severity;
  }
  PrintDatasets(d, query);
  return 0;
}

}  // namespace

Command RegisterValidate(CLI::App& app) {
  auto flags = std::make_shared<ValidateFlags>();
  app.add_option("file", flags->file,
                 "detections file (HDF5), or raw predictions (a calib.predictions file, or a nuScenes results "
                 "JSON with --gt)")
      ->required();
  app.add_option("--gt", flags->ground_truth,
                 "ground truth of raw predictions: a file holding /ground_truth, or the devkit's serialised "
                 "EvalBoxes JSON");
  app.add_option("--query", flags->query, "HDF5 file whose /query rows a results JSON's query_index keys name");
  return [flags]() { return RunValidate(*flags); };
}

}  // namespace calib::app
