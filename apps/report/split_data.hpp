// calib report's data charts read each split's detections through the one
// loader (io/detections_source.hpp): a detections file, or a raw source,
// from the sweep's matched file (DIR/matched/) where it still fits, else
// matched again. Detections whose digest is not the one the metrics files
// were measured on are not drawn beside them.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "calib/detections.hpp"
#include "report/scan.hpp"

namespace calib::report {

// The detections of `measured`'s split (its input.path and input.source) as
// the sweep in `sweep_dir` measured them, or nullopt with the reason in
// `why` (unreadable, or changed since: a different digest than the
// metrics file records).
std::optional<Detections> LoadSplitDetections(const Result& measured, const std::filesystem::path& sweep_dir,
                                              std::string* why);

}  // namespace calib::report
