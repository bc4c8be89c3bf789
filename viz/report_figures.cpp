#include "viz/report_figures.hpp"

#include "sim/fileio.hpp"
#include "viz/plots.hpp"

namespace cohpack::viz {

namespace {

PlotSpec plot_spec(const report::FigurePlan& plan, int width, int height) {
  PlotSpec p;
  p.title = plan.title;
  p.note = plan.note;
  p.x_title = plan.x_title;
  p.y_title = plan.y_title;
  p.width = width;
  p.height = height;
  p.x_from_zero = plan.x_from_zero;
  p.y_from_zero = plan.y_from_zero;
  p.x_range = plan.x_range;
  p.legend_bottom = plan.legend_bottom;
  for (const report::FigureSeries& s : plan.series) {
    PlotSeries ps;
    ps.label = s.label;
    ps.x = s.x;
    ps.y = s.y;
    ps.color = palette_color(std::size_t(s.color));
    ps.dashed = s.dashed;
    ps.markers = s.markers;
    p.series.push_back(std::move(ps));
  }
  return p;
}

}  // namespace

void write_report_figures(const std::vector<report::FigurePlan>& plans,
                          const std::filesystem::path& report_dir, int width, int height) {
  for (const report::FigurePlan& plan : plans) {
    const std::filesystem::path png = report_dir / plan.file;
    ensure_directory(png.parent_path());
    write_plot(plot_spec(plan, width, height), png);
  }
}

}  // namespace cohpack::viz
