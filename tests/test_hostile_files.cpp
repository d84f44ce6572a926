// Hostile detections files: corrupt HDF5 that crashes or hangs libhdf5
// (tests/hostile/hdf5/, reproducers of issue 12 and of the fuzzer), paths
// that are not files, declared sizes the file cannot hold, and the size of
// the duplicate-name check. Every one must end in exit status 3 with a
// message naming the file, never in a signal, a hang or a bad_alloc.
#include <sys/stat.h>

#include <catch2/catch.hpp>
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <optional>
#include <vector>

#include <H5Cpp.h>

#include "calib/error.hpp"
#include "calib/io/detections_file.hpp"
#include "support.hpp"

using namespace calib;
using calib::test::RunCalib;

namespace {

// Sets an environment variable for the lifetime of the guard (the calib
// processes started meanwhile inherit it).
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    setenv(name, value, 1);
  }
  ~ScopedEnv() {
    if (old_) setenv(name_, old_->c_str(), 1);
    else unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

std::vector<std::filesystem::path> HostileHdf5Files() {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(CALIB_HOSTILE_DIR) + "/hdf5")) {
    if (entry.path().extension() == ".h5") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::string Quote(const std::filesystem::path& p) { return "'" + p.string() + "'"; }

// `source` with its root attribute class_names replaced by `names`, written
// in the newest HDF5 format: attributes above 64 KiB (100,000 names) need
// its dense attribute storage, which WriteDetections' default format lacks.
void WriteWithClassNames(const std::filesystem::path& source, const std::filesystem::path& out,
                         const std::vector<std::string>& names) {
  H5::FileAccPropList access;
  access.setLibverBounds(H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
  H5::H5File dst(out.string(), H5F_ACC_TRUNC, H5::FileCreatPropList::DEFAULT, access);
  const H5::H5File src(source.string(), H5F_ACC_RDONLY);
  REQUIRE(H5Ocopy(src.getId(), "detections", dst.getId(), "detections", H5P_DEFAULT,
                  H5P_DEFAULT) >= 0);
  H5::StrType text(H5::PredType::C_S1, H5T_VARIABLE);
  const char* schema = io::kDetectionsSchema;
  dst.createAttribute("schema", text, H5::DataSpace(H5S_SCALAR)).write(text, &schema);
  const std::int64_t version = io::kDetectionsSchemaVersion;
  dst.createAttribute("schema_version", H5::PredType::STD_I64LE, H5::DataSpace(H5S_SCALAR))
      .write(H5::PredType::NATIVE_INT64, &version);
  std::vector<const char*> pointers;
  for (const auto& n : names) pointers.push_back(n.c_str());
  const hsize_t count[1] = {names.size()};
  dst.createAttribute("class_names", text, H5::DataSpace(1, count)).write(text, pointers.data());
}

std::vector<char> Bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

TEST_CASE("every hostile HDF5 file gives exit 3 naming it in validate, evaluate and fit",
          "[hostile][cli]") {
  // The hang reproducer costs one stall limit per command; 4 s is ample for
  // a file of 150 KB even under AddressSanitizer.
  const ScopedEnv stall(io::kPreflightStallVariable, "4");
  const auto out = test::TempDir("hostile_cli");
  const auto files = HostileHdf5Files();
  REQUIRE(files.size() >= 9);  // the nine reproducers of issue 12
  for (const auto& file : files) {
    const auto artefact = out / (file.stem().string() + ".json");
    for (const std::string& command :
         {"validate " + Quote(file), "evaluate --data " + Quote(file) + " --json -",
          "fit --data " + Quote(file) + " --task cls --method TS --scope global --out " +
              Quote(artefact)}) {
      INFO(command);
      const auto r = RunCalib(command);
      INFO(r.output);
      CHECK(r.exit_status == 3);
      CHECK(r.output.find(file.string() + ": ") != std::string::npos);
      // In a fresh process libhdf5 faults on this one (a segfault in the
      // Release build, a sanitizer exit in the sanitizer build).
      if (file.filename() == "h5_84745ad773.h5") {
        const bool crashed = r.output.find("libhdf5 crashed (signal 11, SIGSEGV)") != std::string::npos;
        const bool sanitizer = r.output.find("libhdf5 failed (the reading process ended") != std::string::npos;
        CHECK((crashed || sanitizer));
      }
      if (file.filename() == "hang_globalheap.h5") {
        CHECK(r.output.find("libhdf5 hung while reading the file (no progress for 4 s") !=
              std::string::npos);
      }
    }
    CHECK_FALSE(std::filesystem::exists(artefact));
  }
}

// A looping libhdf5 read is a corrupt file however busy the machine: the
// reader of a machine under load gets little CPU but stays runnable
// (../shared/repro/hdf5/hang_937_load.h5 gave exit 1 under load before).
TEST_CASE("a libhdf5 loop gives exit 3 under competing busy loops too", "[hostile][cli][guard]") {
  const ScopedEnv stall(io::kPreflightStallVariable, "3");
  const std::string file = std::string(CALIB_HOSTILE_DIR) + "/hdf5/hang_937_load.h5";
  const test::CompetingLoops load;
  for (const std::string& command : {"validate " + Quote(file), "evaluate --data " + Quote(file)}) {
    INFO(command);
    const auto r = RunCalib(command);
    INFO(r.output);
    CHECK(r.exit_status == 3);
    CHECK(r.output.find("libhdf5 hung while reading the file (no progress for 3 s") != std::string::npos);
  }
}

TEST_CASE("a crash or hang inside libhdf5 is reported as a corrupt file", "[hostile][io]") {
  io::ReadOptions options;
  options.preflight_stall_seconds = 3;
  const std::string dir = std::string(CALIB_HOSTILE_DIR) + "/hdf5/";
  for (const char* name : {"h5_84745ad773.h5", "h5_eba52c9051.h5", "h5_fa55e1571a.h5",
                           "hang_globalheap.h5"}) {
    const std::string path = dir + name;
    INFO(path);
    try {
      io::ReadDetections(path, options);
      FAIL("accepted");
    } catch (const Error& e) {
      const std::string message = e.what();
      INFO(message);
      // Whether libhdf5 crashes or reports an error on these files depends on
      // its state (free lists) left by earlier reads in this process; the
      // CLI test below reads each in a fresh process.
      CHECK(e.code() == ErrorCode::kInvalidData);
      CHECK(message.rfind(path + ": ", 0) == 0);
    }
  }
  // The hang is reported as one, after the stall limit and not much later.
  const auto start = std::chrono::steady_clock::now();
  try {
    io::ReadDetections(dir + "hang_globalheap.h5", options);
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("hung while reading the file (no progress for 3 s") !=
          std::string::npos);
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  CHECK(seconds >= 3.0);
  CHECK(seconds < 15.0);
}

TEST_CASE("a file image in memory reads like the file, and is guarded too", "[hostile][io]") {
  const auto dir = test::TempDir("hostile_image");
  const auto path = dir / "small.h5";
  io::WriteDetections(path, test::SmallDetections(20));
  const auto bytes = Bytes(path);
  const Detections from_file = io::ReadDetections(path);
  const Detections from_image = io::ReadDetectionsImage(bytes.data(), bytes.size(), "image.h5");
  CHECK(from_image.class_names == from_file.class_names);
  CHECK((from_image.logit == from_file.logit).all());
  CHECK((from_image.label == from_file.label).all());
  CHECK((from_image.gt->isNaN() == from_file.gt->isNaN()).all());

  const auto crash = Bytes(std::string(CALIB_HOSTILE_DIR) + "/hdf5/h5_fa55e1571a.h5");
  try {
    io::ReadDetectionsImage(crash.data(), crash.size(), "crash-image.h5");
    FAIL("accepted");
  } catch (const Error& e) {
    CHECK(e.code() == ErrorCode::kInvalidData);
    // Whether libhdf5 crashes on this image or reports an error depends on
    // its state (free lists) left by earlier reads in this process.
    INFO(e.what());
    CHECK(std::string(e.what()).rfind("crash-image.h5: ", 0) == 0);
  }
  CHECK_THROWS_WITH(io::ReadDetectionsImage(bytes.data(), 0, "empty.h5"),
                    Catch::Contains("empty.h5: is empty"));
  CHECK_THROWS_WITH(io::ReadDetectionsImage(bytes.data(), 100, "cut.h5"),
                    Catch::Contains("cut.h5: cannot open as an HDF5 file image"));
}

TEST_CASE("a FIFO, a directory or a device is refused before it is opened", "[hostile][cli]") {
  const auto dir = test::TempDir("hostile_not_regular");
  const auto fifo = dir / "fifo.h5";
  REQUIRE(mkfifo(fifo.c_str(), 0600) == 0);
  // Opening a FIFO blocks until a writer comes: this must not wait.
  for (const auto& path : {fifo, dir, std::filesystem::path("/dev/zero")}) {
    const auto r = RunCalib("validate " + Quote(path));
    INFO(r.output);
    CHECK(r.exit_status == 3);
    CHECK(r.output.find(path.string() + ": is not a regular file") != std::string::npos);
  }
  const auto r = RunCalib("validate " + Quote(dir / "absent.h5"));
  CHECK(r.exit_status == 3);
  CHECK(r.output.find("absent.h5: cannot open (No such file or directory)") != std::string::npos);
}

TEST_CASE("a dataset declaring 2^40 rows is refused before allocation", "[hostile][io]") {
  const std::string path = std::string(CALIB_HOSTILE_DIR) + "/hdf5/rows_2p40_badalloc.h5";
  // 2^40 float32 rows: 4398046511104 bytes against a file of 147362 bytes.
  CHECK_THROWS_WITH(io::ReadDetections(path),
                    Catch::Contains(path + ": dataset '/detections/logit': declares 1099511627776 "
                                           "rows (4398046511104 bytes), more than the file's "
                                           "147362 bytes can hold"));
}

TEST_CASE("duplicate class names: the first repeat is named, quickly among 100,000",
          "[hostile][io]") {
  const auto dir = test::TempDir("hostile_names");
  Detections d = test::SmallDetections(6);
  // A pairwise scan finds the smallest index c whose name occurred before:
  // "b" at 3 (first at 1), not "a" at 4.
  d.class_names = {"a", "b", "c", "b", "a"};
  io::WriteDetections(dir / "five.h5", d);
  CHECK_THROWS_WITH(io::ReadDetections(dir / "five.h5"),
                    Catch::Contains("entries 1 and 3 are both 'b'; names must be distinct"));

  d.class_names.clear();
  for (int c = 0; c < 100000; ++c) d.class_names.push_back("class_" + std::to_string(c));
  d.class_names.back() = "class_77";
  io::WriteDetections(dir / "small.h5", test::SmallDetections(6));
  WriteWithClassNames(dir / "small.h5", dir / "many.h5", d.class_names);
  const auto start = std::chrono::steady_clock::now();
  CHECK_THROWS_WITH(io::ReadDetections(dir / "many.h5"),
                    Catch::Contains("entries 77 and 99999 are both 'class_77'"));
  // The quadratic scan took 13.7 s here; sorting takes well under one.
  CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < 5.0);
}

TEST_CASE("an empty class name is refused", "[hostile][io]") {
  const auto dir = test::TempDir("hostile_empty_name");
  Detections d = test::SmallDetections(6);
  d.class_names[1] = "";
  io::WriteDetections(dir / "empty_name.h5", d);
  CHECK_THROWS_WITH(io::ReadDetections(dir / "empty_name.h5"),
                    Catch::Contains("root attribute 'class_names': entry 1 is empty"));
}

TEST_CASE("read options and the stall variable are checked", "[hostile][io]") {
  io::ReadOptions options;
  std::string why;
  CHECK(options.IsValid(&why));
  options.preflight_stall_seconds = 0;
  CHECK_FALSE(options.IsValid(&why));
  CHECK(why.find("preflight_stall_seconds") != std::string::npos);
  const ScopedEnv bad(io::kPreflightStallVariable, "soon");
  CHECK_THROWS_WITH(io::DefaultPreflightStallSeconds(),
                    Catch::Contains("CALIB_HDF5_STALL_SECONDS='soon' is not a positive number"));
}
