// Strings out of an HDF5 attribute or dataset, variable-length (as h5py
// writes str) or fixed-length (NUL- or space-padded), for the raw readers.
#pragma once

#include <H5Cpp.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "calib/error.hpp"

namespace calib::io::detail {

inline void ReadRaw(const H5::Attribute& a, const H5::DataType& type, void* buffer) { a.read(type, buffer); }
inline void ReadRaw(const H5::DataSet& d, const H5::DataType& type, void* buffer) { d.read(buffer, type); }

// `object` is an H5::Attribute or H5::DataSet of strings. A count that the
// file cannot hold (more entries than `max_bytes` / 8) is refused before
// anything is allocated for it.
template <typename Object>
std::vector<std::string> ReadStrings(const Object& object,
                                     std::uintmax_t max_bytes = std::numeric_limits<std::uint32_t>::max()) {
  const H5::DataType type = object.getDataType();
  const auto count = static_cast<hsize_t>(object.getSpace().getSimpleExtentNpoints());
  std::vector<std::string> out;
  if (type.getClass() != H5T_STRING || count == 0) return out;
  const H5::StrType file_type = object.getStrType();
  if (count > max_bytes / 8 + 1) {
    throw Error(ErrorCode::kInvalidData, "declares " + std::to_string(count) +
                                             " strings, more than the file can hold; the file is corrupt");
  }
  if (file_type.isVariableStr()) {
    std::vector<char*> ptrs(count, nullptr);
    H5::StrType mem(H5::PredType::C_S1, H5T_VARIABLE);
    mem.setCset(file_type.getCset());
    ReadRaw(object, mem, ptrs.data());
    for (char* p : ptrs) out.emplace_back(p ? p : "");
    H5::DataSpace space = object.getSpace();
    H5Dvlen_reclaim(mem.getId(), space.getId(), H5P_DEFAULT, ptrs.data());
  } else {
    const size_t len = file_type.getSize();
    std::vector<char> buffer(count * len);
    ReadRaw(object, file_type, buffer.data());
    for (hsize_t i = 0; i < count; ++i) {
      std::string s(buffer.data() + i * len, len);
      s.erase(std::find(s.begin(), s.end(), '\0'), s.end());
      while (!s.empty() && s.back() == ' ') s.pop_back();
      out.push_back(s);
    }
  }
  return out;
}

}  // namespace calib::io::detail
