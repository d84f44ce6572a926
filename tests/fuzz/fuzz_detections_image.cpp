// libFuzzer harness: the HDF5 detections reader on in-memory file images.
// The guarded child is off (Preflight::kNone): the fuzzer must see libhdf5's
// own faults to find them. Each one it finds goes to tests/hostile/hdf5/,
// where test_hostile_files.cpp checks that the CLI, whose reads are guarded,
// ends it in exit 3.
#include <cstddef>
#include <cstdint>

#include "calib/error.hpp"
#include "calib/io/detections_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  calib::io::ReadOptions options;
  options.preflight = calib::io::Preflight::kNone;
  options.chunk_rows = 64;  // several chunks even in small seeds
  try {
    calib::io::ReadDetectionsImage(data, size, "fuzz.h5", options);
  } catch (const calib::Error& e) {
    // Only invalid data is an acceptable rejection of a file.
    if (e.code() != calib::ErrorCode::kInvalidData) __builtin_trap();
  }
  return 0;
}
