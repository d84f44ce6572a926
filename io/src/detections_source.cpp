#include "calib/io/detections_source.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>

#include "calib/error.hpp"
#include "calib/io/nuscenes_json.hpp"
#include "calib/io/predictions_file.hpp"
#include "calib/io/raw_input.hpp"
#include "calib/io/sha256.hpp"
#include "detections_schema.hpp"
#include "guarded_h5_reader.hpp"
#include "row_checks.hpp"

namespace calib::io {
namespace {

// Only a regular file's content is looked at: opening a FIFO would block,
// and a device never ends. Anything else goes to the reader, which refuses
// it naming the rule ("is not a regular file", "cannot open").
bool IsRegularFile(const std::filesystem::path& path) {
  struct stat info {};
  return stat(path.c_str(), &info) == 0 && S_ISREG(info.st_mode);
}

// Whether `path` holds an HDF5 superblock signature where the format allows
// one (offset 0, then 512, 1024, 2048, ... : a user block before it).
bool HasHdf5Signature(const std::filesystem::path& path) {
  static constexpr std::array<char, 8> kSignature = {'\x89', 'H', 'D', 'F', '\r', '\n', '\x1a', '\n'};
  struct stat info {};
  if (stat(path.c_str(), &info) != 0 || !S_ISREG(info.st_mode)) return false;
  std::ifstream in(path, std::ios::binary);
  const auto size = static_cast<std::uint64_t>(info.st_size);
  for (std::uint64_t offset = 0; offset + kSignature.size() <= size; offset = offset == 0 ? 512 : offset * 2) {
    std::array<char, 8> head{};
    in.seekg(static_cast<std::streamoff>(offset));
    if (!in.read(head.data(), head.size())) return false;
    if (head == kSignature) return true;
  }
  return false;
}

// Whether the HDF5 file's root attribute `schema` is calib.predictions. The
// attributes are read in the guarded child; a file it cannot read is left
// to the detections reader, which names what is wrong with it.
bool IsPredictionsFile(const std::filesystem::path& path) {
  if (!HasHdf5Signature(path)) return false;
  detail::H5ReadRequest request;
  request.attribute_objects = {"/"};
  try {
    const detail::H5Contents c = detail::ReadH5Guarded(path, request, "a detections or predictions file");
    const detail::H5Attribute* schema = c.Attribute("/", "schema");
    return schema && schema->is_string && schema->strings.size() == 1 && schema->strings[0] == kPredictionsSchema;
  } catch (const Error&) {
    return false;
  }
}

// Section 3's row rules on a raw source's matched rows: the readers checked
// the raw rules; this is the same check every detections file gets.
void CheckMatchedRows(const std::string& name, const Detections& d) {
  std::optional<Violation> v = FindShapeViolation(d);
  if (!v) v = detail::FirstRowViolation(d);
  if (!v) return;
  std::string msg = name + ": matched detections, dataset '/detections/" + v->dataset + "'";
  if (v->row >= 0) msg += ", row " + std::to_string(v->row);
  ThrowInvalidData(msg + ": " + v->rule);
}

}  // namespace

// A raw source serves a command exactly as a detections file read with the
// same request does.
void KeepRequested(Detections& d, const OptionalDatasets& want) {
  if (!want.ego_dist) d.ego_dist.reset();
  if (!want.density) d.density.reset();
  if (!want.z_dens) d.z_dens.reset();
  if (!want.mean) d.mean.reset();
  if (!want.var) d.var.reset();
  if (!want.gt) d.gt.reset();
  if (!want.score_calibrated) d.score_calibrated.reset();
  if (!want.var_calibrated) d.var_calibrated.reset();
}

void HashSourceFiles(std::vector<SourceFile>& files) {
  for (SourceFile& f : files) f.sha256 = Sha256OfFile(f.path);
}

namespace {

LoadedDetections LoadDetectionsFile(const DetectionsSource& source, const DetectionsRequest& request) {
  LoadedDetections out;
  out.form = SourceForm::kDetectionsFile;
  out.files = {{"detections", source.data, ""}};
  ReadOptions read;
  read.datasets = request.datasets;
  read.float32_boxes = request.float32_boxes;
  read.preflight = request.preflight;
  if (request.hash && request.hash_in_background) {
    std::unique_ptr<BackgroundSha256> hash;
    out.detections = ReadDetectionsHashingBeside(source.data, read, &hash);
    out.pending_sha256 = std::move(hash);
  } else if (request.hash) {
    HashedDetections hashed = ReadAndHashDetections(source.data, read);
    out.detections = std::move(hashed.detections);
    out.sha256 = out.files[0].sha256 = std::move(hashed.sha256);
  } else {
    out.detections = ReadDetections(source.data, read);
  }
  if (request.truth) {
    RawReadOptions raw;
    raw.preflight = request.preflight;
    out.truth = ReadDetectionTruth(source.data, raw);
    if (out.truth && out.truth->prediction_index.size() == out.detections.size()) {
      out.detections.prediction_index = out.truth->prediction_index;
    }
  }
  return out;
}

LoadedDetections LoadRawSource(const DetectionsSource& source, SourceForm form, const DetectionsRequest& request) {
  // Each input is refused before a reader opens it (a FIFO would block).
  for (const auto& [flag, path] : source.Given()) {
    struct stat info {};
    if (stat(path.c_str(), &info) == 0 && !S_ISREG(info.st_mode)) {
      ThrowInvalidData(path.string() + ": is not a regular file; " + flag + " names a file of raw predictions or "
                       "their ground truth");
    }
  }
  LoadedDetections out;
  out.form = form;
  out.files = {{"predictions", source.data, ""}};
  if (!source.ground_truth.empty()) out.files.push_back({"ground_truth", source.ground_truth, ""});
  if (!source.query.empty()) out.files.push_back({"query", source.query, ""});
  RawReadOptions read;
  read.preflight = request.preflight;
  // Only what the command uses is read (KeepRequested drops the rest after
  // matching anyway).
  read.var = request.datasets.var;
  read.density = request.datasets.density || request.datasets.z_dens;
  read.query = request.query;
  // The inputs are hashed while the guarded child reads the predictions
  // (the second core is otherwise idle then); `files` is the hash's alone
  // until the read returns.
  const std::function<void()> hash = [&files = out.files] { HashSourceFiles(files); };
  RawDetections raw = ReadRawInput({source.data, source.ground_truth, source.query}, read, source.data_flag,
                                   source.ground_truth_flag, request.hash ? hash : std::function<void()>{});
  out.raw_predictions = raw.predictions.size();
  out.raw_ground_truth = raw.ground_truth.size();
  out.raw_samples = raw.sample_tokens.size();
  MatchedDetections m = MatchToDetections(std::move(raw), request.match, source.data.string());
  CheckMatchedRows(source.data.string(), m.detections);
  out.detections = std::move(m.detections);
  KeepRequested(out.detections, request.datasets);
  if (request.truth) {
    m.truth.prediction_index = *out.detections.prediction_index;
    out.truth = std::move(m.truth);
  }
  if (request.query) out.query = std::move(m.query);
  if (request.hash) out.sha256 = SourceDigest(form, out.files, request.match);
  return out;
}

std::string Number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

}  // namespace

std::string_view SourceFormName(SourceForm form) {
  switch (form) {
    case SourceForm::kDetectionsFile: return "detections";
    case SourceForm::kPredictionsHdf5: return "predictions-hdf5";
    case SourceForm::kNuScenesJson: return "nuscenes-json";
  }
  return "detections";
}

std::vector<std::pair<std::string, std::filesystem::path>> DetectionsSource::Given() const {
  std::vector<std::pair<std::string, std::filesystem::path>> out = {{data_flag, data}};
  if (!ground_truth.empty()) out.emplace_back(ground_truth_flag, ground_truth);
  if (!query.empty()) out.emplace_back(query_flag, query);
  return out;
}

bool DetectionsRequest::IsValid(std::string* why) const {
  return match.IsValid(why);
}

SourceForm DataFormOf(const std::filesystem::path& data) {
  if (!IsRegularFile(data)) return SourceForm::kDetectionsFile;
  if (LooksLikeJson(data)) return SourceForm::kNuScenesJson;
  return IsPredictionsFile(data) ? SourceForm::kPredictionsHdf5 : SourceForm::kDetectionsFile;
}

SourceForm FormOf(const DetectionsSource& source) {
  const std::string data = source.data.string();
  const SourceForm form = DataFormOf(source.data);
  if (form == SourceForm::kNuScenesJson && source.ground_truth.empty()) {
    ThrowUsage(source.ground_truth_flag + ": " + data + " (" + source.data_flag +
               ") is a nuScenes results JSON; name its ground truth (the devkit's serialised EvalBoxes JSON) "
               "with " + source.ground_truth_flag);
  }
  if (form == SourceForm::kPredictionsHdf5 && !source.query.empty()) {
    ThrowUsage(source.query_flag + ": only a results JSON names query rows (query_index); " + data +
               " is an HDF5 predictions file, which holds /predictions/query itself");
  }
  if (form != SourceForm::kDetectionsFile) return form;
  struct stat info {};
  if (source.Given().size() > 1 && stat(data.c_str(), &info) != 0) {
    ThrowInvalidData(data + ": cannot open (" + std::strerror(errno) + "); " + source.data_flag +
                     " names a detections file or raw predictions");
  }
  if (source.Given().size() > 1 && !S_ISREG(info.st_mode)) {
    ThrowInvalidData(data + ": is not a regular file; " + source.data_flag +
                     " names a detections file or raw predictions");
  }
  for (const auto& [flag, path] : source.Given()) {
    if (flag == source.data_flag) continue;
    ThrowUsage(flag + " does not apply here: " + data + " (" + source.data_flag +
               ") is read as a detections file, matched already; " + flag +
               " names the ground truth or queries of raw predictions (a calib.predictions file or a "
               "nuScenes results JSON)");
  }
  return form;
}

SourceForm RawFormOf(const std::filesystem::path& predictions) {
  return IsRegularFile(predictions) && LooksLikeJson(predictions) ? SourceForm::kNuScenesJson
                                                                  : SourceForm::kPredictionsHdf5;
}

LoadedDetections LoadDetections(const DetectionsSource& source, const DetectionsRequest& request) {
  // A lone HDF5 file is read as a detections file straight away; only when
  // the reader refuses it for the predictions schema is it read as raw
  // predictions. FormOf would have forked a guarded child for its schema
  // first, which every detections file paid (docs/choices.md).
  if (source.Given().size() == 1 && IsRegularFile(source.data) && !LooksLikeJson(source.data) &&
      HasHdf5Signature(source.data)) {
    try {
      return LoadDetections(source, SourceForm::kDetectionsFile, request);
    } catch (const Error& e) {
      if (!detail::IsOtherSchemaRefusal(e, source.data.string(), kPredictionsSchema)) throw;
    }
    return LoadDetections(source, SourceForm::kPredictionsHdf5, request);
  }
  return LoadDetections(source, FormOf(source), request);
}

LoadedDetections LoadDetections(const DetectionsSource& source, SourceForm form, const DetectionsRequest& request) {
  std::string why;
  if (!request.IsValid(&why)) ThrowUsage("match settings: " + why);
  if (form == SourceForm::kDetectionsFile) return LoadDetectionsFile(source, request);
  return LoadRawSource(source, form, request);
}

std::string SourceDigest(SourceForm form, const std::vector<SourceFile>& files, const MatchOptions& match) {
  std::ostringstream text;
  text << "calib.detections-source 1\nform " << SourceFormName(form) << "\n";
  for (const SourceFile& f : files) text << f.role << " " << f.sha256 << "\n";
  text << "match_distance " << Number(match.match_distance) << "\nclass_range "
       << (match.class_range ? "detection_cvpr_2019" : "none") << "\nlogit_clip " << Number(match.logit_clip) << "\n";
  return Sha256Hex(text.str());
}

nlohmann::json MatchSettingsJson(const MatchOptions& match) {
  return {{"match_distance", match.match_distance},
          {"class_range", match.class_range ? "detection_cvpr_2019" : "none"},
          {"logit_clip", match.logit_clip}};
}

nlohmann::json SourceRecord(const LoadedDetections& loaded, const MatchOptions& match) {
  if (!loaded.raw()) return nullptr;
  nlohmann::json files = nlohmann::json::array();
  for (const SourceFile& f : loaded.files) {
    nlohmann::json file = {{"role", f.role}, {"path", f.path.string()}};
    if (!f.sha256.empty()) file["sha256"] = f.sha256;
    files.push_back(std::move(file));
  }
  return {{"form", std::string(SourceFormName(loaded.form))}, {"files", std::move(files)},
          {"match", MatchSettingsJson(match)}};
}

void WriteMatchedSource(const std::filesystem::path& path, const LoadedDetections& loaded, int deflate_level) {
  if (!loaded.raw() || !loaded.truth) {
    throw Error(ErrorCode::kOther, path.string() + ": only a raw source loaded with its truth is written as a "
                                   "matched detections file");
  }
  WriteOptions write;
  write.deflate_level = deflate_level;
  WriteMatchedDetections(path, loaded.detections, *loaded.truth, loaded.query, write);
}

MatchedFile::MatchedFile(const LoadedDetections& loaded) {
  std::string pattern = (std::filesystem::temp_directory_path() / "calib-matched-XXXXXX").string();
  if (mkdtemp(pattern.data()) == nullptr) {
    throw Error(ErrorCode::kOther, "cannot create a temporary folder for the matched detections (" +
                                       std::string(std::strerror(errno)) + "); set TMPDIR to a writable folder");
  }
  dir_ = pattern;
  path_ = dir_ / "matched.h5";
  try {
    WriteMatchedSource(path_, loaded);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
    throw;
  }
}

MatchedFile::~MatchedFile() {
  std::error_code ec;
  std::filesystem::remove_all(dir_, ec);
}

}  // namespace calib::io
