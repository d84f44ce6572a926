// The standalone ONNX model of one artefact fit (calib export --format onnx).
#include <charconv>

#include "calib/io/export_onnx.hpp"
#include "calib/version.hpp"
#include "onnx_calibrator.hpp"
#include "onnx_export_common.hpp"

namespace calib::io {
namespace {

std::string Num(double v) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, v);
  return std::string(buffer, result.ptr);
}

}  // namespace

std::vector<std::string> OnnxInputNames(const Artefact& a, const ThresholdFit& f) {
  const bool density = a.DensityAware();
  const maps::ZSourceTraits& z = maps::TraitsOf(f.z_source);
  const bool raw_density = density && z.standardised;
  const bool label = a.scope == Scope::kClasswise || raw_density;
  std::vector<std::string> names;
  if (a.task() == Task::kClassification) {
    names.push_back("logit");
  } else {
    names.push_back("var");
  }
  if (label) names.push_back("label");
  if (a.task() == Task::kRegression && a.traits().uses_ego_distance) names.push_back("ego_dist");
  if (density) names.push_back(z.onnx_input);
  return names;
}

std::string OnnxOutputName(const Artefact& a) {
  return a.task() == Task::kClassification ? "score" : "var_calibrated";
}

namespace onnx {

TensorType DeclaredTypeOf(const std::string& input) {
  TensorType t;
  t.has_shape = true;
  t.elem_type = static_cast<int>(input == "label" ? ElemType::kInt64 : ElemType::kFloat);
  t.shape.push_back(Dim{-1, "N"});
  if (input == "var" || input == "var_calibrated") t.shape.push_back(Dim{kNumOutputs, ""});
  return t;
}

std::vector<std::pair<std::string, std::string>> ModelMetadata(const Artefact& a, const ThresholdFit& f,
                                                               const ExportSource& source,
                                                               const OnnxOptions& options,
                                                               const std::string& key_prefix) {
  std::string classes = "[";
  for (size_t c = 0; c < a.class_names.size(); ++c) {
    if (c) classes += ",";
    classes += "\"";
    for (char ch : a.class_names[c]) {
      if (ch == '"' || ch == '\\') classes += '\\';
      classes += ch;
    }
    classes += "\"";
  }
  classes += "]";
  std::string inputs;
  for (const std::string& n : OnnxInputNames(a, f)) inputs += (inputs.empty() ? "" : ",") + n;
  std::vector<std::pair<std::string, std::string>> entries;
  auto add = [&](const char* key, std::string value) { entries.emplace_back(key, std::move(value)); };
  add("version", std::string(Version()));
  add("task", std::string(TaskName(a.task())));
  add("method", std::string(a.MethodName()));
  add("scope", std::string(ScopeName(a.scope)));
  add("threshold", Num(f.threshold));
  add("gamma", Num(a.gamma));
  add("density_input", DensityInputName(a, f));
  if (a.DensityAware() && maps::TraitsOf(f.z_source).records_model && a.density_model)
    add("density_model_sha256", a.density_model->sha256);
  add("class_names", classes);
  add("inputs", inputs);
  add("precision", options.precision == OnnxPrecision::kFloat64 ? "float64" : "float32");
  add("artefact_sha256", source.sha256);
  for (auto& entry : entries) entry.first = key_prefix + entry.first;
  return entries;
}

std::string GraphDocString(const Artefact& a, const ThresholdFit& f, const ExportSource& source) {
  std::string doc = "calib " + std::string(a.MethodName()) + " " + std::string(ScopeName(a.scope)) +
                    " fit at threshold " + Num(f.threshold) + " of " + source.path + " (sha256 " +
                    source.sha256 + "). Inputs:";
  for (const std::string& name : OnnxInputNames(a, f)) {
    doc += " " + name + " " + ShapeText(DeclaredTypeOf(name));
    if (name == "var") doc += " (sigma^2 of x y z l w h, kappa of yaw)";
    if (name == "label") doc += " (index of calib.class_names)";
    if (name == "density") doc += " (normalised density in [0, 1], standardised in the graph)";
  }
  doc += ". Output: " + OnnxOutputName(a) + " " + ShapeText(DeclaredTypeOf(OnnxOutputName(a))) +
         "; NaN where a label is not one of the classes.";
  return doc;
}

ElemType ComputeType(const OnnxOptions& options) {
  return options.precision == OnnxPrecision::kFloat64 ? ElemType::kDouble : ElemType::kFloat;
}

}  // namespace onnx

std::string OnnxModelExport(const Artefact& a, const ThresholdFit& f, const ExportSource& source,
                            const OnnxOptions& options) {
  (void)ExportGoldenVectors(a, f, source);  // refuses a fit whose map overflows
  onnx::Graph g("calib/", onnx::ComputeType(options));
  std::map<std::string, onnx::Feed> feeds;
  for (const std::string& name : OnnxInputNames(a, f)) {
    const onnx::TensorType type = onnx::DeclaredTypeOf(name);
    g.AddInput({name, type});
    feeds[name] = {name, static_cast<onnx::ElemType>(type.elem_type)};
  }
  const std::string output = OnnxOutputName(a);
  onnx::AppendCalibrator(a, f, feeds, output, g);
  g.AddOutput({output, onnx::DeclaredTypeOf(output)});

  protobuf::Writer graph = g.EncodeContents();
  graph.Bytes(onnx::kGraphName, "calib_" + std::string(a.MethodName()) + "_" + std::string(ScopeName(a.scope)));
  graph.Bytes(onnx::kGraphDocString, onnx::GraphDocString(a, f, source));
  protobuf::Writer model;
  model.Int(onnx::kModelIrVersion, onnx::kIrVersion);
  model.Bytes(onnx::kModelProducerName, "calib");
  model.Bytes(onnx::kModelProducerVersion, Version());
  model.Message(onnx::kModelGraph, graph);
  model.Message(onnx::kModelOpsetImport, onnx::EncodeOpset(onnx::kOpsetVersion));
  for (const auto& [key, value] : onnx::ModelMetadata(a, f, source, options, "calib."))
    model.Message(onnx::kModelMetadata, onnx::EncodeMetadata(key, value));
  return model.bytes();
}

}  // namespace calib::io
