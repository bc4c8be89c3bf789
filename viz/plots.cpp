#include "viz/plots.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <vtkAxis.h>
#include <vtkBrush.h>
#include <vtkChartLegend.h>
#include <vtkChartXY.h>
#include <vtkContextScene.h>
#include <vtkContextView.h>
#include <vtkDoubleArray.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPen.h>
#include <vtkPlot.h>
#include <vtkPlotBar.h>
#include <vtkPlotPoints.h>
#include <vtkRenderer.h>
#include <vtkStringArray.h>
#include <vtkTable.h>
#include <vtkTextProperty.h>

#include "sim/fileio.hpp"
#include "viz/offscreen.hpp"

namespace cohpack::viz {

namespace {

void style_text(vtkTextProperty* tp, int size, bool bold = false) {
  tp->SetFontFamilyToArial();
  tp->SetFontSize(size);
  tp->SetColor(0.1, 0.1, 0.1);
  tp->SetBold(bold);
  tp->ItalicOff();
  tp->ShadowOff();
}

}  // namespace

std::pair<double, std::string> scaled_unit(double max_abs, const std::string& unit) {
  static const std::pair<double, const char*> prefixes[] = {
      {1e3, "k"}, {1, ""}, {1e-3, "m"}, {1e-6, "µ"}, {1e-9, "n"}, {1e-12, "p"}, {1e-15, "f"}};
  if (!(max_abs > 0) || !std::isfinite(max_abs)) return {1.0, unit};
  for (const auto& [f, p] : prefixes)
    if (max_abs >= f) return {f, p + unit};
  return {1e-15, "f" + unit};
}

std::array<double, 3> palette_color(std::size_t index) {
  static const std::array<double, 3> colors[] = {{0.20, 0.35, 0.65}, {0.85, 0.37, 0.0},
                                                 {0.0, 0.55, 0.35},  {0.6, 0.2, 0.6},
                                                 {0.75, 0.1, 0.15},  {0.45, 0.45, 0.45}};
  return colors[index % (sizeof colors / sizeof colors[0])];
}

vtkSmartPointer<vtkImageData> plot_image(const PlotSpec& spec) {
  OffscreenContext ctx(spec.width, spec.height);
  const double font_scale =
      std::clamp(std::min(spec.width / 1000.0, spec.height / 700.0), 0.5, 3.0);
  vtkNew<vtkContextView> view;
  view->SetRenderWindow(ctx.window());
  view->GetRenderer()->SetBackground(1, 1, 1);

  vtkNew<vtkChartXY> chart;
  view->GetScene()->AddItem(chart);
  std::string title = spec.title;
  if (!spec.note.empty()) title += "\n" + spec.note;
  chart->SetTitle(title);
  style_text(chart->GetTitleProperties(), int(22 * font_scale), true);
  chart->SetBarWidthFraction(1.0f);

  double x_min = 0, x_max = 0;
  bool first = true;
  bool any_legend = false;
  for (std::size_t k = 0; k < spec.series.size(); ++k) {
    const PlotSeries& s = spec.series[k];
    const std::size_t n = std::min(s.x.size(), s.y.size());
    vtkNew<vtkTable> table;
    vtkNew<vtkDoubleArray> xs, ys;
    xs->SetName("x");
    ys->SetName(s.label.empty() ? "y" : s.label.c_str());
    xs->SetNumberOfValues(vtkIdType(n));
    ys->SetNumberOfValues(vtkIdType(n));
    for (std::size_t i = 0; i < n; ++i) {
      xs->SetValue(vtkIdType(i), s.x[i]);
      // A log axis is drawn as log10(y) on a linear one (non-positive values: NaN, left out).
      ys->SetValue(vtkIdType(i), !spec.log_y  ? s.y[i]
                                 : s.y[i] > 0 ? std::log10(s.y[i])
                                              : std::numeric_limits<double>::quiet_NaN());
      const double lo = s.bars ? s.x[i] - 0.5 * s.bar_width : s.x[i];
      const double hi = s.bars ? s.x[i] + 0.5 * s.bar_width : s.x[i];
      x_min = first ? lo : std::min(x_min, lo);
      x_max = first ? hi : std::max(x_max, hi);
      first = false;
    }
    table->AddColumn(xs);
    table->AddColumn(ys);
    const std::array<double, 3> c = s.color ? *s.color : palette_color(k);
    // A single point cannot make a line: draw it as a marker.
    const bool single = !s.bars && n < 2;
    vtkPlot* plot = chart->AddPlot(s.bars   ? vtkChart::BAR
                                   : single ? vtkChart::POINTS
                                            : vtkChart::LINE);
    plot->SetInputData(table, 0, 1);
    plot->SetLabel(s.label);
    if (s.bars) {
      auto* bar = vtkPlotBar::SafeDownCast(plot);
      bar->SetWidth(float(s.bar_width));
      bar->SetColor(c[0], c[1], c[2]);
      bar->GetPen()->SetColor(255, 255, 255);
      bar->GetPen()->SetWidth(1.0f);
    } else {
      plot->SetColor(c[0], c[1], c[2]);
      plot->SetWidth(float(2.5 * font_scale));
      if (s.dashed) plot->GetPen()->SetLineType(vtkPen::DASH_LINE);
      if (s.markers || single) {
        auto* points = vtkPlotPoints::SafeDownCast(plot);
        if (points) {
          points->SetMarkerStyle(vtkPlotPoints::CIRCLE);
          points->SetMarkerSize(float(9 * font_scale));
        }
      }
    }
    any_legend = any_legend || !s.label.empty();
  }
  chart->SetShowLegend(any_legend && spec.series.size() > 1);
  if (chart->GetShowLegend()) {
    style_text(chart->GetLegend()->GetLabelProperties(), int(16 * font_scale));
    if (spec.legend_bottom) chart->GetLegend()->SetVerticalAlignment(vtkChartLegend::BOTTOM);
  }

  vtkAxis* ax = chart->GetAxis(vtkAxis::BOTTOM);
  vtkAxis* ay = chart->GetAxis(vtkAxis::LEFT);
  ax->SetTitle(spec.x_title);
  ay->SetTitle(spec.y_title);
  for (vtkAxis* a : {ax, ay}) {
    style_text(a->GetTitleProperties(), int(20 * font_scale), false);
    style_text(a->GetLabelProperties(), int(17 * font_scale), false);
    a->GetGridPen()->SetColor(225, 225, 225);
  }
  if (spec.x_range) {
    x_min = spec.x_range->first;
    x_max = spec.x_range->second;
    first = false;
  }
  if (!first) {
    if (spec.x_from_zero && !spec.x_range) x_min = std::min(x_min, 0.0);
    if (!(x_max > x_min)) x_max = x_min + 1;
    ax->SetBehavior(vtkAxis::FIXED);
    ax->SetRange(x_min, x_max);
    // Whole-number ticks on a range a long counts exactly (a wider one keeps VTK's ticks).
    if (spec.integer_x_ticks && x_min > -1e15 && x_max < 1e15) {
      vtkNew<vtkDoubleArray> ticks;
      vtkNew<vtkStringArray> labels;
      const long step = std::max(1L, long(std::ceil((x_max - x_min) / 20)));
      for (long t = long(std::ceil(x_min)); double(t) <= x_max; t += step) {
        ticks->InsertNextValue(double(t));
        labels->InsertNextValue(std::to_string(t));
      }
      ax->SetCustomTickPositions(ticks, labels);
    }
  }
  // y from 0 (or from a little below the lowest value) to a little above the highest value.
  double y_max = 0, y_lo = 0, y_hi = 0;
  bool any_y = false;
  for (const PlotSeries& s : spec.series)
    for (double y0 : s.y)
      if (const double y = !spec.log_y ? y0 : y0 > 0 ? std::log10(y0) : NAN; std::isfinite(y)) {
        y_max = std::max(y_max, y);
        y_lo = any_y ? std::min(y_lo, y) : y;
        y_hi = any_y ? std::max(y_hi, y) : y;
        any_y = true;
      }
  ay->SetBehavior(vtkAxis::FIXED);
  if (spec.log_y && any_y) {
    // The series were drawn as log10(y) (see above): ticks at the powers of ten, labelled 10^k.
    const double lo = std::floor(y_lo), hi = std::max(std::ceil(y_hi), lo + 1);
    ay->SetRange(lo, hi);
    vtkNew<vtkDoubleArray> ticks;
    vtkNew<vtkStringArray> labels;
    for (double k = lo; k <= hi + 0.5; k += 1) {
      ticks->InsertNextValue(k);
      char buf[32];
      std::snprintf(buf, sizeof buf, "%g", std::pow(10.0, k));
      labels->InsertNextValue(buf);
    }
    ay->SetCustomTickPositions(ticks, labels);
  } else if (spec.y_from_zero || !any_y) {
    ay->SetRange(0, y_max > 0 ? 1.08 * y_max : 1.0);
  } else {
    double margin = 0.08 * (y_hi - y_lo);
    if (!(margin > 0)) margin = y_hi != 0 ? 0.05 * std::abs(y_hi) : 1.0;
    ay->SetRange(y_lo - margin, y_hi + margin);
  }

  vtkSmartPointer<vtkImageData> image = ctx.capture();
  view->GetScene()->ClearItems();
  return image;
}

void write_plot(const PlotSpec& spec, const std::filesystem::path& png) {
  write_png(plot_image(spec), png);
}

void write_analysis_plots(const analysis::Analysis& a, const std::filesystem::path& dir, int width,
                          int height) {
  ensure_directory(dir);
  char note[256];

  {  // RDF
    const analysis::Rdf& r = a.rdf;
    PlotSeries s;
    s.label = "g(r)";
    s.x = r.r_over_d();
    s.y = r.g;
    PlotSpec p;
    p.title = "Radial distribution function";
    // The references are the particles centred below the bed height H (README: porosity.bulk);
    // a particle resting on top of the surface can lie above it.
    std::snprintf(note, sizeof note,
                  "%zu of %zu particles as references (centres below the bed height), mean "
                  "diameter %.4g µm",
                  r.particles, a.particles, r.mean_diameter * 1e6);
    p.note = note;
    p.x_title = "r / mean diameter [-]";
    p.y_title = "g(r) [-]";
    p.series.push_back(std::move(s));
    p.width = width;
    p.height = height;
    analysis::write_rdf_csv(dir / "rdf.csv", r);
    write_plot(p, dir / "rdf.png");
  }

  {  // per-particle net contact force
    const analysis::Histogram& h = a.net_force_histogram;
    const double f_max = h.edges.empty() ? 0.0 : h.edges.back();
    const auto [scale, unit] = scaled_unit(f_max, "N");
    PlotSeries s;
    s.label = "particles";
    s.bars = true;
    const std::vector<double> centres = h.centres();
    for (std::size_t k = 0; k < h.bins(); ++k) {
      s.x.push_back(centres[k] / scale);
      s.y.push_back(double(h.counts[k]));
    }
    s.bar_width = h.bins() > 0 ? (h.edges[1] - h.edges[0]) / scale : 1.0;
    PlotSpec p;
    p.title = "Force distribution";
    std::snprintf(note, sizeof note, "%zu particles, mean |F| = %.4g %s", a.particles,
                  a.net_force_mean / scale, unit.c_str());
    p.note = a.net_force_known ? note : "net contact forces unknown";
    p.x_title = "net contact force |F| [" + unit + "]";
    p.y_title = "number of particles";
    p.series.push_back(std::move(s));
    p.width = width;
    p.height = height;
    analysis::write_histogram_csv(dir / "force_distribution.csv", h, "net_contact_force_N");
    write_plot(p, dir / "force_distribution.png");
  }

  {  // coordination numbers
    const analysis::Histogram& h = a.coordination_histogram;
    PlotSeries s;
    s.label = "particles";
    s.bars = true;
    s.bar_width = 1.0;
    const std::vector<double> centres = h.centres();
    for (std::size_t k = 0; k < h.bins(); ++k) {
      s.x.push_back(centres[k]);
      s.y.push_back(double(h.counts[k]));
    }
    PlotSpec p;
    p.title = "Coordination number";
    std::snprintf(note, sizeof note, "mean %.3f, contact if |x_i - x_j| < %.3g (R_i + R_j)",
                  a.coordination_mean, a.options.critical_factor);
    p.note = note;
    p.x_title = "coordination number [-]";
    p.y_title = "number of particles";
    p.series.push_back(std::move(s));
    p.width = width;
    p.height = height;
    p.x_from_zero = false;
    p.integer_x_ticks = true;
    analysis::write_histogram_csv(dir / "coordination.csv", h, "coordination");
    write_plot(p, dir / "coordination.png");
  }

  if (!a.profile.porosity.empty() && a.mean_radius > 0) {  // porosity against height
    const double D = 2.0 * a.mean_radius;
    PlotSeries s;
    s.label = "porosity";
    for (std::size_t k = 0; k < a.profile.porosity.size(); ++k) {
      s.x.push_back(0.5 * (a.profile.z_edges[k] + a.profile.z_edges[k + 1]) / D);
      s.y.push_back(a.profile.porosity[k]);
    }
    PlotSeries bulk;
    if (a.porosity_bulk) {
      bulk.label = "bulk porosity";
      bulk.x = {0.0, a.height.mean / D};
      bulk.y = {*a.porosity_bulk, *a.porosity_bulk};
      bulk.dashed = true;
    }
    PlotSpec p;
    p.title = "Porosity profile";
    std::snprintf(note, sizeof note,
                  "horizontal slices %.2g mean diameters thick; bed height H = %.3g mean diameters",
                  a.options.profile_dz, a.height.mean / D);
    p.note = note;
    p.x_title = "height z / mean diameter [-]";
    p.y_title = "porosity of the slice [-]";
    p.series.push_back(std::move(s));
    if (a.porosity_bulk) p.series.push_back(std::move(bulk));
    p.width = width;
    p.height = height;
    analysis::write_porosity_profile_csv(dir / "porosity_profile.csv", a.profile);
    write_plot(p, dir / "porosity_profile.png");
  }

  if (const analysis::StressProfile& sp = a.stress_profile;
      !sp.sigma_zz.empty() && a.mean_radius > 0) {  // sigma_zz against height
    const double D = 2.0 * a.mean_radius;
    // Compression drawn positive: the vertical stress -sigma_zz.
    double top = 0;
    for (const std::vector<double>* v : {&sp.sigma_zz, &sp.hydrostatic, &sp.janssen})
      for (double x : *v) top = std::max(top, std::abs(x));
    const auto [scale, unit] = scaled_unit(top, "Pa");
    const auto series = [&](const std::vector<double>& y, const std::string& label) {
      PlotSeries s;
      s.label = label;
      for (std::size_t k = 0; k < y.size(); ++k) {
        s.x.push_back(0.5 * (sp.z_edges[k] + sp.z_edges[k + 1]) / D);
        s.y.push_back(-y[k] / scale);
      }
      return s;
    };
    PlotSpec p;
    p.title = "Vertical stress profile";
    PlotSeries measured = series(sp.sigma_zz, "Love-Weber -sigma_zz of the slice");
    measured.markers = true;
    p.series.push_back(std::move(measured));
    // Janssen before the hydrostatic line: dashed on top, both show where they coincide.
    if (!sp.janssen.empty()) {
      char label[96];
      if (sp.janssen_k)
        std::snprintf(label, sizeof label, "Janssen, fitted K = %.3g", *sp.janssen_k);
      else
        std::snprintf(label, sizeof label, "Janssen, fitted lambda = %.3g 1/m",
                      sp.janssen_lambda.value_or(0.0));
      p.series.push_back(series(sp.janssen, label));
    }
    if (!sp.hydrostatic.empty()) {
      PlotSeries h = series(sp.hydrostatic, "hydrostatic: weight above / floor area");
      h.dashed = true;
      p.series.push_back(std::move(h));
    }
    std::snprintf(note, sizeof note,
                  "slices %.2g D thick (D: mean diameter), shared by volume; bed height %.3g D",
                  sp.z_edges.size() > 1 ? (sp.z_edges[1] - sp.z_edges[0]) / D : 0.0,
                  a.height.mean / D);
    p.note = note;
    p.x_title = "height z / mean diameter [-]";
    p.y_title = "vertical stress -sigma_zz [" + unit + "] (compression > 0)";
    p.y_from_zero = false;
    p.width = width;
    p.height = height;
    analysis::write_stress_profile_csv(dir / "stress_profile.csv", sp);
    write_plot(p, dir / "stress_profile.png");
  }

  if (a.contact_forces_known && a.normal_force_pdf.bins() > 0) {  // P(f/<f>), log y
    const analysis::Histogram& h = a.normal_force_pdf;
    const std::vector<double> centres = h.centres(), density = h.density();
    PlotSeries s;
    s.label = "P(f/<f>)";
    s.markers = true;
    for (std::size_t k = 0; k < h.bins(); ++k)
      if (density[k] > 0) {
        s.x.push_back(centres[k]);
        s.y.push_back(density[k]);
      }
    PlotSpec p;
    p.title = "Contact force distribution";
    const analysis::ForceNetworkSplit& w = a.network;
    std::snprintf(note, sizeof note,
                  "f = F_n - F_coh of the %zu compressive pair contacts (%zu tensile apart)\n"
                  "<f> = %.4g N; strong (f > <f>): %.0f%% of them, %.0f%% of the load",
                  w.compressive, w.tensile, w.mean_compressive, 100 * w.strong_fraction_contacts,
                  100 * w.strong_fraction_load);
    p.note = note;
    p.x_title = "f / <f> [-]";
    p.y_title = "probability density P(f/<f>) [-]";
    p.log_y = true;
    p.series.push_back(std::move(s));
    p.width = width;
    p.height = height;
    analysis::write_histogram_csv(dir / "contact_force_pdf.csv", h, "f_over_mean");
    write_plot(p, dir / "contact_force_pdf.png");
  }
}

void write_local_solid_fraction_plot(const voronoi::Voronoi& v, const std::filesystem::path& dir,
                                     int width, int height) {
  ensure_directory(dir);
  const analysis::Histogram& h = v.histogram;
  PlotSeries bars;
  bars.label = "particles";
  bars.bars = true;
  const std::vector<double> centres = h.centres();
  double top = 0, x_max = 0.8;  // the axis to 0.8 (FCC's 0.74 in view), or further if needed
  for (std::size_t k = 0; k < h.bins(); ++k) {
    bars.x.push_back(centres[k]);
    bars.y.push_back(double(h.counts[k]));
    top = std::max(top, double(h.counts[k]));
    if (h.counts[k] > 0) x_max = std::max(x_max, h.edges[k + 1]);
  }
  bars.bar_width = h.bins() > 0 ? h.edges[1] - h.edges[0] : 1.0;
  PlotSpec p;
  p.title = "Local solid fraction (radical Voronoi cells)";
  p.series.push_back(std::move(bars));
  // The means as vertical lines over the bars.
  const auto mark = [&](const std::optional<double>& x, std::string label, std::size_t colour) {
    if (!x) return;
    PlotSeries s;
    s.label = std::move(label);
    s.x = {*x, *x};
    s.y = {0.0, top};
    s.dashed = true;
    s.color = palette_color(colour);
    p.series.push_back(std::move(s));
  };
  char label[64];
  std::snprintf(label, sizeof label, "mean %.4f", v.mean.value_or(0));
  mark(v.mean, label, 1);
  std::snprintf(label, sizeof label, "mean of the core %.4f", v.mean_core.value_or(0));
  mark(v.mean_core, label, 2);
  char note[256];
  std::snprintf(note, sizeof note,
                "%zu of %zu particles; the cells fill the box up to the highest top, z = %.3g mm\n"
                "core: %zu particles centred in the porosity core box%s",
                v.cells.with_cell, v.cells.volume.size(), v.container.bounds.hi.z() * 1e3,
                v.core_particles, v.core.empty() ? " (empty)" : "");
  p.note = note;
  p.x_title = "local solid fraction V_sphere / V_cell [-]";
  p.y_title = "number of particles";
  p.x_range = std::pair{0.0, x_max};
  p.width = width;
  p.height = height;
  analysis::write_histogram_csv(dir / "local_solid_fraction.csv", h, "local_solid_fraction");
  write_plot(p, dir / "local_solid_fraction.png");
}

}  // namespace cohpack::viz
