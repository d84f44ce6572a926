#include "commands/sweep_inputs.hpp"

#include <ctime>
#include <fstream>
#include <map>

#include "calib/error.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

namespace fs = std::filesystem;

// The k-th shift's partner of `given` (--shift-gt or --shift-query): the one
// given for all, the k-th of one per shift, or none.
std::string PartnerOf(const std::vector<std::string>& given, size_t k, size_t shifts, const std::string& flag) {
  if (given.empty()) return "";
  if (given.size() == 1) return given[0];
  if (given.size() != shifts) {
    ThrowUsage(flag + ": given " + std::to_string(given.size()) + " times for " + std::to_string(shifts) +
               " --shift files; give it once (for every raw --shift) or once per --shift, in their order");
  }
  return given[k];
}

// Refuses every input the sweep would write over: DIR, sweep.log and the
// matched files.
void RefuseWritesOverInputs(const std::vector<SweepSource>& sources, const std::string& out, const fs::path& dir) {
  std::vector<std::string> outputs = {out, (dir / "sweep.log").string()};
  for (const SweepSource& s : sources) {
    if (!s.cache.write) continue;
    outputs.push_back(s.cache.file.string());
    outputs.push_back(io::MatchCacheRecordPath(s.cache).string());
  }
  for (const SweepSource& s : sources)
    for (const auto& [flag, path] : s.source.Given())
      for (const std::string& o : outputs) RefuseOutputOverInput(o, "--out", path.string(), flag);
}

}  // namespace

std::string Timestamp() {
  const std::time_t now = std::time(nullptr);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return buffer;
}

std::string SplitNameOf(const std::string& path) {
  std::string name = fs::path(path).stem().string();
  const std::string results = ".results";
  if (name.size() > results.size() && name.compare(name.size() - results.size(), results.size(), results) == 0)
    name.resize(name.size() - results.size());
  return name;
}

std::vector<SweepSource> PlanSweepSources(const SweepSourceFlags& flags, const fs::path& dir) {
  std::vector<SweepSource> sources(1);
  SweepSource& val = sources[0];
  val.name = "val-test";
  val.source.data = flags.data;
  val.source.ground_truth = flags.ground_truth;
  val.source.query = flags.query;
  val.cache.file = dir / "matched" / "val.h5";
  std::map<std::string, std::string> names = {{val.name, flags.data}};
  const size_t n = flags.shifts.size();
  for (size_t k = 0; k < n; ++k) {
    SweepSource s;
    s.name = SplitNameOf(flags.shifts[k]);
    s.source.data = flags.shifts[k];
    s.source.data_flag = "--shift";
    s.source.ground_truth_flag = "--shift-gt";
    s.source.query_flag = "--shift-query";
    const std::string gt = PartnerOf(flags.shift_ground_truths, k, n, "--shift-gt");
    const std::string query = PartnerOf(flags.shift_queries, k, n, "--shift-query");
    // Given once, a partner serves the raw shifts only: a detections file
    // is matched already.
    const bool shared = flags.shift_ground_truths.size() == 1 || flags.shift_queries.size() == 1;
    const bool raw = !shared || io::DataFormOf(s.source.data) != io::SourceForm::kDetectionsFile;
    if (raw || flags.shift_ground_truths.size() > 1) s.source.ground_truth = gt;
    if (raw || flags.shift_queries.size() > 1) s.source.query = query;
    s.cache.file = dir / "matched" / "shift" / (s.name + ".h5");
    const auto [at, fresh] = names.emplace(s.name, flags.shifts[k]);
    if (!fresh) {
      ThrowUsage("--shift " + flags.shifts[k] + ": its split name '" + s.name + "' is also that of " + at->second +
                 " (metrics are named by split); give each split file once, under distinct names");
    }
    sources.push_back(std::move(s));
  }
  RefuseWritesOverInputs(sources, dir.string(), dir);
  return sources;
}

io::LoadedDetections LoadSweepSource(const SweepSource& s, const fs::path& log) {
  io::DetectionsRequest request;
  request.truth = true;
  request.hash = true;
  const io::SourceForm form = io::FormOf(s.source);
  if (form == io::SourceForm::kDetectionsFile) return io::LoadDetections(s.source, form, request);
  std::error_code ec;
  fs::create_directories(s.cache.file.parent_path(), ec);
  if (ec) {
    throw Error(ErrorCode::kOther, s.cache.file.parent_path().string() + ": cannot create the folder of matched "
                                   "splits (" + ec.message() + ")");
  }
  io::MatchCacheOutcome outcome;
  io::LoadedDetections loaded = io::LoadDetectionsCached(s.source, form, request, s.cache, &outcome);
  // A line as a job's: time, kept | done | redone, match:<split>, the file
  // and why it was (re)matched.
  const bool first = outcome.why == std::vector<std::string>{"no match cached"};
  std::string line = Timestamp() + " " + (outcome.used ? "kept" : first ? "done" : "redone") + " match:" + s.name +
                     " " + s.cache.file.string();
  if (!outcome.used)
    for (size_t k = 0; k < outcome.why.size(); ++k) line += (k ? "; " : ": ") + outcome.why[k];
  std::ofstream(log, std::ios::app) << line << "\n";
  return loaded;
}

}  // namespace calib::app
