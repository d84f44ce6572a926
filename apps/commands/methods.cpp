// `calib methods`: the method table (calib/definitions/maps.hpp) as users and
// build scripts read it: every calibrator of both tasks with its parameters,
// default bounds, start and what it needs.
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "calib/definitions/maps.hpp"
#include "commands/commands.hpp"

namespace calib::app {
namespace {

const char* KindName(maps::FitKind kind) {
  switch (kind) {
    case maps::FitKind::kSmooth: return "smooth";
    case maps::FitKind::kIsotonic: return "isotonic";
    case maps::FitKind::kHistogram: return "histogram";
  }
  return "?";
}

template <typename Method>
void Print(const char* task, bool tsv) {
  for (Method m : maps::AllMethods<Method>()) {
    const maps::MethodTraits& t = maps::TraitsOf(m);
    std::string params;
    for (int j = 0; j < t.num_params; ++j) {
      const maps::ParameterTraits& p = t.params[static_cast<size_t>(j)];
      params += (j ? (tsv ? "," : ", ") : "") + std::string(p.name);
      if (!tsv) {
        std::ostringstream range;
        range << "[" << p.lower << ":" << p.upper << "] start " << p.start;
        params += range.str();
        if (p.scale == maps::BoundScale::kMedianOutput) params += " (x v_med)";
        if (p.scale == maps::BoundScale::kMedianOutputPerDistance) params += " (x v_med / d_med)";
      }
    }
    if (tsv) {
      std::cout << task << "\t" << t.name << "\t" << KindName(t.kind) << "\t"
                << (t.density_aware ? "density" : "-") << "\t" << (params.empty() ? "-" : params)
                << "\n";
    } else {
      std::cout << "  " << task << " " << t.name << ": " << t.formula << " (" << KindName(t.kind)
                << (t.density_aware ? ", needs density" : "")
                << (t.uses_ego_distance ? ", needs ego_dist" : "") << ")"
                << (params.empty() ? "" : "\n      parameters " + params) << "\n";
    }
  }
}

}  // namespace

Command RegisterMethods(CLI::App& app) {
  auto tsv = std::make_shared<bool>(false);
  app.add_flag("--tsv", *tsv,
               "one line a method: task, name, kind (smooth|isotonic|histogram), density, parameters");
  return [tsv]() {
    if (!*tsv) std::cout << "calibrators (DESIGN section 6):\n";
    Print<maps::ClsMethod>("cls", *tsv);
    Print<maps::RegMethod>("reg", *tsv);
    return 0;
  };
}

}  // namespace calib::app
