// The subcommands of the `calib` program. Each registers its flags on the
// CLI11 app and returns the function that runs it once flags are parsed.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace calib::app {

using Command = std::function<int()>;

Command RegisterSynth(CLI::App& app);
Command RegisterValidate(CLI::App& app);
Command RegisterEvaluate(CLI::App& app);
Command RegisterFit(CLI::App& app);
Command RegisterApply(CLI::App& app);
Command RegisterSweep(CLI::App& app);
Command RegisterReport(CLI::App& app);
Command RegisterExport(CLI::App& app);
Command RegisterMethods(CLI::App& app);
Command RegisterDensity(CLI::App& app);
Command RegisterMatch(CLI::App& app);

}  // namespace calib::app
