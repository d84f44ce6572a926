#include "calib/z_source.hpp"

#include <string_view>

#include "calib/error.hpp"

namespace calib {

ZSource ZSourceOf(const Detections& d) {
  return maps::ZSourceOfFile(d.z_dens.has_value(), d.density && d.density_model.has_value());
}

namespace {

// The member of dataset `name` of section 3 that a z source may read.
template <typename D>
auto& DatasetMember(D& d, std::string_view name) {
  return name == "z_dens" ? d.z_dens : d.density;
}

}  // namespace

const Eigen::ArrayXd* ZSourceValues(const Detections& d, ZSource source) {
  const auto& values = DatasetMember(d, maps::TraitsOf(source).dataset);
  return values ? &*values : nullptr;
}

std::optional<Eigen::ArrayXd>& ZSourceDataset(Detections& d, ZSource source) {
  return DatasetMember(d, maps::TraitsOf(source).dataset);
}

namespace {

std::string ModelText(const DensityModelRef& m) { return m.estimator + " model " + m.sha256; }

}  // namespace

void CheckZSourceInput(const Artefact& a, const ThresholdFit& f, const Detections& d,
                       const std::string& source_name) {
  if (!a.DensityAware()) return;
  const maps::ZSourceTraits& t = maps::TraitsOf(f.z_source);
  if (!ZSourceValues(d, f.z_source)) {
    ThrowInvalidData(source_name + ": " + std::string(a.MethodName()) + " (density_source " + t.name +
                     ") needs /detections/" + t.dataset + "; the file has none");
  }
  if (!t.records_model || !a.density_model) return;
  const DensityModelRef& want = *a.density_model;
  if (!d.density_model) {
    ThrowInvalidData(source_name + ": /detections/density names no density model, but the artefact was "
                     "fitted on the density of the " + ModelText(want) +
                     "; score the file with that model (calib density score --model MODEL)");
  }
  if (d.density_model->sha256 != want.sha256) {
    ThrowInvalidData(source_name + ": /detections/density was scored by the " + ModelText(*d.density_model) +
                     ", but the artefact was fitted on the density of the " + ModelText(want) +
                     "; score the file with the artefact's model (calib density score --model MODEL)");
  }
}

double DensityDeviationOf(const Artefact& a, const ThresholdFit& f, const Detections& d, Eigen::Index i) {
  if (!a.DensityAware()) return 0.0;
  const double value = (*ZSourceValues(d, f.z_source))(i);
  const DensityStats s = maps::TraitsOf(f.z_source).standardised ? f.density->StatsOf(d.label(i)) : DensityStats{};
  return maps::Deviation(f.z_source, value, s.mu, s.sigma);
}

}  // namespace calib
