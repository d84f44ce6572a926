#include "calib/io/features_file.hpp"

#include "calib/error.hpp"
#include "guarded_h5_reader.hpp"

namespace calib::io {
namespace {

using detail::H5Array;
using detail::H5ElementKind;

std::string DatasetName(const std::filesystem::path& file, const std::string& dataset) {
  return file.string() + ": dataset '" + dataset + "'";
}

// A [N, D] float dataset as queries (float32 and float64 kept as stored).
density::FeatureView QueriesOf(const H5Array& a, const std::string& what) {
  if (a.shape.size() != 2) {
    ThrowInvalidData(what + " must be two-dimensional, [N, D] (one row per query)");
  }
  if (a.kind != H5ElementKind::kFloat32 && a.kind != H5ElementKind::kFloat64) {
    ThrowInvalidData(what + " holds " + a.type_text + "; store the queries as float32");
  }
  const auto rows = static_cast<Eigen::Index>(a.shape[0]), cols = static_cast<Eigen::Index>(a.shape[1]);
  if (a.kind == H5ElementKind::kFloat32) return density::FeatureView(a.f32(), rows, cols);
  return density::FeatureView(a.f64(), rows, cols);
}

const H5Array& Required(const detail::H5Contents& c, const std::filesystem::path& file,
                        const std::string& dataset, const std::string& why) {
  const H5Array* a = c.Dataset(dataset);
  if (!a) ThrowInvalidData(DatasetName(file, dataset) + " is missing; " + why);
  return *a;
}

const H5Array& IntegerColumn(const detail::H5Contents& c, const std::filesystem::path& file,
                             const std::string& dataset, Eigen::Index rows, const std::string& why) {
  const H5Array& a = Required(c, file, dataset, why);
  const std::string what = DatasetName(file, dataset);
  if (a.shape.size() != 1) ThrowInvalidData(what + " must be one-dimensional, [N]");
  if (a.kind != H5ElementKind::kInt64) ThrowInvalidData(what + " holds " + a.type_text + "; store integers");
  if (static_cast<Eigen::Index>(a.shape[0]) != rows) {
    ThrowInvalidData(what + " has " + std::to_string(a.shape[0]) + " rows but there are " +
                     std::to_string(rows) + " queries; give one per query");
  }
  return a;
}

}  // namespace

QueryFeatures ReadTrainingFeatures(const std::filesystem::path& path) {
  const std::string query = "/features/query", label = "/features/label";
  detail::H5ReadRequest request;
  request.datasets = {query, label};
  request.attribute_objects = {"/"};
  detail::H5Contents c = detail::ReadH5Guarded(path, request, "a features file (/features/query, /features/label)");
  QueryFeatures out;
  out.source = {DatasetName(path, query), DatasetName(path, label)};
  out.queries = QueriesOf(Required(c, path, query, "it holds the training queries [N, D]"), out.source.name);
  const H5Array& labels = IntegerColumn(c, path, label, out.queries.rows(), "it holds each query's class");
  out.labels.resize(labels.count);
  for (std::uint64_t i = 0; i < labels.count; ++i) {
    const std::int64_t v = labels.i64()[i];
    if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) {
      ThrowInvalidData(out.source.label_name + ", row " + std::to_string(i) + ": label " + std::to_string(v) +
                       " is out of range");
    }
    out.labels[i] = static_cast<int>(v);
  }
  if (const auto* names = c.Attribute("/", "class_names")) {
    if (!names->is_string || names->rank > 1) {
      ThrowInvalidData(path.string() + ": root attribute 'class_names' must be a list of strings (one dimension)");
    }
    out.class_names = names->strings;
  }
  out.storage = c.mapping;
  return out;
}

QueryFeatures ReadDetectionQueries(const std::filesystem::path& detections, Eigen::Index rows,
                                   const std::optional<std::filesystem::path>& features) {
  const std::string own = "/detections/query", index = "/detections/prediction_index";
  QueryFeatures out;
  if (!features) {
    detail::H5ReadRequest request;
    request.datasets = {own};
    detail::H5Contents c = detail::ReadH5Guarded(detections, request, "a detections file");
    out.source = {DatasetName(detections, own), DatasetName(detections, "/detections/label")};
    out.queries = QueriesOf(Required(c, detections, own,
                                     "write the queries there, or give --features with the file that "
                                     "holds them (aligned by /detections/prediction_index)"),
                            out.source.name);
    if (out.queries.rows() != rows) {
      ThrowInvalidData(out.source.name + " has " + std::to_string(out.queries.rows()) +
                       " rows but the file has " + std::to_string(rows) + " detections; give one query per detection");
    }
    out.storage = c.mapping;
    return out;
  }
  detail::H5ReadRequest own_request;
  own_request.datasets = {index};
  const detail::H5Contents d = detail::ReadH5Guarded(detections, own_request, "a detections file");
  const H5Array& positions = IntegerColumn(
      d, detections, index, rows,
      "--features needs it to align the features' rows with the detections (calib match writes it)");
  detail::H5ReadRequest request;
  request.datasets = {"/features/query", "/predictions/query"};
  detail::H5Contents q = detail::ReadH5Guarded(*features, request, "a features or predictions file");
  const std::string dataset = q.Dataset("/features/query") ? "/features/query" : "/predictions/query";
  out.source = {DatasetName(*features, dataset), DatasetName(detections, "/detections/label")};
  const density::FeatureView all =
      QueriesOf(Required(q, *features, dataset,
                         "neither /features/query nor /predictions/query is there; give the file of the "
                         "predictions' queries"),
                out.source.name);
  for (Eigen::Index i = 0; i < rows; ++i) {
    const std::int64_t p = positions.i64()[i];
    if (p < 0 || p >= all.rows()) {
      ThrowInvalidData(DatasetName(detections, index) + ", row " + std::to_string(i) + ": prediction " +
                       std::to_string(p) + " is outside [0, " + std::to_string(all.rows()) + "), the rows of " +
                       out.source.name);
    }
  }
  // The aligned rows, copied in the file's precision.
  const auto gather = [&](auto matrix) {
    for (Eigen::Index i = 0; i < rows; ++i) {
      const Eigen::Index p = positions.i64()[i];
      for (Eigen::Index j = 0; j < all.cols(); ++j) (*matrix)(i, j) = static_cast<typename std::decay_t<decltype(*matrix)>::Scalar>(all.at(p, j));
    }
    out.queries = density::FeatureView(*matrix);
    out.storage = matrix;
  };
  if (q.Dataset(dataset)->kind == H5ElementKind::kFloat32) {
    gather(std::make_shared<density::RowMatrixXf>(rows, all.cols()));
  } else {
    gather(std::make_shared<density::RowMatrixXd>(rows, all.cols()));
  }
  return out;
}

}  // namespace calib::io
