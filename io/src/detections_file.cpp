#include "calib/io/detections_file.hpp"

#include <H5Cpp.h>
#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <sstream>
#include <vector>

#include "calib/error.hpp"
#include "calib/io/atomic_file.hpp"
#include "calib/io/sha256.hpp"
#include "deflate_filter.hpp"
#include "shuffle_filter.hpp"
#include "detections_schema.hpp"
#include "detections_wire.hpp"
#include "guarded_child.hpp"
#include "h5_strings.hpp"
#include "hdf5_writer.hpp"
#include "joined_parallel_for.hpp"
#include "row_checks.hpp"

namespace calib::io {
namespace {

constexpr const char* kGroup = "detections";

// Deflate cannot compress better than about 1032:1 (a 258-byte match in two
// bits), so no dataset written by h5py or HDF5 declares more bytes than this
// many times the size of the file that holds it.
constexpr double kMaxCompressionRatio = 1032;

// The box datasets in the order a reader checks them, and which are asked for.
constexpr int kBoxDatasets = 4;
std::array<bool, kBoxDatasets> AskedBoxes(const OptionalDatasets& want) {
  return {want.mean, want.var, want.gt, want.var_calibrated};
}

// Which of the datasets one reader (one guarded child) reads: the primary
// part reads the required and the one-column datasets, and each part the
// box datasets [boxes_from, boxes_to) of that order, as far as they are
// asked for. Every part checks the attributes and the shape of logit.
struct ReadPart {
  bool primary = true;
  int boxes_from = 0, boxes_to = kBoxDatasets;
};

// What one read needs besides the file: its name for messages, its size for
// the declared-size checks, the heartbeat of the guarded child, and its part.
struct ReadContext {
  std::string name;
  std::uintmax_t file_bytes = 0;
  const ReadOptions& options;
  const detail::Heartbeat& heartbeat;
  ReadPart part = {};
};

[[noreturn]] void Reject(const std::string& name, const Violation& v) {
  std::ostringstream msg;
  msg << name << ": ";
  static const std::vector<std::string> root_attributes = {
      "schema", "schema_version", "class_names", "split", "corruption", "severity"};
  if (std::find(root_attributes.begin(), root_attributes.end(), v.dataset) !=
      root_attributes.end()) {
    msg << "root attribute '" << v.dataset << "'";
  } else {
    msg << "dataset '/detections/" << v.dataset << "'";
  }
  if (v.row >= 0) msg << ", row " << v.row;
  msg << ": " << v.rule;
  ThrowInvalidData(msg.str());
}

[[noreturn]] void Reject(const std::string& name, std::string dataset, Eigen::Index row,
                         std::string rule) {
  Reject(name, Violation{std::move(dataset), row, std::move(rule)});
}

// a * b * c, or nullopt when it does not fit in 64 bits.
std::optional<std::uint64_t> CheckedProduct(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  std::uint64_t ab, abc;
  if (__builtin_mul_overflow(a, b, &ab) || __builtin_mul_overflow(ab, c, &abc)) return std::nullopt;
  return abc;
}

// --- attributes -------------------------------------------------------------

hsize_t ElementCount(const H5::DataSpace& space) {
  return static_cast<hsize_t>(space.getSimpleExtentNpoints());
}

std::vector<std::string> ReadStringAttribute(const H5::Attribute& attr, const ReadContext& ctx,
                                             const char* name) {
  const H5::DataType type = attr.getDataType();
  const hsize_t count = ElementCount(attr.getSpace());
  std::vector<std::string> out;
  if (type.getClass() != H5T_STRING || count == 0) return out;
  const H5::StrType file_type = attr.getStrType();
  // Attributes live uncompressed in object headers: each entry takes at
  // least its type's size (a variable-length one at least 8 bytes) there.
  const auto bytes = CheckedProduct(count, std::max<size_t>(8, file_type.getSize()), 1);
  if (!bytes || *bytes > ctx.file_bytes) {
    Reject(ctx.name, name, -1,
           "declares " + std::to_string(count) + " entries, more than the file's " +
               std::to_string(ctx.file_bytes) + " bytes can hold; the file is corrupt");
  }
  out = detail::ReadStringValues(attr, count);
  ctx.heartbeat();
  return out;
}

std::optional<std::string> OptionalString(const H5::H5File& file, const ReadContext& ctx,
                                          const char* name) {
  if (!file.attrExists(name)) return std::nullopt;
  const auto values = ReadStringAttribute(file.openAttribute(name), ctx, name);
  if (values.size() != 1) {
    Reject(ctx.name, name, -1, "must be a single string");
  }
  return values[0];
}

std::optional<std::int64_t> OptionalInteger(const H5::H5File& file, const ReadContext& ctx,
                                            const char* name) {
  if (!file.attrExists(name)) return std::nullopt;
  const H5::Attribute attr = file.openAttribute(name);
  if (attr.getTypeClass() != H5T_INTEGER || ElementCount(attr.getSpace()) != 1) {
    Reject(ctx.name, name, -1, "must be a single integer");
  }
  std::int64_t v = 0;
  attr.read(H5::PredType::NATIVE_INT64, &v);
  ctx.heartbeat();
  return v;
}

// The density model that scored /detections/density, where its attributes
// name one: both attributes or neither, a sha256 of 64 lowercase
// hexadecimal digits and an estimator's name.
std::optional<DensityModelRef> DensityModelOf(const H5::Group& group, const ReadContext& ctx) {
  if (!group.nameExists("density") || group.childObjType("density") != H5O_TYPE_DATASET) return std::nullopt;
  const H5::DataSet ds = group.openDataSet("density");
  const char* sha = kDensityModelShaAttribute;
  const char* estimator = kDensityModelEstimatorAttribute;
  const bool has_sha = ds.attrExists(sha), has_estimator = ds.attrExists(estimator);
  if (!has_sha && !has_estimator) return std::nullopt;
  if (has_sha != has_estimator) {
    Reject(ctx.name, "density", -1,
           std::string("has the attribute '") + (has_sha ? sha : estimator) + "' without '" +
               (has_sha ? estimator : sha) + "'; a scored density names its model by both (calib density score "
               "writes them)");
  }
  auto text = [&](const char* name) {
    const H5::Attribute attr = ds.openAttribute(name);
    const std::vector<std::string> v = ReadStringAttribute(attr, ctx, name);
    if (attr.getTypeClass() != H5T_STRING || v.size() != 1 || v[0].empty() || !IsValidUtf8(v[0])) {
      Reject(ctx.name, "density", -1, std::string("attribute '") + name + "' must be one non-empty UTF-8 string");
    }
    return v[0];
  };
  DensityModelRef m{text(sha), text(estimator)};
  bool hex = m.sha256.size() == 64;
  for (char c : m.sha256) hex = hex && ((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'));
  if (!hex) {
    Reject(ctx.name, "density", -1, std::string("attribute '") + sha +
                                        "' must be 64 lowercase hexadecimal digits (the model file's sha256)");
  }
  return m;
}

// --- datasets -----------------------------------------------------------------

struct DatasetShape {
  int rank = 0;
  hsize_t rows = 0, cols = 1;
};

DatasetShape ShapeOf(const H5::DataSet& ds) {
  const H5::DataSpace space = ds.getSpace();
  DatasetShape shape;
  shape.rank = space.getSimpleExtentNdims();
  hsize_t dims[2] = {0, 1};
  if (shape.rank == 1 || shape.rank == 2) space.getSimpleExtentDims(dims);
  shape.rows = dims[0];
  shape.cols = shape.rank == 2 ? dims[1] : 1;
  return shape;
}

// Refuses a dataset whose declared extent the file cannot hold, before
// anything is allocated for it (a corrupt header can declare 2^40 rows).
void CheckDeclaredSize(const H5::DataSet& ds, const DatasetShape& shape, const ReadContext& ctx,
                       const char* name) {
  const size_t element = std::max<size_t>(1, ds.getDataType().getSize());
  const auto bytes = CheckedProduct(shape.rows, shape.cols, element);
  const double limit = static_cast<double>(ctx.file_bytes) * kMaxCompressionRatio;
  const bool fits_index = shape.rows <= static_cast<hsize_t>(std::numeric_limits<Eigen::Index>::max() / 8);
  if (!bytes || static_cast<double>(*bytes) > limit || !fits_index) {
    std::ostringstream msg;
    msg << "declares " << shape.rows << " rows";
    if (bytes) msg << " (" << *bytes << " bytes)";
    msg << ", more than the file's " << ctx.file_bytes
        << " bytes can hold even compressed; the file is corrupt or truncated";
    Reject(ctx.name, name, -1, msg.str());
  }
}

// Reads rows [begin, begin + count) of a rank-1 or rank-2 dataset into `out`
// (row-major) converting to `mem_type`.
void ReadRows(const H5::DataSet& ds, const DatasetShape& shape, hsize_t begin, hsize_t count,
              const H5::DataType& mem_type, void* out) {
  H5::DataSpace file_space = ds.getSpace();
  hsize_t offset[2] = {begin, 0};
  hsize_t extent[2] = {count, shape.cols};
  file_space.selectHyperslab(H5S_SELECT_SET, extent, offset);
  H5::DataSpace mem_space(shape.rank, extent);
  ds.read(out, mem_type, mem_space, file_space);
}

class DatasetReader {
 public:
  DatasetReader(const H5::Group& group, const ReadContext& ctx, Eigen::Index rows,
                detail::WireWriter& out)
      : group_(group), ctx_(ctx), rows_(rows),
        chunk_(std::max<Eigen::Index>(1, ctx.options.chunk_rows)), out_(out) {}

  bool Has(const char* name) const { return group_.nameExists(name); }

  // Opens `name` and checks its shape ([N] or [N, 7]) and type class.
  H5::DataSet Open(const char* name, int cols, bool integer) const {
    if (group_.childObjType(name) != H5O_TYPE_DATASET) {
      Reject(ctx_.name, name, -1, "is not a dataset (a group or another object has that name)");
    }
    H5::DataSet ds = group_.openDataSet(name);
    const DatasetShape shape = ShapeOf(ds);
    const bool shape_ok = cols == 1 ? shape.rank == 1
                                    : (shape.rank == 2 && shape.cols == static_cast<hsize_t>(cols));
    if (!shape_ok || shape.rows != static_cast<hsize_t>(rows_)) {
      std::ostringstream msg;
      msg << "has shape " << DescribeShape(shape) << " but must be ["
          << rows_ << (cols == 1 ? "]" : ", 7]") << " (one row per detection, like logit)";
      Reject(ctx_.name, name, -1, msg.str());
    }
    CheckDeclaredSize(ds, shape, ctx_, name);
    const H5T_class_t cls = ds.getTypeClass();
    const bool type_ok = integer ? (cls == H5T_INTEGER || cls == H5T_ENUM)
                                 : (cls == H5T_FLOAT || cls == H5T_INTEGER);
    if (!type_ok) {
      Reject(ctx_.name, name, -1,
             integer ? "must hold integers" : "must hold floating-point numbers (float32 or float64)");
    }
    return ds;
  }

  // A float column: float32 (or narrower) datasets travel as float32 and
  // are widened exactly by the receiver; float64 and integer datasets are
  // converted to double by libhdf5, as before.
  void Floats(const char* name, detail::WireColumn column, int cols = 1) const {
    const H5::DataSet ds = Open(name, cols, false);
    const bool single = ds.getTypeClass() == H5T_FLOAT && ds.getDataType().getSize() <= 4;
    if (single) {
      Copy<float>(ds, column, cols, detail::WireType::kF32, H5::PredType::NATIVE_FLOAT);
    } else {
      Copy<double>(ds, column, cols, detail::WireType::kF64, H5::PredType::NATIVE_DOUBLE);
    }
  }

  void Boxes(const char* name, detail::WireColumn column) const { Floats(name, column, kBoxDims); }

  // Integers of any width (and h5py's boolean enum), chunk by chunk; each
  // value is checked by `check(row, value)` before it is narrowed to Out.
  template <typename Out, typename Check>
  void Integers(const char* name, detail::WireColumn column, detail::WireType type,
                Check check) const {
    const H5::DataSet ds = Open(name, 1, true);
    out_.BeginColumn(column, type, static_cast<std::uint64_t>(rows_), 1);
    std::vector<std::int64_t> buffer;
    std::vector<Out> narrow;
    const bool is_enum = ds.getTypeClass() == H5T_ENUM;
    std::vector<std::int8_t> small;
    ForEachChunk([&](hsize_t begin, hsize_t count) {
      buffer.resize(count);
      if (is_enum) {
        // HDF5 does not convert enums to integers; numpy's bool enum has a
        // one-byte integer base whose values are 0 and 1.
        hid_t native = H5Tget_native_type(ds.getDataType().getId(), H5T_DIR_ASCEND);
        const size_t size = H5Tget_size(native);
        if (size != 1) {
          H5Tclose(native);
          Reject(ctx_.name, name, -1, "is an enumeration wider than one byte; store integers");
        }
        small.resize(count);
        H5::DataType mem(native);
        ReadRows(ds, ShapeOf(ds), begin, count, mem, small.data());
        H5Tclose(native);
        for (hsize_t i = 0; i < count; ++i) buffer[i] = small[i];
      } else {
        ReadRows(ds, ShapeOf(ds), begin, count, H5::PredType::NATIVE_INT64, buffer.data());
      }
      narrow.resize(count);
      for (hsize_t i = 0; i < count; ++i) {
        check(static_cast<Eigen::Index>(begin + i), buffer[i]);
        narrow[i] = static_cast<Out>(buffer[i]);
      }
      out_.Values(begin, narrow.data(), count);
    });
  }

 private:
  static std::string DescribeShape(const DatasetShape& s) {
    std::ostringstream out;
    if (s.rank == 0) return "scalar";
    if (s.rank > 2) return "rank " + std::to_string(s.rank);
    out << "[" << s.rows;
    if (s.rank == 2) out << ", " << s.cols;
    out << "]";
    return out.str();
  }

  // Reads chunk by chunk as T and writes to the wire, transposing [N, 7]
  // datasets to column-major.
  template <typename T>
  void Copy(const H5::DataSet& ds, detail::WireColumn column, int cols, detail::WireType type,
            const H5::PredType& mem_type) const {
    const auto rows = static_cast<std::uint64_t>(rows_);
    out_.BeginColumn(column, type, rows, static_cast<std::uint64_t>(cols));
    const DatasetShape shape = ShapeOf(ds);
    std::vector<T> buffer, column_values;
    ForEachChunk([&](hsize_t begin, hsize_t count) {
      buffer.resize(count * static_cast<hsize_t>(cols));
      ReadRows(ds, shape, begin, count, mem_type, buffer.data());
      if (cols == 1) {
        out_.Values(begin, buffer.data(), count);
        return;
      }
      column_values.resize(count);
      for (int k = 0; k < cols; ++k) {
        for (hsize_t i = 0; i < count; ++i) column_values[i] = buffer[i * static_cast<hsize_t>(cols) + static_cast<hsize_t>(k)];
        out_.Values(static_cast<std::uint64_t>(k) * rows + begin, column_values.data(), count);
      }
    });
  }

  template <typename F>
  void ForEachChunk(F f) const {
    for (Eigen::Index begin = 0; begin < rows_; begin += chunk_) {
      f(static_cast<hsize_t>(begin),
        static_cast<hsize_t>(std::min<Eigen::Index>(chunk_, rows_ - begin)));
      ctx_.heartbeat();
    }
  }

  const H5::Group& group_;
  const ReadContext& ctx_;
  Eigen::Index rows_;
  Eigen::Index chunk_;
  detail::WireWriter& out_;
};

// Reads the file's attributes and the selected datasets into the wire
// encoding on `out`. The schema and attribute rules and the label and
// matched ranges are checked; the other row rules are not.
void ReadUnchecked(const H5::H5File& file, const ReadContext& ctx, detail::WireWriter& out) {
  const auto schema = OptionalString(file, ctx, "schema");
  if (!schema) Reject(ctx.name, "schema", -1, "is missing; set it to \"calib.detections\"");
  if (*schema != kDetectionsSchema) {
    Reject(ctx.name, "schema", -1, detail::OtherSchemaRule(*schema));
  }
  const auto version = OptionalInteger(file, ctx, "schema_version");
  if (!version) Reject(ctx.name, "schema_version", -1, "is missing; set it to 1");
  if (*version > kDetectionsSchemaVersion) {
    Reject(ctx.name, "schema_version", -1,
           "is " + std::to_string(*version) + ", newer than this calib reads (1); upgrade calib");
  }
  if (*version < 1) {
    Reject(ctx.name, "schema_version", -1, "is " + std::to_string(*version) + "; versions start at 1");
  }

  Detections d;
  if (!file.attrExists("class_names")) {
    Reject(ctx.name, "class_names", -1, "is missing; it must list the class names by index");
  }
  {
    const H5::Attribute attr = file.openAttribute("class_names");
    if (attr.getTypeClass() != H5T_STRING) {
      Reject(ctx.name, "class_names", -1, "must be an array of strings");
    }
    const int rank = attr.getSpace().getSimpleExtentNdims();
    if (rank > 1) {
      Reject(ctx.name, "class_names", -1,
             "has " + std::to_string(rank) + " dimensions; it must be a one-dimensional array of "
             "strings, one name per class index");
    }
    d.class_names = ReadStringAttribute(attr, ctx, "class_names");
  }
  if (const auto v = FindClassNamesViolation(d.class_names)) Reject(ctx.name, v->dataset, v->row, v->rule);
  d.split = OptionalString(file, ctx, "split").value_or("");
  d.corruption = OptionalString(file, ctx, "corruption").value_or("");
  for (auto [name, value] : {std::pair{"split", &d.split}, std::pair{"corruption", &d.corruption}}) {
    if (!IsValidUtf8(*value)) Reject(ctx.name, name, -1, "is not valid UTF-8 text");
  }
  d.severity = OptionalInteger(file, ctx, "severity");

  if (!file.nameExists(kGroup)) {
    ThrowInvalidData(ctx.name + ": the group /detections is missing; the datasets of "
                                     "DESIGN section 3 live in it");
  }
  const H5::Group group = file.openGroup(kGroup);
  for (const char* required : {"sample", "label", "logit", "matched", "center_dist"}) {
    if (!group.nameExists(required)) {
      Reject(ctx.name, required, -1, "is missing; it is required (DESIGN section 3)");
    }
  }
  // logit fixes N; every other dataset is checked against it.
  if (group.childObjType("logit") != H5O_TYPE_DATASET) {
    Reject(ctx.name, "logit", -1, "is not a dataset (a group or another object has that name)");
  }
  const H5::DataSet logit = group.openDataSet("logit");
  const DatasetShape logit_shape = ShapeOf(logit);
  if (logit_shape.rank != 1) Reject(ctx.name, "logit", -1, "must be one-dimensional, [N]");
  CheckDeclaredSize(logit, logit_shape, ctx, "logit");
  const auto n = static_cast<Eigen::Index>(logit_shape.rows);
  DatasetReader reader(group, ctx, n, out);
  if (ctx.options.datasets.density) d.density_model = DensityModelOf(group, ctx);
  out.Attributes(d);

  using detail::WireColumn;
  using detail::WireType;
  const ReadPart& part = ctx.part;
  const OptionalDatasets& want = ctx.options.datasets;
  auto optional = [&](bool wanted, const char* name, WireColumn column, int cols) {
    if (wanted && reader.Has(name)) reader.Floats(name, column, cols);
  };
  // The box datasets of this part, last in the order datasets are checked in.
  auto boxes = [&] {
    const std::array<bool, kBoxDatasets> asked = AskedBoxes(want);
    const char* names[kBoxDatasets] = {"mean", "var", "gt", "var_calibrated"};
    const WireColumn columns[kBoxDatasets] = {WireColumn::kMean, WireColumn::kVar, WireColumn::kGt,
                                              WireColumn::kVarCalibrated};
    for (int k = part.boxes_from; k < part.boxes_to; ++k) optional(asked[k], names[k], columns[k], kBoxDims);
    out.End();
  };
  if (!part.primary) {
    boxes();
    return;
  }
  const std::int64_t num_classes = static_cast<std::int64_t>(d.class_names.size());
  reader.Integers<std::int64_t>("sample", WireColumn::kSample, WireType::kI64,
                                [](Eigen::Index, std::int64_t) {});
  reader.Integers<int>("label", WireColumn::kLabel, WireType::kI32,
                       [&](Eigen::Index i, std::int64_t v) {
    if (v < 0 || v >= num_classes) {
      Reject(ctx.name, "label", i,
             "label " + std::to_string(v) + " is outside [0, " + std::to_string(num_classes) +
                 "), the range of class_names");
    }
  });
  reader.Floats("logit", WireColumn::kLogit);
  reader.Integers<std::uint8_t>("matched", WireColumn::kMatched, WireType::kU8,
                                [&](Eigen::Index i, std::int64_t v) {
    if (v != 0 && v != 1) {
      Reject(ctx.name, "matched", i, "matched is " + std::to_string(v) + "; it must be 0 or 1");
    }
  });
  reader.Floats("center_dist", WireColumn::kCenterDist);
  optional(want.ego_dist, "ego_dist", WireColumn::kEgoDist, 1);
  optional(want.density, "density", WireColumn::kDensity, 1);
  optional(want.z_dens, "z_dens", WireColumn::kZDens, 1);
  optional(want.score_calibrated, "score_calibrated", WireColumn::kScoreCalibrated, 1);
  boxes();
}

// Opens and reads into the memory file `result_fd`; every libhdf5 exception
// becomes invalid data.
template <typename Open>
void ReadToWire(const ReadContext& ctx, const Open& open, int result_fd) {
  H5::Exception::dontPrint();
  detail::UseLibdeflateForDeflate();
  detail::UseFastUnshuffle();
  try {
    const H5::H5File file = open();
    detail::WireWriter out(result_fd);
    ReadUnchecked(file, ctx, out);
  } catch (const H5::Exception& e) {
    ThrowInvalidData(ctx.name + ": HDF5 could not read the file (" + e.getDetailMsg() +
                     "); is it complete and a detections file?");
  }
}

// The shapes, then the row rules (in parallel blocks).
void CheckRows(const std::string& name, const Detections& d) {
  if (auto v = FindShapeViolation(d)) Reject(name, *v);
  if (auto v = detail::FirstRowViolation(d)) Reject(name, *v);
}

// The parts a guarded read is split into (ReadPart): with two or more box
// datasets asked for, a second child reads all but the first of them while
// the first child reads the rest, so that a read of boxes decompresses on
// two cores; otherwise one child reads everything. The order of the parts
// is the order a single reader checks the datasets in, so the first part
// that fails names the same dataset a single reader would have.
std::vector<ReadPart> PartsOf(const ReadOptions& options) {
  const std::array<bool, kBoxDatasets> asked = AskedBoxes(options.datasets);
  const int count = static_cast<int>(std::count(asked.begin(), asked.end(), true));
  if (count < 2) return {ReadPart{}};
  // The first box dataset asked for stays with the primary part.
  const int first = static_cast<int>(std::find(asked.begin(), asked.end(), true) - asked.begin());
  return {ReadPart{true, 0, first + 1}, ReadPart{false, first + 1, kBoxDatasets}};
}

// With Preflight::kGuardedChild the whole read runs in forked children,
// which hand the arrays back through memory files: libhdf5 never reads the
// file in the calib process, whatever it does to the children.
// `beside` (or empty) is work for this process while the children read.
template <typename Open>
Detections ReadGuarded(const std::string& name, std::uintmax_t file_bytes,
                       const ReadOptions& options, const Open& open,
                       const std::function<void()>& beside = {}) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(ErrorCode::kOther, name + ": read options: " + why);
  std::vector<detail::ChildResult> results;
  if (options.preflight == Preflight::kNone) {
    const detail::Heartbeat nothing = [] {};
    results.push_back(detail::MakeResultFile(name));
    ReadToWire(ReadContext{name, file_bytes, options, nothing}, open, results.back().fd());
    if (beside) beside();
  } else {
    detail::GuardedChildOptions guard;
    guard.stall_seconds = options.preflight_stall_seconds;
    guard.beside_child = beside;
    std::vector<detail::GuardedWork> works;
    for (const ReadPart& part : PartsOf(options)) {
      works.push_back([&, part](const detail::Heartbeat& heartbeat, int result_fd) {
        ReadToWire(ReadContext{name, file_bytes, options, heartbeat, part}, open, result_fd);
      });
    }
    results = detail::RunInGuardedChildren(name, guard, works);
  }
  // The row checks run once, here, on what was handed back, so that nothing
  // the children's memory held is trusted.
  std::vector<int> fds;
  for (const auto& r : results) fds.push_back(r.fd());
  Detections d = detail::ReadWire(fds, name, options.float32_boxes);
  results.clear();
  CheckRows(name, d);
  return d;
}

// --- writing ------------------------------------------------------------------

}  // namespace

bool ReadOptions::IsValid(std::string* why) const {
  if (chunk_rows < 1) {
    if (why) *why = "chunk_rows must be at least 1";
    return false;
  }
  if (!(preflight_stall_seconds > 0) || !std::isfinite(preflight_stall_seconds)) {
    if (why) *why = "preflight_stall_seconds must be a positive number of seconds";
    return false;
  }
  return true;
}

double DefaultPreflightStallSeconds() {
  const char* text = std::getenv(kPreflightStallVariable);
  if (!text || !*text) return 20;
  char* end = nullptr;
  const double seconds = std::strtod(text, &end);
  if (*end != '\0' || !(seconds > 0) || !std::isfinite(seconds)) {
    ThrowUsage(std::string(kPreflightStallVariable) + "='" + text +
               "' is not a positive number of seconds");
  }
  return seconds;
}

namespace {

Detections ReadDetectionsBeside(const std::filesystem::path& path, const ReadOptions& options,
                                const std::function<void()>& beside) {
  const std::string name = path.string();
  // A FIFO would block open() and a directory or device is never a
  // detections file: refuse them before libhdf5 sees them.
  struct stat info {};
  if (stat(name.c_str(), &info) != 0) {
    ThrowInvalidData(name + ": cannot open (" + std::strerror(errno) +
                     "); give the path of a detections file");
  }
  if (!S_ISREG(info.st_mode)) {
    ThrowInvalidData(name + ": is not a regular file (a directory, FIFO or device); give the path "
                            "of a detections file");
  }
  const auto file_bytes = static_cast<std::uintmax_t>(info.st_size);
  return ReadGuarded(name, file_bytes, options, [&name] {
    H5::H5File file;
    try {
      file.openFile(name, H5F_ACC_RDONLY);
    } catch (const H5::Exception&) {
      ThrowInvalidData(name + ": cannot open as an HDF5 file (is it a detections file written "
                              "with h5py or HDF5, and complete?)");
    }
    return file;
  }, beside);
}

}  // namespace

std::string detail::OtherSchemaRule(const std::string& schema) {
  return "is \"" + schema + "\", not \"calib.detections\": this is not a detections file";
}

bool detail::IsOtherSchemaRefusal(const Error& e, const std::string& name, const std::string& schema) {
  return e.code() == ErrorCode::kInvalidData &&
         std::string(e.what()) == name + ": root attribute 'schema': " + OtherSchemaRule(schema);
}

Detections ReadDetections(const std::filesystem::path& path, const ReadOptions& options) {
  return ReadDetectionsBeside(path, options, {});
}

HashedDetections ReadAndHashDetections(const std::filesystem::path& path,
                                       const ReadOptions& options) {
  HashedDetections out;
  out.detections = ReadDetectionsBeside(path, options, [&] { out.sha256 = Sha256OfFile(path); });
  return out;
}

Detections ReadDetectionsHashingBeside(const std::filesystem::path& path, const ReadOptions& options,
                                       std::unique_ptr<BackgroundSha256>* hash) {
  return ReadDetectionsBeside(path, options, [&] { *hash = std::make_unique<BackgroundSha256>(path); });
}

Detections ReadDetectionsImage(const void* image, size_t size, const std::string& name,
                               const ReadOptions& options) {
  if (size == 0) ThrowInvalidData(name + ": is empty; a detections file is an HDF5 file");
  return ReadGuarded(name, size, options, [&] {
    H5::FileAccPropList access;
    // The core driver reads the copy H5Pset_file_image keeps; nothing is
    // written back (no backing store).
    H5Pset_fapl_core(access.getId(), 1 << 16, false);
    H5Pset_file_image(access.getId(), const_cast<void*>(image), size);
    try {
      // The core driver refuses an image when a file of that name exists on
      // disk; nothing exists below /dev/null.
      return H5::H5File("/dev/null/calib-file-image", H5F_ACC_RDONLY,
                        H5::FileCreatPropList::DEFAULT, access);
    } catch (const H5::Exception&) {
      ThrowInvalidData(name + ": cannot open as an HDF5 file image (is it a detections file "
                              "written with h5py or HDF5, and complete?)");
    }
  });
}

void detail::WriteDetectionsInto(H5::H5File& file, const Detections& d, const WriteOptions& options) {
  detail::WriteStringAttribute(file, "schema", {kDetectionsSchema}, true);
  detail::WriteIntegerAttribute(file, "schema_version", kDetectionsSchemaVersion);
  detail::WriteStringAttribute(file, "class_names", d.class_names, false);
  if (!d.split.empty()) detail::WriteStringAttribute(file, "split", {d.split}, true);
  if (!d.corruption.empty()) detail::WriteStringAttribute(file, "corruption", {d.corruption}, true);
  if (d.severity) detail::WriteIntegerAttribute(file, "severity", *d.severity);

  H5::Group group = detail::CreateGroup(file, kGroup);
  detail::DatasetWriter w(group, options);
  w.Column("sample", d.sample, H5::PredType::STD_I64LE, H5::PredType::NATIVE_INT64);
  w.Column("label", d.label, H5::PredType::STD_I32LE, H5::PredType::NATIVE_INT);
  w.Floats("logit", d.logit);
  w.Column("matched", d.matched, H5::PredType::STD_U8LE, H5::PredType::NATIVE_UINT8);
  w.Floats("center_dist", d.center_dist);
  if (d.ego_dist) w.Floats("ego_dist", *d.ego_dist);
  if (d.density) w.Floats("density", *d.density);
  if (d.density && d.density_model) detail::WriteDensityModelAttributes(group, *d.density_model);
  if (d.z_dens) w.Floats("z_dens", *d.z_dens);
  if (d.mean) w.Matrix("mean", *d.mean);
  if (d.var) w.Matrix("var", *d.var);
  if (d.gt) w.Matrix("gt", *d.gt);
  if (d.score_calibrated) w.Floats("score_calibrated", *d.score_calibrated);
  if (d.var_calibrated) w.Matrix("var_calibrated", *d.var_calibrated);
  if (d.prediction_index) {
    w.Column("prediction_index", *d.prediction_index, H5::PredType::STD_I64LE, H5::PredType::NATIVE_INT64);
  }
}

void WriteDetections(const std::filesystem::path& path, const Detections& d,
                     const WriteOptions& options) {
  detail::WriteHdf5Atomically(path, [&](H5::H5File& file) { detail::WriteDetectionsInto(file, d, options); });
}

namespace {

// A byte copy of `source` at `out` (atomically) with datasets of /detections
// added or replaced by `add`, which runs in a guarded child: libhdf5 edits a
// copy of a file it may not survive (the source was only read so far), so a
// crash costs the child and leaves nothing at `out`.
void WriteCopyWith(const std::filesystem::path& source, const std::filesystem::path& out,
                   const std::string& activity, const std::string& what,
                   const std::function<void(H5::Group&, detail::DatasetWriter&)>& add) {
  H5::Exception::dontPrint();
  WriteAtomically(out, [&](const std::filesystem::path& tmp) {
    std::error_code ec;
    std::filesystem::copy_file(source, tmp, std::filesystem::copy_options::overwrite_existing, ec);
    if (ec) {
      throw Error(ErrorCode::kOther, out.string() + ": cannot copy " + source.string() + " (" +
                                         ec.message() + ")");
    }
    detail::GuardedChildOptions guard;
    guard.stall_seconds = ReadOptions{}.preflight_stall_seconds;
    guard.activity = activity;
    detail::RunInGuardedChild(source.string(), guard, [&](const detail::Heartbeat&, int) {
      try {
        H5::H5File file(tmp.string(), H5F_ACC_RDWR);
        H5::Group group = file.openGroup(kGroup);
        WriteOptions options;
        options.floats = FloatStorage::kFloat64;
        detail::DatasetWriter w(group, options);
        add(group, w);
        file.close();
      } catch (const H5::Exception& e) {
        throw Error(ErrorCode::kOther, out.string() + ": HDF5 could not add " + what + " (" +
                                           e.getDetailMsg() + ")");
      }
    });
  });
}

}  // namespace

void WriteCalibratedCopy(const std::filesystem::path& source, const std::filesystem::path& out,
                         const std::optional<Eigen::ArrayXd>& score,
                         const std::optional<BoxArray>& var) {
  WriteCopyWith(source, out, "adding the calibrated outputs to a copy of", "the calibrated outputs",
                [&](H5::Group& group, detail::DatasetWriter& w) {
                  if (score) {
                    if (group.nameExists("score_calibrated")) group.unlink("score_calibrated");
                    w.Floats("score_calibrated", *score);
                  }
                  if (var) {
                    if (group.nameExists("var_calibrated")) group.unlink("var_calibrated");
                    w.Matrix("var_calibrated", *var);
                  }
                });
}

void WriteDensityCopy(const std::filesystem::path& source, const std::filesystem::path& out,
                      const Eigen::ArrayXd& density, bool remove_z_dens,
                      const std::optional<DensityModelRef>& model) {
  WriteCopyWith(source, out, "adding the density to a copy of", "the density",
                [&](H5::Group& group, detail::DatasetWriter& w) {
                  if (group.nameExists("density")) group.unlink("density");
                  if (remove_z_dens && group.nameExists("z_dens")) group.unlink("z_dens");
                  w.Floats("density", density);
                  if (model) detail::WriteDensityModelAttributes(group, *model);
                });
}

void detail::WriteDensityModelAttributes(H5::Group& group, const DensityModelRef& model) {
  H5::DataSet density = group.openDataSet("density");
  WriteStringAttribute(density, kDensityModelShaAttribute, {model.sha256}, true);
  WriteStringAttribute(density, kDensityModelEstimatorAttribute, {model.estimator}, true);
}

}  // namespace calib::io
