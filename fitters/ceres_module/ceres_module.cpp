// libcalib_ceres.so: Ceres's gradient-problem solver behind the interface of
// fitters/src/ceres_module.hpp. Loaded by calib_fitters at the first Ceres
// refinement, so that Ceres and its dependencies are loaded only by the
// processes that use them.
#include <ceres/ceres.h>
#include <glog/logging.h>

#include <mutex>

#include "../src/ceres_module.hpp"

namespace {

using calib::ceres_module::Report;
using calib::ceres_module::Request;
using calib::ceres_module::Termination;

class Function final : public ceres::FirstOrderFunction {
 public:
  explicit Function(const Request& request) : request_(request) {}
  int NumParameters() const override { return request_.dimension; }
  bool Evaluate(const double* u, double* cost, double* gradient) const override {
    return request_.evaluate(u, cost, gradient);
  }

 private:
  const Request& request_;
};

// Ceres reports through glog; its warnings (a line search meeting a flat
// stretch) are not the user's business, and each fit's record says how its
// solver ended. Errors still print, to stderr. Once per process, and not at
// all when the host set glog up itself.
void QuietGlog() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (google::IsGoogleLoggingInitialized()) return;
    FLAGS_minloglevel = google::GLOG_ERROR;
    FLAGS_logtostderr = true;
    google::InitGoogleLogging("calib");
  });
}

Termination TerminationOf(ceres::TerminationType t) {
  switch (t) {
    case ceres::CONVERGENCE: return Termination::kConvergence;
    case ceres::NO_CONVERGENCE: return Termination::kNoConvergence;
    case ceres::FAILURE: return Termination::kFailure;
    default: return Termination::kOther;
  }
}

}  // namespace

extern "C" __attribute__((visibility("default"))) int calib_ceres_module_abi_version() {
  return calib::ceres_module::kAbiVersion;
}

extern "C" __attribute__((visibility("default"))) void calib_ceres_module_solve(
    const Request& request, std::vector<double>* u, Report* report) {
  QuietGlog();
  ceres::GradientProblem problem(new Function(request));
  ceres::GradientProblemSolver::Options solver;
  solver.line_search_direction_type = ceres::LBFGS;
  solver.max_num_iterations = request.max_iterations;
  solver.function_tolerance = request.function_tolerance;
  solver.gradient_tolerance = request.gradient_tolerance;
  solver.parameter_tolerance = request.parameter_tolerance;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  ceres::GradientProblemSolver::Summary summary;
  ceres::Solve(solver, problem, u->data(), &summary);
  report->termination = TerminationOf(summary.termination_type);
  report->message = summary.message;
  if (request.brief_report) report->brief_report = summary.BriefReport();
  report->final_cost = summary.final_cost;
  report->cost_evaluations = summary.num_cost_evaluations;
  report->gradient_evaluations = summary.num_gradient_evaluations;
  report->iterations = static_cast<std::int64_t>(summary.iterations.size());
}
