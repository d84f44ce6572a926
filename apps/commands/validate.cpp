#include <algorithm>
#include <iostream>
#include <vector>

#include "calib/io/detections_file.hpp"
#include "calib/io/features_file.hpp"
#include "commands/commands.hpp"

namespace calib::app {

Command RegisterValidate(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  app.add_option("file", *path, "detections file (HDF5)")->required();
  return [path]() {
    // Every dataset is read and checked; float32 boxes stay float32.
    io::ReadOptions read;
    read.float32_boxes = true;
    const Detections d = io::ReadDetections(*path, read);
    // The queries too, where the file has them: every feature finite.
    const std::optional<io::QueryFeatures> query = io::ReadOwnQueries(*path, d.size());
    // Distinct samples by sorting a copy: a std::set costs a node per row.
    std::vector<std::int64_t> samples(d.sample.data(), d.sample.data() + d.size());
    std::sort(samples.begin(), samples.end());
    samples.erase(std::unique(samples.begin(), samples.end()), samples.end());
    std::cout << *path << ": valid detections file (schema_version 1)\n"
              << "  " << d.size() << " detections, " << samples.size() << " samples, "
              << d.num_classes() << " classes";
    if (!d.split.empty()) std::cout << ", split " << d.split;
    if (!d.corruption.empty()) {
      std::cout << ", corruption " << d.corruption;
      if (d.severity) std::cout << " severity " << *d.severity;
    }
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
    return 0;
  };
}

}  // namespace calib::app
