#include "calib/io/density_model_file.hpp"

#include <H5Cpp.h>

#include <algorithm>
#include <cmath>

#include "calib/error.hpp"
#include "calib/io/atomic_file.hpp"
#include "calib/version.hpp"
#include "guarded_h5_reader.hpp"

namespace calib::io {
namespace {

using density::ClassModel;
using density::DensityModel;
using density::FitNote;
using density::NamedArray;
using density::ParameterSet;

// --- writing --------------------------------------------------------------------

// Attributes and groups without modification times, so that the same model
// gives the same bytes.
class Writer {
 public:
  explicit Writer(H5::H5File& file) : file_(file) {}

  H5::Group Group(const std::string& path) {
    const hid_t props = H5Pcreate(H5P_GROUP_CREATE);
    H5Pset_obj_track_times(props, false);
    const hid_t id = H5Gcreate2(file_.getId(), path.c_str(), H5P_DEFAULT, props, H5P_DEFAULT);
    H5Pclose(props);
    if (id < 0) throw H5::GroupIException("WriteDensityModel", "cannot create " + path);
    H5::Group g(id);
    H5Gclose(id);
    return g;
  }

  static void Strings(H5::H5Object& target, const char* name, const std::vector<std::string>& values,
                      bool scalar) {
    H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
    type.setCset(H5T_CSET_UTF8);
    std::vector<const char*> ptrs;
    for (const auto& v : values) ptrs.push_back(v.c_str());
    const hsize_t dims[1] = {values.size()};
    const H5::DataSpace space = scalar ? H5::DataSpace(H5S_SCALAR) : H5::DataSpace(1, dims);
    target.createAttribute(name, type, space).write(type, ptrs.data());
  }
  static void String(H5::H5Object& target, const char* name, const std::string& value) {
    Strings(target, name, {value}, true);
  }
  template <typename T>
  static void Number(H5::H5Object& target, const char* name, T value, const H5::PredType& file_type,
                     const H5::PredType& mem_type) {
    target.createAttribute(name, file_type, H5::DataSpace(H5S_SCALAR)).write(mem_type, &value);
  }
  static void Doubles(H5::H5Object& target, const char* name, const std::vector<double>& values) {
    const hsize_t dims[1] = {values.size()};
    target.createAttribute(name, H5::PredType::IEEE_F64LE, H5::DataSpace(1, dims))
        .write(H5::PredType::NATIVE_DOUBLE, values.data());
  }

  static void Array(H5::Group& group, const NamedArray& a) {
    std::vector<hsize_t> dims(a.shape.begin(), a.shape.end());
    const H5::DataSpace space(static_cast<int>(dims.size()), dims.data());
    H5::DSetCreatPropList props;
    H5Pset_obj_track_times(props.getId(), false);
    H5::DataSet ds = group.createDataSet(a.name, H5::PredType::IEEE_F64LE, space, props);
    if (a.values.size() > 0) ds.write(a.values.data(), H5::PredType::NATIVE_DOUBLE);
  }

 private:
  H5::H5File& file_;
};

void WriteFit(Writer& w, const std::string& path, const density::ClassDensity* density,
              const std::vector<FitNote>& notes) {
  H5::Group note_group = w.Group(path + "/notes");
  // By name, the order a reader lists them in, so that a model read and
  // written again has the same bytes.
  std::vector<FitNote> sorted = notes;
  std::sort(sorted.begin(), sorted.end(), [](const FitNote& a, const FitNote& b) { return a.name < b.name; });
  for (const FitNote& n : sorted) {
    Writer::Number(note_group, n.name.c_str(), n.value, H5::PredType::IEEE_F64LE, H5::PredType::NATIVE_DOUBLE);
  }
  if (!density) return;
  H5::Group params = w.Group(path + "/parameters");
  for (const NamedArray& a : density->Parameters().arrays) Writer::Array(params, a);
}

void WriteSettings(Writer& w, const density::Settings& settings) {
  H5::Group g = w.Group("/settings");
  for (const density::SettingSpec* spec : settings.specs()) {
    const std::string name(spec->name);
    switch (spec->kind) {
      case density::SettingKind::kChoice: Writer::String(g, name.c_str(), settings.Choice(name)); break;
      case density::SettingKind::kInteger:
        Writer::Number(g, name.c_str(), settings.Integer(name), H5::PredType::STD_I64LE, H5::PredType::NATIVE_INT64);
        break;
      case density::SettingKind::kReal:
        Writer::Number(g, name.c_str(), settings.Real(name), H5::PredType::IEEE_F64LE, H5::PredType::NATIVE_DOUBLE);
        break;
    }
  }
}

// --- reading --------------------------------------------------------------------

class Reader {
 public:
  Reader(const detail::H5Contents& c, std::string name) : c_(c), name_(std::move(name)) {}

  [[noreturn]] void Fail(const std::string& object, const std::string& attribute, const std::string& rule) const {
    const std::string where = object == "/" ? "root attribute '" + attribute + "'"
                                            : "attribute '" + attribute + "' of '" + object + "'";
    ThrowInvalidData(name_ + ": " + where + " " + rule);
  }
  const detail::H5Attribute& Get(const std::string& object, const std::string& attribute) const {
    const auto* a = c_.Attribute(object, attribute);
    if (!a) Fail(object, attribute, "is missing; the file is not a complete density model (calib density fit writes one)");
    return *a;
  }
  std::string String(const std::string& object, const std::string& attribute) const {
    const auto& a = Get(object, attribute);
    if (!a.is_string || a.strings.size() != 1) Fail(object, attribute, "must be a single string");
    return a.strings[0];
  }
  std::vector<std::string> Strings(const std::string& object, const std::string& attribute) const {
    const auto& a = Get(object, attribute);
    if (!a.is_string || a.rank > 1) Fail(object, attribute, "must be a list of strings");
    return a.strings;
  }
  std::vector<double> Numbers(const std::string& object, const std::string& attribute, size_t count) const {
    const auto& a = Get(object, attribute);
    if (a.is_string || a.numbers.size() != count) {
      Fail(object, attribute, "must be " + std::to_string(count) + (count == 1 ? " number" : " numbers"));
    }
    return a.numbers;
  }
  double Number(const std::string& object, const std::string& attribute) const {
    return Numbers(object, attribute, 1)[0];
  }
  std::int64_t Integer(const std::string& object, const std::string& attribute) const {
    const auto& a = Get(object, attribute);
    if (!a.is_integer || a.integers.size() != 1) Fail(object, attribute, "must be a single integer");
    return a.integers[0];
  }
  const detail::H5Contents& contents() const { return c_; }
  const std::string& name() const { return name_; }

 private:
  const detail::H5Contents& c_;
  std::string name_;
};

void ReadSchema(const Reader& r) {
  if (!r.contents().Attribute("/", "schema")) {
    ThrowInvalidData(r.name() + ": root attribute 'schema' is missing; this is not a density model "
                                "(calib density fit writes one)");
  }
  const std::string schema = r.String("/", "schema");
  if (schema != kDensityModelSchema) {
    r.Fail("/", "schema", "is \"" + schema + "\", not \"" + kDensityModelSchema + "\": this is not a density model");
  }
  const std::int64_t version = r.Integer("/", "schema_version");
  if (version > kDensityModelSchemaVersion) {
    r.Fail("/", "schema_version", "is " + std::to_string(version) + ", newer than this calib reads (" +
                                      std::to_string(kDensityModelSchemaVersion) + "); upgrade calib");
  }
  if (version < 1) r.Fail("/", "schema_version", "is " + std::to_string(version) + "; versions start at 1");
}

density::Settings ReadSettings(const Reader& r, const density::EstimatorDefinition& estimator) {
  density::Settings settings = density::DefaultSettings(estimator);
  for (const density::SettingSpec* spec : settings.specs()) {
    const std::string name(spec->name);
    try {
      if (spec->kind == density::SettingKind::kChoice) {
        settings.Set(name, r.String("/settings", name), r.name() + ": /settings");
      } else {
        settings.SetNumber(name, r.Number("/settings", name), r.name() + ": /settings");
      }
    } catch (const Error& e) {
      if (e.code() == ErrorCode::kInvalidData) throw;
      r.Fail("/settings", name, std::string("is out of range (") + e.what() + ")");
    }
  }
  return settings;
}

std::vector<FitNote> ReadNotes(const Reader& r, const std::string& path) {
  std::vector<FitNote> notes;
  const auto it = r.contents().attributes.find(path);
  if (it == r.contents().attributes.end()) return notes;
  for (const auto& [name, value] : it->second) {
    if (value.is_string || value.numbers.size() != 1) r.Fail(path, name, "must be a single number");
    notes.push_back({name, value.numbers[0]});
  }
  return notes;
}

ParameterSet ReadParameters(const Reader& r, const std::string& group) {
  ParameterSet p;
  for (const std::string& path : r.contents().DatasetsUnder(group)) {
    const detail::H5Array& a = *r.contents().Dataset(path);
    NamedArray n;
    n.name = path.substr(group.size() + 1);
    for (std::uint64_t s : a.shape) n.shape.push_back(static_cast<Eigen::Index>(s));
    if (a.kind == detail::H5ElementKind::kUnsupported) {
      ThrowInvalidData(r.name() + ": dataset '" + path + "' holds " + a.type_text + ", not numbers");
    }
    n.values.resize(static_cast<Eigen::Index>(a.count));
    for (std::uint64_t i = 0; i < a.count; ++i) n.values(static_cast<Eigen::Index>(i)) = a.Number(i);
    p.arrays.push_back(std::move(n));
  }
  return p;
}

density::Quantiles ReadQuantiles(const Reader& r, const std::string& path) {
  const std::vector<double> q = r.Numbers(path, "quantiles", 2);
  if (!(q[1] > q[0]) || !std::isfinite(q[0]) || !std::isfinite(q[1])) {
    r.Fail(path, "quantiles", "must be two finite numbers, the first below the second");
  }
  return {q[0], q[1]};
}

std::shared_ptr<const density::ClassDensity> LoadFit(const Reader& r, const DensityModel& m,
                                                     const std::string& path) {
  if (!r.contents().HasGroup(path + "/parameters")) {
    ThrowInvalidData(r.name() + ": group '" + path + "/parameters' is missing; the file is not a complete density model");
  }
  return m.estimator->load(ReadParameters(r, path + "/parameters"), m.dims, m.settings,
                           r.name() + ": " + path + "/parameters");
}

}  // namespace

void WriteDensityModel(const std::filesystem::path& path, const DensityModel& model) {
  H5::Exception::dontPrint();
  WriteAtomically(path, [&](const std::filesystem::path& tmp) {
    try {
      H5::H5File file(tmp.string(), H5F_ACC_TRUNC);
      Writer w(file);
      Writer::String(file, "schema", kDensityModelSchema);
      Writer::Number(file, "schema_version", std::int64_t{kDensityModelSchemaVersion}, H5::PredType::STD_I64LE,
                     H5::PredType::NATIVE_INT64);
      Writer::String(file, "calib_version", std::string(Version()));
      Writer::String(file, "estimator", std::string(model.estimator->name));
      Writer::Number(file, "seed", model.seed, H5::PredType::STD_U64LE, H5::PredType::NATIVE_UINT64);
      Writer::Number(file, "dims", std::int64_t{model.dims}, H5::PredType::STD_I64LE, H5::PredType::NATIVE_INT64);
      Writer::Strings(file, "class_names", model.class_names, false);
      Writer::Doubles(file, "quantile_levels", {model.quantile_lo, model.quantile_hi});
      Writer::String(file, "input_path", model.input.path);
      Writer::String(file, "input_sha256", model.input.sha256);
      Writer::Number(file, "input_rows", std::int64_t{model.input.rows}, H5::PredType::STD_I64LE,
                     H5::PredType::NATIVE_INT64);
      WriteSettings(w, model.settings);
      w.Group("/classes");
      for (int c = 0; c < model.num_classes(); ++c) {
        const ClassModel& cm = model.classes[static_cast<size_t>(c)];
        const std::string g = "/classes/" + std::to_string(c);
        H5::Group group = w.Group(g);
        Writer::Number(group, "samples", std::int64_t{cm.samples}, H5::PredType::STD_I64LE, H5::PredType::NATIVE_INT64);
        Writer::String(group, "fallback", cm.fallback ? "pooled" : "");
        Writer::Number(group, "log_prior", cm.log_prior, H5::PredType::IEEE_F64LE, H5::PredType::NATIVE_DOUBLE);
        Writer::Doubles(group, "quantiles", {cm.quantiles.lo, cm.quantiles.hi});
        WriteFit(w, g, cm.fallback ? nullptr : cm.density.get(), cm.notes);
      }
      if (model.pooled) {
        H5::Group group = w.Group("/pooled");
        Writer::Doubles(group, "quantiles", {model.pooled_quantiles.lo, model.pooled_quantiles.hi});
        WriteFit(w, "/pooled", model.pooled.get(), model.pooled_notes);
      }
      file.close();
    } catch (const H5::Exception& e) {
      throw Error(ErrorCode::kOther, path.string() + ": HDF5 could not write the density model (" +
                                         e.getDetailMsg() + "); is the folder writable?");
    }
  });
}

DensityModel ReadDensityModel(const std::filesystem::path& path) {
  detail::H5ReadRequest request;
  request.attribute_objects = {"/"};
  request.groups = {"/settings", "/classes", "/pooled"};
  const detail::H5Contents contents = detail::ReadH5Guarded(path, request, "a density model (calib density fit)");
  const Reader r(contents, path.string());
  ReadSchema(r);
  DensityModel m;
  const std::string estimator = r.String("/", "estimator");
  m.estimator = density::FindEstimator(estimator);
  if (!m.estimator) {
    r.Fail("/", "estimator", "is \"" + estimator + "\", which this calib does not know (" + density::EstimatorNames() + ")");
  }
  m.settings = ReadSettings(r, *m.estimator);
  const auto& seed = r.Get("/", "seed");
  if (!seed.is_integer || seed.unsigned_integers.size() != 1) r.Fail("/", "seed", "must be a single integer");
  m.seed = seed.unsigned_integers[0];
  m.dims = r.Integer("/", "dims");
  if (m.dims < 1) r.Fail("/", "dims", "must be at least 1");
  m.class_names = r.Strings("/", "class_names");
  if (m.class_names.empty()) r.Fail("/", "class_names", "is empty; a model has at least one class");
  const std::vector<double> levels = r.Numbers("/", "quantile_levels", 2);
  m.quantile_lo = levels[0];
  m.quantile_hi = levels[1];
  m.input = {r.String("/", "input_path"), r.String("/", "input_sha256"), r.Integer("/", "input_rows")};
  if (contents.HasGroup("/pooled")) {
    m.pooled = LoadFit(r, m, "/pooled");
    m.pooled_quantiles = ReadQuantiles(r, "/pooled");
    m.pooled_notes = ReadNotes(r, "/pooled/notes");
  }
  double prior_mass = 0;
  for (size_t c = 0; c < m.class_names.size(); ++c) {
    const std::string g = "/classes/" + std::to_string(c);
    if (!contents.HasGroup(g)) ThrowInvalidData(r.name() + ": group '" + g + "' is missing; every class has one");
    ClassModel cm;
    cm.samples = r.Integer(g, "samples");
    const std::string fallback = r.String(g, "fallback");
    if (fallback != "" && fallback != "pooled") r.Fail(g, "fallback", "must be \"\" or \"pooled\"");
    cm.fallback = fallback == "pooled";
    cm.log_prior = r.Number(g, "log_prior");
    if (!(cm.log_prior <= 0) || !std::isfinite(cm.log_prior)) r.Fail(g, "log_prior", "must be a finite number <= 0");
    prior_mass += std::exp(cm.log_prior);
    cm.quantiles = ReadQuantiles(r, g);
    cm.notes = ReadNotes(r, g + "/notes");
    if (cm.fallback) {
      if (!m.pooled) ThrowInvalidData(r.name() + ": " + g + " falls back to the pooled fit, but group '/pooled' is missing");
      cm.density = m.pooled;
    } else {
      cm.density = LoadFit(r, m, g);
    }
    m.classes.push_back(std::move(cm));
  }
  if (std::abs(prior_mass - 1.0) > 1e-9) {
    ThrowInvalidData(r.name() + ": the classes' priors (exp of log_prior) sum to " + std::to_string(prior_mass) + ", not 1");
  }
  return m;
}

}  // namespace calib::io
