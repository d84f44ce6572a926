// Golden vectors of an artefact's fit: a fixed set of detections that probes
// every class and every regime of its map, with the outputs `calib apply`
// gives them. Every export carries them so that a deployed copy can prove it
// computes what calib computed.
#pragma once

#include "calib/artefact.hpp"

namespace calib {

struct GoldenVectors {
  // Inputs, one row per case.
  Eigen::ArrayXi label;
  Eigen::ArrayXd logit;     // classification
  Eigen::ArrayXd density;   // what the runtime's `density` argument takes: the
                            // raw density, or z_dens where the fit used it; 0
                            // where the method ignores density
  Eigen::ArrayXd ego_dist;  // regression
  BoxArray var;             // regression: sigma^2, kappa in column 6
  // Expected outputs, `calib apply`'s on the scalar path (MapPath::kScalar:
  // the scalar definitions, which the runtime and an exported header run, so
  // that they reproduce them to the bit; `calib apply` itself, on the SIMD
  // passes, is within a few doubles).
  Eigen::ArrayXd confidence;  // classification
  BoxArray variance;          // regression

  Eigen::Index size() const { return label.size(); }
};

// For each class: for classification, logits from -9 to 9 and, for IR, HB and
// DA-IR, logits at and between the map's knots or bin edges; for regression,
// three variance scales and three ego distances. Density-aware methods cross
// these with densities at mu - 1.5 sigma, mu and mu + 1.5 sigma of the class
// (clipped to [0, 1]), or z_dens of -1.5, 0 and 1.5. Then 24 pseudo-random
// probes per class (fixed seed): logits in [-8, 8] or variance scales in
// [e^-2, e^2] and ego distances in [1, 80] m, densities within 3 sigma.
GoldenVectors MakeGoldenVectors(const Artefact& a, const ThresholdFit& f);

}  // namespace calib
