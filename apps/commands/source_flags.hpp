// The command line's way to name a source of detections (io/detections_source.hpp):
// --data FILE alone (a detections file, or a calib.predictions file holding
// its own /ground_truth), or raw predictions with --gt (and, for a results
// JSON whose boxes carry query_index, --query). docs/choices.md, "One way in".
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "calib/io/detections_source.hpp"

namespace calib::app {

struct SourceFlags {
  std::string data, ground_truth, query;
};

// Adds --data (required; `data_help` describes what the command does with
// it), --gt and --query.
void AddSourceFlags(CLI::App& app, SourceFlags& flags, const std::string& data_help);

io::DetectionsSource SourceOf(const SourceFlags& flags);

// RefuseOutputOverInput for each file the flags name.
void RefuseOutputOverSource(const std::string& out, const std::string& out_flag, const SourceFlags& flags);

}  // namespace calib::app
