// Reads named datasets and attributes of any HDF5 file in the guarded child
// (guarded_child.hpp), for the files that are not detections files: query
// features, predictions' queries, density models. The child copies what was
// asked into a memory file; this process maps it and checks every offset, so
// that libhdf5 never reads the file here and nothing the child held is
// trusted beyond its bounds. Large arrays are not copied again: they stay in
// the mapping, which H5Contents keeps alive.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace calib::io::detail {

struct H5ReadRequest {
  // Datasets by full path ("/features/query"); an absent one is left out.
  std::vector<std::string> datasets;
  // Every dataset under these groups, at any depth, with the attributes of
  // the groups below them too.
  std::vector<std::string> groups;
  // Objects whose attributes are read ("/" for the root).
  std::vector<std::string> attribute_objects;
};

enum class H5ElementKind { kFloat32, kFloat64, kInt64, kUnsupported };

struct H5Array {
  std::vector<std::uint64_t> shape;  // empty for a scalar dataset
  H5ElementKind kind = H5ElementKind::kUnsupported;
  std::uint64_t count = 0;
  const void* data = nullptr;  // count elements of kind, row-major, in the mapping
  std::string type_text;       // for messages: "float32", "int16", "string", ...

  const float* f32() const { return static_cast<const float*>(data); }
  const double* f64() const { return static_cast<const double*>(data); }
  const std::int64_t* i64() const { return static_cast<const std::int64_t*>(data); }
  // Element i as a double (any numeric kind).
  double Number(std::uint64_t i) const;
};

struct H5Attribute {
  int rank = 0;  // 0 for a scalar
  bool is_string = false;
  bool is_integer = false;
  std::vector<std::string> strings;
  std::vector<double> numbers;       // every numeric attribute, widened
  std::vector<std::int64_t> integers;  // integer attributes
  std::vector<std::uint64_t> unsigned_integers;  // their bits as unsigned (a seed)
};

class H5Contents {
 public:
  const H5Array* Dataset(const std::string& path) const;
  const H5Attribute* Attribute(const std::string& object, const std::string& name) const;
  // Paths of the datasets read below `group` ("/classes/0/parameters"), sorted.
  std::vector<std::string> DatasetsUnder(const std::string& group) const;
  // Whether `path` names a group in the file (one asked about).
  bool HasGroup(const std::string& path) const;

  std::map<std::string, H5Array> arrays;
  std::map<std::string, std::map<std::string, H5Attribute>> attributes;  // object -> name -> value
  std::vector<std::string> groups;
  std::shared_ptr<const void> mapping;  // keeps the arrays' memory
};

// Reads `request` from `path` in the guarded child. `kind` names the file in
// messages ("a features file"). A path that is not a regular file, a file
// libhdf5 cannot open, and one it crashes or hangs on give Error(kInvalidData)
// naming the path; a dataset that declares more bytes than the file can hold
// too.
H5Contents ReadH5Guarded(const std::filesystem::path& path, const H5ReadRequest& request,
                         const std::string& kind);

}  // namespace calib::io::detail
