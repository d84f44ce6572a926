// The auto route's search of a smooth objective (docs/fitting.md): local
// Newton solves (box_newton.hpp) from every named start, then from
// quasi-random points as long as no two solves agree on the lowest minimum
// found, the best result kept.
#pragma once

#include <string>
#include <vector>

#include "calib/fitters/box_newton.hpp"
#include "calib/fitters/fit_result.hpp"
#include "calib/objectives/objective.hpp"

namespace calib {

struct MultiStartOptions {
  NewtonOptions local;
  // Points of the Sobol sequence in the box tried after the named starts
  // while no two solves agree on the best minimum (docs/fitting.md has the
  // measurements behind the default).
  int quasi_random_starts = 8;
  // Slices of fewer rows also start from the grid of saturated gains, and
  // every named start is solved (SmoothStarts): the NLL of a small slice has
  // basins there that the others miss (docs/fitting.md: every one measured
  // was in a slice of at most 1,146 rows).
  std::int64_t grid_below_rows = 8192;
  // Two solves agree when their objective values differ by at most this
  // much relative to the larger (1 where that is below 1).
  double agreement = 1e-10;

  bool IsValid(std::string* error) const;
};

// One start: a name for the record and a point; with `hold` (not empty), a
// first solve holds the parameters it marks at the point's values and the
// second frees them all from where the first ended (the naive method's
// optimum: the density gains held at 0).
struct NamedStart {
  std::string name;
  std::vector<double> x;
  std::vector<bool> hold;
  // Takes the parameters that `around` does not mark from where the start
  // named "naive" ended (when it ran before this one): the gain grid around
  // the naive optimum.
  std::vector<bool> around;
};

// The best local minimum from `starts` and then from the Sobol points
// "sobol-1", "sobol-2", ...: with `every_named`, every one of `starts` is
// solved, and a Sobol point only while no two solves agree on the best
// value; without, they are solved in order until two agree. Its FitResult:
// fitter "auto", the best solve's point, value and convergence, the
// evaluations and iterations of every solve, `starts` recording each solve
// (the kept one marked) and `minima`.
FitResult MultiStartNewton(const Objective& objective, const Bounds& bounds,
                           const std::vector<NamedStart>& starts, bool every_named,
                           const MultiStartOptions& options);

// The default starts of a smooth map: the local minima of the neighbouring
// threshold's fit ("warm-1", ...; `warm`, lowest first), the naive method's
// optimum when the map has density gains (traits' density_gain, held at the
// identity's 0; its solve begins at `naive_from`, the neighbouring
// threshold's naive optimum, or at the identity where that is empty), the identity, and, for a map with gains, the grid of the
// gains at 0 or at 0.9 of either bound (3^g - 1 starts), the other
// parameters the naive optimum's: where a gain saturates, phi(s z) is a step
// in the sign of z, and the NLL has basins there that the other starts
// miss; some appear only at some thresholds (docs/fitting.md).
std::vector<NamedStart> SmoothStarts(const std::vector<double>& identity, const std::vector<bool>& gains,
                                     const std::vector<std::vector<double>>& warm, const Bounds& bounds,
                                     bool with_grid, const std::vector<double>& naive_from = {});

// Auto's search of a smooth map's objective over `rows` rows: SmoothStarts
// (the grid, and every start solved, below options.grid_below_rows) and
// MultiStartNewton. With `one_basin` (the caller knows that the objective has
// no local minimum in the box but the global one: docs/fitting.md, "One
// basin"), a single solve from the first
// warm start, else the identity, and the multi-start search only when that
// solve does not converge.
FitResult AutoSmoothFit(const Objective& objective, const Bounds& bounds, const std::vector<double>& identity,
                        const std::vector<bool>& gains, const std::vector<std::vector<double>>& warm,
                        std::int64_t rows, bool one_basin, const MultiStartOptions& options,
                        const std::vector<double>& naive_from = {});

}  // namespace calib
