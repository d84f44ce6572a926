#include "calib/artefact.hpp"

#include <cassert>
#include <cmath>

#include "calib/error.hpp"

namespace calib {

const ThresholdFit* Artefact::FitAt(double threshold) const {
  for (const auto& f : fits)
    if (f.threshold == threshold) return &f;
  return nullptr;
}

std::string_view Artefact::MethodName() const {
  return task == Task::kClassification ? ClsMethodName(method) : RegMethodName(reg_method);
}

bool Artefact::DensityAware() const {
  return task == Task::kClassification ? IsDensityAware(method) : IsDensityAware(reg_method);
}

double ApplyClassification(const Artefact& a, const ThresholdFit& f, int label, double logit,
                           std::optional<double> density, std::optional<double> z_from_file) {
  const ClassificationCalibrator& c =
      a.scope == Scope::kClasswise ? f.classes[static_cast<size_t>(label)].calibrator : f.global;
  double z = 0.0;
  if (IsDensityAware(a.method)) {
    if (z_from_file) {
      z = *z_from_file;
    } else {
      assert(density && f.density);
      z = f.density->Z(label, *density);
    }
  }
  return c.Apply(logit, z);
}

void CheckSameClasses(const Artefact& a, const Detections& d, const std::string& source) {
  if (a.class_names != d.class_names) {
    std::string have, want;
    for (const auto& n : d.class_names) have += (have.empty() ? "" : ",") + n;
    for (const auto& n : a.class_names) want += (want.empty() ? "" : ",") + n;
    ThrowInvalidData(source + ": class_names (" + have + ") differ from the artefact's (" + want +
                     "); apply an artefact fitted on data with the same classes");
  }
}

namespace {

// The density deviation source of a density-aware fit, checked against `d`.
void CheckDensityAvailable(const Artefact& a, const ThresholdFit& f, const Detections& d,
                           const std::string& source) {
  if (!a.DensityAware()) return;
  if (f.density_from_file && !d.z_dens) {
    ThrowInvalidData(source + ": the artefact standardised density with z_dens; the file has no "
                              "/detections/z_dens");
  }
  if (!f.density_from_file && !d.density) {
    ThrowInvalidData(source + ": " + std::string(a.MethodName()) +
                     " needs /detections/density; the file has none");
  }
}

double DensityDeviation(const ThresholdFit& f, const Detections& d, Eigen::Index i) {
  return f.density_from_file ? (*d.z_dens)(i) : f.density->Z(d.label(i), (*d.density)(i));
}

}  // namespace

BoxArray CalibratedVariances(const Artefact& a, const ThresholdFit& f, const Detections& d,
                             const std::vector<Eigen::Index>& rows, const std::string& source) {
  CheckSameClasses(a, d, source);
  CheckDensityAvailable(a, f, d, source);
  if (!d.var) ThrowInvalidData(source + ": a regression artefact needs /detections/var; the file has none");
  if (a.reg_method == RegMethod::kDepth && !d.ego_dist) {
    ThrowInvalidData(source + ": Depth needs /detections/ego_dist; the file has none");
  }
  BoxArray out(static_cast<Eigen::Index>(rows.size()), kBoxDims);
  for (size_t j = 0; j < rows.size(); ++j) {
    const Eigen::Index i = rows[j];
    const RegressionCalibrator& c = a.scope == Scope::kClasswise
                                        ? f.classes[static_cast<size_t>(d.label(i))].reg
                                        : f.reg_global;
    const double z = a.DensityAware() ? DensityDeviation(f, d, i) : 0.0;
    const double e = d.ego_dist ? (*d.ego_dist)(i) : 0.0;
    for (int k = 0; k < kBoxDims; ++k)
      out(static_cast<Eigen::Index>(j), k) = c.Apply(k, (*d.var)(i, k), e, z);
  }
  return out;
}

Eigen::ArrayXd CalibratedConfidences(const Artefact& a, const ThresholdFit& f, const Detections& d,
                                     const std::vector<Eigen::Index>& rows,
                                     const std::string& source) {
  CheckSameClasses(a, d, source);
  CheckDensityAvailable(a, f, d, source);
  const bool density_aware = IsDensityAware(a.method);
  Eigen::ArrayXd out(static_cast<Eigen::Index>(rows.size()));
  for (size_t j = 0; j < rows.size(); ++j) {
    const Eigen::Index i = rows[j];
    std::optional<double> q, z;
    if (density_aware) {
      if (f.density_from_file) z = (*d.z_dens)(i);
      else q = (*d.density)(i);
    }
    out(static_cast<Eigen::Index>(j)) = ApplyClassification(a, f, d.label(i), d.logit(i), q, z);
  }
  return out;
}

std::string_view ScopeName(Scope s) { return s == Scope::kGlobal ? "global" : "classwise"; }
std::string_view TaskName(Task t) {
  return t == Task::kClassification ? "classification" : "regression";
}

}  // namespace calib
