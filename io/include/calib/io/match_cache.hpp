// A raw source's matched detections kept on disk (calib sweep's
// DIR/matched/), so that a split is matched once and re-runs read the
// detections file instead. An entry is a detections file as `calib match`
// writes it and, beside it, a record of what made it: the fingerprint (the
// source's form, each input's SHA-256, the match settings, the calib
// version) and the SHA-256 of the detections file. An entry serves a load
// only when both agree with what the load would make; otherwise the source
// is matched again (and the entry rewritten, where writes are allowed), with
// the reasons.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "calib/io/detections_source.hpp"

namespace calib::io {

inline constexpr const char* kMatchCacheSchema = "calib.match-cache";

struct MatchCacheEntry {
  std::filesystem::path file;  // the detections file, e.g. DIR/matched/val.h5; its record beside it (.json)
  bool write = true;           // false: use an entry that fits, never write one (calib report)
};

// How a load used its entry.
struct MatchCacheOutcome {
  bool used = false;             // the entry served the load
  bool written = false;          // the source was matched and the entry (re)written
  std::vector<std::string> why;  // why the entry did not serve: "no match cached", "predictions changed (sha256)", ...
};

// The record's path beside `entry.file` (its extension replaced by .json).
std::filesystem::path MatchCacheRecordPath(const MatchCacheEntry& entry);

// LoadDetections with the entry: a detections file is read as such (the
// entry is not used: `outcome.why` says so); a raw source is hashed, then
// read from the entry when it fits, else matched. The result is the same
// either way: the same detections, truth and digest (`request.hash` is
// implied; the query features are not kept in an entry).
LoadedDetections LoadDetectionsCached(const DetectionsSource& source, const DetectionsRequest& request,
                                      const MatchCacheEntry& entry, MatchCacheOutcome* outcome);
// The same where FormOf(source) is known already.
LoadedDetections LoadDetectionsCached(const DetectionsSource& source, SourceForm form,
                                      const DetectionsRequest& request, const MatchCacheEntry& entry,
                                      MatchCacheOutcome* outcome);

}  // namespace calib::io
