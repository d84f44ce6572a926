// A raw HDF5 source's inputs are hashed while the guarded child reads the
// predictions (io/detections_source.cpp): the digests are sha256sum's of
// each file, whatever its size, with and without the child, and a reader's
// failure is still the one reported.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "calib/error.hpp"
#include "calib/io/detections_source.hpp"
#include "calib/io/predictions_file.hpp"
#include "calib/simulate_raw.hpp"
#include "support.hpp"

namespace fs = std::filesystem;
namespace io = calib::io;

namespace {

std::string ShaSum(const fs::path& p) {
  const auto r = calib::test::RunShell("sha256sum '" + p.string() + "'");
  REQUIRE(r.exit_status == 0);
  return r.output.substr(0, 64);
}

// The digest of docs/choices.md ("One way in") from sha256sum's digests.
std::string ExpectedDigest(const fs::path& dir, const fs::path& pred, const fs::path& gt) {
  const std::string text = "calib.detections-source 1\nform predictions-hdf5\npredictions " + ShaSum(pred) +
                           "\nground_truth " + ShaSum(gt) +
                           "\nmatch_distance 2\nclass_range detection_cvpr_2019\nlogit_clip 9.9999999999999998e-13\n";
  std::ofstream(dir / "digest.txt", std::ios::binary) << text;
  return ShaSum(dir / "digest.txt");
}

}  // namespace

TEST_CASE("a raw HDF5 source hashed beside its read gives sha256sum's digests, at every size", "[source][sha256]") {
  const fs::path dir = calib::test::TempDir("raw_hash_beside");
  // From one frame (a few KiB) to files of several MiB, each with its ground
  // truth in a second file (deflated, so its bytes differ from the first's).
  for (const int samples : {1, 30, 3000}) {
    calib::SimulationOptions sim;
    sim.samples = samples;
    const calib::RawDetections raw = calib::SimulateRawSplit(sim, -1, 0);
    const fs::path pred = dir / ("p" + std::to_string(samples) + ".h5");
    const fs::path gt = dir / ("g" + std::to_string(samples) + ".h5");
    io::WriteOptions plain, deflated;
    plain.deflate_level = 0;
    deflated.deflate_level = 4;
    io::WritePredictionsFile(pred, raw, plain);
    io::WritePredictionsFile(gt, raw, deflated);
    INFO(samples << " samples: " << fs::file_size(pred) << " and " << fs::file_size(gt) << " bytes");
    for (const auto preflight : {io::Preflight::kGuardedChild, io::Preflight::kNone}) {
      io::DetectionsSource source;
      source.data = pred;
      source.ground_truth = gt;
      io::DetectionsRequest request;
      request.hash = true;
      request.preflight = preflight;
      const io::LoadedDetections loaded = io::LoadDetections(source, request);
      REQUIRE(loaded.files.size() == 2);
      CHECK(loaded.files[0].sha256 == ShaSum(pred));
      CHECK(loaded.files[1].sha256 == ShaSum(gt));
      CHECK(loaded.sha256 == ExpectedDigest(dir, pred, gt));
      CHECK(loaded.detections.size() > 0);
      request.hash = false;
      const io::LoadedDetections unhashed = io::LoadDetections(source, request);
      CHECK(unhashed.sha256.empty());
      CHECK(unhashed.files[0].sha256.empty());
      CHECK((unhashed.detections.logit == loaded.detections.logit).all());
    }
  }
  // A truncated predictions file: the reader's refusal, not the hash's
  // digest, whichever finishes first.
  const fs::path whole = dir / "p3000.h5", cut = dir / "cut.h5";
  {
    std::ifstream in(whole, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    bytes.resize(bytes.size() / 2);
    std::ofstream(cut, std::ios::binary) << bytes;
  }
  io::DetectionsSource source;
  source.data = cut;
  source.ground_truth = dir / "g3000.h5";
  io::DetectionsRequest request;
  request.hash = true;
  try {
    io::LoadDetections(source, io::SourceForm::kPredictionsHdf5, request);
    FAIL("a truncated predictions file was read");
  } catch (const calib::Error& e) {
    CHECK(e.code() == calib::ErrorCode::kInvalidData);
    CHECK_THAT(e.what(), Catch::Contains(cut.string()));
  }
}
