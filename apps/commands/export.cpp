// calib export: an artefact's fit in a form a deployed stack loads without
// calib: a minimal JSON artefact for calib/runtime.hpp, or a C++17 header.
#include <iostream>
#include <sstream>

#include "calib/error.hpp"
#include "calib/golden_vectors.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/atomic_file.hpp"
#include "calib/io/export.hpp"
#include "calib/io/sha256.hpp"
#include "commands/commands.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

struct ExportFlags {
  std::string artefact, format, out, name_space;
  std::optional<double> threshold;
};

std::string GridOf(const Artefact& a) {
  std::ostringstream grid;
  for (size_t k = 0; k < a.fits.size(); ++k) grid << (k ? "," : "") << a.fits[k].threshold;
  return grid.str();
}

// The fits to export: the one at --threshold, or all of them (JSON only
// without --threshold; a header holds exactly one).
std::vector<const ThresholdFit*> SelectFits(const Artefact& a, const ExportFlags& f) {
  if (f.threshold) {
    const ThresholdFit* fit = a.FitAt(*f.threshold);
    if (!fit) {
      std::ostringstream msg;
      msg << "--threshold " << *f.threshold << ": " << f.artefact
          << " has no fit at that threshold; its grid is " << GridOf(a);
      ThrowUsage(msg.str());
    }
    return {fit};
  }
  if (f.format == "c-header" && a.fits.size() != 1) {
    ThrowUsage("--threshold: a c-header holds one fit and " + f.artefact + " has " +
               std::to_string(a.fits.size()) + " (grid " + GridOf(a) + "); choose one");
  }
  std::vector<const ThresholdFit*> out;
  for (const ThresholdFit& fit : a.fits) out.push_back(&fit);
  return out;
}

int RunExport(const ExportFlags& f) {
  if (f.format != "c-header" && f.format != "json")
    ThrowUsage("--format '" + f.format + "': expected c-header or json");
  if (!f.name_space.empty() && f.format != "c-header")
    ThrowUsage("--namespace: only a c-header export has a namespace");
  io::HeaderOptions header;
  if (!f.name_space.empty()) header.name_space = f.name_space;
  if (!io::IsValidNamespace(header.name_space))
    ThrowUsage("--namespace '" + header.name_space +
               "': expected a C++ namespace such as calib_export or perception::calibration "
               "(identifiers joined by ::, no keyword, std or reserved name, not inside calib::)");
  RefuseOutputOverInput(f.out, "--out", f.artefact, "--artefact");
  const Artefact a = io::ReadArtefact(f.artefact);
  const std::vector<const ThresholdFit*> fits = SelectFits(a, f);
  const io::ExportSource source{f.artefact, io::Sha256OfFile(f.artefact)};
  const std::string text = f.format == "json"
                               ? io::MinimalArtefactJson(a, fits, source).dump(1) + "\n"
                               : io::CHeaderExport(a, *fits.front(), source, header);
  if (f.out == "-") {
    std::cout << text;
    return 0;
  }
  io::WriteTextAtomically(f.out, text);
  Eigen::Index golden = 0;
  for (const ThresholdFit* fit : fits) golden += io::ExportGoldenVectors(a, *fit, source).size();
  std::ostringstream thresholds;
  for (size_t k = 0; k < fits.size(); ++k) thresholds << (k ? "," : "") << fits[k]->threshold;
  std::cout << "calib export: wrote " << f.out << " (" << f.format << ", " << a.MethodName() << " "
            << ScopeName(a.scope) << " " << TaskName(a.task()) << ", threshold "
            << thresholds.str() << ", " << golden << " golden vectors)\n";
  return 0;
}

}  // namespace

Command RegisterExport(CLI::App& app) {
  auto f = std::make_shared<ExportFlags>();
  app.add_option("--artefact", f->artefact, "artefact to export (JSON)")->required();
  app.add_option("--format", f->format, "c-header (constexpr tables, one threshold) or json (minimal artefact)")
      ->required();
  app.add_option("--threshold", f->threshold,
                 "the fit of the artefact's grid to export, in [0, 1] (json: all fits when absent)")
      ->check(RealIn(0.0, false, 1.0, false));
  app.add_option("--out", f->out, "file to write, or - for standard output")->required();
  app.add_option("--namespace", f->name_space, "c-header: C++ namespace of the tables (default calib_export)");
  return [f]() { return RunExport(*f); };
}

}  // namespace calib::app
