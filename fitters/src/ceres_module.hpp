// The interface between calib_fitters and the Ceres module (the shared
// object libcalib_ceres.so, loaded at the first Ceres refinement). Ceres,
// glog, SuiteSparse and LAPACK come with that module only: a process that
// never refines with Ceres does not load them, which saved about 9 ms of the
// 20 ms it took to start calib (docs/choices.md, "Ceres as a loaded module").
//
// The module is built from the same sources, compiler and standard library
// in the same build as its callers, so the interface passes C++ types;
// kAbiVersion guards against a module left over from another build.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace calib::ceres_module {

inline constexpr int kAbiVersion = 1;
// Symbols the module exports (extern "C").
inline constexpr const char* kAbiVersionSymbol = "calib_ceres_module_abi_version";
inline constexpr const char* kSolveSymbol = "calib_ceres_module_solve";
// Its file name, and the variable that names its path instead.
inline constexpr const char* kFileName = "libcalib_ceres.so";
inline constexpr const char* kPathVariable = "CALIB_CERES_MODULE";

// One unbounded L-BFGS minimisation (ceres::GradientProblemSolver).
struct Request {
  int dimension = 0;
  // Cost and, when `gradient` is not null, its gradient at u; false reports a
  // failed evaluation (the line search backs off). May throw: the exception
  // leaves Solve unchanged.
  std::function<bool(const double* u, double* cost, double* gradient)> evaluate;
  int max_iterations = 0;
  double function_tolerance = 0;
  double gradient_tolerance = 0;
  double parameter_tolerance = 0;
  bool brief_report = false;  // fill Report::brief_report
};

enum class Termination { kConvergence, kNoConvergence, kFailure, kOther };

struct Report {
  Termination termination = Termination::kOther;
  std::string message;
  std::string brief_report;
  double final_cost = 0;
  std::int64_t cost_evaluations = 0;
  std::int64_t gradient_evaluations = 0;
  std::int64_t iterations = 0;
};

using AbiVersionFunction = int (*)();
// Minimises from `u` (the start; the solution on return).
using SolveFunction = void (*)(const Request& request, std::vector<double>* u, Report* report);

// The module's Solve, loaded once (thread-safe). Throws Error(kOther) naming
// every path tried and the loader's reason when the module is missing or of
// another build.
SolveFunction LoadSolve();

}  // namespace calib::ceres_module
