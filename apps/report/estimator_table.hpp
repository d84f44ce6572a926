// calib report: the density estimator ablation (calib sweep
// --density-estimators; the paper's GMM-against-flow table). Each
// estimator's sub-sweep is a sweep folder of its own, DIR/estimators/<name>/,
// read with its manifest as DIR is; the estimators are those DIR's manifest
// names, so a folder swept later without the ablation shows none.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "report/scan.hpp"
#include "report/tables.hpp"

namespace calib::report {

// Per task (classification: D-ECE and LaECE; regression: MCA of the centre),
// rows method x scope (x gamma), columns per estimator the figure on the val
// test part and its mean over the severity-3 shifted splits; the naive
// methods and the uncalibrated detector of DIR (`sorted`) as reference rows,
// the same figure under every estimator. Empty when the last sweep ran no
// ablation; what could not be read goes to `notes`.
std::vector<Table> DensityEstimatorTables(const std::filesystem::path& dir, const std::vector<Result>& sorted,
                                          std::vector<std::string>* notes);

}  // namespace calib::report
