//! The coverage map of a run: `coverage.pgm` (written by `swath run`, see
//! `swath_sim::coverage`) drawn as cells covered once, twice or more, and missed.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::Picture;
use crate::data::{Bounds, RunData};
use crate::draw::{DrawResult, LegendEntry, Stroke, Swatch, Theme, WALL};
use crate::error::PlotError;
use crate::figures::{MapFigure, draw_wall_of, map_figure};

/// Most cells drawn along a side: larger maps are drawn in blocks (each block takes the class
/// of its centre cell).
const MAX_DRAWN: usize = 600;

/// Colour of cells covered once.
pub const ONCE: RGBColor = RGBColor(158, 202, 225);
/// Colour of cells covered twice or more.
pub const TWICE: RGBColor = RGBColor(8, 81, 156);
/// Colour of cells of the region of interest never covered.
pub const MISSED: RGBColor = RGBColor(230, 85, 13);
/// Colour of cells covered outside the region of interest.
pub const OUTSIDE: RGBColor = RGBColor(200, 200, 200);

/// A decoded `coverage.pgm`.
#[derive(Debug, Clone)]
pub struct CoverageMap {
    /// World position of the lower-left corner, length units.
    pub origin: (f64, f64),
    /// Cell side, length units.
    pub cell: f64,
    /// Columns and rows.
    pub size: (usize, usize),
    /// One byte per cell, top row first: bit 7 in the region, bits 0–6 passes.
    pub cells: Vec<u8>,
    /// Whether any cell is in the region.
    pub has_region: bool,
}

/// Most cells accepted in a map (the simulator writes at most 2²⁴).
const MAX_CELLS: usize = 1 << 25;

impl CoverageMap {
    /// Reads `path`; a malformed file is an error naming it.
    pub fn read(path: &Path) -> Result<CoverageMap, PlotError> {
        let bytes = std::fs::read(path).map_err(|e| PlotError::from_open(path, e))?;
        Self::parse(&bytes).ok_or_else(|| PlotError::Malformed {
            path: path.to_path_buf(),
            what: "not a swath coverage map (P5 with a `# swath-coverage x0 y0 cell` line)",
        })
    }

    fn parse(bytes: &[u8]) -> Option<CoverageMap> {
        // Four header lines: magic, our comment, size, maxval.
        let mut lines = Vec::new();
        let mut at = 0;
        while lines.len() < 4 {
            let end = at + bytes.get(at..)?.iter().take(200).position(|&b| b == b'\n')?;
            lines.push(std::str::from_utf8(&bytes[at..end]).ok()?);
            at = end + 1;
        }
        let nums = |s: &str| s.split_whitespace().map(str::parse::<f64>).collect::<Result<Vec<_>, _>>().ok();
        let meta = nums(lines[1].strip_prefix("# swath-coverage ")?)?;
        let size = nums(lines[2])?;
        if lines[0] != "P5" || lines[3] != "255" || meta.len() != 3 || size.len() != 2 {
            return None;
        }
        let (w, h) = (size[0], size[1]);
        let ok_dim = |d: f64| d.fract() == 0.0 && (1.0..=MAX_CELLS as f64).contains(&d);
        if !ok_dim(w) || !ok_dim(h) || w * h > MAX_CELLS as f64 {
            return None;
        }
        if !(meta.iter().all(|v| v.is_finite()) && meta[2] > 0.0) {
            return None;
        }
        let (w, h) = (w as usize, h as usize);
        let cells = bytes.get(at..)?;
        if cells.len() != w * h {
            return None;
        }
        Some(CoverageMap {
            origin: (meta[0], meta[1]),
            cell: meta[2],
            size: (w, h),
            has_region: cells.iter().any(|&c| c & 0x80 != 0),
            cells: cells.to_vec(),
        })
    }

    /// The colour of a cell byte, `None` for nothing to draw.
    fn colour(&self, c: u8) -> Option<RGBColor> {
        match (c & 0x80 != 0, c & 0x7f) {
            (true, 0) => Some(MISSED),
            (false, 0) => None,
            (inside, 1) if inside || !self.has_region => Some(ONCE),
            (inside, _) if inside || !self.has_region => Some(TWICE),
            _ => Some(OUTSIDE),
        }
    }

    /// Box of the drawn cells (region or covered), world frame.
    fn bounds(&self) -> Bounds {
        let (w, h) = self.size;
        let mut b = Bounds::EMPTY;
        for row in 0..h {
            for col in 0..w {
                if self.cells[row * w + col] != 0 {
                    let x = self.origin.0 + col as f64 * self.cell;
                    let y = self.origin.1 + (h - 1 - row) as f64 * self.cell;
                    b.include((x, y));
                    b.include((x + self.cell, y + self.cell));
                }
            }
        }
        b
    }
}

/// The coverage figure ([`draw`]) as a [`Picture`].
pub(crate) struct MapPicture<'a> {
    pub data: &'a RunData,
    pub map: &'a CoverageMap,
    pub summary: &'a str,
    pub prefix: &'a str,
}

impl Picture for MapPicture<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        draw(root, self.data, self.map, self.summary, self.prefix)
    }
}

/// The coverage figure: the map, the wall, and the numbers of `metrics.json` in the caption.
pub fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    data: &RunData,
    map: &CoverageMap,
    summary: &str,
    prefix: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let theme = Theme::new(root.dim_in_pixel());
    root.fill(&WHITE)?;
    let mut b = map.bounds();
    if b.is_empty() {
        b = Bounds { x0: -1.0, x1: 1.0, y0: -1.0, y1: 1.0 };
    }
    let pad = 0.04 * b.width().max(b.height());
    let mut legend = vec![
        LegendEntry::new(Swatch::Line(ONCE, Stroke::Solid), "covered once"),
        LegendEntry::new(Swatch::Line(TWICE, Stroke::Solid), "covered twice or more"),
    ];
    if map.has_region {
        legend.push(LegendEntry::new(Swatch::Line(MISSED, Stroke::Solid), "missed (in the field)"));
        legend.push(LegendEntry::new(Swatch::Line(OUTSIDE, Stroke::Solid), "covered outside the field"));
    }
    if data.wall.is_some() {
        legend.push(LegendEntry::new(Swatch::Line(WALL, Stroke::Dotted), "wall"));
    }
    let fig = MapFigure {
        title: format!("Coverage — {}", data.name),
        caption: format!("{prefix}{}: coverage of the robots' tools. {summary}", data.name),
        legend,
        bounds: b.grown(pad),
    };
    map_figure(root, &theme, &fig, |chart, _| {
        let (w, h) = map.size;
        let step = w.max(h).div_ceil(MAX_DRAWN).max(1);
        let c = map.cell;
        // One rectangle per run of equal colour in each drawn row.
        let mut rects = Vec::new();
        for r in (0..h).step_by(step) {
            let centre_row = (r + step / 2).min(h - 1);
            let y0 = map.origin.1 + (h - r - step.min(h - r)) as f64 * c;
            let y1 = map.origin.1 + (h - r) as f64 * c;
            let mut run: Option<(usize, RGBColor)> = None;
            for col in (0..w).step_by(step).chain(std::iter::once(w)) {
                let colour = if col < w {
                    map.colour(map.cells[centre_row * w + (col + step / 2).min(w - 1)])
                } else {
                    None
                };
                if run.map(|r| Some(r.1)) != Some(colour) {
                    if let Some((start, rc)) = run {
                        let x0 = map.origin.0 + start as f64 * c;
                        let x1 = map.origin.0 + col.min(w) as f64 * c;
                        rects.push(Rectangle::new([(x0, y0), (x1, y1)], rc.filled()));
                    }
                    run = colour.map(|k| (col, k));
                }
            }
        }
        chart.draw_series(rects)?;
        draw_wall_of(chart, &theme, data)
    })
}

/// One point of a mission's progress: what ended, when (s), covered and overlap fractions.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    /// `lap 1`, `pass 2`, …
    pub segment: String,
    /// Seconds.
    pub t: f64,
    /// Covered fraction of the field.
    pub covered: f64,
    /// Overlap over covered area.
    pub overlap: f64,
}

/// The progress figure ([`draw_progress`]) as a [`Picture`].
pub(crate) struct ProgressPicture<'a> {
    pub data: &'a RunData,
    pub progress: &'a [Progress],
    pub prefix: &'a str,
}

impl Picture for ProgressPicture<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        draw_progress(root, self.data, self.progress, self.prefix)
    }
}

/// Coverage against laps and passes: the covered and overlap fractions at the end of each.
pub fn draw_progress<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    data: &RunData,
    progress: &[Progress],
    prefix: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let theme = Theme::new(root.dim_in_pixel());
    root.fill(&WHITE)?;
    let t_end = progress.iter().map(|p| p.t).fold(1e-9, f64::max);
    let (w, h) = root.dim_in_pixel();
    let m = theme.margin();
    let (top, rest) = root.split_vertically(theme.px(40.0) + m);
    top.draw(&Text::new(
        format!("Coverage against laps and passes — {}", data.name),
        (m, m),
        theme.title_font().into_text_style(&top),
    ))?;
    let (chart_area, bottom) = rest.split_vertically(h as i32 - theme.px(40.0) - m - theme.px(50.0));
    let mut chart = ChartBuilder::on(&chart_area)
        .margin(theme.px(16.0))
        .x_label_area_size(theme.px(40.0))
        .y_label_area_size(theme.px(56.0))
        .build_cartesian_2d(0.0..t_end * 1.05, 0.0..100.0)?;
    crate::draw::configure_axes(
        &mut chart,
        &theme,
        &crate::draw::Axes { x_desc: "t [s]", y_desc: "% of the field" },
    )?;
    let covered: Vec<(f64, f64)> =
        std::iter::once((0.0, 0.0)).chain(progress.iter().map(|p| (p.t, 100.0 * p.covered))).collect();
    let overlap: Vec<(f64, f64)> =
        std::iter::once((0.0, 0.0)).chain(progress.iter().map(|p| (p.t, 100.0 * p.overlap))).collect();
    chart.draw_series(LineSeries::new(covered.clone(), ONCE.stroke_width(theme.line() + 1)))?;
    chart.draw_series(covered.iter().skip(1).map(|&p| Circle::new(p, theme.px(4.0), ONCE.filled())))?;
    chart.draw_series(LineSeries::new(overlap.clone(), TWICE.stroke_width(theme.line() + 1)))?;
    chart.draw_series(overlap.iter().skip(1).map(|&p| Circle::new(p, theme.px(4.0), TWICE.filled())))?;
    let font = theme.caption_font();
    // A label above its point; below it when the previous label is closer than an eighth of
    // the time axis (short passes would print over each other).
    let mut last: Option<(f64, bool)> = None;
    for p in progress.iter().filter(|p| p.segment != "end" && p.segment != "done") {
        let below = last.is_some_and(|(t, below)| !below && p.t - t < t_end / 8.0);
        last = Some((p.t, below));
        let y = if below { 100.0 * p.covered - 6.0 } else { (100.0 * p.covered + 4.0).min(97.0) };
        chart.draw_series(std::iter::once(Text::new(
            format!("{} {:.1} %", p.segment, 100.0 * p.covered),
            (p.t, y),
            font.clone().into_text_style(&chart_area),
        )))?;
    }
    let caption = format!(
        "{prefix}{}: covered fraction of the field (light) and overlap over covered area (dark) at the end of each lap and pass.",
        data.name
    );
    bottom.draw(&Text::new(caption, (m, theme.px(10.0)), font.into_text_style(&bottom)))?;
    let _ = w;
    Ok(())
}
