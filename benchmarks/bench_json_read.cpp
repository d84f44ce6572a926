// The nuScenes JSON read in MB/s: calib's reader (simdjson On-Demand, into
// RawDetections with every rule checked) against nlohmann-json (what the
// project used for JSON before), parsing the same files into a DOM and
// taking the same fields out of it. Run by benchmarks/detection_compare.sh.
//
//   calib_bench_json RESULTS.json GT.json [RUNS]
//
// Prints, per reader, the median and minimum seconds over RUNS (default 5)
// runs, taken in turn, and MB/s (10^6 bytes of both files per second) at
// the median.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/io/nuscenes_json.hpp"

namespace {

using Clock = std::chrono::steady_clock;

std::string ReadWhole(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string text(std::filesystem::file_size(path), '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  return text;
}

// NaN literals as null, in one pass.
std::string NanAsNull(const std::string& text) {
  std::string out;
  out.reserve(text.size() + text.size() / 16);
  for (size_t i = 0; i < text.size(); ++i) {
    if (text.compare(i, 3, "NaN") == 0) {
      out += "null";
      i += 2;
    } else {
      out += text[i];
    }
  }
  return out;
}

// nlohmann: the files read, NaN literals replaced, parsed, then the fields calib reads, into plain vectors (the
// translation, size, rotation, velocity, score, names), so that both readers
// do the same work.
size_t NlohmannRead(const std::string& results, const std::string& gt) {
  size_t boxes = 0;
  std::vector<double> numbers;
  std::vector<std::string> names;
  for (const auto* path : {&results, &gt}) {
    // nlohmann reads no NaN literal (Python's json writes one for unknown
    // velocities): null in its place, in the timed part.
    const std::string text = NanAsNull(ReadWhole(*path));
    const nlohmann::json j = nlohmann::json::parse(text);
    const nlohmann::json& samples = path == &results ? j.at("results") : j;
    for (const auto& [token, list] : samples.items()) {
      for (const auto& b : list) {
        for (const char* key : {"translation", "size", "rotation", "velocity"})
          for (const auto& v : b.at(key)) numbers.push_back(v.is_number() ? v.get<double>() : 0.0);
        numbers.push_back(b.value("detection_score", -1.0));
        names.push_back(b.at("detection_name").get<std::string>());
        names.push_back(b.at("attribute_name").get<std::string>());
        ++boxes;
      }
    }
  }
  return boxes;
}

size_t CalibRead(const std::string& results, const std::string& gt) {
  const calib::RawDetections raw = calib::io::ReadNuScenesJson(results, gt);
  return static_cast<size_t>(raw.predictions.size() + raw.ground_truth.size());
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s RESULTS.json GT.json [RUNS]\n", argv[0]);
    return 2;
  }
  const std::string results = argv[1], gt = argv[2];
  const int runs = argc > 3 ? std::max(1, std::atoi(argv[3])) : 5;
  const double megabytes =
      static_cast<double>(std::filesystem::file_size(results) + std::filesystem::file_size(gt)) / 1e6;
  std::vector<double> calib_s, nlohmann_s;
  size_t boxes_calib = 0, boxes_nlohmann = 0;
  for (int r = 0; r < runs; ++r) {
    auto t = Clock::now();
    boxes_calib = CalibRead(results, gt);
    calib_s.push_back(std::chrono::duration<double>(Clock::now() - t).count());
    t = Clock::now();
    boxes_nlohmann = NlohmannRead(results, gt);
    nlohmann_s.push_back(std::chrono::duration<double>(Clock::now() - t).count());
  }
  std::printf("nuScenes JSON read, %.1f MB (results + ground truth), %zu boxes, %d runs in turn\n", megabytes,
              boxes_calib, runs);
  for (const auto& [name, s, boxes] : {std::tuple{"calib (simdjson On-Demand, checked)", &calib_s, boxes_calib},
                                       std::tuple{"nlohmann-json (DOM, same fields)", &nlohmann_s, boxes_nlohmann}}) {
    std::printf("  %-38s median %8.3f s  min %8.3f s  %8.1f MB/s  (%zu boxes)\n", name, Median(*s),
                *std::min_element(s->begin(), s->end()), megabytes / Median(*s), boxes);
  }
  std::printf("  ratio of medians: %.2f\n", Median(nlohmann_s) / Median(calib_s));
  return 0;
}
