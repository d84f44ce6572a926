// Raw predictions and ground truth in HDF5 (DESIGN section 11): the
// `calib.predictions` file, and the /ground_truth group that `calib match`
// keeps in the detections file it writes.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>

#include "calib/io/detections_file.hpp"
#include "calib/matching.hpp"
#include "calib/raw_boxes.hpp"

namespace calib::io {

inline constexpr const char* kPredictionsSchema = "calib.predictions";
inline constexpr int kPredictionsSchemaVersion = 1;

// How a raw read guards the calib process (as ReadOptions does for the
// detections file: libhdf5 runs in a forked child unless kNone).
struct RawReadOptions {
  Preflight preflight = Preflight::kGuardedChild;
  double stall_seconds = DefaultPreflightStallSeconds();
  Eigen::Index chunk_rows = 1 << 16;
  // The predictions' optional columns an HDF5 read fills: one left out is
  // neither read nor checked, and stays std::nullopt (a command reads only
  // what it uses, as from a detections file). The nuScenes JSON reader
  // parses every key either way.
  bool var = true;
  bool density = true;  // density and z_dens
  bool query = true;
  bool IsValid(std::string* why) const;
};

// Reads a `calib.predictions` file: /predictions (required), /ground_truth
// where present (else RawDetections::ground_truth stays empty and
// `has_ground_truth` false), /samples and the root attributes. Every
// dataset's shape and type and every row rule is checked; a rejection is an
// Error with ErrorCode::kInvalidData naming the file, the dataset, the row
// and the rule. Ego offsets: the box centre minus /samples/ego_translation
// of its sample where that is given (global boxes), else the centre itself
// (boxes in the ego frame).
struct RawFile {
  RawDetections raw;
  bool has_ground_truth = false;
};
// `beside` (or empty) is this process's own work while the guarded child
// reads (the input's hash), joined before the read returns; without a child
// it runs after the read. The child's failure is reported before its own.
RawFile ReadPredictionsFile(const std::filesystem::path& path, const RawReadOptions& options = {},
                            const std::function<void()>& beside = {});

// The ground truth of a file holding /ground_truth: a predictions file or a
// detections file written by `calib match`. Its class and attribute names
// and sample tokens come with it.
RawDetections ReadGroundTruthFile(const std::filesystem::path& path, const RawReadOptions& options = {});

// Writes `raw` as a `calib.predictions` file (with /ground_truth), atomically.
// Boxes and ego offsets as given; /samples/token where raw names tokens.
void WritePredictionsFile(const std::filesystem::path& path, const RawDetections& raw,
                          const WriteOptions& options = {});

// `calib match`'s output: the section-3 detections file (with
// prediction_index), plus /detections/score, velocity, attribute and query
// where given, /ground_truth and /samples/token, atomically.
void WriteMatchedDetections(const std::filesystem::path& path, const MatchedDetections& m,
                            const WriteOptions& options = {});
// The same from its parts.
void WriteMatchedDetections(const std::filesystem::path& path, const Detections& detections,
                            const DetectionTruth& truth, const std::optional<QueryArray>& query,
                            const WriteOptions& options = {});

// What detection quality needs of a detections file beyond section 3
// (raw_boxes.hpp, DetectionTruth), or nullopt when it has no /ground_truth.
// Its per-detection arrays have one row per detection of the file.
std::optional<DetectionTruth> ReadDetectionTruth(const std::filesystem::path& path,
                                                 const RawReadOptions& options = {});

// The /query [M, D] dataset of an HDF5 file (the rows a nuScenes JSON's
// query_index keys name), as float32.
QueryArray ReadQueryFile(const std::filesystem::path& path, const RawReadOptions& options = {});

// Takes `gt`'s ground truth into `into` (whose predictions it is matched
// to): labels and attributes mapped by name, samples by token where both
// name tokens (every token of each must be in the other, as the devkit
// requires), else by value. Names `pred_name` and `gt_name` in errors.
void AdoptGroundTruth(RawDetections& into, const RawDetections& gt, const std::string& pred_name,
                      const std::string& gt_name);

}  // namespace calib::io
