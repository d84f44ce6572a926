#include "calib/io/match_cache.hpp"

#include <fstream>

#include "calib/error.hpp"
#include "calib/io/atomic_file.hpp"
#include "calib/io/sha256.hpp"
#include "calib/version.hpp"

namespace calib::io {
namespace {

using nlohmann::json;

// What made an entry: everything that changes the matched detections.
json Fingerprint(SourceForm form, const std::vector<SourceFile>& files, const MatchOptions& match) {
  json inputs = json::object();
  for (const SourceFile& f : files) inputs[f.role] = f.sha256;
  return {{"calib_version", std::string(Version())},
          {"form", std::string(SourceFormName(form))},
          {"inputs", std::move(inputs)},
          {"match", MatchSettingsJson(match)}};
}

std::string Phrase(std::string role) {
  for (char& c : role)
    if (c == '_') c = ' ';
  return role;
}

// Why a stored fingerprint is not the one wanted, one phrase a member.
std::vector<std::string> Differences(const json& stored, const json& wanted) {
  std::vector<std::string> why;
  if (!stored.is_object()) return {"no fingerprint in the cache record"};
  if (stored.value("calib_version", json()) != wanted["calib_version"]) why.push_back("calib version changed");
  if (stored.value("form", json()) != wanted["form"]) why.push_back("input form changed");
  const json stored_inputs = stored.value("inputs", json::object());
  for (const auto& [role, sha] : wanted["inputs"].items()) {
    if (!stored_inputs.contains(role)) why.push_back(Phrase(role) + " given");
    else if (stored_inputs[role] != sha) why.push_back(Phrase(role) + " changed (sha256)");
  }
  if (stored_inputs.is_object()) {
    for (const auto& [role, sha] : stored_inputs.items())
      if (!wanted["inputs"].contains(role)) why.push_back(Phrase(role) + " no longer given");
  }
  if (stored.value("match", json()) != wanted["match"]) why.push_back("match settings changed");
  return why;
}

// The record at `path`: null when absent, a string saying why it cannot be
// read otherwise.
json ReadRecord(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return nullptr;
  try {
    json j = json::parse(in);
    if (!j.is_object() || j.value("schema", std::string()) != kMatchCacheSchema) return "cache record unreadable";
    return j;
  } catch (const std::exception&) {
    return "cache record unreadable";
  }
}

// The entry's detections file read as the load would have made it, or
// nullopt with the reason when it does not serve. Its bytes are checked
// against the record before libhdf5 reads them.
std::optional<LoadedDetections> ReadEntry(const MatchCacheEntry& entry, const json& record,
                                          const DetectionsRequest& request, std::vector<std::string>* why) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(entry.file, ec)) {
    *why = {"the cached detections file is missing"};
    return std::nullopt;
  }
  if (Sha256OfFile(entry.file) != record.value("sha256", std::string())) {
    *why = {"the cached detections file changed since it was matched (sha256)"};
    return std::nullopt;
  }
  DetectionsSource cached;
  cached.data = entry.file;
  DetectionsRequest read = request;
  read.hash = false;
  read.truth = true;  // for prediction_index, as a match keeps it
  read.query = false;
  try {
    LoadedDetections loaded = LoadDetections(cached, SourceForm::kDetectionsFile, read);
    if (!loaded.truth) {
      *why = {"the cached detections file has no /ground_truth"};
      return std::nullopt;
    }
    return loaded;
  } catch (const Error&) {
    *why = {"the cached detections file is unreadable"};
    return std::nullopt;
  }
}

void WriteEntry(const MatchCacheEntry& entry, const LoadedDetections& matched, const json& fingerprint) {
  const std::filesystem::path record_path = MatchCacheRecordPath(entry);
  // The old record goes first: a run killed before the new one is written
  // leaves a detections file that no record vouches for.
  std::error_code ec;
  std::filesystem::remove(record_path, ec);
  WriteMatchedSource(entry.file, matched, 0);
  json record = {{"schema", kMatchCacheSchema},
                 {"schema_version", 1},
                 {"fingerprint", fingerprint},
                 {"sha256", Sha256OfFile(entry.file)},
                 {"raw_predictions", matched.raw_predictions},
                 {"raw_ground_truth", matched.raw_ground_truth},
                 {"raw_samples", matched.raw_samples}};
  json paths = json::object();
  for (const SourceFile& f : matched.files) paths[f.role] = f.path.string();
  record["paths"] = std::move(paths);
  WriteTextAtomically(record_path, record.dump(1) + "\n");
}

}  // namespace

std::filesystem::path MatchCacheRecordPath(const MatchCacheEntry& entry) {
  std::filesystem::path p = entry.file;
  return p.replace_extension(".json");
}

LoadedDetections LoadDetectionsCached(const DetectionsSource& source, const DetectionsRequest& request,
                                      const MatchCacheEntry& entry, MatchCacheOutcome* outcome) {
  return LoadDetectionsCached(source, FormOf(source), request, entry, outcome);
}

LoadedDetections LoadDetectionsCached(const DetectionsSource& source, SourceForm form,
                                      const DetectionsRequest& request, const MatchCacheEntry& entry,
                                      MatchCacheOutcome* outcome) {
  *outcome = {};
  DetectionsRequest hashed = request;
  hashed.hash = true;
  if (form == SourceForm::kDetectionsFile) {
    outcome->why = {"a detections file: nothing to match"};
    return LoadDetections(source, form, hashed);
  }
  std::vector<SourceFile> files = {{"predictions", source.data, ""}};
  if (!source.ground_truth.empty()) files.push_back({"ground_truth", source.ground_truth, ""});
  if (!source.query.empty()) files.push_back({"query", source.query, ""});
  HashSourceFiles(files);
  const json wanted = Fingerprint(form, files, request.match);
  const json record = ReadRecord(MatchCacheRecordPath(entry));
  std::vector<std::string> why = record.is_null()     ? std::vector<std::string>{"no match cached"}
                                 : record.is_string() ? std::vector<std::string>{record.get<std::string>()}
                                                      : Differences(record.value("fingerprint", json()), wanted);
  if (why.empty()) {
    if (std::optional<LoadedDetections> loaded = ReadEntry(entry, record, request, &why)) {
      loaded->form = form;
      loaded->files = files;
      loaded->sha256 = SourceDigest(form, files, request.match);
      loaded->raw_predictions = record.value("raw_predictions", Eigen::Index{0});
      loaded->raw_ground_truth = record.value("raw_ground_truth", Eigen::Index{0});
      loaded->raw_samples = record.value("raw_samples", size_t{0});
      if (!request.truth) loaded->truth.reset();
      outcome->used = true;
      return std::move(*loaded);
    }
  }
  outcome->why = why;
  DetectionsRequest full = request;
  full.datasets = OptionalDatasets{};
  full.truth = true;
  full.query = false;
  full.hash = false;  // hashed above
  LoadedDetections matched = LoadDetections(source, form, full);
  matched.files = files;
  matched.sha256 = SourceDigest(form, files, request.match);
  if (entry.write) {
    WriteEntry(entry, matched, wanted);
    outcome->written = true;
  }
  KeepRequested(matched.detections, request.datasets);
  if (!request.truth) matched.truth.reset();
  return matched;
}

}  // namespace calib::io
