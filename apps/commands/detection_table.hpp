// The terminal's view of detection quality (calib evaluate): AP per class at
// each distance and the TP errors, then mAP and NDS; with artefacts one line
// per score.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "calib/detection_metrics.hpp"

namespace calib::app {

void PrintDetectionTable(std::ostream& out, const DetectionQuality& q, const std::string& score_label);
void PrintDetectionComparison(std::ostream& out, const std::vector<std::string>& labels,
                              const std::vector<const DetectionQuality*>& results);

}  // namespace calib::app
