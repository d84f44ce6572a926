#include "commands/source_flags.hpp"

#include "options/flag_text.hpp"

namespace calib::app {

void AddSourceFlags(CLI::App& app, SourceFlags& flags, const std::string& data_help) {
  app.add_option("--data", flags.data,
                 data_help + ": a detections file (HDF5), or raw predictions (a calib.predictions file, or a "
                             "nuScenes results JSON with --gt), matched on the fly")
      ->required();
  app.add_option("--gt", flags.ground_truth,
                 "ground truth of raw --data: a file holding /ground_truth, or the devkit's serialised EvalBoxes "
                 "JSON (default: the predictions file's own /ground_truth)");
  app.add_option("--query", flags.query, "HDF5 file whose /query rows a results JSON's query_index keys name");
}

io::DetectionsSource SourceOf(const SourceFlags& flags) {
  io::DetectionsSource source;
  source.data = flags.data;
  source.ground_truth = flags.ground_truth;
  source.query = flags.query;
  return source;
}

void RefuseOutputOverSource(const std::string& out, const std::string& out_flag, const SourceFlags& flags) {
  for (const auto& [flag, path] : SourceOf(flags).Given()) RefuseOutputOverInput(out, out_flag, path.string(), flag);
}

}  // namespace calib::app
