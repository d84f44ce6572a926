#include "calib/fitters/differential_evolution.hpp"
#include "calib/fitters/fit_settings.hpp"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <ostream>
#include <string>

#include "calib/error.hpp"
#include "calib/fitters/sobol.hpp"
#include "calib/rng.hpp"

namespace calib {
namespace {

constexpr std::array<std::string_view, 12> kStrategyNames = {
    "best1bin", "rand1bin", "currenttobest1bin", "randtobest1bin", "best2bin", "rand2bin",
    "best1exp", "rand1exp", "currenttobest1exp", "randtobest1exp", "best2exp", "rand2exp"};

bool IsExponential(DeStrategy s) { return static_cast<int>(s) >= 6; }

// The mutation rule without its crossover.
enum class Rule { kBest1, kRand1, kCurrentToBest1, kRandToBest1, kBest2, kRand2 };
Rule RuleOf(DeStrategy s) { return static_cast<Rule>(static_cast<int>(s) % 6); }

// Members drawn besides the candidate; scipy draws five and uses a prefix.
int SamplesNeeded(Rule r) {
  switch (r) {
    case Rule::kBest1: case Rule::kCurrentToBest1: return 2;
    case Rule::kRand1: case Rule::kRandToBest1: return 3;
    case Rule::kBest2: return 4;
    case Rule::kRand2: return 5;
  }
  return 5;
}

double Sanitise(double e) { return std::isnan(e) ? std::numeric_limits<double>::infinity() : e; }

class Solver {
 public:
  Solver(const Objective& f, const Bounds& b, const DeOptions& o)
      : f_(f), o_(o), n_(b.dimension()), rng_(o.seed) {
    for (int j = 0; j < n_; ++j) {
      center_.push_back(0.5 * (b.lower[j] + b.upper[j]));
      width_.push_back(std::abs(b.upper[j] - b.lower[j]));
    }
    rule_ = RuleOf(o.strategy);
    members_ = std::max({5, o.popsize * n_, SamplesNeeded(rule_) + 1});
    if (o.init == DeInit::kSobol) {
      int p = 1;
      while (p < members_) p *= 2;
      members_ = p;
    }
    pop_.assign(static_cast<size_t>(members_ * n_), 0.0);
    energy_.assign(static_cast<size_t>(members_), std::numeric_limits<double>::infinity());
    scale_ = o.mutation_lo;
  }

  FitResult Run(const PolishFunction& polish) {
    const auto start = std::chrono::steady_clock::now();
    Initialise();
    EvaluateAll(pop_, energy_);
    PromoteLowest();
    FitResult r;
    r.fitter = "de";
    bool converged = false, budget_hit = false;
    int nit = 0;
    for (nit = 1; nit <= o_.maxiter; ++nit) {
      if (o_.mutation_lo < o_.mutation_hi) scale_ = rng_.Uniform(o_.mutation_lo, o_.mutation_hi);
      budget_hit = o_.updating == DeUpdating::kImmediate ? GenerationImmediate()
                                                         : GenerationDeferred();
      converged = Converged();
      if (o_.verbosity > 0 && o_.log) {
        *o_.log << "de generation " << nit << ": best " << energy_[0] << ", spread "
                << Spread() << ", " << accepted_ << " trials accepted so far\n";
      }
      if (budget_hit || converged) break;
    }
    r.generations = std::min(nit, o_.maxiter);
    r.converged = converged;
    r.message = converged ? "converged (std(E) <= atol + tol |mean(E)|)"
                : budget_hit ? "maximum number of evaluations reached"
                             : "maximum number of generations reached";
    // How many trials replaced their target: an accepted trial's energy joins
    // the population, so no screening of trials could spare its evaluation.
    r.message += "; " + std::to_string(accepted_) + " of " + std::to_string(nfev_ - members_) +
                 " trials accepted";
    r.x = Scaled(&pop_[0]);
    r.value = energy_[0];
    if (o_.polish && polish) {
      const FitResult p = polish(r.x);
      nfev_ += p.evaluations;
      if (p.value < r.value) {
        r.x = p.x;
        r.value = p.value;
      }
    }
    r.evaluations = nfev_;
    r.accepted_trials = accepted_;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
  }

 private:
  double* Member(std::vector<double>& pop, int i) { return &pop[static_cast<size_t>(i * n_)]; }

  std::vector<double> Scaled(const double* unit) const {
    std::vector<double> x(static_cast<size_t>(n_));
    for (int j = 0; j < n_; ++j) x[j] = center_[j] + (unit[j] - 0.5) * width_[j];
    return x;
  }

  // Called concurrently (initial population, deferred updating): the scaled
  // point lives on the stack for the dimensions of the method table.
  // With a finite `bound` (a trial's target energy), the energy only when it
  // is at most bound, else some number above it (Objective::
  // ValueUnlessAbove): the trial is kept or not exactly as with its energy.
  double Evaluate(const double* unit,
                  double bound = std::numeric_limits<double>::infinity()) const {
    const auto value = [&](const double* x) {
      return Sanitise(std::isinf(bound) ? f_.Value(x) : f_.ValueUnlessAbove(x, bound));
    };
    constexpr int kStack = 16;
    if (n_ > kStack) return value(Scaled(unit).data());
    double x[kStack];
    for (int j = 0; j < n_; ++j) x[j] = center_[j] + (unit[j] - 0.5) * width_[j];
    return value(x);
  }

  void Initialise() {
    const int m = members_;
    switch (o_.init) {
      case DeInit::kRandom:
        for (double& v : pop_) v = rng_.Uniform();
        break;
      case DeInit::kLatinHypercube: {
        const double seg = 1.0 / m;
        std::vector<double> samples(pop_.size());
        for (int i = 0; i < m; ++i)
          for (int j = 0; j < n_; ++j)
            samples[static_cast<size_t>(i * n_ + j)] = seg * rng_.Uniform() + static_cast<double>(i) / m;
        for (int j = 0; j < n_; ++j) {
          std::vector<int> order(static_cast<size_t>(m));
          for (int i = 0; i < m; ++i) order[i] = i;
          for (int i = m - 1; i > 0; --i)
            std::swap(order[i], order[rng_.UniformInt(static_cast<std::uint64_t>(i) + 1)]);
          for (int i = 0; i < m; ++i)
            pop_[static_cast<size_t>(i * n_ + j)] = samples[static_cast<size_t>(order[i] * n_ + j)];
        }
        break;
      }
      case DeInit::kSobol: {
        const std::vector<double> points = ScrambledSobol(m, n_, rng_);
        pop_ = points;
        break;
      }
    }
  }

  // bounds: null, or each member's bound for Evaluate.
  void EvaluateAll(const std::vector<double>& pop, std::vector<double>& energy,
                   const std::vector<double>* bounds = nullptr) {
    auto body = [&] {
      tbb::parallel_for(0, members_, [&](int i) {
        const auto k = static_cast<size_t>(i);
        energy[k] = Evaluate(&pop[k * static_cast<size_t>(n_)],
                             bounds ? (*bounds)[k] : std::numeric_limits<double>::infinity());
      });
    };
    if (o_.threads > 0) {
      tbb::task_arena arena(o_.threads);
      arena.execute(body);
    } else {
      body();
    }
    nfev_ += members_;
  }

  void PromoteLowest() {
    const auto best = static_cast<int>(std::min_element(energy_.begin(), energy_.end()) - energy_.begin());
    if (best == 0) return;
    std::swap(energy_[0], energy_[static_cast<size_t>(best)]);
    std::swap_ranges(Member(pop_, 0), Member(pop_, 0) + n_, Member(pop_, best));
  }

  // Up to five distinct members other than `candidate`, uniformly at random.
  std::array<int, 5> SelectSamples(int candidate) {
    std::vector<int>& idx = sample_scratch_;
    idx.clear();
    for (int i = 0; i < members_; ++i)
      if (i != candidate) idx.push_back(i);
    std::array<int, 5> out{};
    const int take = std::min<int>(5, static_cast<int>(idx.size()));
    for (int k = 0; k < take; ++k) {
      const auto pick = k + static_cast<int>(rng_.UniformInt(static_cast<std::uint64_t>(idx.size() - k)));
      std::swap(idx[static_cast<size_t>(k)], idx[static_cast<size_t>(pick)]);
      out[static_cast<size_t>(k)] = idx[static_cast<size_t>(k)];
    }
    return out;
  }

  void Mutate(int candidate, double* trial) {
    const double* current = Member(pop_, candidate);
    std::copy(current, current + n_, trial);
    const int fill = static_cast<int>(rng_.UniformInt(static_cast<std::uint64_t>(n_)));
    const auto r = SelectSamples(candidate);
    auto p = [&](int i) { return Member(pop_, i); };
    const double* best = p(0);
    std::vector<double>& bprime = bprime_scratch_;
    bprime.assign(static_cast<size_t>(n_), 0.0);
    for (int j = 0; j < n_; ++j) {
      const double F = scale_;
      switch (rule_) {
        case Rule::kBest1: bprime[j] = best[j] + F * (p(r[0])[j] - p(r[1])[j]); break;
        case Rule::kRand1: bprime[j] = p(r[0])[j] + F * (p(r[1])[j] - p(r[2])[j]); break;
        case Rule::kCurrentToBest1:
          bprime[j] = current[j] + F * (best[j] - current[j] + p(r[0])[j] - p(r[1])[j]);
          break;
        case Rule::kRandToBest1: {
          double v = p(r[0])[j];
          v += F * (best[j] - v);
          v += F * (p(r[1])[j] - p(r[2])[j]);
          bprime[j] = v;
          break;
        }
        case Rule::kBest2:
          bprime[j] = best[j] + F * (p(r[0])[j] + p(r[1])[j] - p(r[2])[j] - p(r[3])[j]);
          break;
        case Rule::kRand2:
          bprime[j] = p(r[0])[j] + F * (p(r[1])[j] + p(r[2])[j] - p(r[3])[j] - p(r[4])[j]);
          break;
      }
    }
    std::vector<char>& cross = cross_scratch_;
    cross.assign(static_cast<size_t>(n_), 0);
    for (int j = 0; j < n_; ++j) cross[j] = rng_.Uniform() < o_.recombination;
    if (!IsExponential(o_.strategy)) {
      cross[static_cast<size_t>(fill)] = true;
      for (int j = 0; j < n_; ++j)
        if (cross[j]) trial[j] = bprime[j];
    } else {
      cross[0] = true;
      int at = fill;
      for (int i = 0; i < n_ && cross[static_cast<size_t>(i)]; ++i) {
        trial[at] = bprime[static_cast<size_t>(at)];
        at = (at + 1) % n_;
      }
    }
    // Components outside the unit cube are redrawn uniformly.
    for (int j = 0; j < n_; ++j)
      if (trial[j] > 1.0 || trial[j] < 0.0) trial[j] = rng_.Uniform();
  }

  bool BudgetLeft() const { return o_.max_evaluations <= 0 || nfev_ < o_.max_evaluations; }

  // Returns true when the evaluation budget stopped the generation.
  bool GenerationImmediate() {
    std::vector<double> trial(static_cast<size_t>(n_));
    for (int c = 0; c < members_; ++c) {
      if (!BudgetLeft()) return true;
      Mutate(c, trial.data());
      const double e = Evaluate(trial.data(), energy_[static_cast<size_t>(c)]);
      ++nfev_;
      if (e <= energy_[static_cast<size_t>(c)]) {
        ++accepted_;
        std::copy(trial.begin(), trial.end(), Member(pop_, c));
        energy_[static_cast<size_t>(c)] = e;
        if (e <= energy_[0]) PromoteLowest();
      }
    }
    return false;
  }

  bool GenerationDeferred() {
    if (!BudgetLeft()) return true;
    std::vector<double> trials(pop_.size());
    for (int c = 0; c < members_; ++c) Mutate(c, &trials[static_cast<size_t>(c * n_)]);
    std::vector<double> energies(energy_.size());
    EvaluateAll(trials, energies, &energy_);
    for (int c = 0; c < members_; ++c) {
      if (energies[static_cast<size_t>(c)] <= energy_[static_cast<size_t>(c)]) {
        ++accepted_;
        std::copy(&trials[static_cast<size_t>(c * n_)], &trials[static_cast<size_t>(c * n_)] + n_,
                  Member(pop_, c));
        energy_[static_cast<size_t>(c)] = energies[static_cast<size_t>(c)];
      }
    }
    PromoteLowest();
    return false;
  }

  double Spread() const {
    double mean = 0.0;
    for (double e : energy_) mean += e;
    mean /= members_;
    double var = 0.0;
    for (double e : energy_) var += (e - mean) * (e - mean);
    return std::sqrt(var / members_);
  }

  bool Converged() const {
    double mean = 0.0;
    for (double e : energy_) {
      if (!std::isfinite(e)) return false;
      mean += e;
    }
    mean /= members_;
    return Spread() <= o_.atol + o_.tol * std::abs(mean);
  }

  const Objective& f_;
  const DeOptions& o_;
  int n_;
  Rng rng_;
  Rule rule_;
  int members_ = 0;
  std::vector<double> center_, width_, pop_, energy_;
  // Reused by Mutate (one candidate at a time) so that a generation allocates
  // nothing: small class slices cost little more than the bookkeeping.
  std::vector<int> sample_scratch_;
  std::vector<double> bprime_scratch_;
  std::vector<char> cross_scratch_;
  double scale_ = 0.5;
  std::int64_t nfev_ = 0;
  std::int64_t accepted_ = 0;  // trials that replaced their target member
};

}  // namespace

std::string_view DeStrategyName(DeStrategy s) { return kStrategyNames[static_cast<size_t>(s)]; }

std::string_view DeInitName(DeInit i) {
  switch (i) {
    case DeInit::kLatinHypercube: return "latinhypercube";
    case DeInit::kSobol: return "sobol";
    case DeInit::kRandom: return "random";
  }
  return "?";
}

std::string_view DeUpdatingName(DeUpdating u) {
  return u == DeUpdating::kImmediate ? "immediate" : "deferred";
}

bool DeOptions::IsValid(std::string* error) const {
  // The ranges of the settings table (fit_settings.hpp), the same the
  // command line and Python check.
  if (!InSettingRange("de-popsize", popsize, "popsize", error) ||
      !InSettingRange("de-recombination", recombination, "recombination", error) ||
      !InSettingRange("de-tol", tol, "tol", error) || !InSettingRange("de-atol", atol, "atol", error) ||
      !InSettingRange("de-maxiter", maxiter, "maxiter", error) ||
      !InSettingRange("threads", threads, "threads", error))
    return false;
  // F = 0 never leaves the base vector; dithering draws from [lo, hi).
  if (!(mutation_lo >= 0.0 && mutation_lo <= mutation_hi && mutation_hi > 0.0 && mutation_hi <= 2.0)) {
    *error = "mutation must satisfy 0 <= lo <= hi <= 2 with hi > 0";
    return false;
  }
  return true;
}

FitResult DifferentialEvolution(const Objective& objective, const Bounds& bounds,
                                const DeOptions& options, const PolishFunction& polish) {
  std::string why;
  if (!options.IsValid(&why)) ThrowUsage("differential evolution: " + why);
  if (!bounds.IsValid(&why)) ThrowUsage("differential evolution: " + why);
  if (bounds.dimension() != objective.dimension()) {
    ThrowUsage("differential evolution: bounds and objective differ in dimension");
  }
  Solver solver(objective, bounds, options);
  return solver.Run(polish);
}

}  // namespace calib
