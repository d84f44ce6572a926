#include "onnx_table.hpp"

#include <algorithm>
#include <limits>

namespace calib::io::onnx {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

const std::vector<double>& XOf(const ClassificationCalibrator& c) {
  return maps::TraitsOf(c.method).kind == maps::FitKind::kIsotonic ? c.isotonic.x : c.histogram.edges;
}
const std::vector<double>& YOf(const ClassificationCalibrator& c) {
  return maps::TraitsOf(c.method).kind == maps::FitKind::kIsotonic ? c.isotonic.y : c.histogram.values;
}

// The number of entries of each row's x that are <= v, as int64: a binary
// search over the K = 2^m padded entries (rows sorted, padding +inf).
std::string CountAtMost(const GraphTable& t, const Value& v) {
  Graph& g = *t.graph;
  std::string count = g.Int64(0);
  for (std::int64_t step = t.row_length / 2; step >= 1; step /= 2) {
    const std::string probe = g.Op("Add", {count, g.Int64(step)});
    const std::string index = g.Op("Add", {t.row_start, g.Op("Sub", {probe, g.Int64(1)})});
    const Value candidate(g, g.Op("Gather", {t.x, index}, {{"axis", 0}}));
    const Mask take = candidate <= v;
    count = g.Op("Where", {take.tensor(), probe, count});
  }
  return count;
}

Value Entry(const GraphTable& t, const std::string& table, const std::string& offset) {
  Graph& g = *t.graph;
  return Value(g, g.Op("Gather", {table, g.Op("Add", {t.row_start, offset})}, {{"axis", 0}}));
}

}  // namespace

GraphTable MakeGraphTable(Graph& g, const std::vector<const ClassificationCalibrator*>& sets,
                          const std::string& label) {
  GraphTable t;
  t.graph = &g;
  size_t longest = 0;
  for (const auto* s : sets) longest = std::max({longest, XOf(*s).size(), YOf(*s).size()});
  t.row_length = 1;
  while (static_cast<size_t>(t.row_length) <= longest) t.row_length *= 2;  // K > every row
  std::vector<double> x, y, x_first, x_last, y_first, y_last;
  for (const auto* s : sets) {
    const auto& xs = XOf(*s);
    const auto& ys = YOf(*s);
    x.insert(x.end(), xs.begin(), xs.end());
    x.resize(x.size() + static_cast<size_t>(t.row_length) - xs.size(), kInf);
    y.insert(y.end(), ys.begin(), ys.end());
    y.resize(y.size() + static_cast<size_t>(t.row_length) - ys.size(), ys.empty() ? 0.0 : ys.back());
    if (!xs.empty() && !ys.empty()) {
      x_first.push_back(xs.front());
      x_last.push_back(xs.back());
      y_first.push_back(ys.front());
      y_last.push_back(ys.back());
    }
  }
  const auto rows = static_cast<std::int64_t>(sets.size());
  t.x = g.Reals(x, {rows * t.row_length});
  t.y = g.Reals(y, {rows * t.row_length});
  const bool isotonic = maps::TraitsOf(sets.front()->method).kind == maps::FitKind::kIsotonic;
  if (label.empty()) {
    t.row_start = g.Int64(0);
    if (isotonic) {
      t.x_first = Value(x_first.front());
      t.x_last = Value(x_last.front());
      t.y_first = Value(y_first.front());
      t.y_last = Value(y_last.front());
    }
    return t;
  }
  t.row_start = g.Op("Mul", {label, g.Int64(t.row_length)});
  if (isotonic) {
    auto per_row = [&](const std::vector<double>& values) {
      return Value(g, g.Op("Gather", {g.Reals(values, {rows}), label}, {{"axis", 0}}));
    };
    t.x_first = per_row(x_first);
    t.x_last = per_row(x_last);
    t.y_first = per_row(y_first);
    t.y_last = per_row(y_last);
  }
  return t;
}

Value TableInterpolate(const GraphTable& t, const Value& v) {
  Graph& g = *t.graph;
  // The segment [x[k-1], x[k]) holding v, k = #(x <= v) in [1, n - 1] inside
  // the knots; k = 1 stands in for 0 where v is left of them (the result
  // is then y_first, and the entries read exist).
  const std::string count = CountAtMost(t, v);
  const std::string one = g.Int64(1);
  const std::string k = g.Op("Where", {g.Op("Equal", {count, g.Int64(0)}), one, count});
  const std::string before = g.Op("Sub", {k, one});
  const Value inside = maps::InterpolateBetween(Entry(t, t.x, before), Entry(t, t.x, k),
                                                Entry(t, t.y, before), Entry(t, t.y, k), v);
  const Value clipped = maps::Select(v <= t.x_first, t.y_first,
                                     maps::Select(v >= t.x_last, t.y_last, inside));
  return maps::Select(v == v, clipped, v);  // NaN gives NaN
}

Value TableBin(const GraphTable& t, const Value& p) {
  const Value value = Entry(t, t.y, CountAtMost(t, p));
  return maps::Select(p == p, value, p);  // NaN gives NaN
}

}  // namespace calib::io::onnx
