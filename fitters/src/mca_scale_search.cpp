#include "calib/fitters/mca_scale_search.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace calib {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The search runs over mu, the multiplier of the squared residuals q (1 /
// factor, or the factor for a concentration): level k covers row i while
// mu q_i <= H_k, H_k its squared half-width, so its count C_k(mu) = #{q_i <=
// H_k / mu} falls as mu grows, and row i leaves it just past mu = H_k / q_i.
class ScaleProblem {
 public:
  ScaleProblem(std::vector<double> q, McaVariant variant)
      : q_(std::move(q)), levels_(LevelsOf(variant)), variant_(variant),
        n_(static_cast<double>(q_.size())) {
    for (double& x : q_)
      if (std::isnan(x)) x = kInf;
    std::sort(q_.begin(), q_.end());
    zeros_ = static_cast<std::int64_t>(std::upper_bound(q_.begin(), q_.end(), 0.0) - q_.begin());
    for (size_t k = 0; k < levels_.levels.size(); ++k) {
      const double h = levels_.half_widths[k];
      h2_.push_back(h * h);
      varying_.push_back(h > 0.0 && std::isfinite(h));
    }
  }

  size_t Levels() const { return h2_.size(); }
  double SquaredHalfWidth(size_t k) const { return h2_[k]; }
  bool Varying(size_t k) const { return varying_[k]; }
  double Q(std::int64_t i) const { return q_[static_cast<size_t>(i)]; }

  // C_k(mu) for every level; a varying level's count is searched within
  // [lo[k], hi[k]] (counts known to bracket it; null: the whole range).
  std::vector<std::int64_t> Counts(double mu, const std::int64_t* lo = nullptr,
                                   const std::int64_t* hi = nullptr) const {
    std::vector<std::int64_t> c(Levels());
    for (size_t k = 0; k < Levels(); ++k) {
      if (!varying_[k]) {
        c[k] = h2_[k] == 0.0 ? zeros_ : static_cast<std::int64_t>(q_.size());
        continue;
      }
      const auto first = q_.begin() + (lo ? lo[k] : 0);
      const auto last = hi ? q_.begin() + hi[k] : q_.end();
      c[k] = std::upper_bound(first, last, h2_[k] / mu) - q_.begin();
    }
    return c;
  }

  // The area (a fraction, not percent) of the coverage counts c.
  double Area(const std::vector<std::int64_t>& c) const {
    double area = 0.0;
    for (size_t k = 1; k < c.size(); ++k) area += Segment(k, Off(c, k - 1), Off(c, k));
    return area;
  }

  // A lower bound of the area anywhere in (a, b] from the counts at its ends
  // (each count lies between them there): each segment's area is at least
  // its trapezoid of the distances from the diagonal, halved for the
  // toolbox's crossing rule ((d0^2 + d1^2) / (|d0| + |d1|) >= (|d0| + |d1|) / 2).
  double LowerBound(const std::vector<std::int64_t>& at_a, const std::vector<std::int64_t>& at_b) const {
    const double factor = variant_ == McaVariant::kDesign ? 1.0 : 0.5;
    double bound = 0.0, previous = 0.0;
    for (size_t k = 0; k < at_a.size(); ++k) {
      const double hi = Off(at_a, k), lo = Off(at_b, k);
      const double distance = lo > 0.0 ? lo : (hi < 0.0 ? -hi : 0.0);
      if (k > 0) bound += factor * 0.5 * (levels_.levels[k] - levels_.levels[k - 1]) * (previous + distance);
      previous = distance;
    }
    return bound;
  }

  double Off(const std::vector<std::int64_t>& c, size_t k) const {
    return static_cast<double>(c[k]) / n_ - levels_.levels[k];
  }
  double Segment(size_t k, double d0, double d1) const {
    return MiscalibrationSegment(levels_.levels[k] - levels_.levels[k - 1], d0, d1, variant_);
  }

  // Where the minimum can lie: below min_k mu_k^- every level covers more
  // than its share (each |coverage - level| falls as mu grows), above
  // max_k mu_k^+ every level covers less (each grows), so the area is
  // monotone outside. mu_k^- = H_k / q_(floor(t_k) + 1), mu_k^+ = H_k /
  // q_(ceil(t_k)), t_k = p_k n, q_(j) the j-th smallest.
  std::pair<double, double> Window() const {
    double lo = kInf, hi = 0.0;
    for (size_t k = 0; k < Levels(); ++k) {
      if (!varying_[k]) continue;
      const double t = levels_.levels[k] * n_;
      const auto below = std::min(static_cast<size_t>(std::floor(t)), q_.size() - 1);
      const auto at = static_cast<size_t>(std::max(1.0, std::ceil(t))) - 1;
      lo = std::min(lo, h2_[k] / q_[below]);
      hi = std::max(hi, h2_[k] / q_[at]);
    }
    // The toolbox's crossing rule is not monotone in a segment whose one end
    // is level 0 held off the diagonal by exact zeros: no pruning above then.
    if (variant_ == McaVariant::kUncertaintyToolbox && zeros_ > 0) hi = kInf;
    return {lo, hi};
  }

 private:
  std::vector<double> q_;
  const CoverageLevels& levels_;
  McaVariant variant_;
  double n_;
  std::int64_t zeros_ = 0;
  std::vector<double> h2_;
  std::vector<bool> varying_;
};

struct Best {
  double area = kInf;
  double mu = 1.0;
  void Offer(double a, double at) {
    if (a < area) {
      area = a;
      mu = at;
    }
  }
};

// An interval (a, b] of mu with the counts at both ends.
struct Interval {
  double a, b;
  std::vector<std::int64_t> at_a, at_b;
};

// Every breakpoint in (a, b] in order, the area after each group of equal
// ones offered at the geometric midpoint of the stretch it holds on.
void Sweep(const ScaleProblem& p, const Interval& s, std::int64_t* breakpoints, Best* best) {
  struct Breakpoint {
    double mu;
    std::uint32_t level;
  };
  std::vector<Breakpoint> list;
  for (size_t k = 0; k < p.Levels(); ++k) {
    if (!p.Varying(k)) continue;
    for (std::int64_t i = s.at_b[k]; i < s.at_a[k]; ++i)
      list.push_back({p.SquaredHalfWidth(k) / p.Q(i), static_cast<std::uint32_t>(k)});
  }
  *breakpoints += static_cast<std::int64_t>(list.size());
  std::sort(list.begin(), list.end(), [](const Breakpoint& x, const Breakpoint& y) { return x.mu < y.mu; });
  std::vector<std::int64_t> counts = s.at_a;
  double area = p.Area(counts);
  auto around = [&](size_t k) {
    return (k > 0 ? p.Segment(k, p.Off(counts, k - 1), p.Off(counts, k)) : 0.0) +
           (k + 1 < counts.size() ? p.Segment(k + 1, p.Off(counts, k), p.Off(counts, k + 1)) : 0.0);
  };
  for (size_t i = 0; i < list.size();) {
    const double mu = list[i].mu;
    for (; i < list.size() && list[i].mu == mu; ++i) {
      const size_t k = list[i].level;
      area -= around(k);
      --counts[k];
      area += around(k);
    }
    const double next = i < list.size() ? list[i].mu : s.b;
    if (mu >= s.b) break;
    best->Offer(area, std::sqrt(mu) * std::sqrt(next));
  }
}

// Breakpoints an interval may hold before it is swept rather than split.
constexpr std::int64_t kSweepBreakpoints = 512;

}  // namespace

OutputScale BestOutputScale(std::span<const double> squared, bool concentration, double lo, double hi,
                            McaVariant variant) {
  OutputScale out;
  if (squared.empty()) return out;
  const ScaleProblem p(std::vector<double>(squared.begin(), squared.end()), variant);
  const double mu_lo = concentration ? lo : 1.0 / hi, mu_hi = concentration ? hi : 1.0 / lo;
  auto [w_lo, w_hi] = p.Window();
  // w_lo is a breakpoint itself (a row's at mu_k^-): a hair below it the
  // area is the same and no row sits on the point.
  w_lo = std::clamp(w_lo * (1.0 - 1e-12), mu_lo, mu_hi);
  w_hi = std::clamp(w_hi, mu_lo, mu_hi);
  Best best;
  std::vector<Interval> stack;
  Interval root{w_lo, w_hi, p.Counts(w_lo), {}};
  best.Offer(p.Area(root.at_a), w_lo);
  if (w_hi > w_lo) {
    root.at_b = p.Counts(w_hi);
    best.Offer(p.Area(root.at_b), w_hi);
    stack.push_back(std::move(root));
  }
  // Branch and bound: an interval whose lower bound is no better than the
  // best area found is dropped; a small one is swept exactly; a larger one
  // is split at its geometric midpoint (whose area is offered), the half of
  // the lower bound searched first.
  while (!stack.empty()) {
    Interval s = std::move(stack.back());
    stack.pop_back();
    if (p.LowerBound(s.at_a, s.at_b) >= best.area) continue;
    std::int64_t inside = 0;
    for (size_t k = 0; k < s.at_a.size(); ++k) inside += s.at_a[k] - s.at_b[k];
    if (inside <= kSweepBreakpoints) {
      Sweep(p, s, &out.breakpoints, &best);
      continue;
    }
    const double m = std::sqrt(s.a) * std::sqrt(s.b);
    std::vector<std::int64_t> at_m = p.Counts(m, s.at_b.data(), s.at_a.data());
    best.Offer(p.Area(at_m), m);
    Interval left{s.a, m, std::move(s.at_a), at_m}, right{m, s.b, std::move(at_m), std::move(s.at_b)};
    const bool left_first = p.LowerBound(left.at_a, left.at_b) <= p.LowerBound(right.at_a, right.at_b);
    stack.push_back(left_first ? std::move(right) : std::move(left));
    stack.push_back(left_first ? std::move(left) : std::move(right));
  }
  out.factor = concentration ? best.mu : 1.0 / best.mu;
  out.value = 100.0 * best.area;
  return out;
}

}  // namespace calib
