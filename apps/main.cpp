// calib: measures and fits post-hoc uncertainty calibration of 3D detectors.
// Exit status: 0 success, 2 usage error, 3 invalid input data, 4 fit failed,
// 1 anything else.
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <string>

#include "calib/error.hpp"
#include "calib/io/atomic_file.hpp"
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
// Output that did not reach standard output (a full disk, a closed pipe's
// EIO, /dev/full) fails a command that had succeeded: exit 1, named.
[[noreturn]] void Finish(int status) {
  std::string why;
  if (!calib::io::FlushStandardOutput(&why) && status == 0) {
    std::cerr << "calib: cannot write to standard output" << (why.empty() ? "" : " (" + why + ")")
              << "; the output is incomplete: is the disk full or the reader gone?\n";
    status = static_cast<int>(calib::ErrorCode::kOther);
  }
  std::cerr.flush();
  std::fflush(nullptr);
#if defined(__SANITIZE_ADDRESS__) || defined(CALIB_HAS_ASAN)
  std::exit(status);
#else
  std::_Exit(status);
#endif
}

int Run(int argc, char** argv);

// For every command: a switch given twice, a single-valued option given
// twice, or any option given an empty value is a usage error (CLI11 would
// take the last one, or an empty text for "not given").
void RefuseRepeatsAndEmptyValues(const CLI::App& command) {
  for (const CLI::Option* option : command.get_options()) {
    if (option->count() == 0) continue;
    const std::string name = option->get_name();
    if (option->get_items_expected_max() <= 1 && option->count() > 1)
      calib::ThrowUsage(name + " is given " + std::to_string(option->count()) + " times; give it once");
    for (const std::string& value : option->results())
      if (value.empty() && option->get_items_expected_max() > 0)
        calib::ThrowUsage(name + " has an empty value; give it a value, or leave the flag out for its default");
  }
  // A command's own subcommands (calib density fit | score) follow the rule too.
  for (const CLI::App* nested : command.get_subcommands()) RefuseRepeatsAndEmptyValues(*nested);
}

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
  add("density", "fit a query-density model or score detections' queries with one", calib::app::RegisterDensity);
  add("match", "match raw predictions to ground truth into a detections file (nuScenes matching)",
      calib::app::RegisterMatch);

  // An unknown command word would otherwise be reported as a missing one.
  if (argc > 1 && argv[1][0] != '-') {
    const std::string word = argv[1];
    bool known = false;
    for (auto& [sub, run] : commands) known = known || sub->get_name() == word;
    if (!known) {
      std::cerr << "calib: unknown command '" << word
                << "'; the commands are synth, validate, evaluate, fit, apply, sweep, report, export, methods, density, match (calib --help)\n";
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
      if (!sub->parsed()) continue;
      RefuseRepeatsAndEmptyValues(*sub);
      return run();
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
