// calib report, step 5: the page and the files of DIR/report/.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "report/scan.hpp"
#include "report/tables.hpp"

namespace calib::report {

// The HTML page: headline tables, shift summary, gamma ablation, then the
// detail (reliability, coverage, Mahalanobis CDFs, density histograms) and
// notes on anything left out. `title` names the results folder.
std::string Page(const std::string& title, const std::vector<Result>& sorted, const std::vector<Table>& tables,
                 const std::filesystem::path& artefact_dir, std::vector<std::string> notes);

// Scans DIR, writes DIR/report/{tables.md, <table>.csv, <table>.tex,
// index.html} (each atomically) and returns the Markdown.
std::string WriteReport(const std::filesystem::path& dir);

}  // namespace calib::report
