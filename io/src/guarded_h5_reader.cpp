#include "guarded_h5_reader.hpp"

#include <H5Cpp.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <limits>

#include "calib/error.hpp"
#include "calib/io/detections_file.hpp"
#include "deflate_filter.hpp"
#include "shuffle_filter.hpp"
#include "guarded_child.hpp"
#include "h5_strings.hpp"

namespace calib::io::detail {
namespace {

constexpr std::uint64_t kMagic = 0x35683262696c6163ULL;  // "calib2h5"
constexpr std::uint64_t kAlign = 64;
// Deflate's best ratio (detections_file.cpp): no dataset declares more bytes
// than this many times its file's size.
constexpr double kMaxCompressionRatio = 1032;
constexpr std::uint64_t kChunkBytes = 8 << 20;

enum Tag : std::uint8_t { kDatasetTag = 1, kAttributeTag = 2, kGroupTag = 3 };

// --- the child: libhdf5 into the memory file ---------------------------------

class IndexWriter {
 public:
  void U8(std::uint8_t v) { text_.push_back(static_cast<char>(v)); }
  void U64(std::uint64_t v) { text_.append(reinterpret_cast<const char*>(&v), sizeof v); }
  void Text(const std::string& s) {
    U64(s.size());
    text_ += s;
  }
  const std::string& text() const { return text_; }

 private:
  std::string text_;
};

class ChildWriter {
 public:
  ChildWriter(int fd, const std::string& name) : fd_(fd), name_(name) {}

  // Reserves `bytes` at an aligned offset and returns it.
  std::uint64_t Reserve(std::uint64_t bytes) {
    at_ = (at_ + kAlign - 1) / kAlign * kAlign;
    const std::uint64_t offset = at_;
    at_ += bytes;
    return offset;
  }
  void Put(const void* data, std::uint64_t bytes, std::uint64_t offset) {
    const char* p = static_cast<const char*>(data);
    while (bytes > 0) {
      const ssize_t n = pwrite(fd_, p, bytes, static_cast<off_t>(offset));
      if (n <= 0) {
        throw Error(ErrorCode::kOther, name_ + ": cannot write the guarded reader's memory file (" +
                                           std::strerror(errno) + ")");
      }
      p += n;
      bytes -= static_cast<std::uint64_t>(n);
      offset += static_cast<std::uint64_t>(n);
    }
  }
  void Finish(const IndexWriter& index) {
    const std::uint64_t offset = Reserve(index.text().size());
    Put(index.text().data(), index.text().size(), offset);
    const std::uint64_t footer[3] = {offset, index.text().size(), kMagic};
    Put(footer, sizeof footer, Reserve(sizeof footer));
  }

 private:
  int fd_;
  std::string name_;
  std::uint64_t at_ = 0;
};

struct ChildContext {
  std::string name;
  std::uintmax_t file_bytes;
  const Heartbeat& heartbeat;
  ChildWriter& out;
  IndexWriter& index;
};

std::string TypeText(const H5::DataType& type, H5T_class_t cls) {
  const size_t bits = type.getSize() * 8;
  switch (cls) {
    case H5T_FLOAT: return "float" + std::to_string(bits);
    case H5T_INTEGER: return "int" + std::to_string(bits);
    case H5T_STRING: return "string";
    case H5T_ENUM: return "enum";
    case H5T_COMPOUND: return "compound";
    default: return "another HDF5 type";
  }
}

bool Exists(const H5::H5File& file, const std::string& path) {
  if (path == "/") return true;
  std::string prefix;
  size_t from = 1;
  while (from <= path.size()) {
    const size_t slash = path.find('/', from);
    prefix = path.substr(0, slash == std::string::npos ? path.size() : slash);
    if (H5Lexists(file.getId(), prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (slash == std::string::npos) break;
    from = slash + 1;
  }
  return true;
}

H5O_type_t TypeOf(const H5::H5File& file, const std::string& path) {
  H5O_info_t info{};
  if (H5Oget_info_by_name(file.getId(), path.c_str(), &info, H5P_DEFAULT) < 0) return H5O_TYPE_UNKNOWN;
  return info.type;
}

void ReadDataset(const H5::H5File& file, const std::string& path, const ChildContext& ctx) {
  const H5::DataSet ds = file.openDataSet(path);
  const H5::DataSpace space = ds.getSpace();
  const int rank = space.getSimpleExtentNdims();
  std::vector<hsize_t> dims(static_cast<size_t>(std::max(rank, 0)));
  if (rank > 0) space.getSimpleExtentDims(dims.data());
  const H5::DataType type = ds.getDataType();
  const H5T_class_t cls = ds.getTypeClass();
  H5ElementKind kind = H5ElementKind::kUnsupported;
  if (cls == H5T_FLOAT) kind = type.getSize() <= 4 ? H5ElementKind::kFloat32 : H5ElementKind::kFloat64;
  if (cls == H5T_INTEGER) kind = H5ElementKind::kInt64;
  std::uint64_t count = 1;
  bool overflow = false;
  for (hsize_t d : dims) overflow = overflow || __builtin_mul_overflow(count, d, &count);
  const std::uint64_t element = kind == H5ElementKind::kFloat32 ? 4 : 8;
  const double declared = static_cast<double>(count) * static_cast<double>(std::max<size_t>(1, type.getSize()));
  if (overflow || declared > static_cast<double>(ctx.file_bytes) * kMaxCompressionRatio || rank > 8) {
    ThrowInvalidData(ctx.name + ": dataset '" + path + "' declares more values than the file's " +
                     std::to_string(ctx.file_bytes) + " bytes can hold; the file is corrupt or truncated");
  }
  std::uint64_t offset = 0;
  if (kind != H5ElementKind::kUnsupported && count > 0) {
    offset = ctx.out.Reserve(count * element);
    const H5::PredType& mem = kind == H5ElementKind::kFloat32   ? H5::PredType::NATIVE_FLOAT
                              : kind == H5ElementKind::kFloat64 ? H5::PredType::NATIVE_DOUBLE
                                                                : H5::PredType::NATIVE_INT64;
    if (rank == 0) {
      std::vector<char> one(element);
      ds.read(one.data(), mem);
      ctx.out.Put(one.data(), element, offset);
    } else {
      const std::uint64_t row_values = count / std::max<hsize_t>(1, dims[0]);
      const std::uint64_t rows_per_chunk = std::max<std::uint64_t>(1, kChunkBytes / std::max<std::uint64_t>(1, row_values * element));
      std::vector<char> buffer;
      for (hsize_t begin = 0; begin < dims[0]; begin += rows_per_chunk) {
        const hsize_t rows = std::min<hsize_t>(rows_per_chunk, dims[0] - begin);
        std::vector<hsize_t> start(dims.size(), 0), extent = dims;
        start[0] = begin;
        extent[0] = rows;
        H5::DataSpace file_space = ds.getSpace();
        file_space.selectHyperslab(H5S_SELECT_SET, extent.data(), start.data());
        H5::DataSpace mem_space(rank, extent.data());
        buffer.resize(rows * row_values * element);
        ds.read(buffer.data(), mem, mem_space, file_space);
        ctx.out.Put(buffer.data(), buffer.size(), offset + begin * row_values * element);
        ctx.heartbeat();
      }
    }
  }
  ctx.index.U8(kDatasetTag);
  ctx.index.Text(path);
  ctx.index.U8(static_cast<std::uint8_t>(kind));
  ctx.index.Text(TypeText(type, cls));
  ctx.index.U64(dims.size());
  for (hsize_t d : dims) ctx.index.U64(d);
  ctx.index.U64(kind == H5ElementKind::kUnsupported ? 0 : count);
  ctx.index.U64(offset);
}

void ReadAttributes(const H5::H5Object& object, const std::string& path, const ChildContext& ctx) {
  const int n = object.getNumAttrs();
  for (int k = 0; k < n; ++k) {
    const H5::Attribute attr = object.openAttribute(static_cast<unsigned>(k));
    const H5::DataType type = attr.getDataType();
    const H5T_class_t cls = attr.getTypeClass();
    const hsize_t count = static_cast<hsize_t>(attr.getSpace().getSimpleExtentNpoints());
    if (static_cast<double>(count) * 8 > static_cast<double>(ctx.file_bytes)) {
      ThrowInvalidData(ctx.name + ": attribute '" + attr.getName() + "' of '" + path +
                       "' declares more entries than the file can hold; the file is corrupt");
    }
    ctx.index.U8(kAttributeTag);
    ctx.index.Text(path);
    ctx.index.Text(attr.getName());
    ctx.index.U64(static_cast<std::uint64_t>(std::max(0, attr.getSpace().getSimpleExtentNdims())));
    if (cls == H5T_STRING) {
      const std::vector<std::string> values = ReadStringValues(attr, count);
      ctx.index.U8(1);
      ctx.index.U8(0);
      ctx.index.U64(values.size());
      for (const std::string& s : values) ctx.index.Text(s);
    } else if (cls == H5T_INTEGER || cls == H5T_FLOAT) {
      const bool integer = cls == H5T_INTEGER;
      std::vector<double> numbers(count);
      std::vector<std::uint64_t> bits(count, 0);
      if (count > 0) attr.read(H5::PredType::NATIVE_DOUBLE, numbers.data());
      if (integer && count > 0) {
        const bool is_unsigned = H5Tget_sign(type.getId()) == H5T_SGN_NONE;
        attr.read(is_unsigned ? H5::PredType::NATIVE_UINT64 : H5::PredType::NATIVE_INT64, bits.data());
      }
      ctx.index.U8(0);
      ctx.index.U8(integer ? 1 : 0);
      ctx.index.U64(count);
      for (hsize_t i = 0; i < count; ++i) {
        std::uint64_t as_bits;
        std::memcpy(&as_bits, &numbers[i], sizeof as_bits);
        ctx.index.U64(as_bits);
        ctx.index.U64(bits[i]);
      }
    } else {
      ctx.index.U8(2);  // a type calib does not read: present, no value
      ctx.index.U8(0);
      ctx.index.U64(0);
    }
    ctx.heartbeat();
  }
}

void ReadGroup(const H5::H5File& file, const std::string& path, const ChildContext& ctx, int depth) {
  if (depth > 16) ThrowInvalidData(ctx.name + ": groups nest deeper than 16 below '" + path + "'");
  ctx.index.U8(kGroupTag);
  ctx.index.Text(path);
  const H5::Group group = file.openGroup(path);
  ReadAttributes(group, path, ctx);
  const hsize_t n = group.getNumObjs();
  for (hsize_t k = 0; k < n; ++k) {
    const std::string child = (path == "/" ? "" : path) + "/" + group.getObjnameByIdx(k);
    const H5O_type_t t = TypeOf(file, child);
    if (t == H5O_TYPE_DATASET) {
      ReadDataset(file, child, ctx);
      ReadAttributes(file.openDataSet(child), child, ctx);
    } else if (t == H5O_TYPE_GROUP) {
      ReadGroup(file, child, ctx, depth + 1);
    }
  }
}

void ChildRead(const std::string& name, std::uintmax_t file_bytes, const H5ReadRequest& request,
               const std::string& kind, const Heartbeat& heartbeat, int fd) {
  H5::Exception::dontPrint();
  UseLibdeflateForDeflate();
  UseFastUnshuffle();
  H5::H5File file;
  try {
    file.openFile(name, H5F_ACC_RDONLY);
  } catch (const H5::Exception&) {
    ThrowInvalidData(name + ": cannot open as an HDF5 file (is it " + kind + ", complete?)");
  }
  ChildWriter out(fd, name);
  IndexWriter index;
  const ChildContext ctx{name, file_bytes, heartbeat, out, index};
  try {
    for (const std::string& path : request.datasets) {
      if (Exists(file, path) && TypeOf(file, path) == H5O_TYPE_DATASET) ReadDataset(file, path, ctx);
    }
    for (const std::string& path : request.groups) {
      if (Exists(file, path) && TypeOf(file, path) == H5O_TYPE_GROUP) ReadGroup(file, path, ctx, 0);
    }
    for (const std::string& path : request.attribute_objects) {
      if (!Exists(file, path)) continue;
      const H5O_type_t t = TypeOf(file, path);
      if (t == H5O_TYPE_GROUP) ReadAttributes(file.openGroup(path), path, ctx);
      if (t == H5O_TYPE_DATASET) ReadAttributes(file.openDataSet(path), path, ctx);
    }
  } catch (const H5::Exception& e) {
    ThrowInvalidData(name + ": HDF5 could not read the file (" + e.getDetailMsg() + "); is it " + kind +
                     ", complete?");
  }
  out.Finish(index);
}

// --- this process: the mapping, checked ---------------------------------------

class IndexReader {
 public:
  IndexReader(const char* data, std::uint64_t size, const std::string& name)
      : data_(data), size_(size), name_(name) {}
  bool AtEnd() const { return at_ >= size_; }
  std::uint8_t U8() {
    Need(1);
    return static_cast<std::uint8_t>(data_[at_++]);
  }
  std::uint64_t U64() {
    Need(8);
    std::uint64_t v;
    std::memcpy(&v, data_ + at_, 8);
    at_ += 8;
    return v;
  }
  std::string Text() {
    const std::uint64_t n = U64();
    Need(n);
    std::string s(data_ + at_, n);
    at_ += n;
    return s;
  }

 private:
  void Need(std::uint64_t n) const {
    if (n > size_ - std::min(at_, size_)) {
      throw Error(ErrorCode::kOther, name_ + ": the guarded reader's result is truncated");
    }
  }
  const char* data_;
  std::uint64_t size_;
  std::string name_;
  std::uint64_t at_ = 0;
};

H5Contents Parse(int fd, const std::string& name) {
  struct stat info {};
  if (fstat(fd, &info) != 0 || info.st_size < 24) {
    throw Error(ErrorCode::kOther, name + ": the guarded reader's result is missing");
  }
  const auto size = static_cast<std::uint64_t>(info.st_size);
  void* base = mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
  if (base == MAP_FAILED) {
    throw Error(ErrorCode::kOther, name + ": cannot map the guarded reader's result (" + std::strerror(errno) + ")");
  }
  H5Contents out;
  out.mapping = std::shared_ptr<const void>(base, [size](const void* p) { munmap(const_cast<void*>(p), size); });
  const char* bytes = static_cast<const char*>(base);
  std::uint64_t footer[3];
  std::memcpy(footer, bytes + size - sizeof footer, sizeof footer);
  if (footer[2] != kMagic || footer[0] > size || footer[1] > size - footer[0]) {
    throw Error(ErrorCode::kOther, name + ": the guarded reader's result is malformed");
  }
  IndexReader index(bytes + footer[0], footer[1], name);
  while (!index.AtEnd()) {
    const std::uint8_t tag = index.U8();
    if (tag == kGroupTag) {
      out.groups.push_back(index.Text());
    } else if (tag == kDatasetTag) {
      const std::string path = index.Text();
      H5Array a;
      a.kind = static_cast<H5ElementKind>(index.U8());
      a.type_text = index.Text();
      const std::uint64_t rank = index.U64();
      if (rank > 8) throw Error(ErrorCode::kOther, name + ": the guarded reader's result is malformed");
      for (std::uint64_t k = 0; k < rank; ++k) a.shape.push_back(index.U64());
      a.count = index.U64();
      const std::uint64_t offset = index.U64();
      const std::uint64_t element = a.kind == H5ElementKind::kFloat32 ? 4 : 8;
      if (a.count > 0) {
        if (offset > footer[0] || a.count > (footer[0] - offset) / element || offset % kAlign != 0) {
          throw Error(ErrorCode::kOther, name + ": the guarded reader's result is malformed");
        }
        a.data = bytes + offset;
      }
      out.arrays[path] = std::move(a);
    } else if (tag == kAttributeTag) {
      const std::string object = index.Text(), attr_name = index.Text();
      H5Attribute a;
      a.rank = static_cast<int>(std::min<std::uint64_t>(index.U64(), 32));
      const std::uint8_t kind = index.U8();
      a.is_string = kind == 1;
      a.is_integer = index.U8() == 1;
      const std::uint64_t count = index.U64();
      for (std::uint64_t i = 0; i < count; ++i) {
        if (a.is_string) {
          a.strings.push_back(index.Text());
          continue;
        }
        const std::uint64_t number_bits = index.U64(), integer_bits = index.U64();
        double number;
        std::memcpy(&number, &number_bits, sizeof number);
        a.numbers.push_back(number);
        a.unsigned_integers.push_back(integer_bits);
        a.integers.push_back(static_cast<std::int64_t>(integer_bits));
      }
      out.attributes[object][attr_name] = std::move(a);
    } else {
      throw Error(ErrorCode::kOther, name + ": the guarded reader's result is malformed");
    }
  }
  return out;
}

}  // namespace

double H5Array::Number(std::uint64_t i) const {
  switch (kind) {
    case H5ElementKind::kFloat32: return static_cast<double>(f32()[i]);
    case H5ElementKind::kFloat64: return f64()[i];
    case H5ElementKind::kInt64: return static_cast<double>(i64()[i]);
    default: return std::numeric_limits<double>::quiet_NaN();
  }
}

const H5Array* H5Contents::Dataset(const std::string& path) const {
  const auto it = arrays.find(path);
  return it == arrays.end() ? nullptr : &it->second;
}

const H5Attribute* H5Contents::Attribute(const std::string& object, const std::string& name) const {
  const auto o = attributes.find(object);
  if (o == attributes.end()) return nullptr;
  const auto a = o->second.find(name);
  return a == o->second.end() ? nullptr : &a->second;
}

std::vector<std::string> H5Contents::DatasetsUnder(const std::string& group) const {
  std::vector<std::string> out;
  const std::string prefix = group + "/";
  for (const auto& [path, array] : arrays) {
    if (path.compare(0, prefix.size(), prefix) == 0) out.push_back(path);
  }
  return out;
}

bool H5Contents::HasGroup(const std::string& path) const {
  return std::find(groups.begin(), groups.end(), path) != groups.end();
}

H5Contents ReadH5Guarded(const std::filesystem::path& path, const H5ReadRequest& request,
                         const std::string& kind) {
  const std::string name = path.string();
  struct stat info {};
  if (stat(name.c_str(), &info) != 0) {
    ThrowInvalidData(name + ": cannot open (" + std::strerror(errno) + "); give the path of " + kind);
  }
  if (!S_ISREG(info.st_mode)) {
    ThrowInvalidData(name + ": is not a regular file (a directory, FIFO or device); give the path of " + kind);
  }
  const auto file_bytes = static_cast<std::uintmax_t>(info.st_size);
  GuardedChildOptions guard;
  guard.stall_seconds = DefaultPreflightStallSeconds();
  if (request.datasets.empty() && request.groups.empty()) guard.heap_bytes = 0;
  ChildResult result = RunInGuardedChild(name, guard, [&](const Heartbeat& heartbeat, int fd) {
    ChildRead(name, file_bytes, request, kind, heartbeat, fd);
  });
  return Parse(result.fd(), name);
}

}  // namespace calib::io::detail
