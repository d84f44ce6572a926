// k-means as scikit-learn 1.2's KMeans(n_init=1) runs it to initialise a
// GaussianMixture: the data centred on their mean, k-means++ seeding with
// 2 + floor(ln k) local trials, then Lloyd iterations until the labels stop
// changing or the centres move by at most tol times the mean variance of the
// features (squared shift summed over centres), at most max_iter times,
// empty clusters given the points farthest from their centres. The random
// draws are calib's (Rng), not numpy's: the same algorithm, other numbers.
#pragma once

#include <Eigen/Core>
#include <string>

#include "calib/density/features.hpp"
#include "calib/rng.hpp"

namespace calib::density {

struct KMeansOptions {
  int clusters = 1;
  int max_iter = 300;
  double tol = 1e-4;

  bool IsValid(std::string* why) const;
};

struct KMeansResult {
  RowMatrixXd centers;    // [k, D], in the data's own coordinates
  Eigen::VectorXi labels;  // [n], the nearest centre of each row
  int iterations = 0;
};

// k-means++ seeding (sklearn's _kmeans_plusplus) on rows x: indices of the
// chosen rows in order.
Eigen::VectorXi KMeansPlusPlus(const RowMatrixXd& x, int clusters, Rng& rng);

// Lloyd iterations from `initial_centers` (sklearn's _kmeans_single_lloyd).
KMeansResult Lloyd(const RowMatrixXd& x, const RowMatrixXd& initial_centers,
                   const KMeansOptions& options);

// Seeding then Lloyd; x needs at least `clusters` rows.
KMeansResult KMeans(const RowMatrixXd& x, const KMeansOptions& options, Rng& rng);

}  // namespace calib::density
