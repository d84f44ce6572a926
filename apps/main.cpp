// calib: measures and fits post-hoc uncertainty calibration of 3D detectors.
// Exit status: 0 success, 2 usage error, 3 invalid input data, 4 fit failed,
// 1 anything else.
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <string>

#include "calib/error.hpp"
#include "calib/version.hpp"
#include "commands/commands.hpp"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CALIB_HAS_ASAN 1
#endif
#endif

namespace {

// Ends the process once a command is done: everything it wrote is
// committed (atomic files are renamed into place before a command returns),
// so only the streams are flushed. _Exit skips the static destructors and
// atexit handlers (libhdf5's, TBB's), which took about 2.5 ms of a 70 ms
// fit (docs/choices.md). Under
// AddressSanitizer the normal exit stays, for LeakSanitizer's check.
[[noreturn]] void Finish(int status) {
  std::cout.flush();
  std::cerr.flush();
  std::fflush(nullptr);
#if defined(__SANITIZE_ADDRESS__) || defined(CALIB_HAS_ASAN)
  std::exit(status);
#else
  std::_Exit(status);
#endif
}

int Run(int argc, char** argv);

}  // namespace

int main(int argc, char** argv) { Finish(Run(argc, argv)); }

namespace {

int Run(int argc, char** argv) {
  CLI::App app{"calib: measure and fit post-hoc uncertainty calibration of 3D object detectors"};
  app.set_version_flag("--version", std::string(calib::Version()));
  app.require_subcommand(1);
  std::map<CLI::App*, calib::app::Command> commands;
  auto add = [&](const char* name, const char* help, auto registrar) {
    CLI::App* sub = app.add_subcommand(name, help);
    commands[sub] = registrar(*sub);
  };
  add("synth", "write simulated detector caches (val + shifted splits)", calib::app::RegisterSynth);
  add("validate", "check a detections file against the schema", calib::app::RegisterValidate);
  add("evaluate", "measure calibration over a threshold grid", calib::app::RegisterEvaluate);
  add("fit", "fit a calibrator over a threshold grid into an artefact", calib::app::RegisterFit);
  add("apply", "write a copy of a detections file with calibrated outputs", calib::app::RegisterApply);
  add("sweep", "fit every method x scope (x gamma) and evaluate each on every split", calib::app::RegisterSweep);
  add("report", "tables (Markdown, CSV, LaTeX) from a sweep's results", calib::app::RegisterReport);
  add("export", "an artefact's fit as a C++ header or minimal JSON for deployment", calib::app::RegisterExport);
  add("methods", "list the calibrators, their parameters and bounds", calib::app::RegisterMethods);
  add("match", "match raw predictions to ground truth into a detections file (nuScenes matching)",
      calib::app::RegisterMatch);

  // An unknown command word would otherwise be reported as a missing one.
  if (argc > 1 && argv[1][0] != '-') {
    const std::string word = argv[1];
    bool known = false;
    for (auto& [sub, run] : commands) known = known || sub->get_name() == word;
    if (!known) {
      std::cerr << "calib: unknown command '" << word
                << "'; the commands are synth, validate, evaluate, fit, apply, sweep, report, export, methods, match (calib --help)\n";
      return static_cast<int>(calib::ErrorCode::kUsage);
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "calib: " << e.what() << "\n(run 'calib --help' or 'calib <command> --help')\n";
    return static_cast<int>(calib::ErrorCode::kUsage);
  }
  try {
    for (auto& [sub, run] : commands) {
      if (sub->parsed()) return run();
    }
    return static_cast<int>(calib::ErrorCode::kUsage);
  } catch (const calib::Error& e) {
    std::cerr << "calib: " << e.what() << "\n";
    return e.exit_status();
  } catch (const std::exception& e) {
    std::cerr << "calib: unexpected failure: " << e.what() << "\n";
    return static_cast<int>(calib::ErrorCode::kOther);
  }
}

}  // namespace
