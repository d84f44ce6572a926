// Writers of query features (`calib synth --query-dim D`): a features file
// for `calib density fit` (/features/query [N, D] float32, /features/label
// [N] int32, root class_names), and a detections file with its queries
// (/detections/query [N, D] float32 beside section 3's datasets). Both
// atomic (atomic_file.hpp).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "calib/detections.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/raw_boxes.hpp"

namespace calib::io {

void WriteFeaturesFile(const std::filesystem::path& path, const QueryArray& query, const std::vector<int>& label,
                       const std::vector<std::string>& class_names);

void WriteDetectionsWithQueries(const std::filesystem::path& path, const Detections& d, const QueryArray& query,
                                const WriteOptions& options = {});

}  // namespace calib::io
