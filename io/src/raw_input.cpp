#include "calib/io/raw_input.hpp"

#include "calib/error.hpp"

namespace calib::io {

RawDetections ReadRawInput(const RawInputPaths& paths, const RawReadOptions& options, const std::string& pred_flag,
                           const std::string& gt_flag, const std::function<void()>& beside) {
  const std::string pred = paths.predictions.string(), gt = paths.ground_truth.string();
  if (LooksLikeJson(paths.predictions)) {
    if (paths.ground_truth.empty()) {
      ThrowUsage(gt_flag + ": " + pred + " (" + pred_flag + ") is a nuScenes results JSON; name its ground truth "
                 "(the devkit's serialised EvalBoxes JSON)");
    }
    if (!LooksLikeJson(paths.ground_truth)) {
      ThrowUsage(gt_flag + ": " + gt + " is not JSON; a results JSON takes its ground truth in the devkit's "
                 "serialised EvalBoxes JSON form");
    }
    NuScenesJsonOptions json;
    json.query_file = paths.query;
    json.hdf5 = options;
    RawDetections raw = ReadNuScenesJson(paths.predictions, paths.ground_truth, json);
    if (beside) beside();
    return raw;
  }
  if (!paths.query.empty()) {
    ThrowUsage("--query: only a results JSON names query rows (query_index); an HDF5 predictions file holds "
               "/predictions/query itself");
  }
  RawFile file = ReadPredictionsFile(paths.predictions, options, beside);
  if (paths.ground_truth.empty()) {
    if (!file.has_ground_truth) {
      ThrowUsage(gt_flag + ": " + pred + " (" + pred_flag + ") holds no /ground_truth; name the file that does");
    }
    return std::move(file.raw);
  }
  if (LooksLikeJson(paths.ground_truth)) {
    ThrowUsage(gt_flag + ": " + gt + " is JSON; an HDF5 predictions file takes its ground truth from an HDF5 "
               "file holding /ground_truth");
  }
  const RawDetections truth = ReadGroundTruthFile(paths.ground_truth, options);
  AdoptGroundTruth(file.raw, truth, pred, gt);
  return std::move(file.raw);
}

}  // namespace calib::io
