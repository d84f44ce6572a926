// Writing HDF5 the way every calib output does it: UTF-8 variable-length
// strings, no modification times (the same data give the same bytes),
// chunked datasets with shuffle + deflate. Shared by the detections file,
// its ground truth (calib match) and the predictions file (calib synth).
#pragma once

#include <H5Cpp.h>

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "calib/io/detections_file.hpp"

namespace calib::io::detail {

void WriteStringAttribute(H5::H5Object& target, const char* name,
                          const std::vector<std::string>& values, bool scalar);
void WriteIntegerAttribute(H5::H5Object& target, const char* name, std::int64_t value);

// A group without modification times.
H5::Group CreateGroup(H5::H5Location& parent, const char* name);

// Creates `path` through a temporary file (atomic_file.hpp) and hands it to
// `write`; libhdf5's exceptions become an Error naming `path`.
void WriteHdf5Atomically(const std::filesystem::path& path, const std::function<void(H5::H5File&)>& write);

// The section-3 attributes and /detections of `d` (detections_file.cpp).
void WriteDetectionsInto(H5::H5File& file, const Detections& d, const WriteOptions& options);

// The attributes of `group`'s dataset `density` that name the model which
// scored it (kDensityModelShaAttribute, kDensityModelEstimatorAttribute).
void WriteDensityModelAttributes(H5::Group& group, const DensityModelRef& model);

class DatasetWriter {
 public:
  DatasetWriter(H5::Group& group, const WriteOptions& options) : group_(group), options_(options) {}

  // Each dataset is written with its own length: the writer stores what it
  // is given, so that the readers' shape checks can be exercised.
  template <typename Array>
  void Column(const char* name, const Array& values, const H5::PredType& file_type,
              const H5::PredType& mem_type) {
    const Eigen::Index rows = values.size();
    H5::DataSet ds = Create(name, rows, 1, file_type);
    if (rows > 0) {
      hsize_t dims[1] = {static_cast<hsize_t>(rows)};
      H5::DataSpace space(1, dims);
      ds.write(values.data(), mem_type, space, space);
    }
  }

  // Doubles in the options' float storage.
  void Floats(const char* name, const Eigen::ArrayXd& values);
  // A column-major [N, K] array of doubles (boxes, velocities), stored [N, K]
  // in the options' float storage, a block of chunk_rows rows at a time.
  template <typename Derived>
  void Matrix(const char* name, const Eigen::ArrayBase<Derived>& m) {
    const Eigen::Index rows = m.rows(), cols = m.cols();
    H5::DataSet ds = Create(name, rows, cols, FloatType());
    std::vector<double> buffer;
    for (Eigen::Index begin = 0; begin < rows; begin += options_.chunk_rows) {
      const Eigen::Index count = std::min(options_.chunk_rows, rows - begin);
      buffer.resize(static_cast<size_t>(count * cols));
      for (Eigen::Index i = 0; i < count; ++i)
        for (Eigen::Index k = 0; k < cols; ++k)
          buffer[static_cast<size_t>(i * cols + k)] = static_cast<double>(m(begin + i, k));
      WriteRows(ds, begin, count, cols, buffer.data());
    }
  }
  // A row-major [N, D] float32 array (query features), stored as float32.
  void Float32Rows(const char* name, const float* data, Eigen::Index rows, Eigen::Index cols);
  // Variable-length UTF-8 strings, [N].
  void Strings(const char* name, const std::vector<std::string>& values);

 private:
  const H5::PredType& FloatType() const;
  static void WriteRows(H5::DataSet& ds, Eigen::Index begin, Eigen::Index count, Eigen::Index cols,
                        const double* data);
  H5::DataSet Create(const char* name, Eigen::Index rows, Eigen::Index cols, const H5::DataType& type);

  H5::Group& group_;
  const WriteOptions options_;  // a copy: callers pass temporaries (WriteOptions{})
};

}  // namespace calib::io::detail
