#include "calib/io/query_writer.hpp"

#include <H5Cpp.h>

#include "calib/error.hpp"
#include "hdf5_writer.hpp"

namespace calib::io {

void WriteFeaturesFile(const std::filesystem::path& path, const QueryArray& query, const std::vector<int>& label,
                       const std::vector<std::string>& class_names) {
  if (static_cast<size_t>(query.rows()) != label.size()) ThrowUsage(path.string() + ": one label per query row");
  detail::WriteHdf5Atomically(path, [&](H5::H5File& file) {
    detail::WriteStringAttribute(file, "class_names", class_names, false);
    H5::Group group = detail::CreateGroup(file, "features");
    detail::DatasetWriter w(group, WriteOptions{});
    w.Float32Rows("query", query.data(), query.rows(), query.cols());
    const Eigen::Map<const Eigen::ArrayXi> labels(label.data(), static_cast<Eigen::Index>(label.size()));
    w.Column("label", labels, H5::PredType::STD_I32LE, H5::PredType::NATIVE_INT);
  });
}

void WriteDetectionsWithQueries(const std::filesystem::path& path, const Detections& d, const QueryArray& query,
                                const WriteOptions& options) {
  if (query.rows() != d.size()) ThrowUsage(path.string() + ": one query row per detection");
  detail::WriteHdf5Atomically(path, [&](H5::H5File& file) {
    detail::WriteDetectionsInto(file, d, options);
    H5::Group group = file.openGroup("detections");
    detail::DatasetWriter(group, options).Float32Rows("query", query.data(), query.rows(), query.cols());
  });
}

}  // namespace calib::io
