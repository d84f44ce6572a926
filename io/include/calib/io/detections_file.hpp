// The detections file (HDF5, schema_version 1) of DESIGN section 3.
#pragma once

#include <filesystem>

#include "calib/detections.hpp"

namespace calib::io {

inline constexpr const char* kDetectionsSchema = "calib.detections";
inline constexpr int kDetectionsSchemaVersion = 1;

struct ReadOptions {
  // Rows read per HDF5 hyperslab: bounds the conversion buffer, so a file
  // needs one copy in memory, not two.
  Eigen::Index chunk_rows = 1 << 16;
};

// Reads and validates a detections file. Every rejection is an Error with
// ErrorCode::kInvalidData whose message names the file, the dataset, the row
// and the rule broken.
Detections ReadDetections(const std::filesystem::path& path, const ReadOptions& options = {});

enum class FloatStorage { kFloat32, kFloat64 };

struct WriteOptions {
  // Detector caches are float32; float64 keeps calibrated outputs exact.
  FloatStorage floats = FloatStorage::kFloat64;
  // gzip level for the chunked datasets (0 = none). Level 4 halves typical
  // caches at a small cost in write time.
  int deflate_level = 4;
  Eigen::Index chunk_rows = 1 << 16;
};

// Writes `d` atomically (temporary file, then rename).
void WriteDetections(const std::filesystem::path& path, const Detections& d,
                     const WriteOptions& options = {});

// Writes `out` as a byte copy of `source` with /detections/score_calibrated
// and/or /detections/var_calibrated (float64) added or replaced, atomically.
// Every other dataset and attribute of the source is kept as it was.
void WriteCalibratedCopy(const std::filesystem::path& source, const std::filesystem::path& out,
                         const std::optional<Eigen::ArrayXd>& score,
                         const std::optional<BoxArray>& var);

}  // namespace calib::io
