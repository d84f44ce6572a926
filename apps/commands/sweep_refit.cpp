// The refit bootstrap of calib sweep (sweep_refit.hpp).
#include "commands/sweep_refit.hpp"

#include <cmath>
#include <optional>
#include <utility>

#include "calib/bootstrap_intervals.hpp"
#include "calib/error.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

using nlohmann::json;

// Mean and standard deviation with n - 1 in the denominator (numpy's
// std(ddof=1)); no deviation for one value (numpy's is NaN). Summed in
// index order, so the figures do not depend on threads.
std::pair<double, std::optional<double>> MeanAndDeviation(const std::vector<double>& values) {
  double sum = 0;
  for (double v : values) sum += v;
  const double mean = sum / static_cast<double>(values.size());
  if (values.size() < 2) return {mean, std::nullopt};
  double squares = 0;
  for (double v : values) squares += (v - mean) * (v - mean);
  return {mean, std::sqrt(squares / static_cast<double>(values.size() - 1))};
}

// One figure's spread over the refits: null where a refit leaves it
// undefined (as the frame bootstrap gives no interval then).
json FigureSpread(const std::vector<MetricValues>& figures, int metric, double confidence) {
  std::vector<double> values;
  for (const MetricValues& f : figures) {
    if (!f[static_cast<size_t>(metric)]) return nullptr;
    values.push_back(*f[static_cast<size_t>(metric)]);
  }
  const auto [mean, deviation] = MeanAndDeviation(values);
  const std::optional<Interval> interval = PercentileInterval(values, confidence);
  return {{"values", values},
          {"mean", mean},
          {"sd", deviation ? json(*deviation) : json(nullptr)},
          {"interval", interval ? json{interval->lo, interval->hi} : json(nullptr)}};
}

}  // namespace

bool RefitOptions::IsValid(std::string* error) const {
  if (replicates < 0 || replicates > 100'000) {
    *error = "replicates must lie in [0, 100000] (" + std::to_string(replicates) + " given)";
    return false;
  }
  if (!(confidence > 0 && confidence < 1)) {
    *error = "confidence must lie in (0, 1)";
    return false;
  }
  return true;
}

void AddRefitFlags(CLI::App& app, RefitFlags* flags) {
  app.add_option("--refit-bootstrap", flags->replicates,
                 "R: refit every calibrator on R resamples of the calibration part's frames and give the spread "
                 "of its test figures (docs/sweep.md, \"Refit spread\"; costs R x the fits and evaluations)")
      ->check(IntegerIn(0, 100'000));
  app.add_option("--refit-seed", flags->seed, "seed of the --refit-bootstrap resamples (default 0)")->check(Seed());
  app.add_option("--refit-confidence", flags->confidence,
                 "of the percentile interval of the refits' figures, in (0, 1) (default 0.95)")
      ->check(RealIn(0.0, true, 1.0, true));
}

RefitOptions RefitOptionsOf(const RefitFlags& flags) {
  if (flags.replicates == 0 && flags.seed)
    ThrowUsage("--refit-seed does not apply here: it seeds the resamples of --refit-bootstrap, which is not given");
  if (flags.replicates == 0 && flags.confidence)
    ThrowUsage("--refit-confidence does not apply here: it sets the interval of --refit-bootstrap, which is not given");
  RefitOptions options;
  options.replicates = flags.replicates;
  if (flags.seed) options.seed = *flags.seed;
  if (flags.confidence) options.confidence = *flags.confidence;
  std::string error;
  if (!options.IsValid(&error)) ThrowUsage("--refit-bootstrap: " + error);
  return options;
}

RefitResamples::RefitResamples(const Int64Array& sample, const std::vector<Eigen::Index>& calib_rows,
                               const RefitOptions& options)
    : frames_(IndexFrames(sample, calib_rows)),
      calib_rows_(calib_rows),
      draws_(Resamples::Draw(frames_.size(), options.replicates, options.seed)),
      options_(options) {
  // by_frame lists the positions frame by frame: frame f's run starts after
  // the rows of the frames before it.
  frame_start_.assign(static_cast<size_t>(frames_.size()) + 1, 0);
  for (std::int32_t f : frames_.of_row) ++frame_start_[static_cast<size_t>(f) + 1];
  for (size_t f = 1; f < frame_start_.size(); ++f) frame_start_[f] += frame_start_[f - 1];
}

std::vector<Eigen::Index> RefitResamples::Rows(int r) const {
  std::vector<Eigen::Index> rows;
  rows.reserve(calib_rows_.size());
  for (std::int64_t f = 0; f < frames_.size(); ++f) {
    const std::int64_t count = draws_.Count(r, f);
    const auto first = static_cast<size_t>(frame_start_[static_cast<size_t>(f)]);
    const auto last = static_cast<size_t>(frame_start_[static_cast<size_t>(f) + 1]);
    for (std::int64_t c = 0; c < count; ++c)
      for (size_t k = first; k < last; ++k) rows.push_back(calib_rows_[static_cast<size_t>(frames_.by_frame[k])]);
  }
  return rows;
}

json RefitResamples::DrawsJson() const {
  json draws = json::array();
  for (int r = 0; r < replicates(); ++r) {
    std::vector<std::int64_t> drawn;
    for (std::int64_t f = 0; f < frames_.size(); ++f)
      for (std::int64_t c = draws_.Count(r, f); c > 0; --c) drawn.push_back(frames_.sample[static_cast<size_t>(f)]);
    draws.push_back(std::move(drawn));
  }
  return {{"schema", "calib.refit-draws"},
          {"schema_version", 1},
          {"replicates", replicates()},
          {"seed", options_.seed},
          {"frames", frames_.size()},
          {"draws", std::move(draws)}};
}

json RefitSpreadJson(const std::vector<MetricValues>& figures, Task task, const RefitOptions& options) {
  json spread = json::object();
  for (int m = 0; m < kNumMetrics; ++m)
    if (IsClassificationMetric(m) == (task == Task::kClassification))
      spread[std::string(kMetricNames[static_cast<size_t>(m)])] = FigureSpread(figures, m, options.confidence);
  return {{"replicates", options.replicates},
          {"seed", options.seed},
          {"confidence", options.confidence},
          {"interval", "percentile"},
          {"unit", "calibration frame"},
          {"figures", std::move(spread)}};
}

json RefitFingerprint(const RefitOptions& options) {
  return {{"replicates", options.replicates}, {"seed", options.seed}, {"confidence", options.confidence}};
}

}  // namespace calib::app
