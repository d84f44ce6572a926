#include "calib/artefact.hpp"

#include <cmath>
#include <sstream>

#include "calib/error.hpp"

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
  if (t.density_aware && f.density_from_file && !d.z_dens) {
    ThrowInvalidData(source + ": the artefact standardised density with z_dens; the file has no "
                              "/detections/z_dens");
  }
  if (t.density_aware && !f.density_from_file && !d.density) {
    ThrowInvalidData(source + ": " + t.name + " needs /detections/density; the file has none");
  }
  if (t.uses_ego_distance && !d.ego_dist) {
    ThrowInvalidData(source + ": " + t.name + " needs /detections/ego_dist; the file has none");
  }
}

namespace {

double DensityDeviation(const Artefact& a, const ThresholdFit& f, const Detections& d,
                        Eigen::Index i) {
  if (!a.DensityAware()) return 0.0;
  return f.density_from_file ? (*d.z_dens)(i) : f.density->Z(d.label(i), (*d.density)(i));
}

[[noreturn]] void ThrowNonFinite(const std::string& source, Eigen::Index row, const char* what,
                                 double value) {
  std::ostringstream msg;
  msg << source << ": row " << row << ": the artefact gives " << what << " " << value
      << "; its fit is degenerate for this detection: refit the artefact";
  ThrowInvalidData(msg.str());
}

// CalibratedVariances with var_at(j, k) the uncalibrated variance of rows[j],
// its inputs checked by the caller.
template <typename VarAt>
BoxArray CalibratedVariancesOf(const Artefact& a, const ThresholdFit& f, const Detections& d,
                               const std::vector<Eigen::Index>& rows, const VarAt& var_at,
                               const std::string& source) {
  BoxArray out(static_cast<Eigen::Index>(rows.size()), kBoxDims);
  for (size_t j = 0; j < rows.size(); ++j) {
    const Eigen::Index i = rows[j];
    const auto& c = std::get<RegressionCalibrator>(f.SetFor(a.scope, d.label(i)));
    const double z = DensityDeviation(a, f, d, i);
    const double e = d.ego_dist ? (*d.ego_dist)(i) : 0.0;
    for (int k = 0; k < kBoxDims; ++k) {
      const double w = c.Apply(k, var_at(j, k), e, z);
      if (!(std::isfinite(w) && w > 0.0)) ThrowNonFinite(source, i, "the calibrated variance", w);
      out(static_cast<Eigen::Index>(j), k) = w;
    }
  }
  return out;
}

}  // namespace

BoxArray CalibratedVariances(const Artefact& a, const ThresholdFit& f, const Detections& d,
                             const std::vector<Eigen::Index>& rows, const std::string& source) {
  CheckArtefactInputs(a, f, d, source);
  if (!d.var && !d.f32.var)
    ThrowInvalidData(source + ": a regression artefact needs /detections/var; the file has none");
  // A float32 var widens exactly to the double a BoxArray would hold.
  return CalibratedVariancesOf(
      a, f, d, rows,
      [&](size_t j, int k) {
        return d.var ? (*d.var)(rows[j], k) : static_cast<double>((*d.f32.var)(rows[j], k));
      },
      source);
}

BoxArray CalibratedVariances(const Artefact& a, const ThresholdFit& f, const Detections& d,
                             const std::vector<Eigen::Index>& rows, const BoxArray& var,
                             const std::string& source) {
  if (var.rows() != static_cast<Eigen::Index>(rows.size()) || var.cols() != kBoxDims)
    throw Error(ErrorCode::kOther, "CalibratedVariances: the variances given are not one row a row");
  CheckArtefactInputs(a, f, d, source);
  return CalibratedVariancesOf(
      a, f, d, rows, [&](size_t j, int k) { return var(static_cast<Eigen::Index>(j), k); }, source);
}

Eigen::ArrayXd CalibratedConfidences(const Artefact& a, const ThresholdFit& f, const Detections& d,
                                     const std::vector<Eigen::Index>& rows,
                                     const std::string& source) {
  CheckArtefactInputs(a, f, d, source);
  Eigen::ArrayXd out(static_cast<Eigen::Index>(rows.size()));
  for (size_t j = 0; j < rows.size(); ++j) {
    const Eigen::Index i = rows[j];
    const auto& c = std::get<ClassificationCalibrator>(f.SetFor(a.scope, d.label(i)));
    const double s = c.Apply(d.logit(i), DensityDeviation(a, f, d, i));
    if (!(s >= 0.0 && s <= 1.0)) ThrowNonFinite(source, i, "the calibrated confidence", s);
    out(static_cast<Eigen::Index>(j)) = s;
  }
  return out;
}

}  // namespace calib
