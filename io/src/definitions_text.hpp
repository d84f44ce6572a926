// The texts of calib/definitions/scalar.hpp and maps.hpp, embedded at
// configure time: `calib export --format c-header` copies the part between
// their markers into each header, so that exported headers run the one
// definition of every map.
#pragma once

#include <string_view>

namespace calib::io::internal {

extern const std::string_view kScalarDefinitions;
extern const std::string_view kMapDefinitions;

}  // namespace calib::io::internal
