// calib report DIR: the paper's tables (Markdown, CSV, LaTeX) and one HTML
// page of tables and charts (inline SVG, opens offline) from a sweep's
// results folder (all shards' files in it). The work is in apps/report/:
// scan, rank, tables, plots, write.
#include <iostream>

#include "commands/commands.hpp"
#include "report/write.hpp"

namespace calib::app {

Command RegisterReport(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  app.add_option("dir", *dir, "results folder of calib sweep")->required();
  return [dir]() {
    const std::string markdown = report::WriteReport(*dir);
    const std::string out = (std::filesystem::path(*dir) / "report").string();
    std::cout << markdown << "wrote " << out << "/tables.md, one .csv and .tex per table, and " << out
              << "/index.html (tables and charts)\n";
    return 0;
  };
}

}  // namespace calib::app
