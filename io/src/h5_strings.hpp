// The strings of an HDF5 string attribute, variable-length (h5py's) or
// fixed-length (NUL-terminated or NUL/space padded): the one reader of both
// the detections reader and the guarded reader of other files.
#pragma once

#include <H5Cpp.h>

#include <algorithm>
#include <string>
#include <vector>

namespace calib::io::detail {

// `count` entries of the string attribute `attr` (its element count, which
// the caller has checked against the file's size).
inline std::vector<std::string> ReadStringValues(const H5::Attribute& attr, hsize_t count) {
  const H5::StrType file_type = attr.getStrType();
  std::vector<std::string> out;
  if (file_type.isVariableStr()) {
    std::vector<char*> ptrs(count, nullptr);
    H5::StrType mem(H5::PredType::C_S1, H5T_VARIABLE);
    mem.setCset(file_type.getCset());
    attr.read(mem, ptrs.data());
    for (char* p : ptrs) out.emplace_back(p ? p : "");
    H5::DataSpace space = attr.getSpace();
    H5Dvlen_reclaim(mem.getId(), space.getId(), H5P_DEFAULT, ptrs.data());
    return out;
  }
  const size_t len = file_type.getSize();
  std::vector<char> buffer(count * len);
  attr.read(file_type, buffer.data());
  for (hsize_t i = 0; i < count; ++i) {
    std::string s(buffer.data() + i * len, len);
    s.erase(std::find(s.begin(), s.end(), '\0'), s.end());
    while (!s.empty() && s.back() == ' ') s.pop_back();
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace calib::io::detail
