// Flag text to typed values: the one place where the command line's words
// and numbers become the enums, grids and numbers the libraries take. Every
// parser throws a usage Error (exit 2) whose message names the flag and
// states what it accepts; the libraries know nothing of flag text.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "calib/artefact.hpp"
#include "calib/calibrators.hpp"
#include "calib/fitters/differential_evolution.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/fitters/nlopt_search.hpp"
#include "calib/split.hpp"

namespace calib {

// GRID: `0.3`, a strictly increasing list `0.1,0.3`, or a range
// `start:stop:step` with start < stop and step > 0. Range points are
// start + k * step while they do not exceed stop (with a 1e-9 allowance so
// that 0.60 is kept), each rounded to 12 decimals so that 0.05:0.60:0.05
// yields the same doubles as writing 0.05,0.1,...,0.6 by hand. Thresholds lie
// in [0, 1]; at most 100000 points. Throws a usage Error naming `flag`.
// (Moved here from libcalib with its name and signature; the fuzz harnesses
// reach it and ParsePart through this header.)
std::vector<double> ParseThresholdGrid(std::string_view text, std::string_view flag);

// A plain decimal number: digits with an optional fraction (or a fraction
// alone, .5) and an optional exponent (1e-3), with a leading '-' only where
// `minus_allowed`; no '+', no spaces, no hexadecimal, inf or nan. Every
// number of a flag is read by this rule.
bool IsPlainDecimal(std::string_view text, bool minus_allowed);
// Its value, or nothing when `text` is not plain decimal or overflows.
std::optional<double> ParsePlainDecimal(std::string_view text, bool minus_allowed);

// "calib", "test", "all"; throws a usage Error naming `flag` otherwise.
Part ParsePart(std::string_view text, std::string_view flag);

}  // namespace calib

namespace calib::app {

// Method names (ParseClsMethod/ParseRegMethod until the method-traits table
// replaces them), then the names of the typed options (scipy's and NLopt's
// spellings).
ClsMethod ParseClsMethodFlag(std::string_view text, std::string_view flag);
RegMethod ParseRegMethodFlag(std::string_view text, std::string_view flag);
DeStrategy ParseDeStrategy(std::string_view text, std::string_view flag);
DeInit ParseDeInit(std::string_view text, std::string_view flag);
DeUpdating ParseDeUpdating(std::string_view text, std::string_view flag);
NloptAlgorithm ParseNloptAlgorithm(std::string_view text, std::string_view flag);
Fitter ParseFitter(std::string_view text, std::string_view flag);
Scope ParseScope(std::string_view text, std::string_view flag);
McaVariant ParseMcaVariant(std::string_view text, std::string_view flag);
std::string_view McaVariantName(McaVariant v);  // "design", "uncertainty-toolbox"
ConfidenceLoss ParseConfidenceLoss(std::string_view text, std::string_view flag);
VarianceLoss ParseVarianceLoss(std::string_view text, std::string_view flag);

// "F" with F in (0, 2], or "lo,hi" with 0 <= lo < hi <= 2 (dithering).
std::pair<double, double> ParseMutation(std::string_view text, std::string_view flag);

// "T=0.1:10,s_T=-5:5": finite lo < hi per name, no name twice, no empty item.
std::map<std::string, std::pair<double, double>> ParseBounds(std::string_view text,
                                                             std::string_view flag);

// "a,b,c": every item non-empty and given once.
std::vector<std::string> ParseList(std::string_view text, std::string_view flag);

// "K/N" with 1 <= K <= N <= 100000, decimal digits only.
std::pair<int, int> ParseShard(std::string_view text, std::string_view flag);

// A finite decimal number; `lo_open`/`hi_open` say whether each end is
// excluded. The message states the interval, e.g. "in (0, 1)".
double ParseReal(std::string_view text, std::string_view flag, double lo, bool lo_open, double hi,
                 bool hi_open);

// The same check on a number that arrived as a number (from Python): the
// message is the flag's, "NAME: 'V' must be a number in (0, 1)", with V
// written as the shortest decimal that reads back as v.
double CheckRealIn(double v, std::string_view name, double lo, bool lo_open, double hi, bool hi_open);

// CLI11 validators that run the checks above on a flag's text where CLI11
// parses it (the error becomes "FLAG: message", exit 2).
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
