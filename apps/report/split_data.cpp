#include "report/split_data.hpp"

#include "calib/error.hpp"
#include "calib/io/detections_source.hpp"
#include "calib/io/match_cache.hpp"
#include "report/rank.hpp"

namespace calib::report {

std::optional<Detections> LoadSplitDetections(const Result& measured, const std::filesystem::path& sweep_dir,
                                              std::string* why) {
  io::DetectionsSource source;
  source.data = measured.data_path;
  io::DetectionsRequest request;
  request.hash = true;
  try {
    io::LoadedDetections loaded;
    if (measured.data_source.is_object()) {
      for (const auto& file : measured.data_source.value("files", nlohmann::json::array())) {
        const std::string role = file.value("role", std::string()), path = file.value("path", std::string());
        if (role == "ground_truth") source.ground_truth = path;
        if (role == "query") source.query = path;
      }
      const nlohmann::json match = measured.data_source.value("match", nlohmann::json::object());
      request.match.match_distance = match.value("match_distance", request.match.match_distance);
      request.match.class_range = match.value("class_range", std::string("detection_cvpr_2019")) != "none";
      request.match.logit_clip = match.value("logit_clip", request.match.logit_clip);
      io::MatchCacheEntry entry;
      entry.file = sweep_dir / "matched" /
                   (measured.split == kInDistributionSplit ? "val.h5" : "shift/" + measured.split + ".h5");
      entry.write = false;  // the report never writes into the sweep's folders
      io::MatchCacheOutcome outcome;
      loaded = io::LoadDetectionsCached(source, request, entry, &outcome);
    } else {
      loaded = io::LoadDetections(source, request);
    }
    if (!measured.data_sha256.empty() && loaded.sha256 != measured.data_sha256) {
      *why = measured.data_path + " changed since the sweep measured it (sha256); re-run calib sweep to measure it";
      return std::nullopt;
    }
    return std::move(loaded.detections);
  } catch (const Error& e) {
    *why = e.what();
    return std::nullopt;
  }
}

}  // namespace calib::report
