#include "calib/io/predictions_file.hpp"

#include <H5Cpp.h>
#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <functional>
#include <cstring>
#include <limits>
#include <map>
#include <set>

#include "array_bundle.hpp"
#include "calib/error.hpp"
#include "calib/math.hpp"
#include "deflate_filter.hpp"
#include "shuffle_filter.hpp"
#include "guarded_child.hpp"
#include "hdf5_strings.hpp"

namespace calib::io {
namespace {

using detail::BundleType;

// Deflate cannot compress better than about 1032:1, so no dataset declares
// more bytes than this many times the file's size (detections_file.cpp).
constexpr double kMaxCompressionRatio = 1032;

struct Source {
  std::string name;
  std::uintmax_t file_bytes = 0;
  const RawReadOptions& columns;  // which optional prediction columns are read
  Eigen::Index chunk_rows = 1 << 16;
  const detail::Heartbeat& heartbeat;
  detail::BundleWriter& out;
};

[[noreturn]] void RejectDataset(const std::string& file, const std::string& dataset, Eigen::Index row,
                                const std::string& rule) {
  std::string msg = file + ": dataset '/" + dataset + "'";
  if (row >= 0) msg += ", row " + std::to_string(row);
  ThrowInvalidData(msg + ": " + rule);
}

[[noreturn]] void RejectAttribute(const std::string& file, const std::string& attribute, const std::string& rule) {
  ThrowInvalidData(file + ": root attribute '" + attribute + "': " + rule);
}

// kInt32: integers that must fit 32 bits (labels, attributes, point counts),
// narrowed here; kFloat: doubles, [N, K] arrays sent column by column.
enum class Kind { kInteger, kInt32, kFloat, kFloat32 };

// One dataset of `group` into the bundle as `key`: rank 1 when cols == 1,
// else [rows, cols] (cols 0: any width); rows -1: any length. Integers
// travel as int64, floats as double (kFloat32: as float32).
// Returns the rows read.
Eigen::Index ReadDataset(const H5::Group& group, const std::string& group_name, const char* name,
                         Eigen::Index rows, Eigen::Index cols, Kind kind, const Source& src,
                         const std::string& key) {
  const std::string dataset = group_name + "/" + name;
  if (group.childObjType(name) != H5O_TYPE_DATASET) {
    RejectDataset(src.name, dataset, -1, "is not a dataset (a group or another object has that name)");
  }
  const H5::DataSet ds = group.openDataSet(name);
  const H5::DataSpace space = ds.getSpace();
  const int rank = space.getSimpleExtentNdims();
  hsize_t dims[2] = {0, 1};
  if (rank == 1 || rank == 2) space.getSimpleExtentDims(dims);
  const bool rank_ok = cols == 1 ? rank == 1 : rank == 2 && (cols == 0 || dims[1] == static_cast<hsize_t>(cols));
  if (!rank_ok || (rows >= 0 && dims[0] != static_cast<hsize_t>(rows))) {
    std::string want = "[" + (rows >= 0 ? std::to_string(rows) : std::string("N"));
    if (cols != 1) want += ", " + (cols > 0 ? std::to_string(cols) : std::string("D"));
    want += "]";
    std::string have = rank == 1 ? "[" + std::to_string(dims[0]) + "]"
                       : rank == 2 ? "[" + std::to_string(dims[0]) + ", " + std::to_string(dims[1]) + "]"
                                   : "rank " + std::to_string(rank);
    RejectDataset(src.name, dataset, -1, "has shape " + have + " but must be " + want + " (DESIGN section 11)");
  }
  const H5T_class_t cls = ds.getTypeClass();
  const bool integer = kind == Kind::kInteger || kind == Kind::kInt32;
  const bool type_ok = integer ? cls == H5T_INTEGER : (cls == H5T_FLOAT || cls == H5T_INTEGER);
  if (!type_ok) RejectDataset(src.name, dataset, -1, integer ? "must hold integers" : "must hold numbers");
  const std::uint64_t n = dims[0], width = rank == 2 ? dims[1] : 1;
  const double declared = static_cast<double>(n) * static_cast<double>(width) *
                          static_cast<double>(std::max<size_t>(1, ds.getDataType().getSize()));
  if (declared > static_cast<double>(src.file_bytes) * kMaxCompressionRatio ||
      n > static_cast<std::uint64_t>(std::numeric_limits<std::int32_t>::max())) {
    RejectDataset(src.name, dataset, -1,
                  "declares " + std::to_string(n) + " rows, more than the file's " +
                      std::to_string(src.file_bytes) + " bytes can hold; the file is corrupt or truncated");
  }
  const bool columns = kind == Kind::kFloat && rank == 2;
  const BundleType type = kind == Kind::kInteger ? BundleType::kI64
                          : kind == Kind::kInt32 ? BundleType::kI32
                          : kind == Kind::kFloat32 ? BundleType::kF32
                          : columns ? BundleType::kF64Columns : BundleType::kF64;
  const H5::PredType& mem = integer ? H5::PredType::NATIVE_INT64
                            : kind == Kind::kFloat ? H5::PredType::NATIVE_DOUBLE : H5::PredType::NATIVE_FLOAT;
  const size_t mem_size = integer ? 8 : detail::ElementSize(type);
  src.out.Begin(key, type, n, width);
  std::vector<char> buffer;
  std::vector<double> column;
  std::vector<std::int32_t> narrow;
  const auto chunk = static_cast<std::uint64_t>(std::max<Eigen::Index>(1, src.chunk_rows));
  for (std::uint64_t begin = 0; begin < n; begin += chunk) {
    const std::uint64_t count = std::min(chunk, n - begin);
    buffer.resize(count * width * mem_size);
    hsize_t offset[2] = {begin, 0}, extent[2] = {count, width};
    H5::DataSpace file_space = ds.getSpace();
    file_space.selectHyperslab(H5S_SELECT_SET, extent, offset);
    H5::DataSpace mem_space(rank, extent);
    ds.read(buffer.data(), mem, mem_space, file_space);
    if (kind == Kind::kInt32) {
      const auto* wide = reinterpret_cast<const std::int64_t*>(buffer.data());
      narrow.resize(count);
      for (std::uint64_t i = 0; i < count; ++i) {
        if (wide[i] < std::numeric_limits<std::int32_t>::min() || wide[i] > std::numeric_limits<std::int32_t>::max()) {
          RejectDataset(src.name, dataset, static_cast<Eigen::Index>(begin + i),
                        "is " + std::to_string(wide[i]) + "; it must fit a 32-bit integer");
        }
        narrow[i] = static_cast<std::int32_t>(wide[i]);
      }
      src.out.Values(begin, narrow.data(), count);
    } else if (columns) {
      const auto* rows_of = reinterpret_cast<const double*>(buffer.data());
      column.resize(count);
      for (std::uint64_t k = 0; k < width; ++k) {
        for (std::uint64_t i = 0; i < count; ++i) column[i] = rows_of[i * width + k];
        src.out.Values(k * n + begin, column.data(), count);
      }
    } else {
      src.out.Values(begin * width, buffer.data(), count * width);
    }
    src.heartbeat();
  }
  return static_cast<Eigen::Index>(n);
}

void CheckSchema(const H5::H5File& file, const Source& src, bool detections_allowed) {
  if (!file.attrExists("schema")) RejectAttribute(src.name, "schema", "is missing; set it to \"calib.predictions\"");
  const auto schema = detail::ReadStrings(file.openAttribute("schema"));
  const bool predictions = schema.size() == 1 && schema[0] == kPredictionsSchema;
  const bool detections = schema.size() == 1 && schema[0] == kDetectionsSchema;
  if (!predictions && !(detections_allowed && detections)) {
    RejectAttribute(src.name, "schema",
                    "is \"" + (schema.empty() ? std::string() : schema[0]) + "\", not \"calib.predictions\"" +
                        (detections_allowed ? " or \"calib.detections\"" : "") + ": this is not a predictions file");
  }
  if (!file.attrExists("schema_version")) RejectAttribute(src.name, "schema_version", "is missing; set it to 1");
  const H5::Attribute attr = file.openAttribute("schema_version");
  if (attr.getTypeClass() != H5T_INTEGER || attr.getSpace().getSimpleExtentNpoints() != 1) {
    RejectAttribute(src.name, "schema_version", "must be a single integer");
  }
  std::int64_t version = 0;
  attr.read(H5::PredType::NATIVE_INT64, &version);
  const int newest = predictions ? kPredictionsSchemaVersion : kDetectionsSchemaVersion;
  if (version > newest || version < 1) {
    RejectAttribute(src.name, "schema_version",
                    "is " + std::to_string(version) + "; this calib reads version 1" +
                        (version > newest ? " (upgrade calib)" : ""));
  }
}

void ReadRootAttributes(const H5::H5File& file, const Source& src) {
  for (const char* name : {"class_names", "attribute_names", "split", "corruption"}) {
    if (!file.attrExists(name)) continue;
    const H5::Attribute attr = file.openAttribute(name);
    if (attr.getTypeClass() != H5T_STRING) RejectAttribute(src.name, name, "must hold strings");
    src.out.Strings(std::string("attr/") + name, detail::ReadStrings(attr));
  }
  if (file.attrExists("severity")) {
    const H5::Attribute attr = file.openAttribute("severity");
    if (attr.getTypeClass() != H5T_INTEGER) RejectAttribute(src.name, "severity", "must be an integer");
    std::int64_t v = 0;
    attr.read(H5::PredType::NATIVE_INT64, &v);
    src.out.Begin("attr/severity", BundleType::kI64, 1, 1);
    src.out.Values(0, &v, 1);
  }
  src.heartbeat();
}

// Which datasets of /predictions a part of a read takes: all, those before
// var (in the order below), or var and those after it.
enum class PredictionColumns { kAll, kBeforeVar, kFromVar };

// The rows of `group`'s label dataset, for a part that does not read it (the
// part that does checks it; its failure comes first), or -1.
Eigen::Index LabelRows(const H5::Group& g) {
  if (!g.nameExists("label") || g.childObjType("label") != H5O_TYPE_DATASET) return -1;
  const H5::DataSpace space = g.openDataSet("label").getSpace();
  if (space.getSimpleExtentNdims() != 1) return -1;
  hsize_t rows = 0;
  space.getSimpleExtentDims(&rows);
  return static_cast<Eigen::Index>(rows);
}

// The datasets of one box group: the required ones, then the optional ones
// where present.
void ReadBoxGroup(const H5::H5File& file, const char* group_name, bool predictions, const Source& src,
                  PredictionColumns columns = PredictionColumns::kAll) {
  if (!file.nameExists(group_name)) {
    ThrowInvalidData(src.name + ": the group /" + group_name + " is missing (DESIGN section 11)");
  }
  const H5::Group g = file.openGroup(group_name);
  const std::string prefix = std::string(group_name) + "/";
  const auto optional_in = [&](Eigen::Index n) {
    return [&, n](const char* name, Eigen::Index cols, Kind kind) {
      if (g.nameExists(name)) ReadDataset(g, group_name, name, n, cols, kind, src, prefix + name);
    };
  };
  const auto read_from_var = [&](Eigen::Index n) {
    const auto optional = optional_in(n);
    if (src.columns.var) optional("var", kBoxDims, Kind::kFloat);
    if (src.columns.density) optional("density", 1, Kind::kFloat);
    if (src.columns.density) optional("z_dens", 1, Kind::kFloat);
    if (src.columns.query) optional("query", 0, Kind::kFloat32);
  };
  if (columns == PredictionColumns::kFromVar) {
    const Eigen::Index n = LabelRows(g);
    if (n >= 0) read_from_var(n);
    return;
  }
  for (const char* required : {"sample", "label", "box"}) {
    if (!g.nameExists(required)) RejectDataset(src.name, prefix + required, -1, "is missing; it is required (DESIGN section 11)");
  }
  const Eigen::Index n = ReadDataset(g, group_name, "label", -1, 1, Kind::kInt32, src, prefix + "label");
  ReadDataset(g, group_name, "sample", n, 1, Kind::kInteger, src, prefix + "sample");
  ReadDataset(g, group_name, "box", n, kBoxDims, Kind::kFloat, src, prefix + "box");
  const auto optional = optional_in(n);
  optional("velocity", 2, Kind::kFloat);
  optional("attribute", 1, Kind::kInt32);
  optional("ego_translation", 0, Kind::kFloat);
  if (predictions) {
    if (!g.nameExists("score") && !g.nameExists("logit")) {
      RejectDataset(src.name, prefix + "score", -1, "is missing, and so is logit; give one of them (DESIGN section 11)");
    }
    optional("score", 1, Kind::kFloat);
    optional("logit", 1, Kind::kFloat);
    if (columns == PredictionColumns::kAll) read_from_var(n);
  } else {
    optional("num_pts", 1, Kind::kInt32);
  }
}

void ReadSamples(const H5::H5File& file, const Source& src) {
  if (!file.nameExists("samples")) return;
  const H5::Group g = file.openGroup("samples");
  Eigen::Index s = -1;
  if (g.nameExists("token")) {
    if (g.childObjType("token") != H5O_TYPE_DATASET) RejectDataset(src.name, "samples/token", -1, "is not a dataset");
    const H5::DataSet ds = g.openDataSet("token");
    if (ds.getTypeClass() != H5T_STRING || ds.getSpace().getSimpleExtentNdims() != 1) {
      RejectDataset(src.name, "samples/token", -1, "must be a one-dimensional array of strings");
    }
    const auto tokens = detail::ReadStrings(ds, src.file_bytes);
    s = static_cast<Eigen::Index>(tokens.size());
    src.out.Strings("samples/token", tokens);
  }
  if (g.nameExists("ego_translation")) {
    ReadDataset(g, "samples", "ego_translation", s, 3, Kind::kFloat, src, "samples/ego_translation");
  }
}

// What one read asks of the file.
struct Wanted {
  bool predictions = false, ground_truth = false, detection_extras = false, query = false;
  bool ground_truth_required = false;  // else read only where present
  bool header = true;  // the schema, the root attributes and /samples
  PredictionColumns prediction_columns = PredictionColumns::kAll;
};

// A predictions file with its ground truth is read by three children at
// once (1.1 M predictions and 1.3 M boxes were 0.7 s of inflating in one
// child): the header and the predictions' datasets before var; var and the
// datasets after it; the ground truth (about 100, 45 and 95 MB of deflated
// data here). Each reads a consecutive stretch of one child's order, so the
// verdict of the first part that fails is the failure a read in one child
// reports.
std::vector<Wanted> PartsOf(const Wanted& want, const RawReadOptions& options) {
  if (!want.predictions || !want.ground_truth || want.detection_extras || want.query) return {want};
  Wanted first = want, second = want, third = want;
  first.ground_truth = false;
  first.prediction_columns = PredictionColumns::kBeforeVar;
  second.header = third.header = false;
  second.ground_truth = false;
  second.prediction_columns = PredictionColumns::kFromVar;
  third.predictions = false;
  // Nothing from var onwards is read: no child for it.
  if (!options.var && !options.density && !options.query) return {first, third};
  return {first, second, third};
}

void ReadToBundle(const std::string& name, std::uintmax_t file_bytes, const RawReadOptions& options,
                  const Wanted& want, const detail::Heartbeat& heartbeat, int fd) {
  H5::Exception::dontPrint();
  detail::UseLibdeflateForDeflate();
  detail::UseFastUnshuffle();
  try {
    H5::H5File file;
    try {
      file.openFile(name, H5F_ACC_RDONLY);
    } catch (const H5::Exception&) {
      ThrowInvalidData(name + ": cannot open as an HDF5 file (is it complete?)");
    }
    detail::BundleWriter out(fd);
    const Source src{name, file_bytes, options, options.chunk_rows, heartbeat, out};
    if (want.query) {
      if (!file.nameExists("query")) RejectDataset(name, "query", -1, "is missing; query_index keys name its rows");
      ReadDataset(file.openGroup("/"), "", "query", -1, 0, Kind::kFloat32, src, "query");
      return;
    }
    if (want.header) {
      CheckSchema(file, src, !want.predictions);
      ReadRootAttributes(file, src);
      ReadSamples(file, src);
    }
    if (want.predictions) ReadBoxGroup(file, "predictions", true, src, want.prediction_columns);
    if (want.ground_truth && (file.nameExists("ground_truth") || want.ground_truth_required)) {
      ReadBoxGroup(file, "ground_truth", false, src);
    }
    if (want.detection_extras && file.nameExists("detections") && file.nameExists("ground_truth")) {
      const H5::Group g = file.openGroup("detections");
      if (!g.nameExists("logit")) RejectDataset(name, "detections/logit", -1, "is missing");
      const Eigen::Index n = ReadDataset(g, "detections", "logit", -1, 1, Kind::kFloat, src, "detections/logit");
      for (const auto& [ds, cols, kind] : {std::tuple{"score", 1, Kind::kFloat}, std::tuple{"velocity", 2, Kind::kFloat},
                                           std::tuple{"attribute", 1, Kind::kInt32},
                                           std::tuple{"prediction_index", 1, Kind::kInteger}}) {
        if (g.nameExists(ds)) ReadDataset(g, "detections", ds, n, cols, kind, src, std::string("detections/") + ds);
      }
    }
  } catch (const H5::Exception& e) {
    ThrowInvalidData(name + ": HDF5 could not read the file (" + e.getDetailMsg() + "); is it complete?");
  }
}

// --- the calib process's side --------------------------------------------------------

class Assembler {
 public:
  Assembler(const detail::BundleReader& bundle, std::string name) : b_(bundle), name_(std::move(name)) {}

  bool Has(const std::string& key) const { return b_.Has(key); }
  std::uint64_t Columns(const std::string& key) const { return b_.At(key).cols; }
  std::vector<std::string> Strings(const std::string& key) const { return b_.Has(key) ? b_.At(key).strings : std::vector<std::string>{}; }

  Eigen::ArrayXd Doubles(const std::string& key) const {
    Eigen::ArrayXd out(static_cast<Eigen::Index>(b_.At(key).rows));
    b_.Copy(key, out.data());
    return out;
  }
  Int64Array Int64s(const std::string& key) const {
    Int64Array out(static_cast<Eigen::Index>(b_.At(key).rows));
    b_.Copy(key, out.data());
    return out;
  }
  // 32-bit integers, checked to lie in [lo, hi).
  Eigen::ArrayXi Ints(const std::string& key, std::int64_t lo, std::int64_t hi, const std::string& rule) const {
    const auto& r = b_.At(key);
    if (r.type != detail::BundleType::kI32) throw Error(ErrorCode::kOther, name_ + ": the reader's result has " + key + " of another type");
    Eigen::ArrayXi out(static_cast<Eigen::Index>(r.rows));
    b_.Copy(key, out.data());
    // One vectorised pass; the row loop only to name the first bad row.
    const bool in_range = (out.cast<std::int64_t>() >= lo && out.cast<std::int64_t>() < hi).all();
    for (Eigen::Index i = 0; i < out.size() && !in_range; ++i) {
      if (out(i) < lo || out(i) >= hi) RejectDataset(name_, key, i, "is " + std::to_string(out(i)) + "; " + rule);
    }
    return out;
  }
  // An [N, K] record, copied once into a column-major array.
  template <int K>
  Eigen::Array<double, Eigen::Dynamic, K> Matrix(const std::string& key) const {
    const auto& r = b_.At(key);
    if ((K != Eigen::Dynamic && r.cols != static_cast<std::uint64_t>(K)) || r.type != detail::BundleType::kF64Columns) {
      throw Error(ErrorCode::kOther, name_ + ": the reader's result has " + key + " of another shape");
    }
    Eigen::Array<double, Eigen::Dynamic, K> out(static_cast<Eigen::Index>(r.rows), static_cast<Eigen::Index>(r.cols));
    b_.Copy(key, out.data());
    return out;
  }
  Eigen::ArrayXXd AnyMatrix(const std::string& key) const { return Matrix<Eigen::Dynamic>(key); }
  QueryArray Query(const std::string& key) const {
    const auto& r = b_.At(key);
    QueryArray q(static_cast<Eigen::Index>(r.rows), static_cast<Eigen::Index>(r.cols));
    b_.Copy(key, q.data());
    return q;
  }

 private:
  const detail::BundleReader& b_;
  std::string name_;
};

struct Names {
  std::vector<std::string> classes, attributes, tokens;
};

void ReadBoxes(const Assembler& a, const std::string& group, const Names& names, const Eigen::ArrayXXd* sample_ego,
               const std::string& file, BoxSet& b) {
  const auto num_classes = static_cast<std::int64_t>(names.classes.size());
  b.label = a.Ints(group + "/label", 0, num_classes,
                   "labels must lie in [0, " + std::to_string(num_classes) + "), the range of class_names");
  b.sample = a.Int64s(group + "/sample");
  const Eigen::Index n = b.label.size();
  b.box = a.Matrix<kBoxDims>(group + "/box");
  b.velocity = a.Has(group + "/velocity") ? VelocityArray(a.Matrix<2>(group + "/velocity"))
                                          : VelocityArray::Constant(n, 2, std::numeric_limits<double>::quiet_NaN());
  if (a.Has(group + "/attribute")) {
    if (names.attributes.empty()) {
      RejectDataset(file, group + "/attribute", -1,
                    "is given but the root attribute 'attribute_names' is missing; name the attributes");
    }
    b.attribute = a.Ints(group + "/attribute", -1, static_cast<std::int64_t>(names.attributes.size()),
                         "attributes must be -1 (none) or an index into attribute_names");
  } else {
    b.attribute = Eigen::ArrayXi::Constant(n, -1);
  }
  const std::int64_t samples = names.tokens.empty() ? (sample_ego ? sample_ego->rows() : -1)
                                                    : static_cast<std::int64_t>(names.tokens.size());
  const bool samples_in_range = samples < 0 || (b.sample >= 0 && b.sample < samples).all();
  for (Eigen::Index i = 0; i < n && !samples_in_range; ++i) {
    if (b.sample(i) < 0 || b.sample(i) >= samples) {
      RejectDataset(file, group + "/sample", i,
                    "is " + std::to_string(b.sample(i)) + "; with /samples it must index them, in [0, " +
                        std::to_string(samples) + ")");
    }
  }
  const std::string ego = group + "/ego_translation";
  if (a.Has(ego) && a.Columns(ego) == 2) {
    b.ego_offset = a.Matrix<2>(ego);  // no second copy
  } else if (a.Has(ego)) {
    const Eigen::ArrayXXd e = a.AnyMatrix(ego);
    if (e.cols() < 2 || e.cols() > 3) RejectDataset(file, ego, -1, "must be [N, 2] or [N, 3]");
    b.ego_offset = e.leftCols(2);
  } else {
    b.ego_offset.resize(n, 2);
    for (Eigen::Index i = 0; i < n; ++i) {
      b.ego_offset(i, 0) = b.box(i, 0) - (sample_ego ? (*sample_ego)(b.sample(i), 0) : 0.0);
      b.ego_offset(i, 1) = b.box(i, 1) - (sample_ego ? (*sample_ego)(b.sample(i), 1) : 0.0);
    }
  }
}

[[noreturn]] void RejectViolation(const std::string& file, const Violation& v) {
  RejectDataset(file, v.dataset, v.row, v.rule);
}

Names ReadNames(const Assembler& a, const std::string& file) {
  Names names;
  names.classes = a.Strings("attr/class_names");
  if (names.classes.empty()) RejectAttribute(file, "class_names", "is missing or empty; it must name every class index");
  BenchmarkClassOfLabels(names.classes, file + ": root attribute 'class_names'");
  names.attributes = a.Strings("attr/attribute_names");
  names.tokens = a.Strings("samples/token");
  std::set<std::string> seen;
  for (size_t i = 0; i < names.tokens.size(); ++i) {
    if (!seen.insert(names.tokens[i]).second) {
      RejectDataset(file, "samples/token", static_cast<Eigen::Index>(i),
                    "token '" + names.tokens[i] + "' appears twice; sample tokens must be distinct");
    }
  }
  for (const auto* list : {&names.classes, &names.attributes}) {
    std::set<std::string> distinct(list->begin(), list->end());
    if (distinct.size() != list->size()) {
      RejectAttribute(file, list == &names.classes ? "class_names" : "attribute_names", "repeats a name; names must be distinct");
    }
  }
  return names;
}

RawDetections Assemble(const detail::BundleReader& bundle, const std::string& file, bool predictions,
                       bool* has_ground_truth) {
  const Assembler a(bundle, file);
  const Names names = ReadNames(a, file);
  RawDetections raw;
  raw.class_names = names.classes;
  raw.attribute_names = names.attributes;
  raw.sample_tokens = names.tokens;
  const auto split = a.Strings("attr/split"), corruption = a.Strings("attr/corruption");
  if (!split.empty()) raw.split = split[0];
  if (!corruption.empty()) raw.corruption = corruption[0];
  if (a.Has("attr/severity")) raw.severity = a.Int64s("attr/severity")(0);
  std::optional<Eigen::ArrayXXd> sample_ego;
  if (a.Has("samples/ego_translation")) sample_ego = a.AnyMatrix("samples/ego_translation");
  const int classes = static_cast<int>(names.classes.size()), attributes = static_cast<int>(names.attributes.size());
  if (predictions) {
    Predictions& p = raw.predictions;
    ReadBoxes(a, "predictions", names, sample_ego ? &*sample_ego : nullptr, file, p);
    if (a.Has("predictions/logit")) p.logit = a.Doubles("predictions/logit");
    if (a.Has("predictions/score")) {
      p.score = a.Doubles("predictions/score");
    } else {
      p.score = p.logit->unaryExpr([](double l) { return math::Sigmoid(l); });
    }
    if (a.Has("predictions/var")) p.var = a.Matrix<kBoxDims>("predictions/var");
    if (a.Has("predictions/density")) p.density = a.Doubles("predictions/density");
    if (a.Has("predictions/z_dens")) p.z_dens = a.Doubles("predictions/z_dens");
    if (a.Has("predictions/query")) p.query = a.Query("predictions/query");
    if (auto v = FindPredictionViolation(p, classes, attributes)) RejectViolation(file, *v);
  }
  *has_ground_truth = a.Has("ground_truth/label");
  if (*has_ground_truth) {
    GroundTruth& g = raw.ground_truth;
    ReadBoxes(a, "ground_truth", names, sample_ego ? &*sample_ego : nullptr, file, g);
    g.num_pts = a.Has("ground_truth/num_pts")
                    ? a.Ints("ground_truth/num_pts", -1, std::numeric_limits<int>::max(),
                             "num_pts counts points (>= 0), or is -1 where unknown")
                    : Eigen::ArrayXi::Constant(g.size(), -1);
    if (auto v = FindGroundTruthViolation(g, classes, attributes)) RejectViolation(file, *v);
  }
  return raw;
}

std::uintmax_t RegularFileSize(const std::string& name) {
  struct stat info {};
  if (stat(name.c_str(), &info) != 0) {
    ThrowInvalidData(name + ": cannot open (" + std::strerror(errno) + ")");
  }
  if (!S_ISREG(info.st_mode)) ThrowInvalidData(name + ": is not a regular file (a directory, FIFO or device)");
  return static_cast<std::uintmax_t>(info.st_size);
}

// The memory files of one read, open while its bundle is read.
struct ReadResult {
  std::vector<detail::ChildResult> files;
  std::vector<int> fds() const {
    std::vector<int> out;
    for (const auto& f : files) out.push_back(f.fd());
    return out;
  }
};

// Runs the read (guarded unless asked not to), its parts in children of
// their own, and returns their bundles' files. `beside` (or empty) runs in
// this process while the children read, else after.
ReadResult ReadGuarded(const std::string& name, const RawReadOptions& options, const Wanted& want,
                       const std::function<void()>& beside = {}) {
  std::string why;
  if (!options.IsValid(&why)) throw Error(ErrorCode::kOther, name + ": read options: " + why);
  const std::uintmax_t bytes = RegularFileSize(name);
  const std::vector<Wanted> parts = PartsOf(want, options);
  ReadResult result;
  if (options.preflight == Preflight::kNone) {
    for (const Wanted& part : parts) {
      result.files.push_back(detail::MakeResultFile(name));
      ReadToBundle(name, bytes, options, part, [] {}, result.files.back().fd());
    }
    if (beside) beside();
    return result;
  }
  detail::GuardedChildOptions guard;
  guard.stall_seconds = options.stall_seconds;
  guard.beside_child = beside;
  std::vector<detail::GuardedWork> works;
  for (const Wanted& part : parts) {
    works.push_back([&, part](const detail::Heartbeat& heartbeat, int fd) {
      ReadToBundle(name, bytes, options, part, heartbeat, fd);
    });
  }
  result.files = detail::RunInGuardedChildren(name, guard, works);
  return result;
}

}  // namespace

bool RawReadOptions::IsValid(std::string* why) const {
  if (chunk_rows < 1) {
    if (why) *why = "chunk_rows must be at least 1";
    return false;
  }
  if (!(stall_seconds > 0) || !std::isfinite(stall_seconds)) {
    if (why) *why = "stall_seconds must be a positive number of seconds";
    return false;
  }
  return true;
}

RawFile ReadPredictionsFile(const std::filesystem::path& path, const RawReadOptions& options,
                            const std::function<void()>& beside) {
  const std::string name = path.string();
  const ReadResult result = ReadGuarded(name, options, Wanted{true, true, false}, beside);
  const detail::BundleReader bundle(result.fds(), name);
  RawFile out;
  out.raw = Assemble(bundle, name, true, &out.has_ground_truth);
  return out;
}

RawDetections ReadGroundTruthFile(const std::filesystem::path& path, const RawReadOptions& options) {
  const std::string name = path.string();
  const ReadResult result = ReadGuarded(name, options, Wanted{false, true, false, false, true});
  const detail::BundleReader bundle(result.fds(), name);
  bool has = false;
  RawDetections raw = Assemble(bundle, name, false, &has);
  return raw;
}

std::optional<DetectionTruth> ReadDetectionTruth(const std::filesystem::path& path, const RawReadOptions& options) {
  const std::string name = path.string();
  const ReadResult result = ReadGuarded(name, options, Wanted{false, true, true});
  const detail::BundleReader bundle(result.fds(), name);
  const Assembler a(bundle, name);
  if (!a.Has("ground_truth/label")) return std::nullopt;
  bool has = false;
  RawDetections raw = Assemble(bundle, name, false, &has);
  DetectionTruth t;
  t.ground_truth = std::move(raw.ground_truth);
  t.attribute_names = std::move(raw.attribute_names);
  t.sample_tokens = std::move(raw.sample_tokens);
  const Eigen::Index n = static_cast<Eigen::Index>(bundle.At("detections/logit").rows);
  for (const char* ds : {"score", "velocity", "attribute"}) {
    if (!a.Has(std::string("detections/") + ds)) {
      RejectDataset(name, std::string("detections/") + ds, -1,
                    "is missing beside /ground_truth; detection quality needs it (write the file with calib match)");
    }
  }
  t.score = a.Doubles("detections/score");
  t.velocity = a.Matrix<2>("detections/velocity");
  if (a.Has("detections/prediction_index")) t.prediction_index = a.Int64s("detections/prediction_index");
  t.attribute = a.Ints("detections/attribute", -1, static_cast<std::int64_t>(t.attribute_names.size()),
                       "attributes must be -1 (none) or an index into attribute_names");
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(t.score(i) >= 0 && t.score(i) <= 1)) RejectDataset(name, "detections/score", i, "must lie in [0, 1]");
    if (std::isinf(t.velocity(i, 0)) || std::isinf(t.velocity(i, 1))) {
      RejectDataset(name, "detections/velocity", i, "is infinite; give a finite velocity, or NaN where unknown");
    }
  }
  return t;
}

QueryArray ReadQueryFile(const std::filesystem::path& path, const RawReadOptions& options) {
  const std::string name = path.string();
  const ReadResult result = ReadGuarded(name, options, Wanted{false, false, false, true});
  const detail::BundleReader bundle(result.fds(), name);
  return Assembler(bundle, name).Query("query");
}

void AdoptGroundTruth(RawDetections& into, const RawDetections& gt, const std::string& pred_name,
                      const std::string& gt_name) {
  GroundTruth g = gt.ground_truth;
  std::map<std::string, int> class_index, attribute_index;
  for (size_t c = 0; c < into.class_names.size(); ++c) class_index[into.class_names[c]] = static_cast<int>(c);
  for (size_t c = 0; c < into.attribute_names.size(); ++c) attribute_index[into.attribute_names[c]] = static_cast<int>(c);
  std::vector<int> class_map, attribute_map;
  for (const auto& name : gt.class_names) {
    const auto it = class_index.find(name);
    if (it == class_index.end()) {
      // A class the predictions do not name: appended, so its ground truth
      // still counts (as misses).
      class_index[name] = static_cast<int>(into.class_names.size());
      into.class_names.push_back(name);
    }
    class_map.push_back(class_index[name]);
  }
  for (const auto& name : gt.attribute_names) {
    if (!attribute_index.count(name)) {
      attribute_index[name] = static_cast<int>(into.attribute_names.size());
      into.attribute_names.push_back(name);
    }
    attribute_map.push_back(attribute_index[name]);
  }
  for (Eigen::Index i = 0; i < g.size(); ++i) {
    g.label(i) = class_map[static_cast<size_t>(g.label(i))];
    if (g.attribute(i) >= 0) g.attribute(i) = attribute_map[static_cast<size_t>(g.attribute(i))];
  }
  if (!into.sample_tokens.empty() && !gt.sample_tokens.empty()) {
    std::map<std::string, std::int64_t> index;
    for (size_t s = 0; s < into.sample_tokens.size(); ++s) index[into.sample_tokens[s]] = static_cast<std::int64_t>(s);
    for (const auto& token : gt.sample_tokens) {
      if (!index.count(token)) {
        ThrowInvalidData(gt_name + ": sample '" + token + "' has ground truth but is not a sample of " + pred_name +
                         "; predictions and ground truth must cover the same samples (as the devkit requires)");
      }
    }
    const std::set<std::string> gt_tokens(gt.sample_tokens.begin(), gt.sample_tokens.end());
    for (const auto& token : into.sample_tokens) {
      if (!gt_tokens.count(token)) {
        ThrowInvalidData(pred_name + ": sample '" + token + "' is not a sample of " + gt_name +
                         "; predictions and ground truth must cover the same samples (as the devkit requires)");
      }
    }
    for (Eigen::Index i = 0; i < g.size(); ++i) g.sample(i) = index[gt.sample_tokens[static_cast<size_t>(g.sample(i))]];
  } else if (into.sample_tokens.empty() != gt.sample_tokens.empty()) {
    ThrowInvalidData((into.sample_tokens.empty() ? gt_name : pred_name) +
                     ": names sample tokens and the other input does not; give /samples/token in both or in neither");
  }
  into.ground_truth = std::move(g);
}

}  // namespace calib::io
