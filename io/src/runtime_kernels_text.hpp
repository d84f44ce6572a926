// The text of calib/runtime_kernels.hpp, embedded at configure time.
#pragma once

#include <string_view>

namespace calib::io::internal {

extern const std::string_view kRuntimeKernelsHeader;

}  // namespace calib::io::internal
