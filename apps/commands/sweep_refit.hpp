// The refit bootstrap of calib sweep (--refit-bootstrap R; issue 29 item 5,
// docs/sweep.md "Refit spread"): each calibrator fitted again on R resamples
// of the calibration part's frames (with replacement; a frame's detections
// move together), each refit evaluated on every split, and the spread of
// the test figures those refits give in each metrics file. It measures the
// noise the calibration split and the optimiser put into a fit, which the
// frame bootstrap of the test figures (--bootstrap) does not see.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/definitions/maps.hpp"
#include "calib/evaluate.hpp"
#include "calib/resamples.hpp"

namespace calib::app {

struct RefitOptions {
  int replicates = 0;  // R; 0: no refits
  std::uint64_t seed = 0;
  double confidence = 0.95;  // of the percentile interval of the refits' figures

  bool IsValid(std::string* error) const;
};

// --refit-bootstrap R, --refit-seed S, --refit-confidence C as given.
struct RefitFlags {
  int replicates = 0;
  std::optional<std::uint64_t> seed;
  std::optional<double> confidence;
};

void AddRefitFlags(CLI::App& app, RefitFlags* flags);

// The settings, checked: --refit-seed and --refit-confidence only with
// --refit-bootstrap (a usage error otherwise).
RefitOptions RefitOptionsOf(const RefitFlags& flags);

// The calibration part's frames (sample values) drawn R times, resample r
// from Rng(seed, r) as the frame bootstrap draws (Resamples::Draw).
class RefitResamples {
 public:
  RefitResamples(const Int64Array& sample, const std::vector<Eigen::Index>& calib_rows, const RefitOptions& options);

  int replicates() const { return draws_.replicates(); }
  // The rows refit r fits on: frame by frame in ascending sample value, each
  // drawn frame's calibration rows (in file order) as many times as it is
  // drawn. `calib fit --part all` on a file of exactly these rows, in this
  // order, gives the same artefact.
  std::vector<Eigen::Index> Rows(int r) const;
  // DIR/refit-draws.json: the seed, and the sample values each refit drew
  // (ascending, each as often as drawn).
  nlohmann::json DrawsJson() const;

 private:
  FrameIndex frames_;
  std::vector<Eigen::Index> calib_rows_;
  std::vector<std::int64_t> frame_start_;  // frame f's positions: by_frame[frame_start_[f] .. frame_start_[f + 1])
  Resamples draws_;
  RefitOptions options_;
};

inline constexpr const char* kRefitDrawsFile = "refit-draws.json";

// The `refit_spread` member of a metrics file of an artefact of `task`, from
// its refits' figures on one split (figures[r], the threshold means of refit
// r): R, the seed and confidence, and for each figure of the task's family
// the refits' values, their mean, standard deviation (n - 1) and
// percentile interval; a figure some refit leaves undefined is null.
nlohmann::json RefitSpreadJson(const std::vector<MetricValues>& figures, Task task, const RefitOptions& options);

// The `refit_bootstrap` member of a metrics file's fingerprint.
nlohmann::json RefitFingerprint(const RefitOptions& options);

}  // namespace calib::app
