#include <cassert>
#include <cctype>
#include <charconv>
#include <cstdio>
#include <sstream>

#include <set>

#include "calib/error.hpp"
#include "calib/io/export.hpp"
#include "calib/version.hpp"
#include "definitions_text.hpp"
#include "parameter_sets.hpp"

namespace calib::io {
namespace {

// The shortest decimal that reads back as exactly v, as a double literal.
std::string Num(double v) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, v);
  std::string s(buffer, result.ptr);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

// A C++ string literal of arbitrary bytes: octal escapes (at most three
// digits, so the next character can never join them) for anything unusual.
std::string Quoted(const std::string& text) {
  std::string out = "\"";
  for (unsigned char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20 || c >= 0x7f || c == '?') {
      char esc[8];
      std::snprintf(esc, sizeof esc, "\\%03o", c);
      out += esc;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

template <typename Range, typename Format>
std::string List(const Range& values, Format format) {
  std::string out;
  bool first = true;
  for (const auto& v : values) {
    if (!first) out += ", ";
    out += format(v);
    first = false;
  }
  return out;
}

std::string NumList(const std::vector<double>& v) { return List(v, Num); }

// Text safe inside a // comment: control characters (a newline would end the
// comment and let the rest through as code) become '?'.
std::string CommentText(const std::string& text) {
  std::string out = text;
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  return out;
}

// The method's map in the exported header: its position in the method list
// (calib/definitions/maps.hpp, embedded below), with its name as a comment.
template <typename Method>
std::string MapTypeOf(Method m, const char* list) {
  return std::string("detail::MapAt<detail::") + list + ", " +
         std::to_string(static_cast<int>(m)) + "> /*" + maps::TraitsOf(m).name + "*/";
}

// Per-class density statistics where the method standardises raw density.
void WriteDensityTables(std::ostream& o, const Artefact& a, const ThresholdFit& f) {
  if (!a.DensityAware() || !maps::TraitsOf(f.z_source).standardised || !f.density) return;
  std::vector<double> mu, sigma;
  for (size_t c = 0; c < a.class_names.size(); ++c) {
    const DensityStats& s = f.density->StatsOf(static_cast<int>(c));
    mu.push_back(s.mu);
    sigma.push_back(s.sigma);
  }
  o << "// Density statistics of each class over the calibration detections at the\n"
       "// threshold (the pooled ones where a class had too few): z = (density - mu) / sigma.\n"
    << "inline constexpr double kDensityMu[kNumClasses] = {" << NumList(mu) << "};\n"
    << "inline constexpr double kDensitySigma[kNumClasses] = {" << NumList(sigma) << "};\n\n";
}

// Where the density is scored by a model: the model the `density` argument
// must come from (nothing for the other z sources).
std::string DensityModelLines(const Artefact& a, const ThresholdFit& f) {
  if (!a.DensityAware() || !maps::TraitsOf(f.z_source).records_model || !a.density_model) return "";
  return "// The density model (calib density fit) whose normalised density `density` must\n"
         "// be: its file's sha256 and estimator.\n"
         "inline constexpr const char* kDensityModelSha256 = \"" + a.density_model->sha256 + "\";\n"
         "inline constexpr const char* kDensityModelEstimator = " + Quoted(a.density_model->estimator) + ";\n";
}

// The line of Calibrate that computes z.
std::string DeviationLine(const Artefact& a, const ThresholdFit& f) {
  if (!a.DensityAware()) return "";
  if (!maps::TraitsOf(f.z_source).standardised) return "  const double z = density;\n";
  return "  const double z = detail::StandardisedDensity(density, kDensityMu[label], "
         "kDensitySigma[label]);\n";
}

// The definitions of calib/definitions/{scalar,maps}.hpp, copied between
// their markers: the exported header calls the one text of every map.
void WriteDefinitions(std::ostream& o) {
  constexpr std::string_view kBegin = "// calib-definitions-begin";
  constexpr std::string_view kEnd = "// calib-definitions-end";
  o << "namespace detail {\n\n";
  for (const std::string_view text : {internal::kScalarDefinitions, internal::kMapDefinitions}) {
    const size_t marker = text.find(kBegin), end = text.find(kEnd);
    const size_t begin = marker == std::string_view::npos ? marker : text.find('\n', marker);
    if (begin == std::string_view::npos || end == std::string_view::npos || end < begin) {
      throw Error(ErrorCode::kOther,
                  "this calib was built without the definition markers of "
                  "calib/definitions/{scalar,maps}.hpp; rebuild it from an unmodified source tree");
    }
    o << text.substr(begin + 1, end - begin - 1) << "\n";
  }
  o << "}  // namespace detail\n\n";
}

void WriteClassification(std::ostream& o, const Artefact& a, const ThresholdFit& f,
                         const GoldenVectors& g) {
  const auto sets = SetsOf<ClassificationCalibrator>(a, f);
  const ClsMethod method = std::get<ClsMethod>(a.method);
  const maps::MethodTraits& traits = maps::TraitsOf(method);
  const std::string set_index = a.scope == Scope::kGlobal ? "0" : "label";
  const auto names = ParameterNames(method);
  o << "inline constexpr int kNumParamSets = " << sets.size() << ";  // "
    << (a.scope == Scope::kGlobal ? "global: one for every class" : "class-wise: one per class")
    << "\n";
  if (!names.empty()) {
    o << "inline constexpr int kNumParams = " << names.size() << ";  // "
      << List(names, [](const std::string& s) { return s; }) << "\n"
      << "inline constexpr double kParams[kNumParamSets][kNumParams] = {\n";
    for (const auto* c : sets) o << "    {" << NumList(c->params) << "},\n";
    o << "};\n";
  }
  const bool isotonic = traits.kind == maps::FitKind::kIsotonic;
  if (traits.kind != maps::FitKind::kSmooth) {
    // Knots (or edges and values) of every set, concatenated; set s owns
    // [kBegin[s], kBegin[s + 1]) of kX. HB's values have one entry more per set.
    std::vector<double> x, y;
    std::vector<size_t> begin_x = {0}, begin_y = {0};
    for (const auto* c : sets) {
      const auto& xs = isotonic ? c->isotonic.x : c->histogram.edges;
      const auto& ys = isotonic ? c->isotonic.y : c->histogram.values;
      x.insert(x.end(), xs.begin(), xs.end());
      y.insert(y.end(), ys.begin(), ys.end());
      begin_x.push_back(x.size());
      begin_y.push_back(y.size());
    }
    const bool empty_x = x.empty();  // HB with one bin: no inner edges at all
    if (empty_x) x.push_back(0.0);
    auto sizes = [](const std::vector<size_t>& v) {
      return List(v, [](size_t s) { return std::to_string(s); });
    };
    o << (isotonic ? "// Isotonic knots (x rising, y the calibrated confidence) of each set.\n"
                   : "// Inner bin edges and bin values of each set.\n")
      << "inline constexpr std::size_t kXBegin[kNumParamSets + 1] = {" << sizes(begin_x) << "};\n"
      << "inline constexpr double kX[] = {" << NumList(x) << "};"
      << (empty_x ? "  // one unused entry: no set has inner edges" : "") << "\n"
      << "inline constexpr std::size_t kYBegin[kNumParamSets + 1] = {" << sizes(begin_y) << "};\n"
      << "inline constexpr double kY[] = {" << NumList(y) << "};\n";
  }
  o << "\n";
  WriteDensityTables(o, a, f);
  WriteDefinitions(o);

  const bool density_used = a.DensityAware();
  o << "// The calibrated confidence of a detection with this logit and predicted class\n"
       "// `label` (an index of kClassNames); NaN where the label is out of range.\n"
    << "inline double Calibrate(double logit, int label, double "
    << (density_used ? "density" : "/*density: unused by " + std::string(a.MethodName()) + "*/")
    << " = 0.0) noexcept {\n"
    << "  if (label < 0 || label >= kNumClasses) return std::numeric_limits<double>::quiet_NaN();\n"
    << DeviationLine(a, f);
  o << "  const double* p = " << (names.empty() ? "nullptr" : "kParams[" + set_index + "]")
    << ";\n";
  if (traits.kind == maps::FitKind::kSmooth) {
    o << "  const detail::TableView table{};\n";
  } else {
    o << "  const detail::TableView table{kX + kXBegin[" << set_index << "], kXBegin[" << set_index
      << " + 1] - kXBegin[" << set_index << "], kY + kYBegin[" << set_index << "]};\n";
  }
  o << "  return detail::CalibratedConfidence<" << MapTypeOf(method, "ClassificationMaps")
    << ">(p, table, logit, " << (density_used ? "z" : "0.0") << ", kGamma);\n";
  o << "}\n\n";

  o << "// Golden vectors: inputs and the confidence `calib apply` gives them.\n"
       "struct GoldenCase {\n  int label;\n  double logit;\n  double density;\n  double expected;\n};\n"
       "inline constexpr GoldenCase kGolden[] = {\n";
  for (Eigen::Index i = 0; i < g.size(); ++i)
    o << "    {" << g.label(i) << ", " << Num(g.logit(i)) << ", " << Num(g.density(i)) << ", "
      << Num(g.confidence(i)) << "},\n";
  o << "};\n\n"
       "// The largest |Calibrate - expected| over kGolden (infinity where one is NaN):\n"
       "// 0 when this build computes what calib computed. Run it once at start-up.\n"
       "inline double GoldenMaxError() noexcept {\n"
       "  double worst = 0.0;\n"
       "  for (const GoldenCase& c : kGolden) {\n"
       "    const double e = std::fabs(Calibrate(c.logit, c.label, c.density) - c.expected);\n"
       "    if (std::isnan(e)) return std::numeric_limits<double>::infinity();\n"
       "    worst = std::max(worst, e);\n"
       "  }\n"
       "  return worst;\n"
       "}\n";
}

void WriteRegression(std::ostream& o, const Artefact& a, const ThresholdFit& f,
                     const GoldenVectors& g) {
  const auto sets = SetsOf<RegressionCalibrator>(a, f);
  const RegMethod method = std::get<RegMethod>(a.method);
  const maps::MethodTraits& traits = maps::TraitsOf(method);
  const std::string set_index = a.scope == Scope::kGlobal ? "0" : "label";
  const auto names = ParameterNames(method);
  o << "inline constexpr int kNumParamSets = " << sets.size() << ";  // "
    << (a.scope == Scope::kGlobal ? "global: one for every class" : "class-wise: one per class")
    << "\n"
    << "inline constexpr int kNumOutputs = 7;  // x y z l w h yaw\n"
    << "inline constexpr int kNumParams = " << names.size() << ";  // "
    << List(names, [](const std::string& s) { return s; }) << "\n"
    << "inline constexpr double kParams[kNumParamSets][kNumOutputs][kNumParams] = {\n";
  for (const auto* c : sets) {
    o << "    {";
    for (int k = 0; k < kBoxDims; ++k) o << (k ? ", " : "") << "{" << NumList(c->params[static_cast<size_t>(k)]) << "}";
    o << "},\n";
  }
  o << "};\n\n";
  WriteDensityTables(o, a, f);
  WriteDefinitions(o);

  const bool reads_var = !traits.ignores_variance, reads_ego = traits.uses_ego_distance;
  const bool density_used = a.DensityAware();
  o << "// Calibrates the seven outputs of a detection of class `label`: var holds\n"
       "// sigma^2 of x, y, z, l, w, h and the yaw concentration kappa; out (may alias\n"
       "// var) receives the calibrated ones, all NaN where the label is out of range.\n"
    << "inline void Calibrate(const double* "
    << (reads_var ? std::string("var") : "/*var: unused by " + std::string(traits.name) + "*/")
    << ", int label, double " << (reads_ego ? "ego_dist" : "/*ego_dist: unused*/") << ", double "
    << (density_used ? "density" : "/*density: unused*/") << ", double* out) noexcept {\n"
    << "  if (label < 0 || label >= kNumClasses) {\n"
    << "    for (int k = 0; k < kNumOutputs; ++k) out[k] = std::numeric_limits<double>::quiet_NaN();\n"
    << "    return;\n  }\n"
    << DeviationLine(a, f)
    << "  for (int k = 0; k < kNumOutputs; ++k) {\n"
    << "    const double* p = kParams[" << set_index << "][k];\n";
  o << "    out[k] = detail::CalibratedVariance<" << MapTypeOf(method, "RegressionMaps") << ">(p, "
    << (reads_var ? "var[k]" : "0.0") << ", " << (reads_ego ? "ego_dist" : "0.0") << ", "
    << (density_used ? "z" : "0.0") << ", kGamma);\n  }\n}\n\n";


  o << "// Golden vectors: inputs and the outputs `calib apply` gives them.\n"
       "struct GoldenCase {\n  int label;\n  double ego_dist;\n  double density;\n"
       "  double var[kNumOutputs];\n  double expected[kNumOutputs];\n};\n"
       "inline constexpr GoldenCase kGolden[] = {\n";
  for (Eigen::Index i = 0; i < g.size(); ++i) {
    std::vector<double> v, e;
    for (int k = 0; k < kBoxDims; ++k) {
      v.push_back(g.var(i, k));
      e.push_back(g.variance(i, k));
    }
    o << "    {" << g.label(i) << ", " << Num(g.ego_dist(i)) << ", " << Num(g.density(i)) << ", {"
      << NumList(v) << "}, {" << NumList(e) << "}},\n";
  }
  o << "};\n\n"
       "// The largest |Calibrate - expected| over kGolden and the seven outputs\n"
       "// (infinity where one is NaN): 0 when this build computes what calib computed.\n"
       "inline double GoldenMaxError() noexcept {\n"
       "  double worst = 0.0;\n"
       "  for (const GoldenCase& c : kGolden) {\n"
       "    double out[kNumOutputs];\n"
       "    Calibrate(c.var, c.label, c.ego_dist, c.density, out);\n"
       "    for (int k = 0; k < kNumOutputs; ++k) {\n"
       "      const double e = std::fabs(out[k] - c.expected[k]);\n"
       "      if (std::isnan(e)) return std::numeric_limits<double>::infinity();\n"
       "      worst = std::max(worst, e);\n"
       "    }\n"
       "  }\n"
       "  return worst;\n"
       "}\n";
}

}  // namespace

bool IsValidNamespace(const std::string& name) {
  static const std::set<std::string> kKeywords = {
      "alignas", "alignof", "and", "and_eq", "asm", "auto", "bitand", "bitor", "bool", "break",
      "case", "catch", "char", "char8_t", "char16_t", "char32_t", "class", "compl", "concept",
      "const", "consteval", "constexpr", "constinit", "const_cast", "continue", "co_await",
      "co_return", "co_yield", "decltype", "default", "delete", "do", "double", "dynamic_cast",
      "else", "enum", "explicit", "export", "extern", "false", "float", "for", "friend", "goto",
      "if", "inline", "int", "long", "mutable", "namespace", "new", "noexcept", "not", "not_eq",
      "nullptr", "operator", "or", "or_eq", "private", "protected", "public", "register",
      "reinterpret_cast", "requires", "return", "short", "signed", "sizeof", "static",
      "static_assert", "static_cast", "struct", "switch", "template", "this", "thread_local",
      "throw", "true", "try", "typedef", "typeid", "typename", "union", "unsigned", "using",
      "virtual", "void", "volatile", "wchar_t", "while", "xor", "xor_eq", "std"};
  if (name.empty()) return false;
  size_t start = 0;
  bool first = true;
  while (true) {
    const size_t end = name.find("::", start);
    const std::string part = name.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (part.empty() || std::isdigit(static_cast<unsigned char>(part[0])) || part[0] == '_' ||
        part.find("__") != std::string::npos || kKeywords.count(part) || (first && part == "calib"))
      return false;
    for (char c : part)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
    if (end == std::string::npos) return true;
    start = end + 2;
    first = false;
  }
}

std::string CHeaderExport(const Artefact& a, const ThresholdFit& f, const ExportSource& source,
                          const HeaderOptions& options) {
  const GoldenVectors g = ExportGoldenVectors(a, f, source);
  const bool classification = a.task() == Task::kClassification;
  std::ostringstream o;
  o << "// " << options.name_space << ": "
    << (classification ? "calibrated confidences" : "calibrated box variances") << " of the "
    << a.MethodName() << " " << ScopeName(a.scope) << " fit at threshold " << Num(f.threshold)
    << ".\n"
    << "// Generated by calib " << Version() << " (`calib export --format c-header`) from\n"
    << "// " << CommentText(source.path) << " (sha256 " << source.sha256 << ").\n"
    << "// Do not edit: export again. Self-contained C++17; no JSON at run time, no\n"
       "// allocation, noexcept. Numbers are written in their shortest exact form, so the\n"
       "// tables hold the artefact's doubles to the bit. Built without -ffast-math and\n"
       "// with -ffp-contract=off (no fused multiply-add), as calib is, it gives calib's\n"
       "// outputs to the bit; otherwise to an ulp or so. GoldenMaxError() tells which.\n"
    << "#pragma once\n\n#include <algorithm>\n#include <array>\n#include <cctype>\n#include <cmath>\n"
       "#include <cstddef>\n#include <limits>\n#include <optional>\n#include <string>\n"
       "#include <string_view>\n#include <type_traits>\n#include <utility>\n\n"
    << "namespace " << options.name_space << " {\n\n"
    << "inline constexpr const char* kTask = \"" << TaskName(a.task()) << "\";\n"
    << "inline constexpr const char* kMethod = \"" << a.MethodName() << "\";\n"
    << "inline constexpr const char* kScope = \"" << ScopeName(a.scope) << "\";\n"
    << "inline constexpr const char* kArtefactSha256 = \"" << source.sha256 << "\";\n"
    << "inline constexpr double kThreshold = " << Num(f.threshold) << ";\n"
    << "inline constexpr double kGamma = " << Num(a.gamma) << ";\n"
    << "// What Calibrate's `density` argument is: \"raw\" (the detector's normalised\n"
       "// density, standardised here), \"z_dens\" (already standardised) or \"ignored\".\n"
    << "inline constexpr const char* kDensityInput = \"" << DensityInputName(a, f) << "\";\n"
    << DensityModelLines(a, f)
    << "inline constexpr int kNumClasses = " << a.class_names.size() << ";\n"
    << "inline constexpr const char* kClassNames[kNumClasses] = {" << List(a.class_names, Quoted)
    << "};\n\n";
  if (classification) WriteClassification(o, a, f, g);
  else WriteRegression(o, a, f, g);
  o << "\n}  // namespace " << options.name_space << "\n";
  return o.str();
}

}  // namespace calib::io
