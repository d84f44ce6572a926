#include "calib/artefact.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string_view>

#include "calib/error.hpp"
#include "calib/kernels/kernels.hpp"
#include "calib/z_source.hpp"

namespace calib {

void CheckSameClasses(const Artefact& a, const Detections& d, const std::string& source) {
  if (a.class_names != d.class_names) {
    std::string have, want;
    for (const auto& n : d.class_names) have += (have.empty() ? "" : ",") + n;
    for (const auto& n : a.class_names) want += (want.empty() ? "" : ",") + n;
    ThrowInvalidData(source + ": class_names (" + have + ") differ from the artefact's (" + want +
                     "); apply an artefact fitted on data with the same classes");
  }
}

void CheckArtefactInputs(const Artefact& a, const ThresholdFit& f, const Detections& d,
                         const std::string& source) {
  CheckSameClasses(a, d, source);
  const maps::MethodTraits& t = a.traits();
  CheckZSourceInput(a, f, d, source);
  if (t.uses_ego_distance && !d.ego_dist) {
    ThrowInvalidData(source + ": " + t.name + " needs /detections/ego_dist; the file has none");
  }
}

namespace {

[[noreturn]] void ThrowNonFinite(const std::string& source, Eigen::Index row, const char* what,
                                 double value) {
  std::ostringstream msg;
  msg << source << ": row " << row << ": the artefact gives " << what << " " << value
      << "; its fit is degenerate for this detection: refit the artefact";
  ThrowInvalidData(msg.str());
}

// The positions [0, rows.size()) grouped by the parameter set they take: one
// group under global scope, one per class under class-wise scope; each in
// row order. Group g is order[begin[g], begin[g + 1]) and takes
// f.SetFor(a.scope, g).
struct ParameterGroups {
  std::vector<size_t> order;
  std::vector<size_t> begin;
};

// The label of row i, checked against the artefact's classes (a reader
// checks a file's labels against its own class names; detections built in
// memory may hold any).
int CheckedLabel(const Artefact& a, const Detections& d, Eigen::Index i, const std::string& source) {
  const int label = d.label(i);
  if (label < 0 || static_cast<size_t>(label) >= a.class_names.size()) {
    std::ostringstream msg;
    msg << source << ": row " << i << ": label " << label << " is not one of the "
        << a.class_names.size() << " classes of the artefact";
    ThrowInvalidData(msg.str());
  }
  return label;
}

ParameterGroups GroupByParameterSet(const Artefact& a, const Detections& d,
                                    const std::vector<Eigen::Index>& rows,
                                    const std::string& source) {
  ParameterGroups g;
  g.order.resize(rows.size());
  const size_t groups = a.scope == Scope::kGlobal ? 1 : a.class_names.size();
  g.begin.assign(groups + 1, 0);
  std::vector<size_t> group_of(rows.size(), 0);
  for (size_t j = 0; j < rows.size(); ++j) {
    const int label = CheckedLabel(a, d, rows[j], source);
    if (a.scope == Scope::kClasswise) group_of[j] = static_cast<size_t>(label);
    ++g.begin[group_of[j] + 1];
  }
  for (size_t c = 0; c < groups; ++c) g.begin[c + 1] += g.begin[c];
  std::vector<size_t> next(g.begin.begin(), g.begin.end() - 1);
  for (size_t j = 0; j < rows.size(); ++j) g.order[next[group_of[j]]++] = j;
  return g;
}

// Rows are gathered, mapped by the SIMD pass and scattered back this many at
// a time (a few columns of them stay in the first-level cache).
constexpr size_t kApplyBlock = 1024;

// Whether `path` comes to the scalar definitions: kScalar, or kDefault under
// CALIB_APPLY=scalar (docs/choices.md, "Applying a map through the SIMD
// passes"). The variable is read at every call, so a test can set it.
bool Scalar(MapPath path) {
  if (path == MapPath::kScalar) return true;
  const char* v = std::getenv("CALIB_APPLY");
  if (v == nullptr || *v == '\0' || std::string_view(v) == "simd") return false;
  if (std::string_view(v) == "scalar") return true;
  throw Error(ErrorCode::kUsage, std::string("CALIB_APPLY=") + v +
                                     ": use scalar (every map row by row with the scalar "
                                     "definitions) or simd (the default), or unset it");
}

// Calls block(set, at, m) for the positions at[0, m) of each group in turn,
// kApplyBlock at a time, with the parameter set the group takes.
template <typename Block>
void ForEachGroupBlock(const Artefact& a, const ThresholdFit& f, const ParameterGroups& groups,
                       const Block& block) {
  for (size_t g = 0; g + 1 < groups.begin.size(); ++g) {
    if (groups.begin[g] == groups.begin[g + 1]) continue;
    const ParameterSet& set = f.SetFor(a.scope, static_cast<int>(g));
    for (size_t from = groups.begin[g]; from < groups.begin[g + 1]; from += kApplyBlock)
      block(set, groups.order.data() + from, std::min(kApplyBlock, groups.begin[g + 1] - from));
  }
}

// CalibratedVariances with var_at(j, k) the uncalibrated variance of rows[j],
// its inputs checked by the caller. Each output of a parameter group's rows
// goes through the SIMD pass of the map (the map text of
// calib/definitions/maps.hpp on batches); the first row, in row order and
// then output order, whose calibrated output is not finite and positive is
// reported.
template <typename VarAt>
BoxArray CalibratedVariancesOf(const Artefact& a, const ThresholdFit& f, const Detections& d,
                               const std::vector<Eigen::Index>& rows, const VarAt& var_at,
                               const std::string& source, MapPath path) {
  BoxArray out(static_cast<Eigen::Index>(rows.size()), kBoxDims);
  const ParameterGroups groups = GroupByParameterSet(a, d, rows, source);
  std::vector<double> v(kApplyBlock), e(kApplyBlock), z(kApplyBlock), w(kApplyBlock);
  const bool scalar = Scalar(path);
  ForEachGroupBlock(a, f, groups, [&](const ParameterSet& set, const size_t* at, size_t m) {
    const auto& c = std::get<RegressionCalibrator>(set);
    const kernels::CalibratedVariance pass =
        scalar ? nullptr : kernels::ActiveKernels().calibrated_variance[static_cast<size_t>(c.method)];
    for (size_t j = 0; j < m; ++j) {
      const Eigen::Index i = rows[at[j]];
      e[j] = d.ego_dist ? (*d.ego_dist)(i) : 0.0;
      z[j] = DensityDeviationOf(a, f, d, i);
    }
    for (int k = 0; k < kBoxDims; ++k) {
      for (size_t j = 0; j < m; ++j) v[j] = var_at(at[j], k);
      if (pass != nullptr) {
        pass(v.data(), e.data(), z.data(), m, c.gamma, c.params[static_cast<size_t>(k)].data(),
             w.data());
      } else {
        for (size_t j = 0; j < m; ++j) w[j] = c.Apply(k, v[j], e[j], z[j]);
      }
      for (size_t j = 0; j < m; ++j) out(static_cast<Eigen::Index>(at[j]), k) = w[j];
    }
  });
  for (size_t j = 0; j < rows.size(); ++j) {
    for (int k = 0; k < kBoxDims; ++k) {
      const double x = out(static_cast<Eigen::Index>(j), k);
      if (!(std::isfinite(x) && x > 0.0)) ThrowNonFinite(source, rows[j], "the calibrated variance", x);
    }
  }
  return out;
}

}  // namespace

std::string MapApplicationOf(const Artefact& a) { return MapApplicationOf(a.method); }

std::string MapApplicationOf(const std::variant<ClsMethod, RegMethod>& method) {
  // The maps whose SIMD pass takes a transcendental function (xsimd's exp,
  // log, log1p, tanh): a smooth confidence map; DA-TS's variance map.
  const auto* cls = std::get_if<ClsMethod>(&method);
  const bool depends = cls ? maps::TraitsOf(*cls).kind == maps::FitKind::kSmooth
                           : std::get<RegMethod>(method) == RegMethod::kDATS;
  if (!depends) return "";
  return Scalar(MapPath::kDefault) ? "scalar" : std::string(kernels::ActiveKernels().isa);
}

BoxArray CalibratedVariances(const Artefact& a, const ThresholdFit& f, const Detections& d,
                             const std::vector<Eigen::Index>& rows, const std::string& source,
                             MapPath path) {
  CheckArtefactInputs(a, f, d, source);
  if (!d.var && !d.f32.var)
    ThrowInvalidData(source + ": a regression artefact needs /detections/var; the file has none");
  // A float32 var widens exactly to the double a BoxArray would hold.
  return CalibratedVariancesOf(
      a, f, d, rows,
      [&](size_t j, int k) {
        return d.var ? (*d.var)(rows[j], k) : static_cast<double>((*d.f32.var)(rows[j], k));
      },
      source, path);
}

BoxArray CalibratedVariances(const Artefact& a, const ThresholdFit& f, const Detections& d,
                             const std::vector<Eigen::Index>& rows, const BoxArray& var,
                             const std::string& source, MapPath path) {
  if (var.rows() != static_cast<Eigen::Index>(rows.size()) || var.cols() != kBoxDims)
    throw Error(ErrorCode::kOther, "CalibratedVariances: the variances given are not one row a row");
  CheckArtefactInputs(a, f, d, source);
  return CalibratedVariancesOf(
      a, f, d, rows, [&](size_t j, int k) { return var(static_cast<Eigen::Index>(j), k); }, source,
      path);
}

Eigen::ArrayXd CalibratedConfidences(const Artefact& a, const ThresholdFit& f, const Detections& d,
                                     const std::vector<Eigen::Index>& rows,
                                     const std::string& source, MapPath path) {
  CheckArtefactInputs(a, f, d, source);
  Eigen::ArrayXd out(static_cast<Eigen::Index>(rows.size()));
  const bool scalar = Scalar(path);
  const kernels::CalibratedConfidence pass =
      scalar || a.traits().kind != maps::FitKind::kSmooth
          ? nullptr
          : kernels::ActiveKernels().calibrated_confidence[static_cast<size_t>(std::get<ClsMethod>(a.method))];
  if (pass == nullptr) {
    // A table (isotonic knots, bins), or any map on the scalar path: row by
    // row, each with its own parameter set.
    for (size_t j = 0; j < rows.size(); ++j) {
      const Eigen::Index i = rows[j];
      const auto& c = std::get<ClassificationCalibrator>(f.SetFor(a.scope, CheckedLabel(a, d, i, source)));
      out(static_cast<Eigen::Index>(j)) = c.Apply(d.logit(i), DensityDeviationOf(a, f, d, i));
    }
  } else {
    // A smooth map: each parameter set's rows through the SIMD pass.
    const ParameterGroups groups = GroupByParameterSet(a, d, rows, source);
    std::vector<double> l(kApplyBlock), z(kApplyBlock), s(kApplyBlock);
    ForEachGroupBlock(a, f, groups, [&](const ParameterSet& set, const size_t* at, size_t m) {
      const auto& c = std::get<ClassificationCalibrator>(set);
      for (size_t j = 0; j < m; ++j) {
        const Eigen::Index i = rows[at[j]];
        l[j] = d.logit(i);
        z[j] = DensityDeviationOf(a, f, d, i);
      }
      pass(l.data(), z.data(), m, c.gamma, c.params.data(), s.data());
      for (size_t j = 0; j < m; ++j) out(static_cast<Eigen::Index>(at[j])) = s[j];
    });
  }
  for (size_t j = 0; j < rows.size(); ++j) {
    const double x = out(static_cast<Eigen::Index>(j));
    if (!(x >= 0.0 && x <= 1.0)) ThrowNonFinite(source, rows[j], "the calibrated confidence", x);
  }
  return out;
}

}  // namespace calib
