//! Figures of studies (`swath study`): panels of line plots and heatmaps over a sweep's
//! parameters, drawn from plain data (the caller aggregates the results table).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::draw::{DrawResult, Theme, draw_centred_lines, robot_color, sane_range, wrap};
use crate::{Picture, PlotError, write_svg_and_png};

/// One curve of a line panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points, in x order; points with a non-finite coordinate (or ≤ 0 on a log axis) are skipped.
    pub points: Vec<(f64, f64)>,
}

/// A line plot.
#[derive(Debug, Clone, PartialEq)]
pub struct LinePanel {
    /// Title above the panel.
    pub title: String,
    /// x axis text.
    pub x_label: String,
    /// y axis text.
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The curves.
    pub series: Vec<Series>,
}

/// A heatmap over two parameters, each cell annotated with its value.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatPanel {
    /// Title above the panel.
    pub title: String,
    /// x axis text.
    pub x_label: String,
    /// y axis text.
    pub y_label: String,
    /// Column values (x), in order.
    pub xs: Vec<f64>,
    /// Row values (y), in order.
    pub ys: Vec<f64>,
    /// `values[row][column]`; `None` is drawn grey (no value: e.g. never settled).
    pub values: Vec<Vec<Option<f64>>>,
    /// The colour scale's range (low = dark); `None`: the values' own range.
    pub range: Option<(f64, f64)>,
}

/// A panel of a study figure.
#[derive(Debug, Clone, PartialEq)]
pub enum Panel {
    /// Line plot.
    Line(LinePanel),
    /// Heatmap.
    Heat(HeatPanel),
}

/// A study figure: a title, a caption and panels on a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyFigure {
    /// Title.
    pub title: String,
    /// One paragraph under the title.
    pub caption: String,
    /// Panels per row.
    pub columns: usize,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
    /// Size in pixels.
    pub size: (u32, u32),
}

/// Writes `figure` as `<stem>.svg` and `<stem>.png` in `out_dir`; returns the two paths.
pub fn write_study_figure(
    figure: &StudyFigure,
    out_dir: &Path,
    stem: &str,
) -> Result<Vec<PathBuf>, PlotError> {
    std::fs::create_dir_all(out_dir)
        .map_err(|source| PlotError::Io { path: out_dir.to_path_buf(), source })?;
    Ok(write_svg_and_png(figure, figure.size, out_dir, stem)?.0.into())
}

impl Picture for StudyFigure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        draw(root, self)
    }
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, figure: &StudyFigure) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let theme = Theme::new(figure.size);
    root.fill(&WHITE)?;
    let (w, _) = root.dim_in_pixel();
    let margin = theme.margin();
    let mut top = margin;
    let title = wrap(root, &figure.title, &theme.title_font(), w as i32 - 2 * margin)?;
    top += draw_centred_lines(root, &title, &theme.title_font(), w as i32 / 2, top)?;
    let caption = wrap(root, &figure.caption, &theme.caption_font(), w as i32 - 2 * margin)?;
    top += draw_centred_lines(root, &caption, &theme.caption_font(), w as i32 / 2, top)?;
    let body = root.margin(top + theme.px(8.0), margin / 2, margin / 2, margin / 2);
    let columns = figure.columns.max(1);
    let rows = figure.panels.len().div_ceil(columns).max(1);
    let areas = body.split_evenly((rows, columns));
    for (panel, area) in figure.panels.iter().zip(areas.iter()) {
        match panel {
            Panel::Line(p) => line_panel(area, &theme, p)?,
            Panel::Heat(p) => heat_panel(area, &theme, p)?,
        }
    }
    Ok(())
}

/// A short label: about three significant digits.
fn short(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0".into();
    }
    let magnitude = v.abs();
    if !(1e-3..1e5).contains(&magnitude) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    let decimals = (2.0 - magnitude.log10().floor()).clamp(0.0, 6.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

fn line_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, theme: &Theme, p: &LinePanel) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let tx = |x: f64| if p.log_x { x.log10() } else { x };
    let ty = |y: f64| if p.log_y { y.log10() } else { y };
    let ok = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
    let series: Vec<(String, Vec<(f64, f64)>)> = p
        .series
        .iter()
        .map(|s| {
            let pts = s
                .points
                .iter()
                .filter(|(x, y)| ok(*x, p.log_x) && ok(*y, p.log_y))
                .map(|&(x, y)| (tx(x), ty(y)))
                .collect();
            (s.label.clone(), pts)
        })
        .collect();
    let all = series.iter().flat_map(|s| s.1.iter());
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in all {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = 0.05 * (y1 - y0).max(if p.log_y { 0.1 } else { 1e-12 });
    let (y0, y1) = sane_range(y0 - pad, y1 + pad);
    let (x0, x1) = sane_range(x0, x1);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, theme.legend_font())
        .margin(theme.px(10.0))
        .x_label_area_size(theme.px(60.0))
        .y_label_area_size(theme.px(90.0))
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let fx = move |v: &f64| short(if p.log_x { 10f64.powf(*v) } else { *v });
    let fy = move |v: &f64| short(if p.log_y { 10f64.powf(*v) } else { *v });
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style(theme.tick_font())
        .axis_desc_style(theme.desc_font())
        .bold_line_style(RGBColor(0, 0, 0).mix(0.12))
        .max_light_lines(0)
        .draw()?;
    for (i, (label, pts)) in series.iter().enumerate() {
        let color = robot_color(i + 2);
        let style = ShapeStyle { color: color.to_rgba(), filled: false, stroke_width: theme.line() };
        let r = theme.px(4.0);
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), style))?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        chart.draw_series(pts.iter().map(|&c| Circle::new(c, r, color.filled())))?;
    }
    if series.len() > 1 || series.first().is_some_and(|s| !s.0.is_empty()) {
        chart
            .configure_series_labels()
            .label_font(theme.legend_font())
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
    }
    Ok(())
}

/// Viridis, five stops, interpolated.
fn colour(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 } * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn heat_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, theme: &Theme, p: &HeatPanel) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (nx, ny) = (p.xs.len().max(1), p.ys.len().max(1));
    let finite = p.values.iter().flatten().flatten().copied().filter(|v| v.is_finite());
    let (lo, hi) = p
        .range
        .unwrap_or_else(|| finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v))));
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, theme.legend_font())
        .margin(theme.px(10.0))
        .x_label_area_size(theme.px(60.0))
        .y_label_area_size(theme.px(90.0))
        .build_cartesian_2d(-0.5..nx as f64 - 0.5, -0.5..ny as f64 - 0.5)?;
    let label = |values: &[f64], v: f64| {
        let i = v.round();
        if (v - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < values.len() {
            short(values[i as usize])
        } else {
            String::new()
        }
    };
    let fx = |v: &f64| label(&p.xs, *v);
    let fy = |v: &f64| label(&p.ys, *v);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_labels(nx * 2 + 1)
        .y_labels(ny * 2 + 1)
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
        .label_style(theme.tick_font())
        .axis_desc_style(theme.desc_font())
        .draw()?;
    // Cell labels: 14 design pixels, smaller where cells are narrow.
    let cell = f64::from(area.dim_in_pixel().0) / nx as f64;
    let font: FontDesc<'_> = (crate::draw::FAMILY, f64::from(theme.px(14.0)).min(cell / 4.5)).into_font();
    for (row, values) in p.values.iter().enumerate() {
        for (col, v) in values.iter().enumerate() {
            let (x, y) = (col as f64, row as f64);
            let fill = match v {
                Some(v) if v.is_finite() => colour(if hi > lo { (v - lo) / (hi - lo) } else { 0.5 }),
                _ => RGBColor(200, 200, 200),
            };
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)],
                fill.filled(),
            )))?;
            let text = v.map_or_else(|| "–".to_string(), short);
            let light = fill.0 as u32 + fill.1 as u32 + fill.2 as u32 > 400;
            let style =
                font.color(if light { &BLACK } else { &WHITE }).pos(Pos::new(HPos::Center, VPos::Center));
            chart.draw_series(std::iter::once(Text::new(text, (x, y), style)))?;
        }
    }
    Ok(())
}
