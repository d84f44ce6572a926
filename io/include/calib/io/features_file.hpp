// Query features from HDF5 (DESIGN section 13): the training features file
// (/features/query [N, D] float32, /features/label [N] int32, optional root
// attribute class_names) and the queries of detections to score, from
// /detections/query of the detections file or from a features file aligned
// by /detections/prediction_index. Every file is read in the guarded child.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "calib/density/features.hpp"

namespace calib::io {

struct QueryFeatures {
  density::FeatureView queries;          // [N, D], into `storage`
  std::shared_ptr<const void> storage;   // keeps the queries' memory
  std::vector<int> labels;               // /features/label (training files)
  std::vector<std::string> class_names;  // the root attribute, when present
  density::FeatureSource source;         // names the datasets in messages
};

// Reads TRAIN.h5. Throws Error(kInvalidData) naming the file and dataset
// for a missing dataset, a wrong shape or type, or label count mismatch.
QueryFeatures ReadTrainingFeatures(const std::filesystem::path& path);

// The queries of the `rows` detections of `detections` (whose labels the
// caller has): /detections/query, or, with `features`, rows
// /detections/prediction_index of that file's /features/query (or
// /predictions/query, a predictions file). Throws Error(kInvalidData) naming
// the file, dataset and row.
QueryFeatures ReadDetectionQueries(const std::filesystem::path& detections, Eigen::Index rows,
                                   const std::optional<std::filesystem::path>& features);

}  // namespace calib::io
