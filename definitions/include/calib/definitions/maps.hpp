// Every calibrator of DESIGN section 6, defined once: its map, its analytic
// gradient where it is smooth, and its traits (name, task, parameter names,
// bounds, start, whether it needs the density or the ego distance, how it is
// fitted). Fit, apply, evaluate, sweep, report, the runtime, the exporter,
// the Python package and the benchmarks take what they need from here; no
// other list of methods exists. docs/adding-a-calibrator.md walks through
// adding one.
//
// Header-only C++17, standard library only. Maps are templates on the
// parameter type P (double, or a Ceres Jet when Ceres differentiates the
// objective) and the input type X (double, or a SIMD batch), written without
// branches (scalar.hpp's Select), and with the floating-point evaluation
// order that calib's artefacts, golden vectors and exported headers fix.
//
// The text between the markers is copied into every exported header, which
// calls these maps (io/src/export_header.cpp).
#pragma once

#include <array>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

#include "calib/definitions/scalar.hpp"

namespace calib::maps {

// calib-definitions-begin
enum class Task { kClassification, kRegression };

// How a method is fitted.
enum class FitKind {
  kSmooth,     // a parametric map of the logit; NLL or Brier by DE, NLopt or Ceres
  kIsotonic,   // an isotonic (PAVA) map of the method's feature; the feature's
               // parameters, if any, searched by DE or NLopt (not smooth)
  kHistogram,  // equal-mass histogram binning of the method's feature
};

// What values a parameter may take in an artefact (checked when it is read).
enum class Domain { kReal, kPositive, kNonNegative };

// Regression bounds scale with the data (docs/fitting.md): the bound and the
// start are multiplied by the slice's median output v_med, or by v_med / d_med
// with d_med the median ego distance.
enum class BoundScale { kFixed, kMedianOutput, kMedianOutputPerDistance };

struct ParameterTraits {
  const char* name = "";
  double lower = 0.0, upper = 0.0;  // default search bounds
  double start = 0.0;               // the identity (uncalibrated) map
  Domain domain = Domain::kReal;
  BoundScale scale = BoundScale::kFixed;
  // A density sensitivity (s_T, s_a, s_b, s_sigma): at 0 the map ignores the
  // density. The auto fitter starts from the naive method's optimum, these
  // held at 0 (docs/fitting.md).
  bool density_gain = false;
};

// Second derivatives are stored as the packed upper triangle of the
// symmetric matrix, row by row: (0,0), (0,1), ..., (0,k-1), (1,1), ...
constexpr int PackedIndex(int i, int j, int k) {
  return i <= j ? i * k - i * (i - 1) / 2 + (j - i) : PackedIndex(j, i, k);
}

inline constexpr int kMaxParameters = 6;

struct MethodTraits {
  const char* name = "";
  Task task = Task::kClassification;
  int num_params = 0;
  std::array<ParameterTraits, kMaxParameters> params{};
  bool density_aware = false;
  bool uses_ego_distance = false;
  FitKind kind = FitKind::kSmooth;
  const char* formula = "";  // the mapping as DESIGN section 6 writes it
  bool ignores_variance = false;  // regression maps that do not read v (Depth)
  // The density-free method a density-aware one is compared with (reports mark
  // DA-TS against TS); empty for the density-free methods.
  const char* baseline = "";
  // An isotonic method whose feature is linear in its parameters with an
  // intercept, u = sum_{j != k} p_j f_j(l, z) + p_k with f_j what Feature
  // gives at the j-th unit vector: the index k of the intercept; -1 for every
  // other method. The isotonic fit and its predictions do not change under
  // u -> a u + c with a > 0, so the fit searches only the direction of the
  // weights (docs/fitting.md).
  int linear_feature_intercept = -1;
};

// ---- classification: the calibrated confidence of logit l, density deviation z

// TS: sigmoid(l / T).
struct TsMap {
  static constexpr MethodTraits kTraits = {
      "TS", Task::kClassification, 1, {{{"T", 0.05, 20.0, 1.0, Domain::kPositive}}},
      false, false, FitKind::kSmooth, "sigmoid(l / T)"};
  template <typename P, typename X>
  static auto Logit(const P* p, const X& l, const X& /*z*/, double /*gamma*/) {
    return l / p[0];
  }
  template <typename X>
  static void Gradient(const double* p, const X& l, const X& /*z*/, double /*gamma*/, X* dm) {
    dm[0] = -l / (p[0] * p[0]);
  }
  // The gradient and the Hessian (packed: PackedIndex) of m.
  template <typename X>
  static void GradientAndHessian(const double* p, const X& l, const X& z, double gamma, X* dm, X* d2m) {
    Gradient(p, l, z, gamma, dm);
    d2m[0] = 2.0 * l / (p[0] * p[0] * p[0]);
  }
};

// PS: sigmoid(a l + b).
struct PsMap {
  static constexpr MethodTraits kTraits = {
      "PS", Task::kClassification, 2,
      {{{"a", 0.01, 10.0, 1.0}, {"b", -10.0, 10.0, 0.0}}},
      false, false, FitKind::kSmooth, "sigmoid(a l + b)"};
  template <typename P, typename X>
  static auto Logit(const P* p, const X& l, const X& /*z*/, double /*gamma*/) {
    return p[0] * l + p[1];
  }
  template <typename X>
  static void Gradient(const double* /*p*/, const X& l, const X& /*z*/, double /*gamma*/, X* dm) {
    dm[0] = l;
    dm[1] = X(1.0);
  }
  template <typename X>
  static void GradientAndHessian(const double* p, const X& l, const X& z, double gamma, X* dm, X* d2m) {
    Gradient(p, l, z, gamma, dm);
    for (int j = 0; j < 3; ++j) d2m[j] = X(0.0);
  }
};

// IR: isotonic map of p = sigmoid(l) to the outcome.
struct IrMap {
  static constexpr MethodTraits kTraits = {
      "IR", Task::kClassification, 0, {}, false, false, FitKind::kIsotonic,
      "isotonic (PAVA) map of p"};
  template <typename P, typename X>
  static X Feature(const P* /*p*/, const X& l, const X& /*z*/) {
    return Sigmoid(l);
  }
  // The p whose feature is u at z = 0 (golden vectors probe the knots).
  static double ProbabilityOfFeature(const double* /*p*/, double u) { return u; }
};

// HB: equal-mass histogram binning of p = sigmoid(l).
struct HbMap {
  static constexpr MethodTraits kTraits = {
      "HB", Task::kClassification, 0, {}, false, false, FitKind::kHistogram,
      "histogram binning of p (equal-mass bins)"};
  template <typename P, typename X>
  static X Feature(const P* /*p*/, const X& l, const X& /*z*/) {
    return Sigmoid(l);
  }
  static double ProbabilityOfFeature(const double* /*p*/, double u) { return u; }
};

// DA-TS: sigmoid(l / (T phi(s_T z))).
struct DaTsMap {
  static constexpr MethodTraits kTraits = {
      "DA-TS", Task::kClassification, 2,
      {{{"T", 0.05, 20.0, 1.0, Domain::kPositive},
        {"s_T", -10.0, 10.0, 0.0, Domain::kReal, BoundScale::kFixed, true}}},
      true, false, FitKind::kSmooth, "sigmoid(l / (T phi(s_T z)))", false, "TS"};
  template <typename P, typename X>
  static auto Logit(const P* p, const X& l, const X& z, double gamma) {
    return l / (p[0] * Phi(gamma, p[1] * z));
  }
  template <typename X>
  static void Gradient(const double* p, const X& l, const X& z, double gamma, X* dm) {
    using std::tanh;
    GradientAt(p, l, z, gamma, X(tanh(p[1] * z)), dm);
  }
  template <typename X>
  static void GradientAndHessian(const double* p, const X& l, const X& z, double gamma, X* dm, X* d2m) {
    using std::tanh;
    GradientAndHessianAt(p, l, z, gamma, X(tanh(p[1] * z)), dm, d2m);
  }
  // Logit and GradientAndHessian from one tanh (the SIMD Hessian pass):
  // the same bits as the two calls.
  template <typename X>
  static X LogitGradientAndHessian(const double* p, const X& l, const X& z, double gamma, X* dm, X* d2m) {
    using std::tanh;
    const X t = tanh(p[1] * z);
    GradientAndHessianAt(p, l, z, gamma, t, dm, d2m);
    return l / (p[0] * PhiOfTanh(gamma, t));
  }
  template <typename X>
  static void GradientAndHessianAt(const double* p, const X& l, const X& z, double gamma, const X& t, X* dm,
                                   X* d2m) {
    GradientAt(p, l, z, gamma, t, dm);
    const X phi = PhiOfTanh(gamma, t);
    const X d1 = PhiPrimeOfTanh(gamma, t) * z;
    const X d2 = PhiSecondOfTanh(gamma, t) * z * z;
    d2m[0] = 2.0 * l / (p[0] * p[0] * p[0] * phi);
    d2m[1] = l * d1 / (p[0] * p[0] * phi * phi);
    d2m[2] = -l / p[0] * (d2 / (phi * phi) - 2.0 * d1 * d1 / (phi * phi * phi));
  }
  // The gradient given t = tanh(s_T z).
  template <typename X>
  static void GradientAt(const double* p, const X& l, const X& z, double gamma, const X& t, X* dm) {
    const X phi = PhiOfTanh(gamma, t);
    dm[0] = -l / (p[0] * p[0] * phi);
    dm[1] = -l / (p[0] * phi * phi) * PhiPrimeOfTanh(gamma, t) * z;
  }
};

// DA-PS: sigmoid(a l phi(s_a z) + b phi(s_b z)).
struct DaPsMap {
  static constexpr MethodTraits kTraits = {
      "DA-PS", Task::kClassification, 4,
      {{{"a", 0.01, 10.0, 1.0}, {"b", -10.0, 10.0, 0.0},
        {"s_a", -10.0, 10.0, 0.0, Domain::kReal, BoundScale::kFixed, true},
        {"s_b", -10.0, 10.0, 0.0, Domain::kReal, BoundScale::kFixed, true}}},
      true, false, FitKind::kSmooth, "sigmoid(a l phi(s_a z) + b phi(s_b z))", false, "PS"};
  template <typename P, typename X>
  static auto Logit(const P* p, const X& l, const X& z, double gamma) {
    return p[0] * l * Phi(gamma, p[2] * z) + p[1] * Phi(gamma, p[3] * z);
  }
  template <typename X>
  static void Gradient(const double* p, const X& l, const X& z, double gamma, X* dm) {
    using std::tanh;
    GradientAt(p, l, z, gamma, X(tanh(p[2] * z)), X(tanh(p[3] * z)), dm);
  }
  // Packed (a,a) (a,b) (a,s_a) (a,s_b) (b,b) (b,s_a) (b,s_b) (s_a,s_a) (s_a,s_b) (s_b,s_b).
  template <typename X>
  static void GradientAndHessian(const double* p, const X& l, const X& z, double gamma, X* dm, X* d2m) {
    using std::tanh;
    GradientAndHessianAt(p, l, z, gamma, X(tanh(p[2] * z)), X(tanh(p[3] * z)), dm, d2m);
  }
  // Logit and GradientAndHessian from one tanh each (the SIMD Hessian
  // pass): the same bits as the two calls.
  template <typename X>
  static X LogitGradientAndHessian(const double* p, const X& l, const X& z, double gamma, X* dm, X* d2m) {
    using std::tanh;
    const X ta = tanh(p[2] * z), tb = tanh(p[3] * z);
    GradientAndHessianAt(p, l, z, gamma, ta, tb, dm, d2m);
    return p[0] * l * PhiOfTanh(gamma, ta) + p[1] * PhiOfTanh(gamma, tb);
  }
  template <typename X>
  static void GradientAndHessianAt(const double* p, const X& l, const X& z, double gamma, const X& ta,
                                   const X& tb, X* dm, X* d2m) {
    GradientAt(p, l, z, gamma, ta, tb, dm);
    for (int j = 0; j < 10; ++j) d2m[j] = X(0.0);
    d2m[2] = l * (PhiPrimeOfTanh(gamma, ta) * z);
    d2m[6] = PhiPrimeOfTanh(gamma, tb) * z;
    d2m[7] = p[0] * l * PhiSecondOfTanh(gamma, ta) * z * z;
    d2m[9] = p[1] * PhiSecondOfTanh(gamma, tb) * z * z;
  }
  // The gradient given ta = tanh(s_a z) and tb = tanh(s_b z).
  template <typename X>
  static void GradientAt(const double* p, const X& l, const X& z, double gamma, const X& ta, const X& tb,
                         X* dm) {
    dm[0] = l * PhiOfTanh(gamma, ta);
    dm[1] = PhiOfTanh(gamma, tb);
    dm[2] = p[0] * l * PhiPrimeOfTanh(gamma, ta) * z;
    dm[3] = p[1] * PhiPrimeOfTanh(gamma, tb) * z;
  }
};

// DA-IR: isotonic map of u = w_s p + w_d z + b to the outcome.
struct DaIrMap {
  static constexpr MethodTraits kTraits = {
      "DA-IR", Task::kClassification, 3,
      {{{"w_s", 0.0, 1.0, 1.0}, {"w_d", -1.0, 1.0, 0.0}, {"b", -1.0, 1.0, 0.0}}},
      true, false, FitKind::kIsotonic, "isotonic map of u = w_s p + w_d z + b", false, "IR", 2};
  template <typename P, typename X>
  static X Feature(const P* p, const X& l, const X& z) {
    return p[0] * Sigmoid(l) + p[1] * z + p[2];
  }
  // NaN where w_s = 0 (the feature does not depend on p).
  static double ProbabilityOfFeature(const double* p, double u) {
    return p[0] != 0.0 ? (u - p[2]) / p[0] : std::nan("");
  }
};

// Beta calibration (Kull, Silva Filho and Flach 2017):
// sigmoid(a ln p - b ln(1 - p) + c), p = sigmoid(l) clipped to [1e-6, 1 - 1e-6];
// ln(1 - p) is evaluated as log1p(-p). a = b = 1, c = 0 is the identity.
struct BetaMap {
  static constexpr MethodTraits kTraits = {
      "Beta", Task::kClassification, 3,
      {{{"a", 0.0, 20.0, 1.0, Domain::kNonNegative},
        {"b", 0.0, 20.0, 1.0, Domain::kNonNegative},
        {"c", -20.0, 20.0, 0.0}}},
      false, false, FitKind::kSmooth, "sigmoid(a ln p - b ln(1 - p) + c)"};
  template <typename P, typename X>
  static auto Logit(const P* p, const X& l, const X& /*z*/, double /*gamma*/) {
    using std::log;
    using std::log1p;
    const X s = ClipProbability(Sigmoid(l));
    return p[0] * log(s) - p[1] * log1p(-s) + p[2];
  }
  template <typename X>
  static void Gradient(const double* /*p*/, const X& l, const X& /*z*/, double /*gamma*/, X* dm) {
    using std::log;
    using std::log1p;
    const X s = ClipProbability(Sigmoid(l));
    dm[0] = log(s);
    dm[1] = -log1p(-s);
    dm[2] = X(1.0);
  }
  template <typename X>
  static void GradientAndHessian(const double* p, const X& l, const X& z, double gamma, X* dm, X* d2m) {
    Gradient(p, l, z, gamma, dm);
    for (int j = 0; j < 6; ++j) d2m[j] = X(0.0);
  }
};

// ---- regression: the calibrated output of v (sigma^2, or kappa for yaw),
// ego distance d and density deviation z, one output at a time. Each map's
// ScaleOutput(p, f) turns p into the parameters whose output is f times p's
// (the auto fitter's exact search over that scale, docs/fitting.md).

// Depth: a d + b (ignores v).
struct DepthVarMap {
  static constexpr MethodTraits kTraits = {
      "Depth", Task::kRegression, 2,
      {{{"a", -20.0, 20.0, 0.0, Domain::kReal, BoundScale::kMedianOutputPerDistance},
        {"b", -20.0, 20.0, 1.0, Domain::kReal, BoundScale::kMedianOutput}}},
      false, true, FitKind::kSmooth, "a d + b", true};
  template <typename P, typename X>
  static auto Output(const P* p, const X& /*v*/, const X& d, const X& /*z*/, double /*gamma*/) {
    return p[0] * d + p[1];
  }
  static void ScaleOutput(double* p, double f) {
    p[0] *= f;
    p[1] *= f;
  }
  template <typename X>
  static void Gradient(const double* /*p*/, const X& /*v*/, const X& d, const X& /*z*/,
                       double /*gamma*/, X* dv) {
    dv[0] = d;
    dv[1] = X(1.0);
  }
  template <typename X>
  static void GradientAndHessian(const double* p, const X& v, const X& d, const X& z, double gamma, X* dv,
                                 X* d2v) {
    Gradient(p, v, d, z, gamma, dv);
    for (int j = 0; j < 3; ++j) d2v[j] = X(0.0);
  }
};

// TS: v / T.
struct TsVarMap {
  static constexpr MethodTraits kTraits = {
      "TS", Task::kRegression, 1, {{{"T", 0.01, 100.0, 1.0, Domain::kPositive}}},
      false, false, FitKind::kSmooth, "v / T"};
  template <typename P, typename X>
  static auto Output(const P* p, const X& v, const X& /*d*/, const X& /*z*/, double /*gamma*/) {
    return v / p[0];
  }
  static void ScaleOutput(double* p, double f) { p[0] /= f; }
  template <typename X>
  static void Gradient(const double* p, const X& v, const X& /*d*/, const X& /*z*/,
                       double /*gamma*/, X* dv) {
    dv[0] = -v / (p[0] * p[0]);
  }
  template <typename X>
  static void GradientAndHessian(const double* p, const X& v, const X& d, const X& z, double gamma, X* dv,
                                 X* d2v) {
    Gradient(p, v, d, z, gamma, dv);
    d2v[0] = 2.0 * v / (p[0] * p[0] * p[0]);
  }
};

// DA-TS: (s v + b) phi(s_sigma z).
struct DaTsVarMap {
  static constexpr MethodTraits kTraits = {
      "DA-TS", Task::kRegression, 3,
      {{{"s", 0.01, 100.0, 1.0},
        {"b", 0.0, 10.0, 0.0, Domain::kReal, BoundScale::kMedianOutput},
        {"s_sigma", -10.0, 10.0, 0.0, Domain::kReal, BoundScale::kFixed, true}}},
      true, false, FitKind::kSmooth, "(s v + b) phi(s_sigma z)", false, "TS"};
  template <typename P, typename X>
  static auto Output(const P* p, const X& v, const X& /*d*/, const X& z, double gamma) {
    return (p[0] * v + p[1]) * Phi(gamma, p[2] * z);
  }
  static void ScaleOutput(double* p, double f) {
    p[0] *= f;
    p[1] *= f;
  }
  template <typename X>
  static void Gradient(const double* p, const X& v, const X& /*d*/, const X& z, double gamma,
                       X* dv) {
    using std::tanh;
    GradientAt(p, v, z, gamma, X(tanh(p[2] * z)), dv);
  }
  // Packed (s,s) (s,b) (s,s_sigma) (b,b) (b,s_sigma) (s_sigma,s_sigma).
  template <typename X>
  static void GradientAndHessian(const double* p, const X& v, const X& /*d*/, const X& z, double gamma,
                                 X* dv, X* d2v) {
    using std::tanh;
    const X t = tanh(p[2] * z);
    GradientAt(p, v, z, gamma, t, dv);
    const X d1 = PhiPrimeOfTanh(gamma, t) * z;
    d2v[0] = X(0.0);
    d2v[1] = X(0.0);
    d2v[2] = v * d1;
    d2v[3] = X(0.0);
    d2v[4] = d1;
    d2v[5] = (p[0] * v + p[1]) * PhiSecondOfTanh(gamma, t) * z * z;
  }
  // The gradient given t = tanh(s_sigma z).
  template <typename X>
  static void GradientAt(const double* p, const X& v, const X& z, double gamma, const X& t, X* dv) {
    const X phi = PhiOfTanh(gamma, t);
    dv[0] = v * phi;
    dv[1] = phi;
    dv[2] = (p[0] * v + p[1]) * PhiPrimeOfTanh(gamma, t) * z;
  }
};

// ---- the lists: every method of each task, in the order of its enum.
template <typename... Maps>
struct MapList {
  static constexpr std::size_t kSize = sizeof...(Maps);
  static constexpr std::array<MethodTraits, kSize> kTraits = {Maps::kTraits...};
};

using ClassificationMaps =
    MapList<TsMap, PsMap, IrMap, HbMap, DaTsMap, DaPsMap, DaIrMap, BetaMap>;
enum class ClsMethod { kTS, kPS, kIR, kHB, kDATS, kDAPS, kDAIR, kBeta };

using RegressionMaps = MapList<TsVarMap, DepthVarMap, DaTsVarMap>;
enum class RegMethod { kTS, kDepth, kDATS };

template <typename Method>
struct MapsOf;
template <>
struct MapsOf<ClsMethod> {
  using type = ClassificationMaps;
};
template <>
struct MapsOf<RegMethod> {
  using type = RegressionMaps;
};

// Every method of a task, in enum order: for (auto m : AllMethods<ClsMethod>()).
template <typename Method>
constexpr std::array<Method, MapsOf<Method>::type::kSize> AllMethods() {
  std::array<Method, MapsOf<Method>::type::kSize> out{};
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = static_cast<Method>(i);
  return out;
}

template <typename Method>
constexpr const MethodTraits& TraitsOf(Method m) {
  return MapsOf<Method>::type::kTraits[static_cast<std::size_t>(m)];
}

// Whether gamma changes the map: only the smooth maps receive it (their
// Logit and Output take gamma; an isotonic or histogram Feature does not),
// and of those only the density-aware ones use it. DA-IR is density-aware
// without gamma: an ablation over gamma fits it once.
constexpr bool UsesGamma(const MethodTraits& t) {
  return t.density_aware && t.kind == FitKind::kSmooth;
}

// The map type at position I of a list: MapAt<ClassificationMaps, 4> is DaTsMap.
template <typename List, std::size_t I>
struct MapAtIndex;
template <typename First, typename... Rest>
struct MapAtIndex<MapList<First, Rest...>, 0> {
  using type = First;
};
template <std::size_t I, typename First, typename... Rest>
struct MapAtIndex<MapList<First, Rest...>, I> {
  using type = typename MapAtIndex<MapList<Rest...>, I - 1>::type;
};
template <typename List, std::size_t I>
using MapAt = typename MapAtIndex<List, I>::type;

// Type-level dispatch: f(MapTag<Map>{}) with the map of method m.
template <typename Map>
struct MapTag {
  using type = Map;
};
namespace internal {
template <typename F, typename First, typename... Rest>
decltype(auto) VisitAt(std::size_t index, F&& f, MapList<First, Rest...>) {
  if constexpr (sizeof...(Rest) == 0) {
    return f(MapTag<First>{});  // index is valid: it came from the enum
  } else {
    if (index == 0) return f(MapTag<First>{});
    return VisitAt(index - 1, std::forward<F>(f), MapList<Rest...>{});
  }
}
}  // namespace internal

template <typename Method, typename F>
decltype(auto) VisitMap(Method m, F&& f) {
  return internal::VisitAt(static_cast<std::size_t>(m), std::forward<F>(f),
                           typename MapsOf<Method>::type{});
}

// Method names compare case-insensitively with '-' and '_' ignored: "da_ts",
// "DATS" and "DA-TS" are one method.
inline std::string MethodKey(std::string_view text) {
  std::string key;
  for (char c : text)
    if (c != '-' && c != '_') key += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return key;
}

template <typename Method>
std::optional<Method> FindMethod(std::string_view name) {
  const std::string key = MethodKey(name);
  for (Method m : AllMethods<Method>())
    if (MethodKey(TraitsOf(m).name) == key) return m;
  return std::nullopt;
}

// "TS, PS, IR, ...": for messages and usage texts.
template <typename Method>
std::string MethodNameList(const char* separator = ", ") {
  std::string out;
  for (Method m : AllMethods<Method>()) {
    if (!out.empty()) out += separator;
    out += TraitsOf(m).name;
  }
  return out;
}

// The index of parameter `name` of method m, or -1.
template <typename Method>
int ParameterIndex(Method m, std::string_view name) {
  const MethodTraits& t = TraitsOf(m);
  for (int j = 0; j < t.num_params; ++j)
    if (name == t.params[static_cast<std::size_t>(j)].name) return j;
  return -1;
}

// ---- applying a fitted map

// A fitted map's table: isotonic knots (x, y), or histogram inner edges (x)
// and bin values (y, one more than the edges).
struct TableView {
  const double* x = nullptr;
  std::size_t x_size = 0;
  const double* y = nullptr;
};

// A table's lookups: TableInterpolate for isotonic knots, TableBin for
// histogram bins. A consumer with another table type (the ONNX exporter's
// graph tables) gives its own overloads, found by argument-dependent lookup.
inline double TableInterpolate(const TableView& t, double v) {
  return Interpolate(t.x, t.y, t.x_size, v);
}
inline double TableBin(const TableView& t, double p) { return BinValue(t.x, t.x_size, t.y, p); }

// The calibrated confidence of one detection under map Map with parameters p
// (a template on the parameter, input and table types, like the maps).
template <typename Map, typename P, typename X, typename Table>
X CalibratedConfidence(const P* p, const Table& table, const X& logit, const X& z, double gamma) {
  if constexpr (Map::kTraits.kind == FitKind::kSmooth) {
    return Sigmoid(Map::Logit(p, logit, z, gamma));
  } else if constexpr (Map::kTraits.kind == FitKind::kIsotonic) {
    return TableInterpolate(table, Map::Feature(p, logit, z));
  } else {
    return TableBin(table, Map::Feature(p, logit, z));
  }
}

inline double CalibratedConfidence(ClsMethod m, const double* p, const TableView& table,
                                   double logit, double z, double gamma) {
  return VisitMap(m, [&](auto tag) {
    return CalibratedConfidence<typename decltype(tag)::type>(p, table, logit, z, gamma);
  });
}

// The calibrated output (floored to stay positive) of one regression output.
template <typename Map, typename P, typename X>
X CalibratedVariance(const P* p, const X& v, const X& ego_dist, const X& z, double gamma) {
  return FloorVariance(X(Map::Output(p, v, ego_dist, z, gamma)));
}

inline double CalibratedVariance(RegMethod m, const double* p, double v, double ego_dist,
                                 double z, double gamma) {
  return VisitMap(m, [&](auto tag) {
    return CalibratedVariance<typename decltype(tag)::type>(p, v, ego_dist, z, gamma);
  });
}
// calib-definitions-end

}  // namespace calib::maps
