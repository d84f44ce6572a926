#include "commands/synth_queries.hpp"

#include <iomanip>
#include <sstream>
#include <system_error>

#include "calib/error.hpp"
#include "calib/io/query_writer.hpp"
#include "calib/simulate_queries.hpp"

namespace calib::app {

QueryArray SplitQueries(const Detections& d, const SimulationOptions& sim, int dim, int corruption, int severity) {
  return SimulateQueries(d.label, *d.density, dim, sim.seed, QueryStream(corruption, severity, false));
}

std::string WriteTrainingFeatures(const std::filesystem::path& dir, const SimulationOptions& sim, int dim) {
  std::error_code ec;
  std::filesystem::create_directories(dir / "features", ec);
  if (ec) {
    throw Error(ErrorCode::kOther, "synth --out " + dir.string() + ": cannot create the folder features/ (" +
                                       ec.message() + ")");
  }
  const TrainingQueries t = SimulateTrainingQueries(sim, dim);
  const std::filesystem::path path = dir / "features" / "train.h5";
  io::WriteFeaturesFile(path, t.query, t.label, NuScenesClassNames());
  std::ostringstream line;
  line << std::left << std::setw(24) << "train features" << std::right << std::setw(8) << t.query.rows()
       << " true positives, D = " << dim << "  -> " << path.string() << "\n";
  return line.str();
}

}  // namespace calib::app
