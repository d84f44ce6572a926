// Differential evolution with scipy.optimize.differential_evolution's
// semantics, so that published settings carry over: the population lives in
// the unit cube and is scaled into the bounds, out-of-bounds trial components
// are redrawn uniformly, the best member is kept at index 0, ties are
// accepted (<=), and the search stops when
// std(energies) <= atol + tol * |mean(energies)|.
#pragma once

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>

#include "calib/fitters/fit_result.hpp"
#include "calib/objectives/objective.hpp"

namespace calib {

enum class DeStrategy {
  kBest1Bin, kRand1Bin, kCurrentToBest1Bin, kRandToBest1Bin, kBest2Bin, kRand2Bin,
  kBest1Exp, kRand1Exp, kCurrentToBest1Exp, kRandToBest1Exp, kBest2Exp, kRand2Exp,
};
enum class DeInit { kLatinHypercube, kSobol, kRandom };
enum class DeUpdating { kImmediate, kDeferred };

// scipy's names: "best1bin", "currenttobest1exp", ...; "latinhypercube",
// "sobol", "random"; "immediate", "deferred".
std::string_view DeStrategyName(DeStrategy s);
std::string_view DeInitName(DeInit i);
std::string_view DeUpdatingName(DeUpdating u);

struct DeOptions {
  // Defaults are scipy's.
  DeStrategy strategy = DeStrategy::kBest1Bin;
  // Population = max(5, popsize * dimension) members (Sobol rounds up to a
  // power of two; strategies that draw k members need at least k + 1).
  // Larger populations explore more and cost proportionally more. At most
  // kMaxPopsize, so that popsize * dimension cannot overflow.
  static constexpr int kMaxPopsize = 10000;
  int popsize = 15;
  // Mutation F; with mutation_lo < mutation_hi, dithered: F is drawn
  // uniformly from [lo, hi) once per generation, which speeds convergence.
  double mutation_lo = 0.5;
  double mutation_hi = 1.0;
  // Crossover probability CR: higher mixes faster but loses diversity.
  double recombination = 0.7;
  // Convergence: std(E) <= atol + tol * |mean(E)|.
  double tol = 0.01;
  double atol = 0.0;
  int maxiter = 1000;
  // 0: unlimited. Otherwise the search stops once this many evaluations
  // have been spent (checked before each evaluation in immediate mode and
  // before each generation in deferred mode).
  std::int64_t max_evaluations = 0;
  DeInit init = DeInit::kLatinHypercube;
  // Immediate updating uses improvements within a generation (scipy's
  // default); deferred updating evaluates the whole trial population at once,
  // in parallel.
  DeUpdating updating = DeUpdating::kImmediate;
  // Run the polish function (a local optimiser) from the best member.
  bool polish = true;
  std::uint64_t seed = 0;
  // Threads for the parallel population evaluations (initial population and
  // deferred updating); 0 = all cores. Results do not depend on it.
  int threads = 0;
  // 0 silent; 1 a line per generation to `log`.
  int verbosity = 0;
  std::ostream* log = nullptr;

  bool IsValid(std::string* error) const;
};

// A local refinement from a starting point (e.g. Ceres); its evaluations are
// added to the DE total and its result kept when it improves on DE's.
using PolishFunction = std::function<FitResult(const std::vector<double>& start)>;

FitResult DifferentialEvolution(const Objective& objective, const Bounds& bounds,
                                const DeOptions& options, const PolishFunction& polish = {});

}  // namespace calib
