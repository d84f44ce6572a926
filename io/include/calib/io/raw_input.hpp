// One way to the raw input of `calib match` (and Python's calib.match):
// predictions and ground truth in either form of DESIGN section 11, told
// apart by their content.
#pragma once

#include <filesystem>
#include <functional>
#include <string>

#include "calib/io/nuscenes_json.hpp"
#include "calib/io/predictions_file.hpp"

namespace calib::io {

struct RawInputPaths {
  std::filesystem::path predictions;   // HDF5 calib.predictions, or a nuScenes results JSON
  std::filesystem::path ground_truth;  // a file holding /ground_truth, or a ground-truth JSON; empty:
                                       // the predictions file's own /ground_truth
  std::filesystem::path query;         // HDF5 with /query, for a results JSON's query_index
};

// Reads and checks both. A results JSON takes a ground-truth JSON; an HDF5
// predictions file an HDF5 ground truth (its own when `ground_truth` is
// empty). A missing or mismatched partner is a usage Error naming the
// flags `pred_flag` and `gt_flag`. `beside` (or empty) runs while the
// predictions file is read in its guarded child (ReadPredictionsFile), or
// after the read where there is no child (a JSON, Preflight::kNone); once.
RawDetections ReadRawInput(const RawInputPaths& paths, const RawReadOptions& options = {},
                           const std::string& pred_flag = "--pred", const std::string& gt_flag = "--gt",
                           const std::function<void()>& beside = {});

}  // namespace calib::io
