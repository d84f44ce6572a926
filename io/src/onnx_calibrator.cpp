#include "onnx_calibrator.hpp"

#include <cmath>
#include <limits>

#include "calib/io/export_onnx.hpp"
#include "onnx_table.hpp"
#include "parameter_sets.hpp"
#include "onnx_value.hpp"

namespace calib::io::onnx {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The per-detection context every map needs: the graph, the class of each
// row (made safe to gather with) and whether it was valid.
struct Rows {
  Graph* g = nullptr;
  bool has_label = false;
  std::string label;  // int64 [N], invalid labels replaced by 0
  std::string valid;  // bool [N]
  std::int64_t num_classes = 0;
};

// A real input as a compute-type tensor.
Value RealInput(Graph& g, const Feed& feed) {
  if (static_cast<int>(g.compute()) == static_cast<int>(feed.type)) return Value(g, feed.tensor);
  return Value(g, g.Op("Cast", {feed.tensor}, {{"to", static_cast<int>(g.compute())}}));
}

Rows LabelRows(Graph& g, const Feed* label, std::int64_t num_classes) {
  Rows r;
  r.g = &g;
  r.num_classes = num_classes;
  if (!label) return r;
  r.has_label = true;
  std::string raw = label->tensor;
  if (label->type != ElemType::kInt64)
    raw = g.Op("Cast", {raw}, {{"to", static_cast<int>(ElemType::kInt64)}});
  const std::string zero = g.Int64(0);
  const std::string negative = g.Op("Less", {raw, zero});
  const std::string below_count = g.Op("Less", {raw, g.Int64(num_classes)});
  r.valid = g.Op("And", {g.Op("Not", {negative}), below_count});
  r.label = g.Op("Where", {r.valid, raw, zero});
  return r;
}

// A per-class table's entry for each row: Gather(table [C, ...], label).
Value PerClass(const Rows& r, const std::vector<double>& values, std::vector<std::int64_t> dims) {
  Graph& g = *r.g;
  return Value(g, g.Op("Gather", {g.Reals(values, std::move(dims)), r.label}, {{"axis", 0}}));
}

// z as the fit's z source computes it (standardised with the class's
// statistics, or as given); 0 for the methods that ignore it.
Value DensityDeviation(const Artefact& a, const ThresholdFit& f, const std::map<std::string, Feed>& feeds,
                       const Rows& r) {
  if (!a.DensityAware()) return Value(0.0);
  const std::string input = maps::TraitsOf(f.z_source).onnx_input;
  if (!maps::TraitsOf(f.z_source).standardised) return RealInput(*r.g, feeds.at(input));
  std::vector<double> mu, sigma;
  for (size_t c = 0; c < a.class_names.size(); ++c) {
    const DensityStats& s = f.density->StatsOf(static_cast<int>(c));
    mu.push_back(s.mu);
    sigma.push_back(s.sigma);
  }
  const auto classes = static_cast<std::int64_t>(a.class_names.size());
  // The arguments in the order of the graph's nodes since the first export.
  return maps::Deviation(f.z_source, RealInput(*r.g, feeds.at(input)), PerClass(r, mu, {classes}),
                         PerClass(r, sigma, {classes}));
}

// Replaces invalid rows by NaN, rounds to float32 and names the output.
void WriteOutput(const Rows& r, Value out, bool matrix, const std::string& name) {
  Graph& g = *r.g;
  std::string tensor = out.Name(g);
  if (r.has_label) {
    std::string valid = r.valid;
    if (matrix) valid = g.Op("Reshape", {valid, g.Int64s({-1, 1}, {2})});
    tensor = g.Op("Where", {valid, tensor, g.Real(kNaN)});
  }
  if (g.compute() != ElemType::kFloat)
    tensor = g.Op("Cast", {tensor}, {{"to", static_cast<int>(ElemType::kFloat)}});
  g.OpNamed("Identity", {tensor}, name);
}

template <typename Map>
Value Confidence(const Artefact& a, const ThresholdFit& f, const Rows& r, const Value& logit,
                 const Value& z) {
  const auto sets = SetsOf<ClassificationCalibrator>(a, f);
  const double gamma = sets.front()->gamma;
  const GraphTable table = Map::kTraits.kind == maps::FitKind::kSmooth
                               ? GraphTable{}
                               : MakeGraphTable(*r.g, sets, r.has_label && sets.size() > 1 ? r.label : "");
  if (sets.size() == 1) {
    return maps::CalibratedConfidence<Map>(sets.front()->params.data(), table, logit, z, gamma);
  }
  std::vector<Value> p;
  const auto classes = static_cast<std::int64_t>(sets.size());
  for (int j = 0; j < Map::kTraits.num_params; ++j) {
    std::vector<double> column;
    for (const auto* s : sets) column.push_back(s->params[static_cast<size_t>(j)]);
    p.push_back(PerClass(r, column, {classes}));
  }
  return maps::CalibratedConfidence<Map>(p.data(), table, logit, z, gamma);
}

template <typename Map>
Value Variance(const Artefact& a, const ThresholdFit& f, const Rows& r, const Value& var,
               const Value& ego_dist, const Value& z) {
  const auto sets = SetsOf<RegressionCalibrator>(a, f);
  const double gamma = sets.front()->gamma;
  std::vector<Value> p;
  for (int j = 0; j < Map::kTraits.num_params; ++j) {
    std::vector<double> table;  // [sets, 7]
    for (const auto* s : sets)
      for (int k = 0; k < kNumOutputs; ++k) table.push_back(s->params[static_cast<size_t>(k)][static_cast<size_t>(j)]);
    if (sets.size() == 1) p.emplace_back(*r.g, r.g->Reals(table, {kNumOutputs}));
    else p.push_back(PerClass(r, table, {static_cast<std::int64_t>(sets.size()), kNumOutputs}));
  }
  return maps::CalibratedVariance<Map>(p.data(), var, ego_dist, z, gamma);
}

// [N] -> [N, 1], to broadcast against the seven outputs.
Value Column(Graph& g, const Value& v) {
  if (v.is_constant()) return v;
  return Value(g, g.Op("Reshape", {v.Name(g), g.Int64s({-1, 1}, {2})}));
}

}  // namespace

void AppendCalibrator(const Artefact& a, const ThresholdFit& f, const std::map<std::string, Feed>& feeds,
                      const std::string& output, Graph& g) {
  const auto label = feeds.find("label");
  const Rows r = LabelRows(g, label == feeds.end() ? nullptr : &label->second,
                           static_cast<std::int64_t>(a.class_names.size()));
  const Value z = DensityDeviation(a, f, feeds, r);
  if (a.task() == Task::kClassification) {
    const Value logit = RealInput(g, feeds.at("logit"));
    const Value s = maps::VisitMap(std::get<ClsMethod>(a.method), [&](auto tag) {
      return Confidence<typename decltype(tag)::type>(a, f, r, logit, z);
    });
    WriteOutput(r, s, false, output);
    return;
  }
  const RegMethod method = std::get<RegMethod>(a.method);
  const Value var = RealInput(g, feeds.at("var"));
  const Value ego = maps::TraitsOf(method).uses_ego_distance ? Column(g, RealInput(g, feeds.at("ego_dist")))
                                                             : Value(0.0);
  const Value w = maps::VisitMap(method, [&](auto tag) {
    return Variance<typename decltype(tag)::type>(a, f, r, var, ego, Column(g, z));
  });
  WriteOutput(r, w, true, output);
}

}  // namespace calib::io::onnx
