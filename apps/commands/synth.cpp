#include <tbb/parallel_for.h>

#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <set>
#include <sstream>

#include "calib/error.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/nuscenes_json.hpp"
#include "calib/io/predictions_file.hpp"
#include "calib/math.hpp"
#include "calib/simulate.hpp"
#include "calib/simulate_raw.hpp"
#include "commands/commands.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

struct SynthFlags {
  std::string out;
  SimulationOptions sim;
  bool no_shift = false;
  bool float64 = false;
  bool raw = false;       // also raw predictions + ground truth (calib.predictions)
  bool raw_json = false;  // and their nuScenes JSON forms
};

struct SplitJob {
  int corruption = -1;
  int severity = 0;
  std::filesystem::path path;
  std::filesystem::path raw;  // DIR/raw/<split> without extension
};

std::string SplitLabel(const SplitJob& job) {
  if (job.corruption < 0) return "val";
  return std::string(Corruptions()[job.corruption].name) + " s" + std::to_string(job.severity);
}

// The raw form of one split (calib synth --raw): its predictions file and,
// with --raw-json, the results and ground-truth JSON beside it. Raw files
// store float64 (the two forms then hold the same doubles).
std::string WriteRawSplit(const SynthFlags& flags, const SplitJob& job, std::mutex& hdf5) {
  const RawDetections raw = SimulateRawSplit(flags.sim, job.corruption, job.severity);
  const std::filesystem::path h5 = job.raw.string() + ".h5";
  {
    std::lock_guard<std::mutex> lock(hdf5);
    io::WritePredictionsFile(h5, raw, io::WriteOptions{io::FloatStorage::kFloat64});
  }
  std::ostringstream line;
  line << std::left << std::setw(24) << ("raw " + SplitLabel(job)) << std::right << std::setw(8)
       << raw.predictions.size() << " predictions, " << std::setw(6) << raw.ground_truth.size()
       << " ground-truth boxes  -> " << h5.string();
  if (flags.raw_json) {
    io::WriteNuScenesJson(job.raw.string() + ".results.json", job.raw.string() + ".gt.json", raw);
    line << " (+ .results.json, .gt.json)";
  }
  return line.str() + "\n";
}

int RunSynth(const SynthFlags& flags) {
  std::string why;
  if (!flags.sim.IsValid(&why)) ThrowUsage("synth: " + why);
  if (flags.raw_json && !flags.raw) ThrowUsage("--raw-json: it writes the JSON forms beside --raw's files; add --raw");
  const std::filesystem::path dir(flags.out);
  std::error_code ec;
  std::filesystem::create_directories(dir / "shift", ec);
  if (ec) {
    throw Error(ErrorCode::kOther, "synth --out " + flags.out + ": cannot create the folder (" +
                                       ec.message() + ")");
  }
  if (flags.raw) {
    std::filesystem::create_directories(dir / "raw" / "shift", ec);
    if (ec) {
      throw Error(ErrorCode::kOther, "synth --out " + flags.out + ": cannot create the folder raw/ (" +
                                         ec.message() + ")");
    }
  }
  std::vector<SplitJob> jobs = {{-1, 0, dir / "val.h5", dir / "raw" / "val"}};
  if (!flags.no_shift) {
    for (int c = 0; c < static_cast<int>(Corruptions().size()); ++c) {
      for (int s = 1; s <= 3; ++s) {
        const std::string name = std::string(Corruptions()[c].name) + "-" + std::to_string(s);
        jobs.push_back({c, s, dir / "shift" / (name + ".h5"), dir / "raw" / "shift" / name});
      }
    }
  }
  io::WriteOptions write;
  write.floats = flags.float64 ? io::FloatStorage::kFloat64 : io::FloatStorage::kFloat32;
  const auto start = std::chrono::steady_clock::now();
  std::mutex hdf5;  // the HDF5 library is not thread-safe
  std::vector<std::string> lines(jobs.size());
  tbb::parallel_for(size_t{0}, jobs.size(), [&](size_t j) {
    const SplitJob& job = jobs[j];
    const Detections d = SimulateSplit(flags.sim, job.corruption, job.severity);
    std::set<std::int64_t> samples(d.sample.data(), d.sample.data() + d.size());
    Eigen::Index above = 0, tp_above = 0;
    for (Eigen::Index i = 0; i < d.size(); ++i) {
      if (math::Sigmoid(d.logit(i)) >= 0.05) {
        ++above;
        tp_above += d.matched(i);
      }
    }
    {
      std::lock_guard<std::mutex> lock(hdf5);
      io::WriteDetections(job.path, d, write);
    }
    std::ostringstream line;
    line << std::left << std::setw(24) << SplitLabel(job) << std::right << std::setw(8)
              << d.size() << " detections, " << std::setw(5) << samples.size() << " samples, "
              << std::fixed << std::setprecision(1) << std::setw(5)
              << static_cast<double>(above) / static_cast<double>(samples.size())
              << " per sample >= 0.05, precision " << std::setprecision(3)
              << (above ? static_cast<double>(tp_above) / static_cast<double>(above) : 0.0)
              << "  -> " << job.path.string() << "\n";
    lines[j] = line.str();
    if (flags.raw) lines[j] += WriteRawSplit(flags, job, hdf5);
  });
  for (const auto& line : lines) std::cout << line;
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "synth: wrote " << jobs.size() << " files to " << dir.string() << " in "
            << std::setprecision(1) << seconds << " s (seed " << flags.sim.seed << ")\n";
  return 0;
}

}  // namespace

Command RegisterSynth(CLI::App& app) {
  auto flags = std::make_shared<SynthFlags>();
  app.add_option("--out", flags->out, "output folder (val.h5 and shift/*.h5)")->required();
  app.add_option("--seed", flags->sim.seed, "random seed; the same seed gives the same files")
      ->check(Seed())
      ->capture_default_str();
  app.add_option("--samples", flags->sim.samples, "frames of the validation split")
      ->check(IntegerIn(1, 10'000'000))
      ->capture_default_str();
  app.add_option("--shift-samples", flags->sim.shift_samples, "frames of each shifted split")
      ->check(IntegerIn(1, 10'000'000))
      ->capture_default_str();
  app.add_option("--candidates", flags->sim.candidates_per_sample,
                 "mean detection candidates per frame, in (0, 300]")
      ->check(RealIn(0.0, true, 300.0, false))
      ->capture_default_str();
  app.add_flag("--no-shift", flags->no_shift, "write only the validation split");
  app.add_flag("--float64", flags->float64, "store floats as float64 (default float32)");
  app.add_flag("--raw", flags->raw,
               "also write raw predictions and ground truth (calib.predictions, float64) of every split to "
               "DIR/raw/, for calib match");
  app.add_flag("--raw-json", flags->raw_json,
               "with --raw: also the nuScenes JSON forms (NAME.results.json, NAME.gt.json) beside them");
  return [flags]() { return RunSynth(*flags); };
}

}  // namespace calib::app
