// Flag text to typed values: the command line's own parsers beside the fit
// settings' syntax (calib/fitters/setting_text.hpp, included here so that
// ParseThresholdGrid, ParsePart and the name parsers keep this header): the
// CLI11 validators of the other commands' numbers, shards, the part a
// fraction leaves, and outputs over inputs. Every parser throws a usage
// Error (exit 2) whose message names the flag and states what it accepts.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "calib/bootstrap.hpp"
#include "calib/fitters/setting_text.hpp"
#include "calib/split.hpp"

namespace calib::app {

// --interval of calib evaluate: percentile or basic.
IntervalKind ParseIntervalKind(std::string_view text, std::string_view flag);

// "K/N" with 1 <= K <= N <= 100000, decimal digits only.
std::pair<int, int> ParseShard(std::string_view text, std::string_view flag);

// CLI11 validators of a flag's text with the settings' number syntax (the
// error becomes "FLAG: message", exit 2), for the flags that are not fit
// settings (synth's sizes, apply's threshold, the sweep's jobs).
CLI::Validator IntegerIn(std::int64_t lo, std::int64_t hi);
CLI::Validator RealIn(double lo, bool lo_open, double hi, bool hi_open);
// An unsigned 64-bit integer: decimal digits only, at most 18446744073709551615.
CLI::Validator Seed();

// The rows of `part` (SelectPart), refusing a fraction (usage error naming
// `flag`) that leaves the calibration or the test part of `file` without a
// sample, e.g. --calib-fraction 1e-300.
std::vector<Eigen::Index> SelectNonEmptyPart(const Int64Array& sample, Part part, double fraction,
                                             std::string_view flag, const std::string& file);

// Refuses an output path that is the same file as one of the inputs
// (filesystem equivalence, so ./x.h5 and x.h5 and hard links match): a usage
// Error naming both flags. Either path may not exist yet; "-" is stdout.
void RefuseOutputOverInput(const std::string& out, std::string_view out_flag, const std::string& in,
                           std::string_view in_flag);

}  // namespace calib::app
