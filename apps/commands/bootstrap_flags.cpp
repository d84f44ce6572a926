#include "commands/bootstrap_flags.hpp"

#include "calib/error.hpp"
#include "options/flag_text.hpp"

namespace calib::app {

void AddBootstrapFlags(CLI::App& app, BootstrapFlags* flags) {
  app.add_option("--bootstrap", flags->bootstrap,
                 "B: percentile intervals of every figure from B resamples of the frames (sample values), "
                 "and paired comparisons (docs/metrics.md)")
      ->check(IntegerIn(1, 100'000));
  app.add_option("--confidence", flags->confidence, "of the --bootstrap intervals, in (0, 1) (default 0.95)")
      ->check(RealIn(0.0, true, 1.0, true));
  app.add_option("--interval", flags->interval,
                 "percentile (default: the resamples' quantiles) or basic (those reflected about the figure)");
  app.add_option("--bootstrap-seed", flags->bootstrap_seed, "seed of the --bootstrap resamples (default 0)")
      ->check(Seed());
}

BootstrapOptions BootstrapOptionsOf(const BootstrapFlags& flags) {
  if (flags.bootstrap == 0 && flags.confidence)
    ThrowUsage("--confidence does not apply here: it sets the intervals of --bootstrap, which is not given");
  if (flags.bootstrap == 0 && flags.bootstrap_seed)
    ThrowUsage("--bootstrap-seed does not apply here: it seeds the resamples of --bootstrap, which is not given");
  if (flags.bootstrap == 0 && flags.interval)
    ThrowUsage("--interval does not apply here: it reads the intervals of --bootstrap, which is not given");
  BootstrapOptions options;
  options.replicates = flags.bootstrap;
  if (flags.confidence) options.confidence = *flags.confidence;
  if (flags.interval) options.interval = ParseIntervalKind(*flags.interval, "--interval");
  if (flags.bootstrap_seed) options.seed = *flags.bootstrap_seed;
  return options;
}

}  // namespace calib::app
