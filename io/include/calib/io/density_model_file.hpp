// The density model file (HDF5, schema "calib.density_model", version 1):
// everything `calib density score` needs, versioned like an artefact.
//
// Root attributes: schema, schema_version, calib_version, estimator, seed
// (uint64), dims, class_names, quantile_levels [0.001, 0.999], input_path,
// input_sha256, input_rows. /settings: one attribute per setting (numbers,
// or strings for choices). /classes/<c> for c = 0, 1, ...: attributes
// samples, fallback ("" or "pooled"), log_prior, quantiles [lo, hi];
// /classes/<c>/notes: what the fit reported (jitter, iterations, ...);
// /classes/<c>/parameters: the estimator's arrays in float64 at full
// precision (none for a fallback class). /pooled, when a class fell back:
// quantiles, notes and parameters of the fit on every class's queries.
#pragma once

#include <filesystem>
#include <string>

#include "calib/density/model.hpp"

namespace calib::io {

inline constexpr const char* kDensityModelSchema = "calib.density_model";
inline constexpr int kDensityModelSchemaVersion = 1;

// Writes `model` atomically (temporary file, then rename).
void WriteDensityModel(const std::filesystem::path& path, const density::DensityModel& model);

// Reads and checks a model file in the guarded child. A file of another
// schema, a newer schema_version, an unknown estimator or setting, and
// inconsistent parameters give Error(kInvalidData) naming the file and the
// attribute or dataset.
density::DensityModel ReadDensityModel(const std::filesystem::path& path);

}  // namespace calib::io
