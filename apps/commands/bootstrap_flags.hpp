// The frame bootstrap's flags (DESIGN section 14), as calib evaluate and
// calib sweep take them: --bootstrap B, --confidence, --interval,
// --bootstrap-seed.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <optional>
#include <string>

#include "calib/bootstrap.hpp"

namespace calib::app {

struct BootstrapFlags {
  int bootstrap = 0;  // resamples, 0 for none
  std::optional<double> confidence;
  std::optional<std::string> interval;
  std::optional<std::uint64_t> bootstrap_seed;
};

// Registers the four flags on `app` into `flags`.
void AddBootstrapFlags(CLI::App& app, BootstrapFlags* flags);

// The bootstrap's settings, checked: --confidence, --interval and
// --bootstrap-seed only with --bootstrap (a usage error otherwise).
BootstrapOptions BootstrapOptionsOf(const BootstrapFlags& flags);

}  // namespace calib::app
