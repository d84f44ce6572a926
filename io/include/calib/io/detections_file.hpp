// The detections file (HDF5, schema_version 1) of DESIGN section 3.
#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>

#include "calib/detections.hpp"
#include "calib/io/background_sha256.hpp"

namespace calib::io {

inline constexpr const char* kDetectionsSchema = "calib.detections";
inline constexpr int kDetectionsSchemaVersion = 1;
// The attributes of /detections/density that name the density model which
// scored it (Detections::density_model): its file's sha256 and estimator.
inline constexpr const char* kDensityModelShaAttribute = "model_sha256";
inline constexpr const char* kDensityModelEstimatorAttribute = "model_estimator";

// How a read protects the calib process from libhdf5. HDF5 1.10 trusts every
// byte of a file: a corrupt one can crash it (segmentation fault, heap
// overflow) or make it loop for ever. kGuardedChild reads the file in a
// forked child, which hands the arrays back through a memory file; the calib
// process then checks every row rule on what it received. The child costs a
// fork and one copy of the arrays; see docs/robustness.md for figures.
enum class Preflight {
  kGuardedChild,
  // No child: for trusted files, and for the fuzzer, which must see
  // libhdf5's faults to find them.
  kNone,
};

// The environment variable that sets ReadOptions::preflight_stall_seconds'
// default (a positive number of seconds).
inline constexpr const char* kPreflightStallVariable = "CALIB_HDF5_STALL_SECONDS";

// The default stall limit: $CALIB_HDF5_STALL_SECONDS when set, else 20 s.
// Throws a usage Error when the variable is set to something else than a
// positive number.
double DefaultPreflightStallSeconds();

// Which optional datasets of /detections a read fills (a dataset the file
// lacks stays std::nullopt either way). A command reads only what it uses:
// what is not read is neither held in memory nor checked. The five required
// datasets are always read and checked.
struct OptionalDatasets {
  bool ego_dist = true, density = true, z_dens = true, score_calibrated = true;
  bool mean = true, var = true, gt = true, var_calibrated = true;

  static OptionalDatasets None() {
    return {false, false, false, false, false, false, false, false};
  }
};

struct ReadOptions {
  // Rows read per HDF5 hyperslab: bounds the conversion buffer, so a file
  // needs one copy in memory, not two.
  Eigen::Index chunk_rows = 1 << 16;
  Preflight preflight = Preflight::kGuardedChild;
  // The guarded child is stopped, and the file refused as corrupt, when it
  // has made no progress (read no chunk, no attribute) for this long.
  double preflight_stall_seconds = DefaultPreflightStallSeconds();
  OptionalDatasets datasets;
  // Keep float32 mean, var and gt as float32, in Detections::f32 (half the
  // memory), rather than widened in mean, var and gt. Only for callers that
  // read Detections::f32 (MakeEvaluationInput does); float64 datasets are
  // read into mean, var and gt either way.
  bool float32_boxes = false;

  bool IsValid(std::string* why) const;
};

// Reads and validates a detections file. Every rejection is an Error with
// ErrorCode::kInvalidData whose message names the file, the dataset, the row
// and the rule broken; so is a path that is not a regular file, a dataset
// that declares more rows than the file can hold, and a file libhdf5 crashes
// or hangs on (with the default preflight).
Detections ReadDetections(const std::filesystem::path& path, const ReadOptions& options = {});

// ReadDetections and the file's SHA-256 (Sha256OfFile's digest). With the
// default preflight the hash is computed in a second thread while the
// guarded child reads, which hides its time behind the read's; otherwise
// after the read. A read failure is reported before a hash failure.
struct HashedDetections {
  Detections detections;
  std::string sha256;
};
HashedDetections ReadAndHashDetections(const std::filesystem::path& path,
                                       const ReadOptions& options = {});

// ReadDetections with the file's SHA-256 started beside the guarded child
// (after its fork) and left running past the read: `*hash` owns it, and its
// Get() gives the digest.
Detections ReadDetectionsHashingBeside(const std::filesystem::path& path, const ReadOptions& options,
                                       std::unique_ptr<BackgroundSha256>* hash);

// The same for a file held in memory (an HDF5 file image of `size` bytes);
// `name` stands for the file in messages.
Detections ReadDetectionsImage(const void* image, size_t size, const std::string& name,
                               const ReadOptions& options = {});

enum class FloatStorage { kFloat32, kFloat64 };

struct WriteOptions {
  // Detector caches are float32; float64 keeps calibrated outputs exact.
  FloatStorage floats = FloatStorage::kFloat64;
  // gzip level for the chunked datasets (0 = none). Level 4 halves typical
  // caches at a small cost in write time.
  int deflate_level = 4;
  Eigen::Index chunk_rows = 1 << 16;
};

// Writes `d` atomically (temporary file, then rename).
void WriteDetections(const std::filesystem::path& path, const Detections& d,
                     const WriteOptions& options = {});

// Writes `out` as a byte copy of `source` with /detections/score_calibrated
// and/or /detections/var_calibrated (float64) added or replaced, atomically.
// Every other dataset and attribute of the source is kept as it was.
void WriteCalibratedCopy(const std::filesystem::path& source, const std::filesystem::path& out,
                         const std::optional<Eigen::ArrayXd>& score,
                         const std::optional<BoxArray>& var);

// The same with /detections/density (float64, section 13's normalised query
// density) added or replaced: what `calib density score` writes, with the
// attributes that name `model` where given. With `remove_z_dens`,
// /detections/z_dens is removed (it takes precedence over density in every
// density-aware fit, so it would be stale).
void WriteDensityCopy(const std::filesystem::path& source, const std::filesystem::path& out,
                      const Eigen::ArrayXd& density, bool remove_z_dens,
                      const std::optional<DensityModelRef>& model = std::nullopt);

}  // namespace calib::io
