// calib match: raw predictions + ground truth -> a section-3 detections file
// (DESIGN section 11).
#include <malloc.h>

#include <iomanip>
#include <iostream>

#include "calib/error.hpp"
#include "calib/io/predictions_file.hpp"
#include "calib/io/raw_input.hpp"
#include "calib/matching.hpp"
#include "commands/commands.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

struct MatchFlags {
  std::string pred, gt, query, out;
  double match_distance = 2.0;
  std::string class_range = "detection_cvpr_2019";
  int deflate = 0;
};

int RunMatch(const MatchFlags& flags) {
  // The input's arrays are freed as the output's are gathered: kept in the
  // heap rather than unmapped, their pages serve the output without a fault
  // each (about 10 us a page on a virtual machine).
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  MatchOptions options;
  options.match_distance = flags.match_distance;
  if (flags.class_range == "none") {
    options.class_range = false;
  } else if (flags.class_range != "detection_cvpr_2019") {
    ThrowUsage("--class-range: '" + flags.class_range +
               "' is not a class-range setting; use detection_cvpr_2019 (the devkit's ranges, the default) or none");
  }
  for (const auto& [in, flag] : {std::pair{flags.pred, "--pred"}, std::pair{flags.gt, "--gt"}, std::pair{flags.query, "--query"}}) {
    if (!in.empty()) RefuseOutputOverInput(flags.out, "--out", in, flag);
  }
  RawDetections raw = io::ReadRawInput({flags.pred, flags.gt, flags.query});
  const Eigen::Index n_predictions = raw.predictions.size(), n_ground_truth = raw.ground_truth.size();
  const size_t n_samples = raw.sample_tokens.size();
  const MatchedDetections m = MatchToDetections(std::move(raw), options, flags.pred);
  io::WriteOptions write;
  write.deflate_level = flags.deflate;
  io::WriteMatchedDetections(flags.out, m, write);

  const Detections& d = m.detections;
  const Eigen::Index matched = (d.matched != 0).count();
  std::cout << "calib match: " << n_predictions << " predictions, " << n_ground_truth << " ground-truth boxes";
  if (n_samples > 0) std::cout << " over " << n_samples << " samples";
  std::cout << "\n  kept " << d.size() << " predictions and " << m.truth.ground_truth.size() << " ground-truth boxes ("
            << (options.class_range ? "class ranges of detection_cvpr_2019" : "no class range")
            << ", num_pts > 0 or unknown)\n  matched " << matched << " at " << options.match_distance
            << " m (precision " << std::fixed << std::setprecision(3)
            << (d.size() ? static_cast<double>(matched) / static_cast<double>(d.size()) : 0.0) << ", recall "
            << (m.truth.ground_truth.size() ? static_cast<double>(matched) / static_cast<double>(m.truth.ground_truth.size()) : 0.0)
            << ")\nwrote " << flags.out << "\n";
  return 0;
}

}  // namespace

Command RegisterMatch(CLI::App& app) {
  auto flags = std::make_shared<MatchFlags>();
  app.add_option("--pred", flags->pred, "predictions: HDF5 calib.predictions, or a nuScenes results JSON")->required();
  app.add_option("--gt", flags->gt,
                 "ground truth: a file holding /ground_truth, or the devkit's serialised EvalBoxes JSON "
                 "(default: the predictions file's own /ground_truth)");
  app.add_option("--query", flags->query, "HDF5 file whose /query rows a results JSON's query_index keys name");
  app.add_option("--match-distance", flags->match_distance,
                 "centre distance (m) of the file's matched/center_dist/gt labels; a match is closer than it")
      ->check(RealIn(0.0, true, 1e6, false))
      ->capture_default_str();
  app.add_option("--class-range", flags->class_range,
                 "detection_cvpr_2019 (drop boxes beyond their class range, as the devkit does) or none")
      ->capture_default_str();
  app.add_option("--deflate", flags->deflate,
                 "gzip level of the output's datasets, 0 (none: the fastest) to 9; 4 about halves the file")
      ->check(IntegerIn(0, 9))
      ->capture_default_str();
  app.add_option("--out", flags->out, "detections file to write (HDF5, DESIGN section 3, with /ground_truth)")->required();
  return [flags]() { return RunMatch(*flags); };
}

}  // namespace calib::app
