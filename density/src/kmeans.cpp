#include "calib/density/kmeans.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "calib/error.hpp"

namespace calib::density {
namespace {

double SquaredDistance(const RowMatrixXd& a, Eigen::Index i, const RowMatrixXd& b, Eigen::Index j) {
  return (a.row(i) - b.row(j)).squaredNorm();
}

// sklearn's _tolerance: tol times the mean over features of their variance.
double ScaledTolerance(const RowMatrixXd& x, double tol) {
  const Eigen::RowVectorXd mean = x.colwise().mean();
  const double mean_variance =
      (x.rowwise() - mean).array().square().colwise().mean().mean();
  return mean_variance * tol;
}

// Each row's nearest centre (the first on ties).
void AssignLabels(const RowMatrixXd& x, const RowMatrixXd& centers, Eigen::VectorXi& labels) {
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    int best_k = 0;
    for (Eigen::Index k = 0; k < centers.rows(); ++k) {
      const double d = SquaredDistance(x, i, centers, k);
      if (d < best) {
        best = d;
        best_k = static_cast<int>(k);
      }
    }
    labels(i) = best_k;
  }
}

// The centres' means of their rows; an empty cluster takes the row farthest
// from its (old) centre, as sklearn's _relocate_empty_clusters_dense does.
RowMatrixXd UpdateCenters(const RowMatrixXd& x, const RowMatrixXd& old_centers,
                          const Eigen::VectorXi& labels) {
  const Eigen::Index k_count = old_centers.rows();
  RowMatrixXd sums = RowMatrixXd::Zero(k_count, x.cols());
  Eigen::VectorXd weight = Eigen::VectorXd::Zero(k_count);
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    sums.row(labels(i)) += x.row(i);
    weight(labels(i)) += 1;
  }
  std::vector<Eigen::Index> empty;
  for (Eigen::Index k = 0; k < k_count; ++k) {
    if (weight(k) == 0) empty.push_back(k);
  }
  if (!empty.empty()) {
    std::vector<Eigen::Index> order(static_cast<size_t>(x.rows()));
    std::iota(order.begin(), order.end(), Eigen::Index{0});
    Eigen::VectorXd distance(x.rows());
    for (Eigen::Index i = 0; i < x.rows(); ++i) distance(i) = SquaredDistance(x, i, old_centers, labels(i));
    std::stable_sort(order.begin(), order.end(),
                     [&](Eigen::Index a, Eigen::Index b) { return distance(a) > distance(b); });
    for (size_t e = 0; e < empty.size() && e < order.size(); ++e) {
      const Eigen::Index far = order[e];
      sums.row(labels(far)) -= x.row(far);
      weight(labels(far)) -= 1;
      sums.row(empty[e]) = x.row(far);
      weight(empty[e]) = 1;
    }
  }
  RowMatrixXd centers = old_centers;
  for (Eigen::Index k = 0; k < k_count; ++k) {
    if (weight(k) > 0) centers.row(k) = sums.row(k) / weight(k);
  }
  return centers;
}

}  // namespace

bool KMeansOptions::IsValid(std::string* why) const {
  if (clusters < 1) {
    if (why) *why = "clusters must be at least 1";
    return false;
  }
  if (max_iter < 1) {
    if (why) *why = "max_iter must be at least 1";
    return false;
  }
  if (!(tol >= 0) || !std::isfinite(tol)) {
    if (why) *why = "tol must be a finite number >= 0";
    return false;
  }
  return true;
}

Eigen::VectorXi KMeansPlusPlus(const RowMatrixXd& x, int clusters, Rng& rng) {
  const Eigen::Index n = x.rows();
  const int trials = 2 + static_cast<int>(std::log(static_cast<double>(clusters)));
  Eigen::VectorXi chosen(clusters);
  chosen(0) = static_cast<int>(rng.UniformInt(static_cast<std::uint64_t>(n)));
  Eigen::VectorXd closest(n);
  for (Eigen::Index i = 0; i < n; ++i) closest(i) = SquaredDistance(x, chosen(0), x, i);
  double potential = closest.sum();
  Eigen::VectorXd cumulative(n), candidate(n), best_distances(n);
  for (int c = 1; c < clusters; ++c) {
    std::partial_sum(closest.data(), closest.data() + n, cumulative.data());
    double best_potential = std::numeric_limits<double>::infinity();
    Eigen::Index best_id = 0;
    for (int t = 0; t < trials; ++t) {
      const double target = rng.Uniform() * potential;
      // np.searchsorted(side="left"): the first cumulative value >= target.
      Eigen::Index id = std::lower_bound(cumulative.data(), cumulative.data() + n, target) - cumulative.data();
      id = std::min(id, n - 1);
      for (Eigen::Index i = 0; i < n; ++i) candidate(i) = std::min(closest(i), SquaredDistance(x, id, x, i));
      const double p = candidate.sum();
      if (p < best_potential) {  // np.argmin: the first minimum
        best_potential = p;
        best_id = id;
        best_distances = candidate;
      }
    }
    potential = best_potential;
    closest = best_distances;
    chosen(c) = static_cast<int>(best_id);
  }
  return chosen;
}

KMeansResult Lloyd(const RowMatrixXd& x, const RowMatrixXd& initial_centers,
                   const KMeansOptions& options) {
  const double tol = ScaledTolerance(x, options.tol);
  KMeansResult out;
  out.centers = initial_centers;
  Eigen::VectorXi labels = Eigen::VectorXi::Constant(x.rows(), -1), previous = labels;
  bool strict = false;
  int iteration = 0;
  for (iteration = 0; iteration < options.max_iter; ++iteration) {
    AssignLabels(x, out.centers, labels);
    const RowMatrixXd updated = UpdateCenters(x, out.centers, labels);
    const double shift = (updated - out.centers).rowwise().squaredNorm().sum();
    out.centers = updated;
    if (labels == previous) {
      strict = true;
      break;
    }
    if (shift <= tol) break;
    previous = labels;
  }
  if (!strict) AssignLabels(x, out.centers, labels);
  out.labels = labels;
  out.iterations = std::min(iteration + 1, options.max_iter);
  return out;
}

KMeansResult KMeans(const RowMatrixXd& x, const KMeansOptions& options, Rng& rng) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage("k-means options: " + why);
  if (x.rows() < options.clusters) ThrowUsage("k-means: fewer rows than clusters");
  // Centred, as sklearn computes k-means (the labels do not change; the
  // rounding of the distances does).
  const Eigen::RowVectorXd mean = x.colwise().mean();
  const RowMatrixXd centred = x.rowwise() - mean;
  const Eigen::VectorXi seeds = KMeansPlusPlus(centred, options.clusters, rng);
  RowMatrixXd initial(options.clusters, x.cols());
  for (int k = 0; k < options.clusters; ++k) initial.row(k) = centred.row(seeds(k));
  KMeansResult out = Lloyd(centred, initial, options);
  out.centers.rowwise() += mean;
  return out;
}

}  // namespace calib::density
