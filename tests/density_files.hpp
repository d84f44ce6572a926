// HDF5 files for the density tests: features files and detections files
// with queries, written with libhdf5 directly (so that every shape and type
// the readers must refuse can be made).
#pragma once

#include <H5Cpp.h>

#include <filesystem>
#include <string>
#include <vector>

#include "calib/density/features.hpp"
#include "calib/io/detections_file.hpp"
#include "support.hpp"

namespace calib::test {

inline void WriteMatrix(H5::H5File& f, const std::string& path, const density::RowMatrixXf& m) {
  const hsize_t dims[2] = {static_cast<hsize_t>(m.rows()), static_cast<hsize_t>(m.cols())};
  H5::DataSet ds = f.createDataSet(path, H5::PredType::IEEE_F32LE, H5::DataSpace(2, dims));
  if (m.size() > 0) ds.write(m.data(), H5::PredType::NATIVE_FLOAT);
}

template <typename T>
void WriteVector(H5::H5File& f, const std::string& path, const std::vector<T>& v,
                 const H5::PredType& file_type, const H5::PredType& mem_type) {
  const hsize_t dims[1] = {v.size()};
  H5::DataSet ds = f.createDataSet(path, file_type, H5::DataSpace(1, dims));
  if (!v.empty()) ds.write(v.data(), mem_type);
}

inline void WriteNames(H5::H5File& f, const std::vector<std::string>& names) {
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  std::vector<const char*> ptrs;
  for (const auto& n : names) ptrs.push_back(n.c_str());
  const hsize_t dims[1] = {names.size()};
  f.createAttribute("class_names", type, H5::DataSpace(1, dims)).write(type, ptrs.data());
}

// /features/query and /features/label, with class_names when given.
inline void WriteFeatures(const std::filesystem::path& path, const density::RowMatrixXf& q,
                          const std::vector<int>& labels, const std::vector<std::string>& names = {}) {
  H5::H5File f(path.string(), H5F_ACC_TRUNC);
  f.createGroup("features");
  WriteMatrix(f, "/features/query", q);
  WriteVector(f, "/features/label", labels, H5::PredType::STD_I32LE, H5::PredType::NATIVE_INT);
  if (!names.empty()) WriteNames(f, names);
}

// Adds a dataset to the /detections group of an existing file.
inline void AddQueries(const std::filesystem::path& path, const density::RowMatrixXf& q) {
  H5::H5File f(path.string(), H5F_ACC_RDWR);
  WriteMatrix(f, "/detections/query", q);
}

inline void AddPredictionIndex(const std::filesystem::path& path, const std::vector<std::int64_t>& index) {
  H5::H5File f(path.string(), H5F_ACC_RDWR);
  WriteVector(f, "/detections/prediction_index", index, H5::PredType::STD_I64LE, H5::PredType::NATIVE_INT64);
}

}  // namespace calib::test
