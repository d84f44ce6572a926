// One run of calib sweep (sweep.cpp registers its flags): every job of the
// plan fitted on the calibration part of --data and evaluated on its test
// part and on the shifted files. Results are files under --out, each written
// atomically with the fingerprint of what made it; a re-run keeps those whose
// fingerprint matches and redoes the rest, saying why. --shard K/N runs a
// fixed slice of the jobs.
#pragma once

#include "commands/sweep_plan.hpp"

namespace calib::app {

// Runs the sweep `f` describes (its settings resolved); the exit status.
int RunSweep(const SweepFlags& f);

}  // namespace calib::app
