#include "calib/fitters/multi_start.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "calib/error.hpp"
#include "calib/fitters/sobol.hpp"

#include <tbb/parallel_for.h>

namespace calib {
namespace {

bool Agree(double a, double b, double tolerance) {
  return std::abs(a - b) <= tolerance * std::max({1.0, std::abs(a), std::abs(b)});
}

constexpr size_t kMaxMinima = 4;

// Adds r's point to the distinct minima (by value), lowest first.
void AddMinimum(const FitResult& r, double tolerance, std::vector<std::pair<double, std::vector<double>>>* minima) {
  for (const auto& m : *minima)
    if (Agree(m.first, r.value, tolerance)) return;
  minima->emplace_back(r.value, r.x);
  std::stable_sort(minima->begin(), minima->end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  if (minima->size() > kMaxMinima) minima->pop_back();
}

// One start's solve: with `hold`, first with those parameters held, then
// with all free from where it ended. A solve that fails (the objective not
// finite at its start) ends at +inf and is never kept.
FitResult SolveFrom(const Objective& objective, const Bounds& bounds, const NamedStart& start,
                    const NewtonOptions& local) {
  try {
    if (start.hold.empty()) return BoxNewton(objective, bounds, start.x, local);
    const FitResult held = BoxNewton(objective, bounds, start.x, local, start.hold);
    FitResult r = BoxNewton(objective, bounds, held.x, local);
    r.evaluations += held.evaluations;
    r.generations += held.generations;
    r.naive = held.x;
    return r;
  } catch (const Error& e) {
    if (e.code() != ErrorCode::kFitFailed) throw;
    FitResult failed;
    failed.x = start.x;
    failed.value = std::numeric_limits<double>::infinity();
    failed.message = e.what();
    return failed;
  }
}

// Sobol point `index` (1, 2, ...; the sequence's first point, the box's lower
// corner, is skipped) scaled into the box.
std::vector<NamedStart> SobolStarts(const Bounds& bounds, int count) {
  std::vector<NamedStart> out;
  if (count <= 0) return out;
  const int k = bounds.dimension();
  const std::vector<double> unit = SobolPoints(count + 1, k);
  for (int i = 1; i <= count; ++i) {
    NamedStart s;
    s.name = "sobol-" + std::to_string(i);
    for (int j = 0; j < k; ++j)
      s.x.push_back(bounds.lower[j] + (bounds.upper[j] - bounds.lower[j]) * unit[static_cast<size_t>(i * k + j)]);
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace

bool MultiStartOptions::IsValid(std::string* error) const {
  if (quasi_random_starts < 0 || quasi_random_starts > 1024) {
    *error = "auto quasi_random_starts must lie in [0, 1024]";
    return false;
  }
  if (grid_below_rows < 0) {
    *error = "auto grid_below_rows must be >= 0";
    return false;
  }
  if (!(agreement >= 0.0) || !std::isfinite(agreement)) {
    *error = "auto agreement must be a finite number >= 0";
    return false;
  }
  return local.IsValid(error);
}

FitResult MultiStartNewton(const Objective& objective, const Bounds& bounds,
                           const std::vector<NamedStart>& starts, bool every_named,
                           const MultiStartOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage(why);
  const auto t0 = std::chrono::steady_clock::now();
  FitResult best;
  best.value = std::numeric_limits<double>::infinity();
  size_t kept = 0;
  std::int64_t evaluations = 0, iterations = 0;
  std::vector<StartRecord> records;
  std::vector<std::pair<double, std::vector<double>>> minima;
  bool agreed = false;  // two solves ended at the best value found
  std::vector<FitResult> solved(starts.size());
  std::vector<double> naive;  // where the naive start ended
  auto solve = [&](size_t i) {
    NamedStart start = starts[i];
    if (!start.around.empty() && !naive.empty())
      for (size_t j = 0; j < start.x.size(); ++j)
        if (!start.around[j]) start.x[j] = naive[j];
    solved[i] = SolveFrom(objective, bounds, start, options.local);
  };
  auto take = [&](const std::string& name, const FitResult& r) {
    evaluations += r.evaluations;
    iterations += r.generations;
    records.push_back({"", name, r.value, r.evaluations, r.converged, false});
    if (!std::isfinite(r.value)) return;
    AddMinimum(r, options.agreement, &minima);
    if (std::isfinite(best.value) && Agree(r.value, best.value, options.agreement)) agreed = true;
    else if (r.value < best.value) agreed = false;
    if (r.value < best.value) {
      best = r;
      kept = records.size() - 1;
    }
  };
  // Starts are solved in parallel, each into its own slot, and taken in
  // their order, so the outcome does not depend on the threads.
  if (every_named) {
    // The grid starts from the naive optimum: that one first.
    size_t first = starts.size();
    for (size_t i = 0; i < starts.size(); ++i)
      if (starts[i].name == "naive") first = i;
    if (first < starts.size()) {
      solve(first);
      naive = solved[first].x;
    }
    tbb::parallel_for(size_t{0}, starts.size(), [&](size_t i) {
      if (i != first) solve(i);
    });
    for (size_t i = 0; i < starts.size(); ++i) take(starts[i].name, solved[i]);
  } else {
    // Two at a time (the two cores), until two solves agree.
    for (size_t from = 0; from < starts.size() && !agreed; from += 2) {
      const size_t to = std::min(starts.size(), from + 2);
      tbb::parallel_for(from, to, [&](size_t i) { solve(i); });
      for (size_t i = from; i < to; ++i) take(starts[i].name, solved[i]);
    }
  }
  // Then quasi-random points, one at a time, while no two solves agree.
  for (const NamedStart& start : SobolStarts(bounds, options.quasi_random_starts)) {
    if (agreed) break;
    take(start.name, SolveFrom(objective, bounds, start, options.local));
  }
  if (!std::isfinite(best.value)) {
    throw Error(ErrorCode::kFitFailed, "auto: no start reached a finite objective value (" + best.message + ")");
  }
  records[kept].kept = true;
  std::ostringstream msg;
  msg << (agreed ? "two starts agree" : "no two starts agree (every start tried)") << "; kept "
      << records[kept].start << " (" << records.size() << " starts): " << best.message;
  best.fitter = "auto";
  best.evaluations = evaluations;
  best.generations = iterations;
  best.message = msg.str();
  best.starts = std::move(records);
  best.minima.clear();
  for (auto& m : minima) best.minima.push_back(std::move(m.second));
  best.naive.clear();
  for (size_t i = 0; i < starts.size(); ++i)
    if (starts[i].name == "naive") best.naive = solved[i].naive;
  best.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return best;
}

std::vector<NamedStart> SmoothStarts(const std::vector<double>& identity, const std::vector<bool>& gains,
                                     const std::vector<std::vector<double>>& warm, const Bounds& bounds,
                                     bool with_grid, const std::vector<double>& naive_from) {
  std::vector<NamedStart> starts;
  for (size_t i = 0; i < warm.size(); ++i) starts.push_back({"warm-" + std::to_string(i + 1), warm[i], {}, {}});
  std::vector<size_t> gain;
  for (size_t j = 0; j < gains.size(); ++j)
    if (gains[j]) gain.push_back(j);
  if (!gain.empty()) starts.push_back({"naive", naive_from.empty() ? identity : naive_from, gains, {}});
  starts.push_back({"identity", identity, {}, {}});
  if (!with_grid) return starts;
  // Each gain below (-), at 0 (0) or above (+): the grid of 3^g points but
  // the naive start's (all at 0), in the order of a base-3 count.
  size_t points = 1;
  for (size_t i = 0; i < gain.size(); ++i) points *= 3;
  for (size_t c = 1; c < points; ++c) {
    NamedStart s{"gains ", identity, {}, gains};
    size_t digits = c;
    for (size_t i = 0; i < gain.size(); ++i, digits /= 3) {
      const size_t j = gain[i];
      constexpr int kSign[3] = {0, 1, -1};
      const int sign = kSign[digits % 3];
      const double mid = 0.5 * (bounds.lower[j] + bounds.upper[j]), half = 0.5 * (bounds.upper[j] - bounds.lower[j]);
      s.x[j] = sign == 0 ? identity[j] : mid + 0.9 * sign * half;
      s.name += sign == 0 ? '0' : (sign > 0 ? '+' : '-');
    }
    starts.push_back(std::move(s));
  }
  return starts;
}

}  // namespace calib

namespace calib {

FitResult AutoSmoothFit(const Objective& objective, const Bounds& bounds, const std::vector<double>& identity,
                        const std::vector<bool>& gains, const std::vector<std::vector<double>>& warm,
                        std::int64_t rows, bool one_basin, const MultiStartOptions& options,
                        const std::vector<double>& naive_from) {
  if (one_basin) {
    // Any converged solve ends at the global minimum: a second start could
    // only agree with it.
    const NamedStart first = warm.empty() ? NamedStart{"identity", identity, {}, {}}
                                          : NamedStart{"warm-1", warm.front(), {}, {}};
    MultiStartOptions once = options;
    once.quasi_random_starts = 0;
    FitResult r = MultiStartNewton(objective, bounds, {first}, true, once);
    if (r.converged) {
      // MultiStartNewton's "...; kept <start> (1 starts): <the solve's message>".
      const size_t solve = r.message.find("): ");
      r.message = "one basin (a converged solve is the global minimum); " + r.starts.front().start + ": " +
                  (solve == std::string::npos ? r.message : r.message.substr(solve + 3));
      return r;
    }
  }
  const bool small = rows < options.grid_below_rows;
  return MultiStartNewton(objective, bounds, SmoothStarts(identity, gains, warm, bounds, small, naive_from), small,
                          options);
}

}  // namespace calib
