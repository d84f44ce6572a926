// calib export: an artefact's fit in a form a deployed stack loads without
// calib: a minimal JSON artefact for calib/runtime.hpp, a C++17 header, or
// an ONNX model (standalone, or grafted onto a detector's model).
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "calib/error.hpp"
#include "calib/golden_vectors.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/atomic_file.hpp"
#include "calib/io/export.hpp"
#include "calib/io/export_onnx.hpp"
#include "calib/io/sha256.hpp"
#include "commands/commands.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

struct ExportFlags {
  std::string artefact, format, out, name_space;
  std::optional<double> threshold;
  std::string precision, append_to;
  std::vector<std::string> connect;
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
  if (f.format != "json" && a.fits.size() != 1) {
    ThrowUsage("--threshold: " + std::string(f.format == "onnx" ? "an ONNX model" : "a c-header") +
               " holds one fit and " + f.artefact + " has " + std::to_string(a.fits.size()) +
               " (grid " + GridOf(a) + "); choose one");
  }
  std::vector<const ThresholdFit*> out;
  for (const ThresholdFit& fit : a.fits) out.push_back(&fit);
  return out;
}

// The flags only an ONNX export takes, checked together.
io::OnnxOptions OnnxOptionsOf(const ExportFlags& f) {
  const bool onnx = f.format == "onnx";
  if (!onnx && !f.precision.empty()) ThrowUsage("--precision: only an ONNX export (--format onnx) has one");
  if (!onnx && !f.append_to.empty()) ThrowUsage("--append-to: only an ONNX export (--format onnx) appends");
  if (f.append_to.empty() && !f.connect.empty())
    ThrowUsage("--connect: feeds the calibrator from a model's tensors; give the model with --append-to");
  if (!f.append_to.empty() && f.connect.empty())
    ThrowUsage("--append-to " + f.append_to + ": say which tensors feed the calibrator with --connect INPUT=TENSOR");
  if (!f.append_to.empty() && f.out == "-")
    ThrowUsage("--out -: a grafted model is written to a file; give --out calibrated.onnx");
  io::OnnxOptions options;
  if (f.precision == "float64") options.precision = io::OnnxPrecision::kFloat64;
  else if (!f.precision.empty() && f.precision != "float32")
    ThrowUsage("--precision '" + f.precision + "': expected float32 (the default; TensorRT and onnxruntime) or "
               "float64 (calib's double arithmetic inside the graph; onnxruntime, not TensorRT)");
  return options;
}

std::vector<io::OnnxConnection> ConnectionsOf(const ExportFlags& f) {
  std::vector<io::OnnxConnection> out;
  for (const std::string& text : f.connect) {
    const size_t eq = text.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == text.size())
      ThrowUsage("--connect '" + text + "': expected INPUT=TENSOR, e.g. --connect logit=scores");
    out.push_back({text.substr(0, eq), text.substr(eq + 1)});
  }
  return out;
}

// The model file's bytes (an ONNX file is one protocol-buffer message, at
// most 2 GiB; larger weights live in external data files beside it).
std::string ReadModelFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    ThrowInvalidData("--append-to " + path + ": not a regular file (does it exist?); give the detector's .onnx file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec || size > (std::uintmax_t{1} << 31))
    ThrowInvalidData("--append-to " + path + ": larger than the 2 GiB an ONNX file can hold; keep the weights "
                     "in external data files");
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (!in) ThrowInvalidData("--append-to " + path + ": cannot read it");
  return bytes.str();
}

std::string OnnxText(const ExportFlags& f, const Artefact& a, const ThresholdFit& fit,
                     const io::ExportSource& source) {
  const io::OnnxOptions options = OnnxOptionsOf(f);
  if (f.append_to.empty()) return io::OnnxModelExport(a, fit, source, options);
  return io::OnnxAppendExport(ReadModelFile(f.append_to), f.append_to, ConnectionsOf(f), a, fit, source, options);
}

int RunExport(const ExportFlags& f) {
  if (f.format != "c-header" && f.format != "json" && f.format != "onnx")
    ThrowUsage("--format '" + f.format + "': expected c-header, json or onnx");
  if (!f.name_space.empty() && f.format != "c-header")
    ThrowUsage("--namespace: only a c-header export has a namespace");
  (void)OnnxOptionsOf(f);  // its flags' errors before any file is read
  if (!f.append_to.empty()) RefuseOutputOverInput(f.out, "--out", f.append_to, "--append-to");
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
  const std::string text = f.format == "json"   ? io::MinimalArtefactJson(a, fits, source).dump(1) + "\n"
                           : f.format == "onnx" ? OnnxText(f, a, *fits.front(), source)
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
            << ScopeName(a.scope) << " " << TaskName(a.task()) << ", threshold " << thresholds.str();
  if (f.format == "onnx") {
    std::string inputs;
    for (const std::string& name : io::OnnxInputNames(a, *fits.front())) inputs += (inputs.empty() ? "" : ", ") + name;
    std::cout << ", inputs " << inputs << ", output " << io::OnnxOutputName(a)
              << (f.append_to.empty() ? "" : " added to " + f.append_to) << ")\n";
  } else {
    std::cout << ", " << golden << " golden vectors)\n";
  }
  return 0;
}

}  // namespace

Command RegisterExport(CLI::App& app) {
  auto f = std::make_shared<ExportFlags>();
  app.add_option("--artefact", f->artefact, "artefact to export (JSON)")->required();
  app.add_option("--format", f->format,
                 "c-header (constexpr tables, one threshold), json (minimal artefact) or onnx (an ONNX model, "
                 "one threshold)")
      ->required();
  app.add_option("--threshold", f->threshold,
                 "the fit of the artefact's grid to export, in [0, 1] (json: all fits when absent)")
      ->check(RealIn(0.0, false, 1.0, false));
  app.add_option("--out", f->out, "file to write, or - for standard output")->required();
  app.add_option("--namespace", f->name_space, "c-header: C++ namespace of the tables (default calib_export)");
  app.add_option("--precision", f->precision,
                 "onnx: float32 (default; TensorRT and onnxruntime) or float64 (calib's double arithmetic in "
                 "the graph; onnxruntime only)");
  app.add_option("--append-to", f->append_to, "onnx: graft the calibrator onto this model (a detector's .onnx)");
  app.add_option("--connect", f->connect,
                 "onnx with --append-to: INPUT=TENSOR, the model's tensor that feeds a calibrator input "
                 "(logit, label, density, z_dens, var, ego_dist); once per input")
      ->take_all();
  return [f]() { return RunExport(*f); };
}

}  // namespace calib::app
