// The syntax of a fit setting's text: numbers in plain decimal, threshold
// grids, DE's mutation, search bounds, lists and the names of the typed
// options (scipy's and NLopt's spellings). The settings table
// (fit_settings.hpp) reads every flag and keyword through these, so the
// command line, the sweep and Python share one syntax. Every parser throws
// a usage Error (exit 2) whose message names `flag` (a flag, --de-popsize,
// or a keyword, de_popsize) and states what it accepts.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "calib/artefact.hpp"
#include "calib/fitters/differential_evolution.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/nlopt_search.hpp"
#include "calib/metrics.hpp"
#include "calib/objectives/variance_objectives.hpp"
#include "calib/split.hpp"

namespace calib {

// A plain decimal number: digits with an optional fraction (or a fraction
// alone, .5) and an optional exponent (1e-3), with a leading '-' only where
// `minus_allowed`; no '+', no spaces, no hexadecimal, inf or nan. Every
// number of a setting is read by this rule.
bool IsPlainDecimal(std::string_view text, bool minus_allowed);
// Its value (strtod of the text), or nothing when `text` is not plain
// decimal or overflows; underflow to a subnormal or zero is the number.
std::optional<double> ParsePlainDecimal(std::string_view text, bool minus_allowed);
// Decimal digits with a leading '-' only where `minus_allowed`; nothing when
// outside int64.
std::optional<std::int64_t> ParsePlainInteger(std::string_view text, bool minus_allowed);
// Decimal digits only, at most 18446744073709551615 (a seed).
std::optional<std::uint64_t> ParseUnsignedInteger(std::string_view text);

// The shortest decimal that reads back as `v` ("0.1", "1e-300", "nan").
std::string ShortestText(double v);
// "[0, 1)", "(0, inf)": an interval with its open ends.
std::string IntervalText(double lo, bool lo_open, double hi, bool hi_open);

// GRID: `0.3`, a strictly increasing list `0.1,0.3`, or a range
// `start:stop:step` with start < stop and step > 0. Range points are
// start + k * step while they do not exceed stop (with a 1e-9 allowance so
// that 0.60 is kept), each rounded to 12 decimals so that 0.05:0.60:0.05
// yields the same doubles as writing 0.05,0.1,...,0.6 by hand. Thresholds lie
// in [0, 1]; at most 100000 points.
std::vector<double> ParseThresholdGrid(std::string_view text, std::string_view flag);

// "calib", "test", "all".
Part ParsePart(std::string_view text, std::string_view flag);

// The names of the typed options.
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
FeatureSearch ParseFeatureSearch(std::string_view text, std::string_view flag);
// Method names, with the task in the message ("--method (--task cls)").
ClsMethod ParseClsMethodFlag(std::string_view text, std::string_view flag);
RegMethod ParseRegMethodFlag(std::string_view text, std::string_view flag);
// The accepted names, comma-separated ("de, nlopt, ceres"), for messages and help.
std::string FitterNameList();
std::string DeStrategyNameList();
std::string DeInitNameList();
std::string DeUpdatingNameList();
std::string NloptAlgorithmNameList();

// "F" with F in (0, 2], or "lo,hi" with 0 <= lo < hi <= 2 (dithering).
std::pair<double, double> ParseMutation(std::string_view text, std::string_view flag);

// "T=0.1:10,s_T=-5:5": finite lo < hi per name, no name twice, no empty item.
std::map<std::string, std::pair<double, double>> ParseBounds(std::string_view text,
                                                             std::string_view flag);

// "a,b,c": every item non-empty and given once.
std::vector<std::string> ParseList(std::string_view text, std::string_view flag);

// A finite plain decimal number in the interval; `lo_open`/`hi_open` say
// whether each end is excluded. The message states the interval, e.g.
// "FLAG: '2' must be a number in (0, 1)".
double ParseReal(std::string_view text, std::string_view flag, double lo, bool lo_open, double hi,
                 bool hi_open);
// The same check on a number that arrived as a number (from Python): the
// message is the flag's, with the value written by ShortestText.
double CheckRealIn(double v, std::string_view name, double lo, bool lo_open, double hi, bool hi_open);

}  // namespace calib
