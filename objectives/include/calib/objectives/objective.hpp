// The interface every fitter minimises: a function of a parameter vector,
// optionally with its gradient. One call evaluates the whole data slice; the
// per-detection loop inside is a plain, allocation-free pass.
#pragma once

#include <string>

namespace calib {

class Objective {
 public:
  virtual ~Objective() = default;
  virtual int dimension() const = 0;
  // Name recorded in artefacts: "nll", "brier", "mca", "gaussian-nll".
  virtual std::string name() const = 0;
  // Must be safe to call concurrently from several threads.
  virtual double Value(const double* x) const = 0;
  // Value(x) when it is at most `bound`; otherwise any number above bound
  // (an objective that can prove it sooner, from part of its rows, returns
  // then). Differential evolution keeps a trial only when its energy is at
  // most its target's, so it asks no more than this. Must be safe to call
  // concurrently.
  virtual double ValueUnlessAbove(const double* x, double /*bound*/) const { return Value(x); }
  virtual bool HasGradient() const { return false; }
  // Value and gradient (dimension() entries); only when HasGradient().
  virtual double ValueAndGradient(const double* x, double* gradient) const;
  virtual bool HasHessian() const { return false; }
  // Value, gradient and Hessian (dimension()^2 entries, row-major, symmetric);
  // only when HasHessian().
  virtual double ValueGradientHessian(const double* x, double* gradient, double* hessian) const;
};

// Sums over n rows into means: gradient[0, k) divided by n in place, and the
// packed upper triangle `packed` (maps::PackedIndex) divided by n into the
// full row-major k x k `hessian`.
void UnpackMeanHessian(int k, const double* packed, double n, double* gradient, double* hessian);

}  // namespace calib
