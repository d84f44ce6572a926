// A symbolic value type for calib's map definitions: a tensor of an ONNX
// graph under construction, or a number known at export time. Its arithmetic,
// comparisons and functions append ONNX nodes, so that instantiating a map of
// calib/definitions/maps.hpp on it, `Map::Logit(p, l, z, gamma)` with l and z
// graph inputs, records the map's own expression as a graph: the exporter
// writes no formula. Select (definitions/scalar.hpp) becomes ONNX's Where.
//
// Only operators whose definition is the same from opset 11 on are used, so
// the nodes can join a model of any opset from 11 (comparisons a <= b are
// Or(Less, Equal), false for NaN as in C++).
#pragma once

#include <cmath>
#include <string>

#include "calib/definitions/scalar.hpp"
#include "onnx_graph.hpp"

namespace calib::io::onnx {

class Value {
 public:
  // A number known at export time (a parameter of a global map, a constant
  // of a definition); it becomes an initializer where it meets a tensor.
  Value(double constant = 0.0) : constant_(constant) {}  // NOLINT: implicit, as a double is
  Value(Graph& graph, std::string tensor) : graph_(&graph), tensor_(std::move(tensor)) {}

  Graph* graph() const { return graph_; }
  bool is_constant() const { return graph_ == nullptr; }
  double constant() const { return constant_; }
  // The tensor's name, making the initializer of a constant in `g`.
  std::string Name(Graph& g) const { return graph_ ? tensor_ : g.Real(constant_); }

 private:
  Graph* graph_ = nullptr;
  std::string tensor_;
  double constant_ = 0.0;
};

// The result of a comparison: a bool tensor, or a truth known at export time.
class Mask {
 public:
  explicit Mask(bool constant) : constant_(constant) {}
  Mask(Graph& graph, std::string tensor) : graph_(&graph), tensor_(std::move(tensor)) {}
  Graph* graph() const { return graph_; }
  bool constant() const { return constant_; }
  const std::string& tensor() const { return tensor_; }

 private:
  Graph* graph_ = nullptr;
  std::string tensor_;
  bool constant_ = false;
};

namespace detail {

inline Graph* GraphOf(const Value& a, const Value& b) { return a.graph() ? a.graph() : b.graph(); }

template <typename Fold>
Value Binary(const char* op, const Value& a, const Value& b, Fold fold) {
  Graph* g = GraphOf(a, b);
  if (!g) return Value(fold(a.constant(), b.constant()));
  return Value(*g, g->Op(op, {a.Name(*g), b.Name(*g)}));
}

template <typename Fold>
Value Unary(const char* op, const Value& a, Fold fold) {
  if (a.is_constant()) return Value(fold(a.constant()));
  Graph& g = *a.graph();
  return Value(g, g.Op(op, {a.Name(g)}));
}

template <typename Fold>
Mask Compare(const char* op, const Value& a, const Value& b, Fold fold) {
  Graph* g = GraphOf(a, b);
  if (!g) return Mask(fold(a.constant(), b.constant()));
  return Mask(*g, g->Op(op, {a.Name(*g), b.Name(*g)}));
}

inline Mask Or(const Mask& a, const Mask& b) {
  Graph* g = a.graph() ? a.graph() : b.graph();
  if (!a.graph() || !b.graph()) {  // at least one side known: fold it away
    if (!a.graph() && !b.graph()) return Mask(a.constant() || b.constant());
    const Mask& known = a.graph() ? b : a;
    const Mask& other = a.graph() ? a : b;
    return known.constant() ? Mask(true) : other;
  }
  return Mask(*g, g->Op("Or", {a.tensor(), b.tensor()}));
}

}  // namespace detail

inline Value operator+(const Value& a, const Value& b) {
  return detail::Binary("Add", a, b, [](double x, double y) { return x + y; });
}
inline Value operator-(const Value& a, const Value& b) {
  return detail::Binary("Sub", a, b, [](double x, double y) { return x - y; });
}
inline Value operator*(const Value& a, const Value& b) {
  return detail::Binary("Mul", a, b, [](double x, double y) { return x * y; });
}
inline Value operator/(const Value& a, const Value& b) {
  return detail::Binary("Div", a, b, [](double x, double y) { return x / y; });
}
inline Value operator-(const Value& a) {
  return detail::Unary("Neg", a, [](double x) { return -x; });
}

inline Value abs(const Value& a) {
  return detail::Unary("Abs", a, [](double x) { return std::fabs(x); });
}
inline Value exp(const Value& a) {
  return detail::Unary("Exp", a, [](double x) { return std::exp(x); });
}
inline Value log(const Value& a) {
  return detail::Unary("Log", a, [](double x) { return std::log(x); });
}
inline Value tanh(const Value& a) {
  return detail::Unary("Tanh", a, [](double x) { return std::tanh(x); });
}
// ONNX has no log1p: log(1 + x), exact wherever 1 + x is (the calibrators
// take it of a probability clipped to [1e-6, 1 - 1e-6]).
inline Value log1p(const Value& a) {
  if (a.is_constant()) return Value(std::log1p(a.constant()));
  return log(Value(1.0) + a);
}

inline Mask operator<(const Value& a, const Value& b) {
  return detail::Compare("Less", a, b, [](double x, double y) { return x < y; });
}
inline Mask operator>(const Value& a, const Value& b) {
  return detail::Compare("Greater", a, b, [](double x, double y) { return x > y; });
}
inline Mask operator==(const Value& a, const Value& b) {
  return detail::Compare("Equal", a, b, [](double x, double y) { return x == y; });
}
inline Mask operator<=(const Value& a, const Value& b) { return detail::Or(a < b, a == b); }
inline Mask operator>=(const Value& a, const Value& b) { return detail::Or(a > b, a == b); }

// Where(c, a, b); a mask known at export time picks its side.
inline Value Where(const Mask& c, const Value& a, const Value& b) {
  if (!c.graph()) return c.constant() ? a : b;
  Graph& g = *c.graph();
  return Value(g, g.Op("Where", {c.tensor(), a.Name(g), b.Name(g)}));
}

}  // namespace calib::io::onnx

namespace calib::maps {
template <>
struct SelectOps<io::onnx::Mask, io::onnx::Value> {
  static io::onnx::Value Do(const io::onnx::Mask& c, const io::onnx::Value& a,
                            const io::onnx::Value& b) {
    return io::onnx::Where(c, a, b);
  }
};
}  // namespace calib::maps
