// Plain-text tables for the terminal.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "calib/evaluate.hpp"

namespace calib::app {

// A table with a header row, right-aligned columns after the first, and an
// optional rule before the last row.
struct TextTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  bool rule_before_last = false;
  void Print(std::ostream& out) const;
};

// "3.142" (fixed, `decimals`) or "-" for an absent figure.
std::string FormatValue(const std::optional<double>& v, int decimals = 3);

// The evaluation as a per-class table with the class-averaged headline last.
void PrintEvaluationTable(std::ostream& out, const Evaluation& e,
                          const std::vector<std::string>& class_names);

// Several evaluations of the same data side by side: the headline figures,
// then the class-wise D-ECE and MCA_xyz of each.
void PrintComparisonTables(std::ostream& out, const std::vector<std::string>& labels,
                           const std::vector<const Evaluation*>& evaluations,
                           const std::vector<std::string>& class_names);

}  // namespace calib::app
