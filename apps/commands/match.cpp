// calib match: raw predictions + ground truth -> a section-3 detections file
// (DESIGN section 11).

#include <iomanip>
#include <iostream>
#include <optional>

#include "calib/error.hpp"
#include "calib/io/detections_source.hpp"
#include "calib/io/predictions_file.hpp"
#include "calib/matching.hpp"
#include "commands/commands.hpp"
#include "commands/heap_policy.hpp"
#include "commands/match_density.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

struct MatchFlags {
  std::string pred, gt, query, out, density_model;
  double match_distance = 2.0;
  std::string class_range = "detection_cvpr_2019";
  int deflate = 0;
  bool quiet = false;
};

// What the matching kept and matched, and what it scored (the terminal's
// summary of a match).
void PrintMatchSummary(const MatchFlags& flags, const MatchOptions& options, const io::LoadedDetections& m,
                       const ScoringModel* model, const std::string& replaced) {
  const Detections& d = m.detections;
  const Eigen::Index matched = (d.matched != 0).count();
  std::cout << "calib match: " << m.raw_predictions << " predictions, " << m.raw_ground_truth << " ground-truth boxes";
  if (m.raw_samples > 0) std::cout << " over " << m.raw_samples << " samples";
  std::cout << "\n  kept " << d.size() << " predictions and " << m.truth->ground_truth.size() << " ground-truth boxes ("
            << (options.class_range ? "class ranges of detection_cvpr_2019" : "no class range")
            << ", num_pts > 0 or unknown)\n  matched " << matched << " at " << options.match_distance
            << " m (precision " << std::fixed << std::setprecision(3)
            << (d.size() ? static_cast<double>(matched) / static_cast<double>(d.size()) : 0.0) << ", recall "
            << (m.truth->ground_truth.size() ? static_cast<double>(matched) / static_cast<double>(m.truth->ground_truth.size()) : 0.0)
            << ")\n";
  if (model) {
    std::cout << "  density of every query scored by the " << model->ref.estimator << " model " << flags.density_model
              << " (sha256 " << model->ref.sha256 << ")";
    if (!replaced.empty()) std::cout << "; the predictions' own " << replaced << " replaced";
    std::cout << "\n";
  }
  std::cout << "wrote " << flags.out << "\n";
}

int RunMatch(const MatchFlags& flags) {
  // The input's arrays are freed as the output's are gathered: kept in the
  // heap, their pages serve the output without a fault each.
  KeepFreedMemoryForReuse();
  MatchOptions options;
  options.match_distance = flags.match_distance;
  if (flags.class_range == "none") {
    options.class_range = false;
  } else if (flags.class_range != "detection_cvpr_2019") {
    ThrowUsage("--class-range: '" + flags.class_range +
               "' is not a class-range setting; use detection_cvpr_2019 (the devkit's ranges, the default) or none");
  }
  for (const auto& [in, flag] : {std::pair{flags.pred, "--pred"}, std::pair{flags.gt, "--gt"},
                                 std::pair{flags.query, "--query"}, std::pair{flags.density_model, "--density-model"}}) {
    if (!in.empty()) RefuseOutputOverInput(flags.out, "--out", in, flag);
  }
  // The model first: a model that cannot be used fails before the matching's work.
  std::optional<ScoringModel> model;
  if (!flags.density_model.empty()) model = ReadScoringModel(flags.density_model);
  io::DetectionsSource source;
  source.data = flags.pred;
  source.ground_truth = flags.gt;
  source.query = flags.query;
  source.data_flag = "--pred";
  io::DetectionsRequest request;
  request.truth = request.query = true;
  request.match = options;
  io::LoadedDetections m = io::LoadDetections(source, io::RawFormOf(source.data), request);
  std::string replaced;
  if (model) {
    const std::string queries = flags.query.empty() ? flags.pred + ": dataset '/predictions/query'"
                                                    : flags.query + ": dataset '/query' (by query_index)";
    replaced = ScoreMatchedQueries(*model, queries, m.query, &m.detections);
  }
  io::WriteMatchedSource(flags.out, m, flags.deflate);
  if (!flags.quiet) PrintMatchSummary(flags, options, m, model ? &*model : nullptr, replaced);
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
  app.add_option("--density-model", flags->density_model,
                 "density model (calib density fit): write the normalised density of every query (DESIGN section 13)");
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
  app.add_flag("--quiet", flags->quiet, "print nothing on success");
  return [flags]() { return RunMatch(*flags); };
}

}  // namespace calib::app
