// The parameter sets of a fit in the order the exports index them: the
// global set alone, or one per class (a fallback class holds the global set).
#pragma once

#include <variant>
#include <vector>

#include "calib/artefact.hpp"

namespace calib::io {

template <typename Calibrator>
std::vector<const Calibrator*> SetsOf(const Artefact& a, const ThresholdFit& f) {
  if (a.scope == Scope::kGlobal) return {&std::get<Calibrator>(f.global)};
  std::vector<const Calibrator*> out;
  for (const ClassFit& c : f.classes) out.push_back(&std::get<Calibrator>(c.set));
  return out;
}

}  // namespace calib::io
