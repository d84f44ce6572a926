// Writers of the raw-prediction forms (calib synth) and of calib match's
// output (predictions_file.hpp).
#include <H5Cpp.h>

#include <cmath>

#include "calib/io/predictions_file.hpp"
#include "hdf5_writer.hpp"

namespace calib::io {
namespace {

bool AnyVelocity(const VelocityArray& v) { return !v.isNaN().all(); }
bool AnyAttribute(const Eigen::ArrayXi& a) { return (a >= 0).any(); }

// The rows common to predictions and ground truth. Ego offsets are written
// only where they are not the box centre itself (boxes in the ego frame).
void WriteBoxSet(detail::DatasetWriter& w, const BoxSet& b) {
  w.Column("sample", b.sample, H5::PredType::STD_I64LE, H5::PredType::NATIVE_INT64);
  w.Column("label", b.label, H5::PredType::STD_I32LE, H5::PredType::NATIVE_INT);
  w.Matrix("box", b.box);
  if (AnyVelocity(b.velocity)) w.Matrix("velocity", b.velocity);
  if (AnyAttribute(b.attribute)) w.Column("attribute", b.attribute, H5::PredType::STD_I32LE, H5::PredType::NATIVE_INT);
  if (b.size() > 0 && (b.ego_offset != b.box.leftCols(2)).any()) w.Matrix("ego_translation", b.ego_offset);
}

void WriteGroundTruth(H5::H5File& file, const GroundTruth& g, const WriteOptions& options) {
  H5::Group group = detail::CreateGroup(file, "ground_truth");
  detail::DatasetWriter w(group, options);
  WriteBoxSet(w, g);
  w.Column("num_pts", g.num_pts, H5::PredType::STD_I32LE, H5::PredType::NATIVE_INT);
}

void WriteSamples(H5::H5File& file, const std::vector<std::string>& tokens, const WriteOptions& options) {
  if (tokens.empty()) return;
  H5::Group group = detail::CreateGroup(file, "samples");
  detail::DatasetWriter(group, options).Strings("token", tokens);
}

void WriteNames(H5::H5File& file, const std::vector<std::string>& attribute_names) {
  if (!attribute_names.empty()) detail::WriteStringAttribute(file, "attribute_names", attribute_names, false);
}

}  // namespace

void WritePredictionsFile(const std::filesystem::path& path, const RawDetections& raw, const WriteOptions& options) {
  detail::WriteHdf5Atomically(path, [&](H5::H5File& file) {
    detail::WriteStringAttribute(file, "schema", {kPredictionsSchema}, true);
    detail::WriteIntegerAttribute(file, "schema_version", kPredictionsSchemaVersion);
    detail::WriteStringAttribute(file, "class_names", raw.class_names, false);
    WriteNames(file, raw.attribute_names);
    if (!raw.split.empty()) detail::WriteStringAttribute(file, "split", {raw.split}, true);
    if (!raw.corruption.empty()) detail::WriteStringAttribute(file, "corruption", {raw.corruption}, true);
    if (raw.severity) detail::WriteIntegerAttribute(file, "severity", *raw.severity);
    WriteSamples(file, raw.sample_tokens, options);
    const Predictions& p = raw.predictions;
    H5::Group group = detail::CreateGroup(file, "predictions");
    detail::DatasetWriter w(group, options);
    WriteBoxSet(w, p);
    // The score as given (matching ranks by it), and the logit where the
    // detector has one.
    WriteOptions exact = options;
    exact.floats = FloatStorage::kFloat64;
    detail::DatasetWriter(group, exact).Floats("score", p.score);
    if (p.logit) w.Floats("logit", *p.logit);
    if (p.var) w.Matrix("var", *p.var);
    if (p.density) w.Floats("density", *p.density);
    if (p.z_dens) w.Floats("z_dens", *p.z_dens);
    if (p.query) w.Float32Rows("query", p.query->data(), p.query->rows(), p.query->cols());
    WriteGroundTruth(file, raw.ground_truth, options);
  });
}

void WriteMatchedDetections(const std::filesystem::path& path, const MatchedDetections& m,
                            const WriteOptions& options) {
  detail::WriteHdf5Atomically(path, [&](H5::H5File& file) {
    detail::WriteDetectionsInto(file, m.detections, options);
    WriteNames(file, m.truth.attribute_names);
    H5::Group group = file.openGroup("detections");
    // Detection quality re-ranks by these exact scores: float64 always.
    WriteOptions exact = options;
    exact.floats = FloatStorage::kFloat64;
    detail::DatasetWriter w(group, exact);
    w.Floats("score", m.truth.score);
    w.Matrix("velocity", m.truth.velocity);
    w.Column("attribute", m.truth.attribute, H5::PredType::STD_I32LE, H5::PredType::NATIVE_INT);
    if (m.query) w.Float32Rows("query", m.query->data(), m.query->rows(), m.query->cols());
    WriteGroundTruth(file, m.truth.ground_truth, exact);
    H5::Group gt = file.openGroup("ground_truth");
    detail::WriteStringAttribute(gt, "class_range", {m.truth.class_range ? "detection_cvpr_2019" : "none"}, true);
    WriteSamples(file, m.truth.sample_tokens, options);
  });
}

}  // namespace calib::io
