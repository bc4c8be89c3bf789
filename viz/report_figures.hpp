#pragma once
// The figures of `cohpack report` (the paper's Figures 5-14 from a campaign's runs): renders the
// plans of campaign/report (report::figure_plans) with the plotting code of viz/plots.
#include <filesystem>
#include <vector>

#include "campaign/report.hpp"

namespace cohpack::viz {

// Render every plan to report_dir / plan.file (folders created, PNGs written atomically).
// A series' colour is palette_color(its index): mono / uniform / Gaussian, or Hertz with /
// without cohesion, Hooke with / without, the same in every figure. Throws OutputError naming
// the file.
void write_report_figures(const std::vector<report::FigurePlan>& plans,
                          const std::filesystem::path& report_dir, int width = 900,
                          int height = 640);

}  // namespace cohpack::viz
