#pragma once
// Plots of a run (VTK charts rendered headless through OSMesa): RDF g(r), the distribution of
// the per-particle net contact force, the coordination-number histogram; PNG plus the data as
// CSV (written by sim/analysis) beside each.
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <vtkSmartPointer.h>

#include "sim/analysis.hpp"
#include "voronoi/voronoi.hpp"

class vtkImageData;

namespace cohpack::viz {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;
  bool bars = false;     // a histogram: bars centred on x, bar_width wide (x units)
  double bar_width = 1;  // [x units]
  // An explicit RGB colour in [0, 1] (default: the palette by series index); lines only: a
  // dashed line, circles at the points.
  std::optional<std::array<double, 3>> color;
  bool dashed = false;
  bool markers = false;
};

struct PlotSpec {
  std::string title, x_title, y_title;  // axis titles carry the units
  std::vector<PlotSeries> series;
  int width = 1000, height = 700;  // [px]
  bool x_from_zero = true;         // x axis starts at 0
  bool y_from_zero = true;         // y axis starts at 0; false: fitted to the data, with margins
  std::optional<std::pair<double, double>> x_range;  // a fixed x range (overrides x_from_zero)
  bool legend_bottom = false;    // the legend in the lower right corner (default: upper right)
  bool integer_x_ticks = false;  // ticks (and labels) at the integers only
  bool log_y = false;            // a logarithmic y axis (non-positive values left out)
  std::string note;              // small text under the title (e.g. N, definitions)
};

// The colours of the series without an explicit one, by index (cycling).
std::array<double, 3> palette_color(std::size_t index);

// Render a chart. Throws OutputError when OSMesa fails.
vtkSmartPointer<vtkImageData> plot_image(const PlotSpec& spec);
// The same, written as a PNG atomically. Throws OutputError naming the file.
void write_plot(const PlotSpec& spec, const std::filesystem::path& png);

// A unit prefix that brings values of magnitude `max_abs` into [1, 1000): e.g. 3e-7 N ->
// {1e-6, "µN"} (for unit "N"). Returns {1, unit} for 0 or non-finite values.
std::pair<double, std::string> scaled_unit(double max_abs, const std::string& unit);

// The plots of an analysed final state, each with its CSV, into `dir` (created): rdf.png/.csv
// (g against r in mean diameters), force_distribution.png/.csv (per-particle net contact force
// |F_i|, counts per bin), coordination.png/.csv (particles per coordination number, critical
// distance options.critical_factor (R_i + R_j)), porosity_profile.png/.csv (porosity of
// horizontal slices against height) and, with contact data, contact_force_pdf.png/.csv
// (P(f/<f>) of the compressive net normal forces, log y) and stress_profile.png/.csv (the
// slices' vertical stress -sigma_zz against height beside the hydrostatic and fitted Janssen
// lines). Throws OutputError.
void write_analysis_plots(const analysis::Analysis& a, const std::filesystem::path& dir,
                          int width = 1000, int height = 700);

// local_solid_fraction.png/.csv into `dir` (created): the histogram of the particles' local solid
// fraction (radical Voronoi cells) with its mean over all particles and over the core. Throws
// OutputError.
void write_local_solid_fraction_plot(const voronoi::Voronoi& v, const std::filesystem::path& dir,
                                     int width = 1000, int height = 700);

}  // namespace cohpack::viz
