#include "hdf5_writer.hpp"

#include "calib/error.hpp"
#include "calib/io/atomic_file.hpp"

namespace calib::io::detail {

void WriteStringAttribute(H5::H5Object& target, const char* name,
                          const std::vector<std::string>& values, bool scalar) {
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  type.setCset(H5T_CSET_UTF8);
  std::vector<const char*> ptrs;
  for (const auto& v : values) ptrs.push_back(v.c_str());
  const hsize_t dims[1] = {values.size()};
  H5::DataSpace space = scalar ? H5::DataSpace(H5S_SCALAR) : H5::DataSpace(1, dims);
  H5::Attribute attr = target.createAttribute(name, type, space);
  attr.write(type, ptrs.data());
}

void WriteIntegerAttribute(H5::H5Object& target, const char* name, std::int64_t value) {
  H5::Attribute attr =
      target.createAttribute(name, H5::PredType::STD_I64LE, H5::DataSpace(H5S_SCALAR));
  attr.write(H5::PredType::NATIVE_INT64, &value);
}

void WriteHdf5Atomically(const std::filesystem::path& path, const std::function<void(H5::H5File&)>& write) {
  H5::Exception::dontPrint();
  WriteAtomically(path, [&](const std::filesystem::path& tmp) {
    try {
      H5::H5File file(tmp.string(), H5F_ACC_TRUNC);
      write(file);
      file.close();
    } catch (const H5::Exception& e) {
      throw Error(ErrorCode::kOther, path.string() + ": HDF5 could not write the file (" + e.getDetailMsg() +
                                         "); is the folder writable?");
    }
  });
}

H5::Group CreateGroup(H5::H5Location& parent, const char* name) {
  hid_t group_props = H5Pcreate(H5P_GROUP_CREATE);
  H5Pset_obj_track_times(group_props, false);
  const hid_t group_id = H5Gcreate2(parent.getId(), name, H5P_DEFAULT, group_props, H5P_DEFAULT);
  H5Pclose(group_props);
  if (group_id < 0) throw H5::GroupIException("CreateGroup", std::string("cannot create ") + name);
  H5::Group group(group_id);
  H5Gclose(group_id);
  return group;
}

void DatasetWriter::Floats(const char* name, const Eigen::ArrayXd& values) {
  Column(name, values, FloatType(), H5::PredType::NATIVE_DOUBLE);
}

void DatasetWriter::WriteRows(H5::DataSet& ds, Eigen::Index begin, Eigen::Index count, Eigen::Index cols,
                              const double* data) {
  hsize_t offset[2] = {static_cast<hsize_t>(begin), 0};
  hsize_t extent[2] = {static_cast<hsize_t>(count), static_cast<hsize_t>(cols)};
  H5::DataSpace file_space = ds.getSpace();
  file_space.selectHyperslab(H5S_SELECT_SET, extent, offset);
  H5::DataSpace mem_space(2, extent);
  ds.write(data, H5::PredType::NATIVE_DOUBLE, mem_space, file_space);
}

void DatasetWriter::Float32Rows(const char* name, const float* data, Eigen::Index rows, Eigen::Index cols) {
  H5::DataSet ds = Create(name, rows, cols, H5::PredType::IEEE_F32LE);
  if (rows == 0 || cols == 0) return;
  hsize_t dims[2] = {static_cast<hsize_t>(rows), static_cast<hsize_t>(cols)};
  H5::DataSpace space(2, dims);
  ds.write(data, H5::PredType::NATIVE_FLOAT, space, space);
}

void DatasetWriter::Strings(const char* name, const std::vector<std::string>& values) {
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  type.setCset(H5T_CSET_UTF8);
  std::vector<const char*> ptrs;
  for (const auto& v : values) ptrs.push_back(v.c_str());
  const hsize_t dims[1] = {values.size()};
  H5::DataSpace space(1, dims);
  H5::DSetCreatPropList props;
  H5Pset_obj_track_times(props.getId(), false);
  H5::DataSet ds = group_.createDataSet(name, type, space, props);
  if (!values.empty()) ds.write(ptrs.data(), type);
}

const H5::PredType& DatasetWriter::FloatType() const {
  return options_.floats == FloatStorage::kFloat32 ? H5::PredType::IEEE_F32LE : H5::PredType::IEEE_F64LE;
}

H5::DataSet DatasetWriter::Create(const char* name, Eigen::Index rows, Eigen::Index cols,
                                  const H5::DataType& type) {
  hsize_t dims[2] = {static_cast<hsize_t>(rows), static_cast<hsize_t>(cols)};
  const int rank = cols == 1 ? 1 : 2;
  H5::DataSpace space(rank, dims);
  H5::DSetCreatPropList props;
  // No modification times in object headers: the same data gives the same bytes.
  H5Pset_obj_track_times(props.getId(), false);
  if (rows > 0 && cols > 0) {
    hsize_t chunk[2] = {static_cast<hsize_t>(std::min<Eigen::Index>(rows, options_.chunk_rows)),
                        static_cast<hsize_t>(cols)};
    props.setChunk(rank, chunk);
    if (options_.deflate_level > 0) {
      props.setShuffle();
      props.setDeflate(options_.deflate_level);
    }
  }
  return group_.createDataSet(name, type, space, props);
}

}  // namespace calib::io::detail
