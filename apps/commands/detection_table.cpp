#include "commands/detection_table.hpp"

#include <cmath>
#include <iomanip>

namespace calib::app {
namespace {

std::ostream& Cell(std::ostream& out, double v, int width = 8) {
  if (std::isnan(v)) return out << std::setw(width) << "-";
  return out << std::setw(width) << std::fixed << std::setprecision(4) << v;
}

}  // namespace

void PrintDetectionTable(std::ostream& out, const DetectionQuality& q, const std::string& score_label) {
  out << "\ndetection quality (nuScenes detection benchmark, ranked by " << score_label << "): "
      << q.n_predictions << " predictions, " << q.n_ground_truth << " ground-truth boxes, " << q.n_true_positives
      << " true positives at 2 m\n";
  out << std::left << std::setw(22) << "class" << std::right;
  for (double d : nuscenes::kDistances) out << std::setw(7) << "AP@" << std::setw(0) << std::fixed << std::setprecision(1) << d;
  out << std::setw(8) << "mAP" << std::setw(8) << "ATE" << std::setw(8) << "ASE" << std::setw(8) << "AOE"
      << std::setw(8) << "AVE" << std::setw(8) << "AAE" << "\n";
  const auto& classes = nuscenes::DetectionClasses();
  for (size_t c = 0; c < classes.size(); ++c) {
    out << std::left << std::setw(22) << classes[c].name << std::right;
    for (double ap : q.label_aps[c]) Cell(out, ap, 10);
    Cell(out, q.mean_dist_aps[c]);
    for (double e : q.label_tp_errors[c]) Cell(out, e);
    out << "\n";
  }
  out << std::left << std::setw(22) << "mean" << std::right << std::setw(40) << "";
  Cell(out, q.mean_ap);
  for (double e : q.tp_errors) Cell(out, e);
  out << "\nmAP " << std::fixed << std::setprecision(4) << q.mean_ap << "  NDS " << q.nd_score
      << "  (- : not computed for that class, as the devkit)\n";
}

void PrintDetectionComparison(std::ostream& out, const std::vector<std::string>& labels,
                              const std::vector<const DetectionQuality*>& results) {
  out << "\ndetection quality per score (nuScenes detection benchmark, every detection of the part):\n"
      << std::left << std::setw(36) << "score" << std::right << std::setw(8) << "mAP" << std::setw(8) << "NDS"
      << std::setw(8) << "mATE" << std::setw(8) << "mASE" << std::setw(8) << "mAOE" << std::setw(8) << "mAVE"
      << std::setw(8) << "mAAE" << "\n";
  for (size_t k = 0; k < results.size(); ++k) {
    out << std::left << std::setw(36) << labels[k] << std::right;
    Cell(out, results[k]->mean_ap);
    Cell(out, results[k]->nd_score);
    for (double e : results[k]->tp_errors) Cell(out, e);
    out << "\n";
  }
}

}  // namespace calib::app
