#include "calib/variance_maps.hpp"

#include <algorithm>
#include <cctype>

namespace calib {

std::string_view RegMethodName(RegMethod m) {
  switch (m) {
    case RegMethod::kDepth: return "Depth";
    case RegMethod::kTS: return "TS";
    case RegMethod::kDATS: return "DA-TS";
  }
  return "?";
}

std::optional<RegMethod> ParseRegMethod(std::string_view text) {
  std::string key;
  for (char c : text)
    if (c != '-' && c != '_') key += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (key == "DEPTH") return RegMethod::kDepth;
  if (key == "TS") return RegMethod::kTS;
  if (key == "DATS") return RegMethod::kDATS;
  return std::nullopt;
}

bool IsDensityAware(RegMethod m) { return m == RegMethod::kDATS; }

const std::vector<std::string>& ParameterNames(RegMethod m) {
  static const std::vector<std::string> depth = {"a", "b"}, ts = {"T"}, dats = {"s", "b", "s_sigma"};
  switch (m) {
    case RegMethod::kDepth: return depth;
    case RegMethod::kTS: return ts;
    case RegMethod::kDATS: return dats;
  }
  return ts;
}

double RegressionCalibrator::Apply(int k, double v, double ego_dist, double z) const {
  const double* p = params[static_cast<size_t>(k)].data();
  double out = 0.0;
  switch (method) {
    case RegMethod::kDepth: out = DepthVarMap::Output(p, v, ego_dist, z, gamma); break;
    case RegMethod::kTS: out = TsVarMap::Output(p, v, ego_dist, z, gamma); break;
    case RegMethod::kDATS: out = DaTsVarMap::Output(p, v, ego_dist, z, gamma); break;
  }
  return std::max(out, kMinCalibratedVariance);
}

}  // namespace calib
