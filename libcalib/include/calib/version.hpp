#pragma once
#include <string_view>

namespace calib {
// "x.y.z" of this build; recorded in every artefact and metrics file.
std::string_view Version();
}  // namespace calib
