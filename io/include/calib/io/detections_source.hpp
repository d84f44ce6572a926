// One way in: every command and the Python package obtain detections here.
// A detections file (DESIGN section 3) and a detector's raw output with its
// ground truth (section 11: an HDF5 `calib.predictions` file, or a nuScenes
// results JSON with the devkit's EvalBoxes ground truth) are two sources of
// the same thing. A raw source is matched on the fly (section 11's
// matching, MatchOptions' defaults unless the request says otherwise); every
// rule of sections 3 and 11 is checked by the readers whichever command
// reads, and the matched rows by section 3's row rules once more.
#pragma once

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/detections.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/matching.hpp"
#include "calib/raw_boxes.hpp"

namespace calib::io {

// What a source's main file is, told apart by its content: a JSON document
// is a nuScenes results file; an HDF5 file whose root `schema` is
// "calib.predictions" a raw predictions file; anything else is read as a
// detections file (whose reader names what is wrong with it).
enum class SourceForm { kDetectionsFile, kPredictionsHdf5, kNuScenesJson };

// "detections", "predictions-hdf5", "nuscenes-json": the names the outputs'
// `input.source.form` carry.
std::string_view SourceFormName(SourceForm form);

// Where detections come from: `data` alone (a detections file, or a
// predictions file holding its own /ground_truth), or raw predictions with
// their ground truth and, for a results JSON, the file of its query rows.
struct DetectionsSource {
  std::filesystem::path data;          // detections file, calib.predictions file or results JSON
  std::filesystem::path ground_truth;  // raw only: a file holding /ground_truth, or an EvalBoxes JSON
  std::filesystem::path query;         // results JSON only: the HDF5 file of its query_index rows
  // The flags (or Python arguments) that named them, for messages.
  std::string data_flag = "--data", ground_truth_flag = "--gt", query_flag = "--query";

  // The files given, as (flag, path), data first.
  std::vector<std::pair<std::string, std::filesystem::path>> Given() const;
};

// What a command reads of a source.
struct DetectionsRequest {
  // Section 3's optional datasets the command uses (a raw source's matched
  // rows drop the others, so that every command sees what it asked for).
  OptionalDatasets datasets;
  // Detections files only: float32 mean, var and gt stay float32 (ReadOptions).
  bool float32_boxes = false;
  // The ground truth and per-row score, velocity and attribute that
  // detection quality needs (section 12), where the source has them.
  bool truth = false;
  // Raw sources: keep the predictions' query features of the matched rows.
  bool query = false;
  // The SHA-256 of every input file, and the source's digest (sha256 below).
  bool hash = false;
  // With `hash`, a detections file's SHA-256 is left running past the read
  // in LoadedDetections::pending_sha256 (sha256 stays empty) for the caller
  // to join when it needs it; raw sources are hashed before the load returns.
  bool hash_in_background = false;
  // Raw sources: the matching (section 11's defaults).
  MatchOptions match;
  Preflight preflight = Preflight::kGuardedChild;

  bool IsValid(std::string* why) const;
};

// One input file and its SHA-256 (empty when not hashed). Roles:
// "detections", "predictions", "ground_truth", "query".
struct SourceFile {
  std::string role;
  std::filesystem::path path;
  std::string sha256;
};

struct LoadedDetections {
  Detections detections;
  std::optional<DetectionTruth> truth;  // requested, and the source has ground truth
  std::optional<QueryArray> query;      // requested, raw, and the predictions carry features
  SourceForm form = SourceForm::kDetectionsFile;
  std::vector<SourceFile> files;        // the inputs read, data first
  // With `hash`: a detections file's SHA-256, or a raw source's digest
  // (SourceDigest) that names its inputs and matching in fingerprints.
  std::string sha256;
  // With DetectionsRequest::hash_in_background, a detections file's hash
  // still running: its Get() gives what sha256 (and files[0].sha256) would.
  std::shared_ptr<BackgroundSha256> pending_sha256;
  // Raw sources: what was read before the filters.
  Eigen::Index raw_predictions = 0, raw_ground_truth = 0;
  size_t raw_samples = 0;

  bool raw() const { return form != SourceForm::kDetectionsFile; }
};

// The form of `source.data` (by content, see SourceForm), and the check that
// the other paths fit it: --gt and --query only with raw predictions,
// --query only with a results JSON, a results JSON only with --gt (usage
// errors naming the flags).
SourceForm FormOf(const DetectionsSource& source);
// The form of one file by its content alone (no partner checked).
SourceForm DataFormOf(const std::filesystem::path& data);

// The form of predictions that must be raw (calib match, Python's match):
// a results JSON, else an HDF5 predictions file (whose reader refuses a file
// of another schema, naming it).
SourceForm RawFormOf(const std::filesystem::path& predictions);

// Reads (and, for a raw source, matches) `source`. Invalid data is an Error
// with ErrorCode::kInvalidData naming the file, the dataset or sample token,
// the row and the rule; a source whose parts do not fit a usage Error.
LoadedDetections LoadDetections(const DetectionsSource& source, const DetectionsRequest& request = {});
// The same where FormOf(source) is known already (it reads the file's head).
LoadedDetections LoadDetections(const DetectionsSource& source, SourceForm form, const DetectionsRequest& request);

// The digest of a raw source: SHA-256 of a text naming its form, each input's
// role and SHA-256, and the match settings, so that a change of any of them
// changes it (docs/choices.md, "One way in").
std::string SourceDigest(SourceForm form, const std::vector<SourceFile>& files, const MatchOptions& match);

// Drops the optional datasets `want` does not ask for.
void KeepRequested(Detections& d, const OptionalDatasets& want);

// Fills each file's sha256.
void HashSourceFiles(std::vector<SourceFile>& files);

// The match settings as outputs record them: {match_distance, class_range}.
nlohmann::json MatchSettingsJson(const MatchOptions& match);

// What the outputs' `input` blocks say of a raw source beside its path and
// digest: {form, files: [{role, path, sha256}], match}; null for a
// detections file.
nlohmann::json SourceRecord(const LoadedDetections& loaded, const MatchOptions& match);

// Writes a loaded raw source as the detections file `calib match` writes
// (with /ground_truth where it has the truth, /detections/query where it has
// the features), atomically; deflate level as WriteOptions.
void WriteMatchedSource(const std::filesystem::path& path, const LoadedDetections& loaded, int deflate_level = 0);

// A raw source written as a temporary detections file, for the commands whose
// output is a copy of their input with datasets added (apply, density
// score): they copy this file instead. Removed when the object goes.
class MatchedFile {
 public:
  explicit MatchedFile(const LoadedDetections& loaded);
  ~MatchedFile();
  MatchedFile(const MatchedFile&) = delete;
  MatchedFile& operator=(const MatchedFile&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path dir_, path_;
};

}  // namespace calib::io
