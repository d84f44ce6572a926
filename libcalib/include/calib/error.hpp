// calib::Error and its categories live with the definitions (shared by the
// runtime); this header keeps libcalib's include path.
#pragma once

#include "calib/definitions/error.hpp"
