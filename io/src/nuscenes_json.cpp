#include "calib/io/nuscenes_json.hpp"

#include <simdjson.h>

#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <unordered_map>
#include <unordered_set>

#include "calib/error.hpp"
#include "calib/io/atomic_file.hpp"
#include "calib/nuscenes_benchmark.hpp"
#include "calib/simulate.hpp"

namespace calib::io {
namespace {

namespace od = simdjson::ondemand;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One box as read, before it joins the arrays.
struct JsonBox {
  double translation[3] = {0, 0, 0}, size[3] = {0, 0, 0}, rotation[4] = {0, 0, 0, 0};
  double velocity[2] = {kNaN, kNaN};
  double ego[3] = {0, 0, 0};
  bool has_ego = false, has_translation = false, has_size = false, has_rotation = false;
  bool has_velocity = false, has_name = false, has_attribute = false, has_score = false;
  int label = -1, attribute = -1;
  double score = 0;
  std::int64_t num_pts = -1;
  std::optional<double> logit, density, z_dens;
  std::optional<std::array<double, kBoxDims>> var;
  std::int64_t query_index = -1;
};

// Where the parse is, for messages: file, sample token, box, field.
class Place {
 public:
  explicit Place(std::string name) : name_(std::move(name)) {}
  void Sample(std::string_view token) { token_ = token; box_ = -1; }
  void Box(Eigen::Index box) { box_ = box; }
  [[noreturn]] void Fail(std::string_view field, const std::string& rule) const {
    std::string msg = name_;
    if (!token_.empty()) msg += ": sample '" + token_ + "'";
    if (box_ >= 0) msg += ", box " + std::to_string(box_);
    if (!field.empty()) msg += ", field '" + std::string(field) + "'";
    ThrowInvalidData(msg + ": " + rule);
  }
  [[noreturn]] void Fail(simdjson::error_code e, std::string_view field) const {
    std::string what = simdjson::error_message(e);
    if (e == simdjson::NUMBER_ERROR) {
      what = "a number out of range or malformed (" + what + ")";
    } else if (e == simdjson::UTF8_ERROR) {
      what = "the text is not valid UTF-8 (" + what + "); write the file as UTF-8";
    } else if (e == simdjson::INCORRECT_TYPE) {
      what = "has the wrong type (" + what + ")";
    } else {
      what = "not valid JSON (" + what + "); is the file complete?";
    }
    Fail(field, what);
  }
  const std::string& name() const { return name_; }

 private:
  std::string name_, token_;
  Eigen::Index box_ = -1;
};

template <typename T>
T Get(simdjson::simdjson_result<T>&& r, const Place& at, std::string_view field) {
  T value;
  if (auto e = std::move(r).get(value); e) at.Fail(e, field);
  return value;
}

// A finite number; `nan_ok` reads null and the NaN literal (as Python's json
// writes it) as NaN.
double Number(od::value v, const Place& at, std::string_view field, bool nan_ok = false) {
  // The raw token first (a peek, which consumes nothing): the NaN literal
  // Python's json writes, and null, are not numbers to simdjson.
  std::string_view raw = v.raw_json_token();
  while (!raw.empty() && (raw.back() == ' ' || raw.back() == '\n' || raw.back() == '\r' || raw.back() == '\t')) {
    raw.remove_suffix(1);
  }
  const bool nan_like = raw == "NaN" || raw == "null" || raw == "-NaN";
  if (nan_ok && nan_like) return kNaN;
  if (nan_like || raw == "Infinity" || raw == "-Infinity") {
    at.Fail(field, "is " + std::string(raw) + "; box values must be finite numbers");
  }
  double d;
  if (auto e = v.get_double().get(d); e) at.Fail(e, field);
  if (!std::isfinite(d)) at.Fail(field, "is not finite");
  return d;
}

template <size_t N>
void Numbers(od::value v, double (&out)[N], const Place& at, std::string_view field, bool nan_ok = false) {
  od::array a = Get(v.get_array(), at, field);
  size_t k = 0;
  for (auto element : a) {
    od::value x = Get(std::move(element), at, field);
    if (k >= N) at.Fail(field, "has more than " + std::to_string(N) + " numbers");
    out[k++] = Number(x, at, field, nan_ok);
  }
  if (k != N) at.Fail(field, "has " + std::to_string(k) + " numbers; it must have " + std::to_string(N));
}

std::int64_t Integer(od::value v, const Place& at, std::string_view field) {
  std::int64_t i;
  if (auto e = v.get_int64().get(i); e) at.Fail(field, "must be an integer");
  return i;
}

int ClassOf(std::string_view name, const Place& at) {
  const auto& names = NuScenesClassNames();
  for (size_t c = 0; c < names.size(); ++c)
    if (names[c] == name) return static_cast<int>(c);
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  at.Fail("detection_name", "'" + std::string(name) + "' is not a nuScenes detection class (" + list + ")");
}

int AttributeOf(std::string_view name, const Place& at) {
  if (name.empty()) return -1;
  const auto& names = nuscenes::AttributeNames();
  for (size_t a = 0; a < names.size(); ++a)
    if (names[a] == name) return static_cast<int>(a);
  at.Fail("attribute_name", "'" + std::string(name) + "' is not a nuScenes attribute (or \"\" for none)");
}

JsonBox ReadBox(od::object box, std::string_view token, bool ground_truth, const Place& at) {
  JsonBox b;
  for (auto field : box) {
    const std::string_view key = Get(field.unescaped_key(), at, "");
    od::value v = Get(field.value(), at, key);
    if (key == "translation") {
      Numbers(v, b.translation, at, key);
      b.has_translation = true;
    } else if (key == "size") {
      Numbers(v, b.size, at, key);
      for (double s : b.size)
        if (!(s > 0)) at.Fail(key, "has a size of " + std::to_string(s) + "; sizes must be positive");
      b.has_size = true;
    } else if (key == "rotation") {
      Numbers(v, b.rotation, at, key);
      b.has_rotation = true;
    } else if (key == "velocity") {
      Numbers(v, b.velocity, at, key, true);
      b.has_velocity = true;
    } else if (key == "ego_translation") {
      Numbers(v, b.ego, at, key);
      b.has_ego = true;
    } else if (key == "detection_name") {
      b.label = ClassOf(Get(v.get_string(), at, key), at);
      b.has_name = true;
    } else if (key == "attribute_name") {
      b.attribute = AttributeOf(Get(v.get_string(), at, key), at);
      b.has_attribute = true;
    } else if (key == "detection_score") {
      b.score = Number(v, at, key);
      b.has_score = true;
    } else if (key == "sample_token") {
      const std::string_view own = Get(v.get_string(), at, key);
      if (own != token) at.Fail(key, "is '" + std::string(own) + "', not the sample it is listed under");
    } else if (key == "num_pts") {
      b.num_pts = Integer(v, at, key);
      if (b.num_pts < -1 || b.num_pts > std::numeric_limits<int>::max()) {
        at.Fail(key, "counts points (>= 0), or is -1 where unknown");
      }
    } else if (!ground_truth && key == "logit") {
      b.logit = Number(v, at, key);
    } else if (!ground_truth && key == "var") {
      double var[kBoxDims];
      Numbers(v, var, at, key);
      b.var.emplace();
      for (int k = 0; k < kBoxDims; ++k) {
        if (!(var[k] > 0)) at.Fail(key, "has a variance of " + std::to_string(var[k]) + "; variances (and kappa) must be positive");
        (*b.var)[static_cast<size_t>(k)] = var[k];
      }
    } else if (!ground_truth && key == "density") {
      b.density = Number(v, at, key);
      if (!(*b.density >= 0 && *b.density <= 1)) at.Fail(key, "must lie in [0, 1]");
    } else if (!ground_truth && key == "z_dens") {
      b.z_dens = Number(v, at, key);
    } else if (!ground_truth && key == "query_index") {
      b.query_index = Integer(v, at, key);
      if (b.query_index < 0) at.Fail(key, "must be a row index (>= 0)");
    }
  }
  for (auto [present, name] : {std::pair{b.has_translation, "translation"}, std::pair{b.has_size, "size"},
                               std::pair{b.has_rotation, "rotation"}, std::pair{b.has_name, "detection_name"},
                               std::pair{b.has_attribute, "attribute_name"}}) {
    if (!present) at.Fail(name, "is missing; every box needs it");
  }
  if (!ground_truth && !b.has_score) at.Fail("detection_score", "is missing; every prediction needs it");
  if (!ground_truth && !(b.score >= 0 && b.score <= 1)) at.Fail("detection_score", "must lie in [0, 1]");
  if (ground_truth && !b.has_ego) {
    at.Fail("ego_translation", "is missing; the ground truth's boxes need it for the class ranges (the devkit's serialised form has it)");
  }
  const double norm = b.rotation[0] * b.rotation[0] + b.rotation[1] * b.rotation[1] +
                      b.rotation[2] * b.rotation[2] + b.rotation[3] * b.rotation[3];
  if (!(norm > 0)) at.Fail("rotation", "is a zero quaternion; a rotation needs a non-zero (w, x, y, z)");
  return b;
}

// The arrays a document's boxes go to.
struct Columns {
  std::vector<std::int64_t> sample;
  std::vector<int> label, attribute;
  std::vector<std::array<double, kBoxDims>> box;
  std::vector<std::array<double, 2>> velocity, ego;
  std::vector<bool> has_ego;
  std::vector<double> score;
  std::vector<int> num_pts;
  std::vector<std::optional<double>> logit, density, z_dens;
  std::vector<std::optional<std::array<double, kBoxDims>>> var;
  std::vector<std::int64_t> query_index;
  std::vector<bool> listed;  // ground truth: the samples it lists
};

void Append(Columns& c, const JsonBox& b, std::int64_t sample) {
  c.sample.push_back(sample);
  c.label.push_back(b.label);
  c.attribute.push_back(b.attribute);
  // size is (w, l, h); calib's box is x y z l w h yaw.
  c.box.push_back({b.translation[0], b.translation[1], b.translation[2], b.size[1], b.size[0], b.size[2],
                   QuaternionYaw(b.rotation[0], b.rotation[1], b.rotation[2], b.rotation[3])});
  c.velocity.push_back({b.velocity[0], b.velocity[1]});
  c.ego.push_back({b.ego[0], b.ego[1]});
  c.has_ego.push_back(b.has_ego);
  c.score.push_back(b.score);
  c.num_pts.push_back(static_cast<int>(b.num_pts));
  c.logit.push_back(b.logit);
  c.density.push_back(b.density);
  c.z_dens.push_back(b.z_dens);
  c.var.push_back(b.var);
  c.query_index.push_back(b.query_index);
}

// The {token: [box, ...]} object of either form.
void ReadSamples(od::object samples, bool ground_truth, Place& at, std::vector<std::string>& tokens,
                 std::unordered_map<std::string, std::int64_t>& index, Columns& out) {
  std::unordered_set<std::string> seen;
  for (auto field : samples) {
    const std::string token(Get(field.unescaped_key(), at, ""));
    at.Sample(token);
    if (!seen.insert(token).second) at.Fail("", "the sample token appears twice; tokens must be distinct");
    std::int64_t sample;
    if (ground_truth) {
      const auto it = index.find(token);
      if (it == index.end()) {
        at.Fail("", "has ground truth but the results have no such sample; predictions and ground truth must "
                    "cover the same samples (as the devkit requires)");
      }
      sample = it->second;
      if (out.listed.size() < tokens.size()) out.listed.resize(tokens.size(), false);
      out.listed[static_cast<size_t>(sample)] = true;
    } else {
      sample = static_cast<std::int64_t>(tokens.size());
      index.emplace(token, sample);
      tokens.push_back(token);
    }
    od::array boxes = Get(field.value().get_array(), at, "");
    Eigen::Index k = 0;
    for (auto element : boxes) {
      at.Box(k);
      od::object box = Get(element.get_object(), at, "");
      Append(out, ReadBox(box, token, ground_truth, at), sample);
      ++k;
    }
    if (!ground_truth && k > nuscenes::kMaxBoxesPerSample) {
      at.Box(-1);
      at.Fail("", "has " + std::to_string(k) + " predictions; the nuScenes benchmark allows at most " +
                      std::to_string(nuscenes::kMaxBoxesPerSample) + " per sample (keep the highest-scoring 500)");
    }
  }
  at.Sample("");
}

void ParseDocument(const simdjson::padded_string& padded, const std::string& name, bool ground_truth,
                   std::vector<std::string>& tokens, std::unordered_map<std::string, std::int64_t>& index,
                   Columns& out) {
  Place at(name);
  od::parser parser;
  od::document doc = Get(parser.iterate(padded), at, "");
  od::object root = Get(doc.get_object(), at, "");
  bool found = ground_truth;
  if (ground_truth) {
    ReadSamples(root, true, at, tokens, index, out);
  } else {
    for (auto field : root) {
      const std::string_view key = Get(field.unescaped_key(), at, "");
      if (key == "results") {
        if (found) at.Fail("results", "appears twice");
        found = true;
        ReadSamples(Get(field.value().get_object(), at, "results"), false, at, tokens, index, out);
      }
    }
  }
  if (!found) at.Fail("results", "is missing: a results file is {\"meta\": ..., \"results\": {sample_token: [box, ...]}}");
  // Past the root object only its end may remain.
  const char* rest = nullptr;
  if (doc.current_location().get(rest) == simdjson::SUCCESS) at.Fail(simdjson::TRAILING_CONTENT, "");
}

// The file into simdjson's padded buffer (one read, no copy).
simdjson::padded_string ReadWhole(const std::filesystem::path& path) {
  simdjson::padded_string text;
  if (auto e = simdjson::padded_string::load(path.string()).get(text); e) {
    ThrowInvalidData(path.string() + ": cannot read (" + simdjson::error_message(e) +
                     "); give the path of a nuScenes JSON file");
  }
  return text;
}

template <typename T, typename F>
auto Column(const std::vector<T>& v, F get) {
  using Value = decltype(get(v[0]));
  Eigen::Array<Value, Eigen::Dynamic, 1> out(static_cast<Eigen::Index>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) out(static_cast<Eigen::Index>(i)) = get(v[i]);
  return out;
}

void Fill(BoxSet& b, const Columns& c) {
  const auto n = static_cast<Eigen::Index>(c.label.size());
  b.sample = Eigen::Map<const Int64Array>(c.sample.data(), n);
  b.label = Eigen::Map<const Eigen::ArrayXi>(c.label.data(), n);
  b.attribute = Eigen::Map<const Eigen::ArrayXi>(c.attribute.data(), n);
  b.box.resize(n, kBoxDims);
  b.velocity.resize(n, 2);
  b.ego_offset.resize(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int k = 0; k < kBoxDims; ++k) b.box(i, k) = c.box[static_cast<size_t>(i)][static_cast<size_t>(k)];
    for (int k = 0; k < 2; ++k) {
      b.velocity(i, k) = c.velocity[static_cast<size_t>(i)][static_cast<size_t>(k)];
      b.ego_offset(i, k) = c.ego[static_cast<size_t>(i)][static_cast<size_t>(k)];
    }
  }
}

// The optional per-prediction keys: all boxes or none.
template <typename T>
bool AllOrNone(const std::vector<std::optional<T>>& v, const char* key, const std::string& name) {
  size_t given = 0;
  for (const auto& x : v) given += x.has_value();
  if (given != 0 && given != v.size()) {
    for (size_t i = 0; i < v.size(); ++i) {
      if (!v[i]) {
        ThrowInvalidData(name + ": prediction " + std::to_string(i) + " (in file order) has no '" + key +
                         "' while others do; give it for every box or for none");
      }
    }
  }
  return given != 0;
}

void FillPredictions(Predictions& p, const Columns& c, const std::string& name) {
  Fill(p, c);
  p.score = Eigen::Map<const Eigen::ArrayXd>(c.score.data(), static_cast<Eigen::Index>(c.score.size()));
  const auto value = [](const std::optional<double>& x) { return *x; };
  if (AllOrNone(c.logit, "logit", name)) p.logit = Column(c.logit, value);
  if (AllOrNone(c.density, "density", name)) p.density = Column(c.density, value);
  if (AllOrNone(c.z_dens, "z_dens", name)) p.z_dens = Column(c.z_dens, value);
  if (AllOrNone(c.var, "var", name)) {
    p.var = BoxArray(p.size(), kBoxDims);
    for (Eigen::Index i = 0; i < p.size(); ++i)
      for (int k = 0; k < kBoxDims; ++k) (*p.var)(i, k) = (*c.var[static_cast<size_t>(i)])[static_cast<size_t>(k)];
  }
}

// Each prediction's offset from the ego vehicle: its own ego_translation,
// else its sample's ego position taken from the ground truth.
void DeriveEgoOffsets(RawDetections& raw, const std::vector<bool>& has_ego, const std::string& results_name,
                      const std::string& gt_name) {
  const GroundTruth& g = raw.ground_truth;
  std::vector<std::optional<std::array<double, 2>>> pose(raw.sample_tokens.size());
  for (Eigen::Index i = g.size() - 1; i >= 0; --i) {
    pose[static_cast<size_t>(g.sample(i))] = std::array<double, 2>{g.box(i, 0) - g.ego_offset(i, 0), g.box(i, 1) - g.ego_offset(i, 1)};
  }
  Predictions& p = raw.predictions;
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    if (has_ego[static_cast<size_t>(i)]) continue;
    const auto& at = pose[static_cast<size_t>(p.sample(i))];
    if (!at) {
      ThrowInvalidData(results_name + ": sample '" + raw.sample_tokens[static_cast<size_t>(p.sample(i))] +
                       "': its predictions have no ego_translation and " + gt_name +
                       " has no box in that sample to take the ego position from; add ego_translation to its "
                       "predictions");
    }
    p.ego_offset(i, 0) = p.box(i, 0) - (*at)[0];
    p.ego_offset(i, 1) = p.box(i, 1) - (*at)[1];
  }
}

void AttachQuery(Predictions& p, const std::vector<std::int64_t>& query_index, const NuScenesJsonOptions& options,
                 const std::string& results_name) {
  size_t given = 0;
  for (auto q : query_index) given += q >= 0;
  if (given == 0) return;
  if (given != query_index.size()) {
    ThrowInvalidData(results_name + ": some predictions have a query_index and others not; give it for every box or for none");
  }
  if (options.query_file.empty()) {
    ThrowUsage(results_name + ": the predictions carry query_index; name the HDF5 file holding /query (--query FILE)");
  }
  const QueryArray all = ReadQueryFile(options.query_file, options.hdf5);
  p.query = QueryArray(p.size(), all.cols());
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    const std::int64_t q = query_index[static_cast<size_t>(i)];
    if (q >= all.rows()) {
      ThrowInvalidData(results_name + ": prediction " + std::to_string(i) + " (in file order): query_index " +
                       std::to_string(q) + " is past the " + std::to_string(all.rows()) + " rows of /query in " +
                       options.query_file.string());
    }
    p.query->row(i) = all.row(q);
  }
}

}  // namespace

void ParseNuScenesJson(std::string_view text, const std::string& name, bool ground_truth, RawDetections& out) {
  std::unordered_map<std::string, std::int64_t> index;
  for (size_t s = 0; s < out.sample_tokens.size(); ++s) index.emplace(out.sample_tokens[s], static_cast<std::int64_t>(s));
  Columns c;
  ParseDocument(simdjson::padded_string(text), name, ground_truth, out.sample_tokens, index, c);
  if (ground_truth) {
    Fill(out.ground_truth, c);
    out.ground_truth.num_pts = Eigen::Map<const Eigen::ArrayXi>(c.num_pts.data(), static_cast<Eigen::Index>(c.num_pts.size()));
  } else {
    FillPredictions(out.predictions, c, name);
  }
}

RawDetections ReadNuScenesJson(const std::filesystem::path& results, const std::filesystem::path& ground_truth,
                               const NuScenesJsonOptions& options) {
  RawDetections raw;
  raw.class_names = NuScenesClassNames();
  raw.attribute_names = nuscenes::AttributeNames();
  const std::string results_name = results.string(), gt_name = ground_truth.string();
  std::unordered_map<std::string, std::int64_t> index;
  Columns pred, gt;
  {
    const simdjson::padded_string text = ReadWhole(results);
    ParseDocument(text, results_name, false, raw.sample_tokens, index, pred);
  }
  {
    const simdjson::padded_string text = ReadWhole(ground_truth);
    ParseDocument(text, gt_name, true, raw.sample_tokens, index, gt);
  }
  // Every sample of the results must be listed in the ground truth
  // (possibly with no box): the devkit asserts equal sample sets.
  gt.listed.resize(raw.sample_tokens.size(), false);
  for (size_t s = 0; s < gt.listed.size(); ++s) {
    if (!gt.listed[s]) {
      ThrowInvalidData(results_name + ": sample '" + raw.sample_tokens[s] + "' is not a sample of " + gt_name +
                       "; predictions and ground truth must cover the same samples (as the devkit requires)");
    }
  }
  FillPredictions(raw.predictions, pred, results_name);
  Fill(raw.ground_truth, gt);
  raw.ground_truth.num_pts = Eigen::Map<const Eigen::ArrayXi>(gt.num_pts.data(), static_cast<Eigen::Index>(gt.num_pts.size()));
  DeriveEgoOffsets(raw, pred.has_ego, results_name, gt_name);
  AttachQuery(raw.predictions, pred.query_index, options, results_name);
  return raw;
}

bool LooksLikeJson(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  char c = 0;
  while (in.get(c)) {
    if (c == ' ' || c == '\n' || c == '\r' || c == '\t') continue;
    return c == '{';
  }
  return false;
}

}  // namespace calib::io

namespace calib::io {
namespace {

// Text of a JSON document, with numbers in the shortest form that reads back
// to the same double.
class JsonText {
 public:
  JsonText& Raw(std::string_view s) {
    text_.append(s);
    return *this;
  }
  JsonText& Number(double v) {
    if (std::isnan(v)) return Raw("NaN");  // as Python's json writes it (and the devkit reads it)
    char buffer[32];
    const auto r = std::to_chars(buffer, buffer + sizeof buffer, v);
    text_.append(buffer, r.ptr);
    // A whole number stays a JSON float, as Python writes floats.
    if (std::string_view(buffer, static_cast<size_t>(r.ptr - buffer)).find_first_of(".eE") == std::string_view::npos) text_.append(".0");
    return *this;
  }
  JsonText& Integer(std::int64_t v) { return Raw(std::to_string(v)); }
  JsonText& String(std::string_view s) {
    text_.push_back('"');
    for (char c : s) {
      if (c == '"' || c == '\\') text_.push_back('\\');
      text_.push_back(c);
    }
    text_.push_back('"');
    return *this;
  }
  JsonText& Key(std::string_view k) { return String(k).Raw(": "); }
  JsonText& Numbers(std::initializer_list<double> values) {
    Raw("[");
    bool first = true;
    for (double v : values) {
      if (!first) Raw(", ");
      Number(v);
      first = false;
    }
    return Raw("]");
  }
  const std::string& str() const { return text_; }

 private:
  std::string text_;
};

// A rotation about z whose yaw (QuaternionYaw, as the reader takes it) is
// `yaw` to the bit: (cos(yaw/2), 0, 0, sin(yaw/2)) reads back within a few
// ulps, so its w and z components are stepped by ulps (up to 24 each way)
// until it reads back exactly; where none does, the nearest is kept.
std::array<double, 4> YawQuaternion(double yaw) {
  const double w0 = std::cos(yaw / 2), z0 = std::sin(yaw / 2);
  const auto step = [](double v, int k) {
    for (; k > 0; --k) v = std::nextafter(v, 2.0);
    for (; k < 0; ++k) v = std::nextafter(v, -2.0);
    return v;
  };
  std::array<double, 4> best = {w0, 0.0, 0.0, z0};
  double best_error = std::fabs(QuaternionYaw(w0, 0, 0, z0) - yaw);
  // Nearest first: by the larger of the two step counts.
  for (int radius = 0; radius <= 24 && best_error != 0; ++radius) {
    for (int i = -radius; i <= radius && best_error != 0; ++i) {
      for (int j = -radius; j <= radius; ++j) {
        if (std::max(std::abs(i), std::abs(j)) != radius) continue;
        const double w = step(w0, i), z = step(z0, j);
        const double error = std::fabs(QuaternionYaw(w, 0, 0, z) - yaw);
        if (error < best_error) {
          best_error = error;
          best = {w, 0.0, 0.0, z};
          if (error == 0) break;
        }
      }
    }
  }
  return best;
}

// The fields every box has, in the devkit's serialisation order.
void BoxFields(JsonText& j, const BoxSet& b, Eigen::Index i, const std::string& token) {
  const double yaw = b.box(i, kYawColumn);
  j.Key("sample_token").String(token).Raw(", ");
  j.Key("translation").Numbers({b.box(i, 0), b.box(i, 1), b.box(i, 2)}).Raw(", ");
  j.Key("size").Numbers({b.box(i, 4), b.box(i, 3), b.box(i, 5)}).Raw(", ");
  const std::array<double, 4> q = YawQuaternion(yaw);
  j.Key("rotation").Numbers({q[0], q[1], q[2], q[3]}).Raw(", ");
  j.Key("velocity").Numbers({b.velocity(i, 0), b.velocity(i, 1)}).Raw(", ");
  j.Key("ego_translation").Numbers({b.ego_offset(i, 0), b.ego_offset(i, 1), b.box(i, 2)}).Raw(", ");
}

std::string NameOf(const std::vector<std::string>& names, int index) {
  return index < 0 ? std::string() : names[static_cast<size_t>(index)];
}

// Rows of each sample, samples in order, rows in order within.
std::vector<std::vector<Eigen::Index>> RowsBySample(const Int64Array& sample, size_t samples) {
  std::vector<std::vector<Eigen::Index>> rows(samples);
  for (Eigen::Index i = 0; i < sample.size(); ++i) rows[static_cast<size_t>(sample(i))].push_back(i);
  return rows;
}

}  // namespace

void WriteNuScenesJson(const std::filesystem::path& results, const std::filesystem::path& ground_truth,
                       const RawDetections& raw) {
  const size_t samples = raw.sample_tokens.size();
  const Predictions& p = raw.predictions;
  const GroundTruth& g = raw.ground_truth;
  JsonText r;
  r.Raw("{\"meta\": {\"use_camera\": false, \"use_lidar\": true, \"use_radar\": false, \"use_map\": false, "
        "\"use_external\": false}, \"results\": {");
  const auto pred_rows = RowsBySample(p.sample, samples);
  for (size_t s = 0; s < samples; ++s) {
    r.Raw(s ? ",\n" : "\n").Key(raw.sample_tokens[s]).Raw("[");
    bool first = true;
    for (Eigen::Index i : pred_rows[s]) {
      r.Raw(first ? "{" : ", {");
      first = false;
      BoxFields(r, p, i, raw.sample_tokens[s]);
      r.Key("detection_name").String(raw.class_names[static_cast<size_t>(p.label(i))]).Raw(", ");
      r.Key("detection_score").Number(p.score(i)).Raw(", ");
      r.Key("attribute_name").String(NameOf(raw.attribute_names, p.attribute(i)));
      if (p.logit) r.Raw(", ").Key("logit").Number((*p.logit)(i));
      if (p.var) {
        r.Raw(", ").Key("var").Numbers({(*p.var)(i, 0), (*p.var)(i, 1), (*p.var)(i, 2), (*p.var)(i, 3),
                                        (*p.var)(i, 4), (*p.var)(i, 5), (*p.var)(i, 6)});
      }
      if (p.density) r.Raw(", ").Key("density").Number((*p.density)(i));
      if (p.z_dens) r.Raw(", ").Key("z_dens").Number((*p.z_dens)(i));
      r.Raw("}");
    }
    r.Raw("]");
  }
  r.Raw("\n}}\n");
  JsonText t;
  t.Raw("{");
  const auto gt_rows = RowsBySample(g.sample, samples);
  for (size_t s = 0; s < samples; ++s) {
    t.Raw(s ? ",\n" : "\n").Key(raw.sample_tokens[s]).Raw("[");
    bool first = true;
    for (Eigen::Index i : gt_rows[s]) {
      t.Raw(first ? "{" : ", {");
      first = false;
      BoxFields(t, g, i, raw.sample_tokens[s]);
      t.Key("num_pts").Integer(g.num_pts(i)).Raw(", ");
      t.Key("detection_name").String(raw.class_names[static_cast<size_t>(g.label(i))]).Raw(", ");
      t.Key("detection_score").Number(-1.0).Raw(", ");
      t.Key("attribute_name").String(NameOf(raw.attribute_names, g.attribute(i))).Raw("}");
    }
    t.Raw("]");
  }
  t.Raw("\n}\n");
  WriteTextAtomically(results, r.str());
  WriteTextAtomically(ground_truth, t.str());
}

}  // namespace calib::io
