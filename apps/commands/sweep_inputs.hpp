// calib sweep's inputs: the validation source (--data, with --gt / --query
// for raw predictions) and each shifted one (--shift, with --shift-gt /
// --shift-query), obtained through the one loader. A raw split is matched
// once and kept under DIR/matched/ (val.h5, shift/<split>.h5) by the
// fingerprint of its inputs and match settings: a re-run reads it back, a
// changed input or setting matches again, and sweep.log says which and why.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/io/detections_source.hpp"
#include "calib/io/match_cache.hpp"

namespace calib::app {

struct SweepSourceFlags {
  std::string data, ground_truth, query;
  std::vector<std::string> shifts, shift_ground_truths, shift_queries;
};

// One split's source: its name in the metrics files ("val-test" for --data,
// else the shifted file's SplitNameOf), where its matched detections are
// kept, and the source itself.
struct SweepSource {
  std::string name;
  io::DetectionsSource source;
  io::MatchCacheEntry cache;
};

// The time of a sweep.log line, UTC, as 2026-12-22T06:40:18Z.
std::string Timestamp();

// A shifted file's split name: its file name without extension, and
// without a ".results" before it (calib synth's fog-1.results.json is fog-1).
std::string SplitNameOf(const std::string& path);

// The sources in order (--data first), --shift-gt and --shift-query paired
// with the shifts: given once, each serves every raw shift (the copies of
// one validation set share its annotations); given once per --shift, the
// k-th is the k-th shift's. Usage errors for other counts, for a split name
// given twice, and for an input the sweep would write over (DIR itself,
// sweep.log, a matched file).
std::vector<SweepSource> PlanSweepSources(const SweepSourceFlags& flags, const std::filesystem::path& dir);

// Loads `s` (hashed; with the truth detection quality needs), through its
// cache entry where it is raw, and appends to `log` what was matched and
// why, or that the cached match was used.
io::LoadedDetections LoadSweepSource(const SweepSource& s, const std::filesystem::path& log);

}  // namespace calib::app
