#include "calib/raw_boxes.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <cmath>
#include <limits>
#include <sstream>

namespace calib {
namespace {

constexpr double kMax = std::numeric_limits<double>::max();
bool IsFinite(double v) { return std::fabs(v) <= kMax; }

std::string Num(double v) {
  std::ostringstream out;
  out.precision(17);
  out << v;
  return out.str();
}

Violation At(const std::string& dataset, Eigen::Index row, std::string rule) {
  return Violation{dataset, row, std::move(rule)};
}

std::optional<Violation> LengthViolation(const std::string& dataset, Eigen::Index rows,
                                         Eigen::Index n, const char* name) {
  if (rows == n) return std::nullopt;
  return At(dataset + "/" + name, -1,
            "has " + std::to_string(rows) + " rows but must have " + std::to_string(n) +
                " (one per box, like label)");
}

std::optional<Violation> BoxValueViolation(const BoxSet& b, Eigen::Index i, const std::string& dataset) {
  static const char* kColumns[kBoxDims] = {"x", "y", "z", "l", "w", "h", "yaw"};
  for (int k = 0; k < kBoxDims; ++k) {
    const double v = b.box(i, k);
    const bool size = k >= 3 && k <= 5;
    if (!IsFinite(v) || (size && !(v > 0))) {
      return At(dataset + "/box", i,
                std::string("column ") + std::to_string(k) + " (" + kColumns[k] + ") is " + Num(v) +
                    (size ? "; sizes must be positive finite numbers" : "; it must be a finite number"));
    }
  }
  for (int k = 0; k < 2; ++k) {
    if (std::isinf(b.velocity(i, k))) {
      return At(dataset + "/velocity", i,
                "is infinite; give a finite velocity, or NaN where it is not known");
    }
    if (!IsFinite(b.ego_offset(i, k))) {
      return At(dataset + "/ego_translation", i,
                "the offset from the ego vehicle is " + Num(b.ego_offset(i, k)) + "; it must be finite");
    }
  }
  return std::nullopt;
}

// Whether every row passes the box rules: one branch-free pass per column
// (so that it vectorises); only where a row fails does the row loop run, to
// name the first violation.
bool BoxBlockValid(const BoxSet& b, int num_classes, int num_attributes, Eigen::Index from, Eigen::Index to) {
  unsigned bad = 0;
  for (Eigen::Index i = from; i < to; ++i) {
    bad |= static_cast<unsigned>(b.label(i) < 0) | static_cast<unsigned>(b.label(i) >= num_classes) |
           static_cast<unsigned>(b.attribute(i) < -1) | static_cast<unsigned>(b.attribute(i) >= num_attributes);
  }
  for (int k = 0; k < kBoxDims; ++k) {
    const double* c = b.box.col(k).data();
    const bool size = k >= 3 && k <= 5;
    for (Eigen::Index i = from; i < to; ++i) {
      bad |= static_cast<unsigned>(!(std::fabs(c[i]) <= kMax)) | static_cast<unsigned>(size && !(c[i] > 0));
    }
  }
  for (int k = 0; k < 2; ++k) {
    const double* v = b.velocity.col(k).data();
    const double* e = b.ego_offset.col(k).data();
    for (Eigen::Index i = from; i < to; ++i) {
      bad |= static_cast<unsigned>(std::fabs(v[i]) == std::numeric_limits<double>::infinity()) |
             static_cast<unsigned>(!(std::fabs(e[i]) <= kMax));
    }
  }
  return bad == 0;
}

// The predictions' own value rules over rows [from, to), branch-free.
bool PredictionBlockValid(const Predictions& p, Eigen::Index from, Eigen::Index to) {
  unsigned bad = 0;
  const double* score = p.score.data();
  for (Eigen::Index i = from; i < to; ++i) bad |= static_cast<unsigned>(!((score[i] >= 0.0) & (score[i] <= 1.0)));
  const auto finite = [&](const double* c) {
    for (Eigen::Index i = from; i < to; ++i) bad |= static_cast<unsigned>(!(std::fabs(c[i]) <= kMax));
  };
  if (p.logit) finite(p.logit->data());
  if (p.z_dens) finite(p.z_dens->data());
  if (p.density) {
    const double* q = p.density->data();
    for (Eigen::Index i = from; i < to; ++i) bad |= static_cast<unsigned>(!((q[i] >= 0.0) & (q[i] <= 1.0)));
  }
  for (int k = 0; p.var && k < kBoxDims; ++k) {
    const double* v = p.var->col(k).data();
    for (Eigen::Index i = from; i < to; ++i) bad |= static_cast<unsigned>(!((v[i] > 0.0) & (v[i] <= kMax)));
  }
  return bad == 0;
}

// Whether `block_valid(from, to)` holds over [0, n): in one pass, or in
// blocks on the pool.
template <typename BlockValid>
bool AllRows(Eigen::Index n, RowPasses passes, const BlockValid& block_valid) {
  if (passes == RowPasses::kSerial) return block_valid(Eigen::Index{0}, n);
  constexpr Eigen::Index kBlock = 1 << 16;
  return tbb::parallel_reduce(
      tbb::blocked_range<Eigen::Index>(0, n, kBlock), true,
      [&](const tbb::blocked_range<Eigen::Index>& r, bool valid) { return valid && block_valid(r.begin(), r.end()); },
      [](bool x, bool y) { return x && y; });
}

bool AllBoxesValid(const BoxSet& b, int num_classes, int num_attributes, RowPasses passes) {
  return AllRows(b.label.size(), passes, [&](Eigen::Index from, Eigen::Index to) {
    return BoxBlockValid(b, num_classes, num_attributes, from, to);
  });
}

}  // namespace

double QuaternionYaw(double w, double x, double y, double z) {
  // pyquaternion's rotation_matrix: normalised unless already a unit
  // quaternion to 1e-14, then the product of its left and right
  // multiplication matrices. Of that product the devkit reads the rotated x
  // axis, (R00, R10), summed in the matrix product's order.
  const double squares = w * w + x * x + y * y + z * z;
  if (!(std::fabs(1.0 - squares) < 1e-14)) {
    const double n = std::sqrt(squares);
    if (n > 0) {
      w /= n;
      x /= n;
      y /= n;
      z /= n;
    }
  }
  const double r00 = x * x + w * w + (-z) * z + y * (-y);
  const double r10 = y * x + z * w + w * z + (-x) * (-y);
  return std::atan2(r10, r00);
}

std::optional<Violation> FindBoxViolation(const BoxSet& b, int num_classes, int num_attributes,
                                          const std::string& dataset, RowPasses passes) {
  const Eigen::Index n = b.label.size();
  for (auto [rows, name] : {std::pair{b.sample.size(), "sample"}, std::pair{b.box.rows(), "box"},
                            std::pair{b.velocity.rows(), "velocity"},
                            std::pair{b.attribute.size(), "attribute"},
                            std::pair{b.ego_offset.rows(), "ego_translation"}}) {
    if (auto v = LengthViolation(dataset, rows, n, name)) return v;
  }
  if (AllBoxesValid(b, num_classes, num_attributes, passes)) return std::nullopt;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (b.label(i) < 0 || b.label(i) >= num_classes) {
      return At(dataset + "/label", i,
                "label " + std::to_string(b.label(i)) + " is outside [0, " + std::to_string(num_classes) +
                    "), the range of class_names");
    }
    if (b.attribute(i) < -1 || b.attribute(i) >= num_attributes) {
      return At(dataset + "/attribute", i,
                "attribute " + std::to_string(b.attribute(i)) + " is outside [-1, " +
                    std::to_string(num_attributes) + ") (-1: none; else an index into attribute_names)");
    }
    if (auto v = BoxValueViolation(b, i, dataset)) return v;
  }
  return std::nullopt;
}

std::optional<Violation> FindQueryViolation(const QueryArray& query, const std::string& dataset) {
  if (query.allFinite()) return std::nullopt;  // the vectorised pass; the row only when one fails
  for (Eigen::Index i = 0; i < query.rows(); ++i) {
    for (Eigen::Index j = 0; j < query.cols(); ++j) {
      if (IsFinite(query(i, j))) continue;
      return At(dataset, i, "column " + std::to_string(j) + " is " + Num(query(i, j)) +
                                "; every query feature must be finite (drop or repair the row)");
    }
  }
  return std::nullopt;
}

std::optional<Violation> FindPredictionViolation(const Predictions& p, int num_classes,
                                                 int num_attributes, RowPasses passes) {
  const std::string dataset = "predictions";
  if (auto v = FindBoxViolation(p, num_classes, num_attributes, dataset, passes)) return v;
  const Eigen::Index n = p.size();
  if (auto v = LengthViolation(dataset, p.score.size(), n, "score")) return v;
  if (p.logit) {
    if (auto v = LengthViolation(dataset, p.logit->size(), n, "logit")) return v;
  }
  if (p.var) {
    if (auto v = LengthViolation(dataset, p.var->rows(), n, "var")) return v;
  }
  if (p.density) {
    if (auto v = LengthViolation(dataset, p.density->size(), n, "density")) return v;
  }
  if (p.z_dens) {
    if (auto v = LengthViolation(dataset, p.z_dens->size(), n, "z_dens")) return v;
  }
  if (p.query) {
    if (auto v = LengthViolation(dataset, p.query->rows(), n, "query")) return v;
    if (auto v = FindQueryViolation(*p.query, dataset + "/query")) return v;
  }
  if (AllRows(n, passes, [&](Eigen::Index from, Eigen::Index to) { return PredictionBlockValid(p, from, to); }))
    return std::nullopt;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(p.score(i) >= 0.0 && p.score(i) <= 1.0)) {
      return At(dataset + "/score", i, "score is " + Num(p.score(i)) + "; it must lie in [0, 1]");
    }
    if (p.logit && !IsFinite((*p.logit)(i))) {
      return At(dataset + "/logit", i, "logit is " + Num((*p.logit)(i)) + "; it must be finite");
    }
    if (p.var) {
      for (int k = 0; k < kBoxDims; ++k) {
        const double v = (*p.var)(i, k);
        if (!(v > 0.0 && v <= kMax)) {
          return At(dataset + "/var", i,
                    "column " + std::to_string(k) + " is " + Num(v) +
                        "; variances (and kappa) must be positive finite numbers");
        }
      }
    }
    if (p.density && !((*p.density)(i) >= 0.0 && (*p.density)(i) <= 1.0)) {
      return At(dataset + "/density", i, "density is " + Num((*p.density)(i)) + "; it must lie in [0, 1]");
    }
    if (p.z_dens && !IsFinite((*p.z_dens)(i))) {
      return At(dataset + "/z_dens", i, "z_dens is " + Num((*p.z_dens)(i)) + "; it must be finite");
    }
  }
  return std::nullopt;
}

std::optional<Violation> FindGroundTruthViolation(const GroundTruth& g, int num_classes,
                                                  int num_attributes, RowPasses passes) {
  const std::string dataset = "ground_truth";
  if (auto v = FindBoxViolation(g, num_classes, num_attributes, dataset, passes)) return v;
  if (auto v = LengthViolation(dataset, g.num_pts.size(), g.size(), "num_pts")) return v;
  for (Eigen::Index i = 0; i < g.size(); ++i) {
    if (g.num_pts(i) < -1) {
      return At(dataset + "/num_pts", i,
                "num_pts is " + std::to_string(g.num_pts(i)) +
                    "; it counts points (>= 0), or is -1 where unknown");
    }
  }
  return std::nullopt;
}

}  // namespace calib
