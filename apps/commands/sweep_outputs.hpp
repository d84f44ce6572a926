// Whether calib sweep keeps an output or redoes it (DESIGN section 9): the
// fingerprint stored beside it against the one the run would write, and the
// reasons of a redo as the log gives them.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "commands/sweep_fingerprint.hpp"

namespace calib::app {

// The fingerprint stored in a JSON file of `schema` at `path`: null when the
// file is absent, a string saying why it cannot be used otherwise.
nlohmann::json StoredFingerprint(const std::filesystem::path& path, const char* schema);

// Whether an output is kept, and why not; records the reasons of a redo.
struct Verdict {
  bool keep = false;
  bool existed = false;
  std::vector<std::string> why;
};

Verdict Judge(const nlohmann::json& stored, const Fingerprint& wanted);

// Why a metrics file is redone: its split's own members named with the split
// ("fog-1: data changed (sha256)"), its fit's as they are (the same phrases
// as the artefact's, so the job's log line gives them once).
std::vector<std::string> MetricsDifferences(const nlohmann::json& stored, const Fingerprint& wanted,
                                            const std::string& split);

// Whether a job's outputs were all kept, written anew, or redone, and why.
struct JobOutcome {
  std::string status;
  std::vector<std::string> why;
};

JobOutcome Outcome(const std::vector<Verdict>& verdicts);

}  // namespace calib::app
