// Finds and loads libcalib_ceres.so (fitters/src/ceres_module.hpp).
#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string>
#include <system_error>
#include <vector>

#include "calib/error.hpp"
#include "ceres_module.hpp"

#ifndef CALIB_CERES_MODULE_BUILD_PATH
#define CALIB_CERES_MODULE_BUILD_PATH ""
#endif

namespace calib::ceres_module {
namespace {

namespace fs = std::filesystem;

// Where to look, in order: $CALIB_CERES_MODULE alone when set; else beside
// the binary that holds this code (the calib program, a test, the Python
// extension), in ../lib/calib and ../lib from it (an installed prefix, the
// build tree), and at the path the build tree put it.
std::vector<std::string> Candidates() {
  if (const char* path = std::getenv(kPathVariable); path && *path) return {path};
  std::vector<std::string> out;
  Dl_info info{};
  if (dladdr(reinterpret_cast<const void*>(&LoadSolve), &info) != 0 && info.dli_fname) {
    std::error_code ec;
    fs::path self = fs::canonical(fs::path(info.dli_fname), ec);
    if (ec) self = fs::path(info.dli_fname);
    const fs::path dir = self.parent_path();
    out.push_back((dir / kFileName).string());
    out.push_back((dir / ".." / "lib" / "calib" / kFileName).lexically_normal().string());
    out.push_back((dir / ".." / "lib" / kFileName).lexically_normal().string());
  }
  const std::string built = CALIB_CERES_MODULE_BUILD_PATH;
  if (!built.empty() && std::find(out.begin(), out.end(), built) == out.end()) out.push_back(built);
  return out;
}

SolveFunction Load() {
  std::string tried;
  for (const std::string& path : Candidates()) {
    std::error_code ec;
    if (!fs::exists(path, ec)) {
      tried += "\n  " + path + " (absent)";
      continue;
    }
    // RTLD_LOCAL: Ceres's symbols serve the module only. Never closed: the
    // module lives as long as the process.
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      const char* why = dlerror();
      tried += "\n  " + path + " (" + (why ? why : "cannot be loaded") + ")";
      continue;
    }
    const auto version = reinterpret_cast<AbiVersionFunction>(dlsym(handle, kAbiVersionSymbol));
    const auto solve = reinterpret_cast<SolveFunction>(dlsym(handle, kSolveSymbol));
    if (!version || !solve || version() != kAbiVersion) {
      tried += "\n  " + path + " (from another build of calib: its interface differs)";
      continue;
    }
    return solve;
  }
  throw Error(ErrorCode::kOther,
              std::string("refining with Ceres (--fitter ceres, or de's --de-polish ceres) needs "
                          "the module ") + kFileName + ", which was not found or not loaded; tried:" +
                  tried + "\nreinstall calib, name the module's path in " + kPathVariable +
                  ", or fit with --fitter nlopt, or de with --de-polish none");
}

}  // namespace

SolveFunction LoadSolve() {
  // A failure is not cached: the next fit tries again (and says why again).
  static std::mutex mutex;
  static SolveFunction loaded = nullptr;
  std::lock_guard<std::mutex> lock(mutex);
  if (!loaded) loaded = Load();
  return loaded;
}

}  // namespace calib::ceres_module
