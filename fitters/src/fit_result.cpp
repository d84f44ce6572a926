#include "calib/fitters/fit_result.hpp"

#include <cmath>
#include <sstream>

namespace calib {

bool Bounds::IsValid(std::string* error) const {
  if (lower.size() != upper.size() || lower.empty()) {
    *error = "bounds need one lower and one upper value per parameter";
    return false;
  }
  for (size_t i = 0; i < lower.size(); ++i) {
    if (!std::isfinite(lower[i]) || !std::isfinite(upper[i]) || !(lower[i] < upper[i]) ||
        !std::isfinite(upper[i] - lower[i])) {
      std::ostringstream s;
      s << "bound " << i << " is [" << lower[i] << ", " << upper[i]
        << "]; it must be finite with lower < upper";
      *error = s.str();
      return false;
    }
  }
  return true;
}

std::string FitResult::BriefReport() const {
  std::ostringstream s;
  s.precision(10);
  s << fitter << ": value " << value << " after " << evaluations << " evaluations, "
    << generations << " generations, " << (converged ? "converged" : "not converged");
  if (!message.empty()) s << " (" << message << ")";
  s.precision(3);
  s << ", " << seconds << " s";
  return s.str();
}

}  // namespace calib
