#include "calib/detections.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <limits>
#include <sstream>

namespace calib {
namespace {

std::string Num(double v) {
  std::ostringstream out;
  out.precision(17);
  out << v;
  return out.str();
}

Violation Row(std::string dataset, Eigen::Index row, std::string rule) {
  return Violation{std::move(dataset), row, std::move(rule)};
}

// First row of a box array whose values in `row` break `ok`, for any column.
template <typename Box, typename Predicate>
std::optional<Violation> CheckBoxRow(const Box& box, std::string_view name,
                                     Eigen::Index row, Predicate ok,
                                     std::string_view rule) {
  for (int k = 0; k < kBoxDims; ++k) {
    const double v = static_cast<double>(box(row, k));
    if (!ok(v, k)) {
      std::ostringstream msg;
      msg << "column " << k << " (" << kOutputNames[k] << ") is " << Num(v)
          << "; " << rule;
      return Row(std::string(name), row, msg.str());
    }
  }
  return std::nullopt;
}

// Branch-free tests of one value each, so that the column scans below
// vectorise: NaN fails every comparison, infinities fail the bound.
constexpr double kMax = std::numeric_limits<double>::max();
inline bool IsFinite(double v) { return std::fabs(v) <= kMax; }
inline bool IsPositiveFinite(double v) { return v > 0.0 && v <= kMax; }

// Whether ok(i) holds for every row of [begin, end); no early exit, so the
// loop has no branch.
template <typename Ok>
bool AllRows(Eigen::Index begin, Eigen::Index end, Ok ok) {
  unsigned bad = 0;
  for (Eigen::Index i = begin; i < end; ++i) bad |= static_cast<unsigned>(!ok(i));
  return bad == 0;
}

// Whether rows [begin, end) break no row rule: one pass per column (a few
// ms for millions of rows). Only when some row breaks a rule does the row
// loop below run, to name the first violation in the documented order.
bool AllRowsValid(const Detections& d, Eigen::Index begin, Eigen::Index end) {
  const auto num_classes = static_cast<unsigned>(d.num_classes());
  const int* label = d.label.data();
  const double* logit = d.logit.data();
  const std::uint8_t* matched = d.matched.data();
  const double* cd = d.center_dist.data();
  bool ok = AllRows(begin, end, [&](Eigen::Index i) {
    return (static_cast<unsigned>(label[i]) < num_classes) & IsFinite(logit[i]) &
           (matched[i] <= 1);
  });
  if (ok) {
    ok = AllRows(begin, end, [&](Eigen::Index i) {
      return (matched[i] != 1) | ((cd[i] >= 0.0) & (cd[i] <= kMax));
    });
  }
  auto column = [&](const std::optional<Eigen::ArrayXd>& a, auto test) {
    if (!a || !ok) return;
    const double* p = a->data();
    ok = AllRows(begin, end, [&](Eigen::Index i) { return test(p[i]); });
  };
  column(d.ego_dist, [](double e) { return (e >= 0.0) & (e <= kMax); });
  column(d.density, [](double q) { return (q >= 0.0) & (q <= 1.0); });
  column(d.z_dens, [](double z) { return IsFinite(z); });
  column(d.score_calibrated, [](double s) { return (s >= 0.0) & (s <= 1.0); });
  auto boxes = [&](const auto& a, auto test, bool matched_only) {
    if (!a) return;
    for (int k = 0; k < kBoxDims && ok; ++k) {
      const auto* p = a->col(k).data();
      ok = matched_only
               ? AllRows(begin, end, [&](Eigen::Index i) { return (matched[i] != 1) | test(p[i]); })
               : AllRows(begin, end, [&](Eigen::Index i) { return test(p[i]); });
    }
  };
  boxes(d.mean, IsFinite, false);
  boxes(d.f32.mean, IsFinite, false);
  boxes(d.var, IsPositiveFinite, false);
  boxes(d.f32.var, IsPositiveFinite, false);
  boxes(d.var_calibrated, IsPositiveFinite, false);
  boxes(d.gt, IsFinite, true);
  boxes(d.f32.gt, IsFinite, true);
  return ok;
}

// Index pairs (first, second) of the earliest repeated name: the smallest
// `second` whose name occurs before it, as a pairwise scan would find, in
// O(n log n).
std::optional<std::pair<size_t, size_t>> FirstDuplicate(const std::vector<std::string>& names) {
  std::vector<size_t> order(names.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return names[a] < names[b]; });
  std::optional<std::pair<size_t, size_t>> best;
  for (size_t k = 1; k < order.size(); ++k) {
    // Within a run of equal names `order` ascends, so the run's first two
    // entries are its first occurrence and its first repeat.
    const bool repeat = names[order[k]] == names[order[k - 1]];
    const bool run_start = k < 2 || names[order[k - 1]] != names[order[k - 2]];
    if (repeat && run_start && (!best || order[k] < best->second)) {
      best = std::pair{order[k - 1], order[k]};
    }
  }
  return best;
}

}  // namespace

std::optional<Violation> FindShapeViolation(const Detections& d) {
  if (d.class_names.empty()) {
    return Violation{"class_names", -1,
                     "the root attribute class_names is empty; it must name "
                     "every class index"};
  }
  const Eigen::Index n = d.logit.size();
  auto check = [&](Eigen::Index size, const char* name) -> std::optional<Violation> {
    if (size == n) return std::nullopt;
    std::ostringstream msg;
    msg << "has " << size << " rows but logit has " << n
        << "; every dataset of /detections needs one row per detection";
    return Violation{name, -1, msg.str()};
  };
  if (auto v = check(d.sample.size(), "sample")) return v;
  if (auto v = check(d.label.size(), "label")) return v;
  if (auto v = check(d.matched.size(), "matched")) return v;
  if (auto v = check(d.center_dist.size(), "center_dist")) return v;
  if (d.ego_dist) if (auto v = check(d.ego_dist->size(), "ego_dist")) return v;
  if (d.density) if (auto v = check(d.density->size(), "density")) return v;
  if (d.z_dens) if (auto v = check(d.z_dens->size(), "z_dens")) return v;
  if (d.score_calibrated)
    if (auto v = check(d.score_calibrated->size(), "score_calibrated")) return v;
  if (d.mean) if (auto v = check(d.mean->rows(), "mean")) return v;
  if (d.var) if (auto v = check(d.var->rows(), "var")) return v;
  if (d.gt) if (auto v = check(d.gt->rows(), "gt")) return v;
  if (d.f32.mean) if (auto v = check(d.f32.mean->rows(), "mean")) return v;
  if (d.f32.var) if (auto v = check(d.f32.var->rows(), "var")) return v;
  if (d.f32.gt) if (auto v = check(d.f32.gt->rows(), "gt")) return v;
  if (d.var_calibrated)
    if (auto v = check(d.var_calibrated->rows(), "var_calibrated")) return v;
  if (d.prediction_index)
    if (auto v = check(d.prediction_index->size(), "prediction_index")) return v;
  return std::nullopt;
}

std::optional<Violation> FindRowViolation(const Detections& d, Eigen::Index begin,
                                          Eigen::Index end) {
  if (AllRowsValid(d, begin, end)) return std::nullopt;
  const int num_classes = d.num_classes();
  auto positive = [](double v, int) { return std::isfinite(v) && v > 0.0; };
  auto finite = [](double v, int) { return std::isfinite(v); };
  for (Eigen::Index i = begin; i < end; ++i) {
    const int label = d.label(i);
    if (label < 0 || label >= num_classes) {
      return Row("label", i,
                 "label " + std::to_string(label) + " is outside [0, " +
                     std::to_string(num_classes) + "), the range of class_names");
    }
    if (!std::isfinite(d.logit(i))) {
      return Row("logit", i, "logit is " + Num(d.logit(i)) + "; logits must be finite");
    }
    const std::uint8_t m = d.matched(i);
    if (m > 1) {
      return Row("matched", i,
                 "matched is " + std::to_string(m) + "; it must be 0 or 1");
    }
    if (m == 1) {
      const double cd = d.center_dist(i);
      if (!std::isfinite(cd) || cd < 0.0) {
        return Row("center_dist", i,
                   "matched row has center_dist " + Num(cd) +
                       "; a true positive needs a finite, non-negative centre distance");
      }
    }
    if (d.ego_dist) {
      const double e = (*d.ego_dist)(i);
      if (!std::isfinite(e) || e < 0.0) {
        return Row("ego_dist", i,
                   "ego_dist is " + Num(e) + "; it must be finite and >= 0");
      }
    }
    if (d.density) {
      const double q = (*d.density)(i);
      if (!(q >= 0.0 && q <= 1.0)) {
        return Row("density", i,
                   "density is " + Num(q) + "; the normalised log-density must lie in [0, 1]");
      }
    }
    if (d.z_dens && !std::isfinite((*d.z_dens)(i))) {
      return Row("z_dens", i, "z_dens is " + Num((*d.z_dens)(i)) + "; it must be finite");
    }
    if (d.score_calibrated) {
      const double s = (*d.score_calibrated)(i);
      if (!(s >= 0.0 && s <= 1.0)) {
        return Row("score_calibrated", i,
                   "score_calibrated is " + Num(s) + "; a confidence must lie in [0, 1]");
      }
    }
    if (d.mean) {
      if (auto v = CheckBoxRow(*d.mean, "mean", i, finite, "box values must be finite"))
        return v;
    }
    if (d.f32.mean) {
      if (auto v = CheckBoxRow(*d.f32.mean, "mean", i, finite, "box values must be finite"))
        return v;
    }
    if (d.var) {
      if (auto v = CheckBoxRow(*d.var, "var", i, positive,
                               "variances and kappa must be finite and > 0"))
        return v;
    }
    if (d.f32.var) {
      if (auto v = CheckBoxRow(*d.f32.var, "var", i, positive,
                               "variances and kappa must be finite and > 0"))
        return v;
    }
    if (d.var_calibrated) {
      if (auto v = CheckBoxRow(*d.var_calibrated, "var_calibrated", i, positive,
                               "variances and kappa must be finite and > 0"))
        return v;
    }
    if (d.gt && m == 1) {
      if (auto v = CheckBoxRow(*d.gt, "gt", i, finite,
                               "a matched row needs a finite ground-truth box"))
        return v;
    }
    if (d.f32.gt && m == 1) {
      if (auto v = CheckBoxRow(*d.f32.gt, "gt", i, finite,
                               "a matched row needs a finite ground-truth box"))
        return v;
    }
  }
  return std::nullopt;
}

bool IsValidUtf8(std::string_view s) {
  size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    int extra;
    std::uint32_t cp;
    if (c < 0x80) { ++i; continue; }
    if ((c & 0xE0) == 0xC0) { extra = 1; cp = c & 0x1F; }
    else if ((c & 0xF0) == 0xE0) { extra = 2; cp = c & 0x0F; }
    else if ((c & 0xF8) == 0xF0) { extra = 3; cp = c & 0x07; }
    else return false;
    if (i + static_cast<size_t>(extra) >= s.size()) return false;  // truncated sequence
    for (int k = 1; k <= extra; ++k) {
      const auto b = static_cast<unsigned char>(s[i + static_cast<size_t>(k)]);
      if ((b & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (b & 0x3F);
    }
    const std::uint32_t min[] = {0, 0x80, 0x800, 0x10000};
    if (cp < min[extra] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += static_cast<size_t>(extra) + 1;
  }
  return true;
}

std::optional<Violation> FindClassNamesViolation(const std::vector<std::string>& names) {
  if (names.empty()) return Violation{"class_names", -1, "is empty; it must name every class index"};
  for (size_t c = 0; c < names.size(); ++c) {
    // An empty name cannot head a table row or key a JSON object; it is also
    // what libhdf5 returns for a string whose global-heap entry is damaged.
    if (names[c].empty())
      return Violation{"class_names", -1, "entry " + std::to_string(c) + " is empty; every class needs a name"};
    if (!IsValidUtf8(names[c]))
      return Violation{"class_names", -1,
                       "entry " + std::to_string(c) +
                           " is not valid UTF-8; write the names as UTF-8 text (h5py does for Python str)"};
  }
  if (const auto dup = FirstDuplicate(names)) {
    const auto [e, c] = *dup;
    return Violation{"class_names", -1,
                     "entries " + std::to_string(e) + " and " + std::to_string(c) + " are both '" + names[c] +
                         "'; names must be distinct"};
  }
  return std::nullopt;
}

std::string DescribeMissingBoxes(const Detections& d) {
  const bool mean = d.mean || d.f32.mean, var = d.var || d.f32.var, gt = d.gt || d.f32.gt;
  if (mean && var && gt) return {};
  std::string missing;
  for (auto [name, has] : {std::pair{"mean", mean}, std::pair{"var", var}, std::pair{"gt", gt}}) {
    if (!has) missing += std::string(missing.empty() ? "" : ", ") + name;
  }
  return "needs /detections/mean, var and gt; the file lacks " + missing;
}

}  // namespace calib
