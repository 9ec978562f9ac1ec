//! The three figures, drawn on any plotters backend.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::Picture;
use crate::data::{Bounds, RunData};
use crate::draw::{
    Axes, Chart, DrawResult, FRAME_X, FRAME_Y, LEADER, LEGEND_FOLLOWERS, LegendEntry, LegendLayout, Stroke,
    Swatch, Theme, WALL, configure_axes, draw_centred_lines, draw_curve, line_height, over_white,
    robot_color, sane_range, wrap, x_label_height, y_label_width,
};

/// One of the figures [`crate::plot_run`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Figure {
    /// Paths of all robots and the wall (paper Fig. 7 and 10).
    Paths,
    /// Paths with the semi-local frames and the robots at intervals (paper Fig. 8 and 11).
    Frames,
    /// Formation errors against time (paper Fig. 9 and 12).
    Errors,
}

impl Figure {
    /// Every figure, in the order written.
    pub const ALL: [Figure; 3] = [Figure::Paths, Figure::Frames, Figure::Errors];

    /// File name without extension: `paths`, `frames`, `errors`.
    pub fn stem(self) -> &'static str {
        match self {
            Figure::Paths => "paths",
            Figure::Frames => "frames",
            Figure::Errors => "errors",
        }
    }
}

/// Draws `figure` of `data` on `root`, which it fills.
pub fn draw<DB: DrawingBackend>(
    figure: Figure,
    root: &DrawingArea<DB, Shift>,
    data: &RunData,
    caption_prefix: Option<&str>,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let theme = Theme::new(root.dim_in_pixel());
    root.fill(&WHITE)?;
    let prefix = caption_prefix.map(|p| format!("{} ", p.trim())).unwrap_or_default();
    match figure {
        Figure::Paths => paths(root, &theme, data, &prefix),
        Figure::Frames => frames(root, &theme, data, &prefix),
        Figure::Errors => errors(root, &theme, data, &prefix),
    }
}

/// A [`Figure`] of a run's `data`, its captions after `prefix`, as a [`Picture`].
pub(crate) struct RunFigure<'a> {
    pub figure: Figure,
    pub data: &'a RunData,
    pub prefix: Option<&'a str>,
}

impl Picture for RunFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        draw(self.figure, root, self.data, self.prefix)
    }
}

/// `d_w = 5, L = 4, t = 0–150 s` for captions, each item held together by no-break spaces.
fn parameters(data: &RunData) -> String {
    let mut parts = Vec::new();
    if let Some(d) = data.wall_distance {
        parts.push(format!("d_w\u{a0}=\u{a0}{d}"));
    }
    if data.robots > 1 {
        parts.push(format!("L\u{a0}=\u{a0}{}", data.spacing));
    }
    if let Some((t0, t1)) = data.time_span {
        parts.push(format!("t\u{a0}=\u{a0}{t0}–{t1}\u{a0}s"));
    }
    parts.join(", ")
}

/// Legend entries for the wall and the robots' paths.
fn path_legend(data: &RunData) -> Vec<LegendEntry> {
    let mut legend = Vec::new();
    if data.wall.is_some() {
        legend.push(LegendEntry::new(Swatch::Line(WALL, Stroke::Dotted), "wall"));
    }
    legend.push(LegendEntry::new(Swatch::Line(LEADER, Stroke::Solid), "leader R1"));
    for robot in 2..=data.robots.min(LEGEND_FOLLOWERS + 1) {
        legend.push(LegendEntry::new(
            Swatch::Line(robot_color(robot), Stroke::Dashed),
            format!("follower R{robot}"),
        ));
    }
    if data.robots > LEGEND_FOLLOWERS + 1 {
        legend.push(LegendEntry::new(
            Swatch::None,
            format!("R{}–R{}: the same colours again", LEGEND_FOLLOWERS + 2, data.robots),
        ));
    }
    legend
}

/// The box drawn by the map figures: every robot position, the whole of each closed part of
/// the wall and what lies near the robots of each open part, padded by 5 % and not thinner than 1/20 of its
/// length.
fn map_bounds(data: &RunData) -> Bounds {
    let mut b = data.robot_bounds;
    let robots = b;
    for part in data.wall.iter().flat_map(|w| &w.parts) {
        let near = if robots.is_empty() || part.closed {
            None
        } else {
            let reach = data.wall_distance.unwrap_or(0.0) * 1.5;
            Some(robots.grown(reach.max(0.1 * robots.width().max(robots.height()))))
        };
        for &p in &part.outline {
            if near.is_none_or(|n| n.contains(p)) {
                b.include(p);
            }
        }
    }
    if b.is_empty() {
        b = Bounds { x0: -1.0, x1: 1.0, y0: -1.0, y1: 1.0 };
    }
    let magnitude = b.x0.abs().max(b.x1.abs()).max(b.y0.abs()).max(b.y1.abs());
    let span = b.width().max(b.height()).max(1e-9 * (1.0 + magnitude)).max(1e-300);
    let (cx, cy) = ((b.x0 + b.x1) / 2.0, (b.y0 + b.y1) / 2.0);
    let hx = b.width().max(span / 20.0) / 2.0 + 0.05 * span;
    let hy = b.height().max(span / 20.0) / 2.0 + 0.05 * span;
    let (x0, x1) = sane_range(cx - hx, cx + hx);
    let (y0, y1) = sane_range(cy - hy, cy + hy);
    Bounds { x0, x1, y0, y1 }
}

pub(crate) struct MapFigure {
    pub title: String,
    pub caption: String,
    pub legend: Vec<LegendEntry>,
    pub bounds: Bounds,
}

/// Title, an equal-scale x–y chart, legend and caption, centred on the page. `content` draws
/// into the chart; its second argument is the scale, pixels per length unit.
pub(crate) fn map_figure<DB: DrawingBackend, F>(
    root: &DrawingArea<DB, Shift>,
    theme: &Theme,
    fig: &MapFigure,
    content: F,
) -> DrawResult
where
    DB::ErrorType: 'static,
    F: FnOnce(&mut Chart<'_, DB>, f64) -> DrawResult,
{
    let (w, h) = root.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);
    let m = theme.margin();
    let inner_w = (w - 2 * m).max(1);
    let title_font = theme.title_font();
    let caption_font = theme.caption_font();
    let title = wrap(root, &fig.title, &title_font, inner_w)?;
    let title_h = title.len() as i32 * line_height(&title_font) + theme.px(6.0);
    let caption = wrap(root, &fig.caption, &caption_font, inner_w)?;
    let caption_h = caption.len() as i32 * line_height(&caption_font) + theme.px(4.0);
    let legend = LegendLayout::new(root, theme, &fig.legend, inner_w)?;
    let legend_h = legend.height() + theme.px(10.0);

    let b = fig.bounds;
    let cm = theme.px(12.0);
    let xl = x_label_height(theme);
    let avail_h = (h - 2 * m - title_h - caption_h - legend_h - xl - 2 * cm).max(20);
    let yl = y_label_width(root, theme, (b.y0, b.y1), avail_h)?;
    let avail_w = f64::from((inner_w - yl - 2 * cm).max(20));
    let avail_h = f64::from(avail_h);
    let scale = (avail_w / b.width()).min(avail_h / b.height());
    let (pw, ph) = ((b.width() * scale).floor() as i32, (b.height() * scale).floor() as i32);
    let (chart_w, chart_h) = (pw + yl + 2 * cm, ph + xl + 2 * cm);
    let group = title_h + chart_h + legend_h + caption_h;
    let top = m + ((h - 2 * m - group) / 2).max(0);

    draw_centred_lines(root, &title, &title_font, w / 2, top)?;
    let chart_top = top + title_h;
    let area = root.clone().shrink((((w - chart_w) / 2).max(0), chart_top), (chart_w.max(1), chart_h.max(1)));
    let build = |x: std::ops::Range<f64>, y: std::ops::Range<f64>| {
        ChartBuilder::on(&area)
            .margin(cm)
            .x_label_area_size(xl)
            .y_label_area_size(yl)
            .build_cartesian_2d(x, y)
    };
    // Equal scale from the plotting area's real size (rounding of the layout aside).
    let probe = build(b.x0..b.x1, b.y0..b.y1)?;
    let (pw, ph) = probe.plotting_area().dim_in_pixel();
    let s = (f64::from(pw.max(1)) / b.width()).min(f64::from(ph.max(1)) / b.height());
    let (cx, cy) = ((b.x0 + b.x1) / 2.0, (b.y0 + b.y1) / 2.0);
    let (hx, hy) = (f64::from(pw) / (2.0 * s), f64::from(ph) / (2.0 * s));
    let mut chart = build(cx - hx..cx + hx, cy - hy..cy + hy)?;
    configure_axes(&mut chart, theme, &Axes { x_desc: "x [length unit]", y_desc: "y [length unit]" })?;
    content(&mut chart, s)?;

    legend.draw(root, theme, &fig.legend, w / 2, chart_top + chart_h + theme.px(4.0))?;
    draw_centred_lines(root, &caption, &caption_font, w / 2, chart_top + chart_h + legend_h)?;
    Ok(())
}

pub(crate) fn draw_wall_of<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    theme: &Theme,
    data: &RunData,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    for part in data.wall.iter().flat_map(|w| &w.parts) {
        draw_curve(chart, theme, &part.outline, WALL.to_rgba(), 1, Stroke::Dotted)?;
    }
    Ok(())
}

/// Followers dashed, then the leader solid on top.
fn draw_paths<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    theme: &Theme,
    data: &RunData,
    alpha: f64,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    for (i, path) in data.paths.iter().enumerate().rev() {
        let robot = i + 1;
        let stroke = if robot == 1 { Stroke::Solid } else { Stroke::Dashed };
        draw_curve(
            chart,
            theme,
            path,
            over_white(robot_color(robot), alpha).to_rgba(),
            theme.line(),
            stroke,
        )?;
    }
    Ok(())
}

fn paths<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    theme: &Theme,
    data: &RunData,
    prefix: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let caption = format!(
        "{prefix}{}: the paths of all robots. The wall is dotted, the leader's path solid and the \
         followers' paths dashed ({}).",
        data.name,
        parameters(data)
    );
    let fig = MapFigure {
        title: format!("Robot paths — {}", data.name),
        caption,
        legend: path_legend(data),
        bounds: map_bounds(data),
    };
    map_figure(root, theme, &fig, |chart, _| {
        draw_wall_of(chart, theme, data)?;
        draw_paths(chart, theme, data, 1.0)
    })
}

fn frames<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    theme: &Theme,
    data: &RunData,
    prefix: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let every =
        if data.frame_stride > 1 { format!(", one in {} drawn", data.frame_stride) } else { String::new() };
    let caption = format!(
        "{prefix}{}: the robots every {} s (discs with a heading tick, the formation's line joining \
         them) and the semi-local frame at each of its {} switches{every}: x axis red, y axis green ({}).",
        data.name,
        data.snapshot_interval,
        data.frame_count,
        parameters(data)
    );
    let mut legend = path_legend(data);
    legend
        .push(LegendEntry::new(Swatch::Robot(LEADER), format!("robots every {} s", data.snapshot_interval)));
    legend.push(LegendEntry::new(Swatch::Arrow(FRAME_X), "frame x axis"));
    legend.push(LegendEntry::new(Swatch::Arrow(FRAME_Y), "frame y axis"));
    let fig = MapFigure {
        title: format!("Formation and semi-local frames — {}", data.name),
        caption,
        legend,
        bounds: map_bounds(data),
    };
    map_figure(root, theme, &fig, |chart, scale| {
        draw_wall_of(chart, theme, data)?;
        draw_paths(chart, theme, data, 0.35)?;
        // Arrows 26 design pixels long, shorter where frames crowd (1.5 × the median distance
        // between switches), but not below 14.
        let gaps = data.frames.windows(2).map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y) * scale);
        let mut gaps: Vec<f64> = gaps.filter(|g| *g > 0.0).collect();
        gaps.sort_by(f64::total_cmp);
        let crowded = gaps.get(gaps.len() / 2).map_or(f64::INFINITY, |g| 1.5 * g);
        let arrow = crowded.clamp(f64::from(theme.px(14.0)), f64::from(theme.px(26.0))) / scale;
        for f in &data.frames {
            let o = (f.x, f.y);
            draw_arrow(chart, theme, o, f.phi, arrow, FRAME_X)?;
            draw_arrow(chart, theme, o, f.phi + std::f64::consts::FRAC_PI_2, arrow, FRAME_Y)?;
        }
        let min_r = f64::from(theme.px(5.0)) / scale;
        for snap in &data.snapshots {
            let line: Vec<(f64, f64)> = snap.poses.iter().flatten().map(|p| (p.x, p.y)).collect();
            draw_curve(chart, theme, &line, RGBColor(120, 120, 120).to_rgba(), theme.line(), Stroke::Solid)?;
            for (i, p) in snap.poses.iter().enumerate() {
                let Some(p) = p else { continue };
                let robot = i + 1;
                let r = data.radii[i].max(min_r);
                let disc: Vec<(f64, f64)> = (0..32)
                    .map(|k| {
                        let a = f64::from(k) * std::f64::consts::TAU / 32.0;
                        (p.x + r * a.cos(), p.y + r * a.sin())
                    })
                    .collect();
                let (xr, yr) = (chart.x_range(), chart.y_range());
                let inside = |q: &(f64, f64)| xr.contains(&q.0) && yr.contains(&q.1);
                if !disc.iter().all(inside) {
                    continue;
                }
                let color = robot_color(robot);
                let mut outline = disc.clone();
                outline.push(disc[0]);
                chart.draw_series(std::iter::once(Polygon::new(disc, color.mix(0.35).filled())))?;
                chart.draw_series(std::iter::once(PathElement::new(
                    outline,
                    color.stroke_width(theme.line()),
                )))?;
                let tip = (p.x + 1.8 * r * p.phi.cos(), p.y + 1.8 * r * p.phi.sin());
                draw_curve(chart, theme, &[(p.x, p.y), tip], BLACK.to_rgba(), theme.line(), Stroke::Solid)?;
            }
        }
        Ok(())
    })
}

/// An arrow of `len` length units from `o` at angle `angle`, its head a filled triangle.
fn draw_arrow<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    theme: &Theme,
    o: (f64, f64),
    angle: f64,
    len: f64,
    color: RGBColor,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (u, n) = ((angle.cos(), angle.sin()), (-angle.sin(), angle.cos()));
    let at = |a: f64, b: f64| (o.0 + a * u.0 + b * n.0, o.1 + a * u.1 + b * n.1);
    let head = 0.32 * len;
    draw_curve(chart, theme, &[o, at(len - head * 0.6, 0.0)], color.to_rgba(), theme.line(), Stroke::Solid)?;
    let triangle = vec![at(len, 0.0), at(len - head, 0.4 * head), at(len - head, -0.4 * head)];
    let (xr, yr) = (chart.x_range(), chart.y_range());
    if triangle.iter().all(|q| xr.contains(&q.0) && yr.contains(&q.1)) {
        chart.draw_series(std::iter::once(Polygon::new(triangle, color.filled())))?;
    }
    Ok(())
}

/// One error signal of one follower.
struct Signal<'a> {
    robot: usize,
    points: &'a [(f64, f64)],
    stroke: Stroke,
    label: String,
}

fn errors<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    theme: &Theme,
    data: &RunData,
    prefix: &str,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (w, h) = root.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);
    let m = theme.margin();
    let title_font = theme.title_font();
    let caption_font = theme.caption_font();
    let title = wrap(root, &format!("Formation errors — {}", data.name), &title_font, w - 2 * m)?;
    let title_h = title.len() as i32 * line_height(&title_font) + theme.px(10.0);
    let time = time_range(data);
    // After the transient the errors may be orders of magnitude below their start: the steady
    // part gets a row of its own when the run goes on past the settling time.
    let settle = data.settle_time;
    let steady_row =
        settle > time.0 && data.errors.iter().any(|e| e.d_err.last().is_some_and(|p| p.0 > settle));
    let rows = if steady_row {
        format!(" Top, the whole run; bottom, after the settling time (t ≥ {} s), on its own scale.", settle)
    } else {
        String::new()
    };
    let caption = format!(
        "{prefix}{}: the formation errors of the followers against time. Left, the distance error \
         Δd; right, the angle errors Δβ (solid) and γ (dashed) ({}).{rows}",
        data.name,
        parameters(data)
    );
    let caption = wrap(root, &caption, &caption_font, w - 2 * m)?;
    let caption_h = caption.len() as i32 * line_height(&caption_font) + theme.px(6.0);
    draw_centred_lines(root, &title, &title_font, w / 2, m)?;
    draw_centred_lines(root, &caption, &caption_font, w / 2, h - m - caption_h + theme.px(6.0))?;

    let shown = &data.errors[..data.errors.len().min(LEGEND_FOLLOWERS)];
    let more = data.errors.len() - shown.len();
    let mut distance = Vec::new();
    let mut angles = Vec::new();
    for (k, e) in data.errors.iter().enumerate() {
        let label = |what: &str| if k < shown.len() { format!("R{}{what}", e.robot) } else { String::new() };
        distance.push(Signal { robot: e.robot, points: &e.d_err, stroke: Stroke::Solid, label: label("") });
        angles.push(Signal {
            robot: e.robot,
            points: &e.beta_err,
            stroke: Stroke::Solid,
            label: label(" Δβ"),
        });
        angles.push(Signal { robot: e.robot, points: &e.gamma, stroke: Stroke::Dashed, label: label(" γ") });
    }
    let legend_of = |signals: &[Signal<'_>]| {
        let mut l: Vec<LegendEntry> = signals
            .iter()
            .filter(|s| !s.label.is_empty())
            .map(|s| LegendEntry::new(Swatch::Line(robot_color(s.robot), s.stroke), s.label.clone()))
            .collect();
        if more > 0 {
            l.push(LegendEntry::new(Swatch::None, format!("and {more} more followers")));
        }
        l
    };
    let (dl, al) = (legend_of(&distance), legend_of(&angles));

    let body =
        root.clone().shrink((m, m + title_h), ((w - 2 * m).max(2), (h - 2 * m - title_h - caption_h).max(2)));
    let (left, right) = body.split_horizontally(body.dim_in_pixel().0 as i32 / 2);
    let panel_w = left.dim_in_pixel().0 as i32 - theme.px(16.0);
    let dlay = LegendLayout::new(&left, theme, &dl, panel_w)?;
    let alay = LegendLayout::new(&right, theme, &al, panel_w)?;
    let legend_h = dlay.height().max(alay.height()) + theme.px(8.0);
    let panels = [
        (&left, "Distance error", "Δd [length unit]", &distance, &dl, &dlay),
        (&right, "Angle errors", "Δβ, γ [rad]", &angles, &al, &alay),
    ];
    for (area, heading, y_desc, signals, legend, layout) in panels {
        let (pw, ph) = area.dim_in_pixel();
        let (pw, ph) = (pw as i32, ph as i32);
        let head_font = theme.desc_font();
        let head_h = line_height(&head_font) + theme.px(6.0);
        area.draw(&Text::new(
            heading,
            (pw / 2, 0),
            head_font.color(&BLACK).pos(Pos::new(HPos::Center, VPos::Top)),
        ))?;
        let chart_area = area.clone().shrink((0, head_h), (pw.max(1), (ph - head_h - legend_h).max(1)));
        if !steady_row {
            error_chart(&chart_area, theme, time, y_desc, signals)?;
        } else {
            let (whole, after) = chart_area.split_vertically(chart_area.dim_in_pixel().1 as i32 * 11 / 20);
            error_chart(&whole, theme, time, y_desc, signals)?;
            let steady: Vec<Signal<'_>> = signals
                .iter()
                .map(|s| Signal {
                    points: &s.points[s.points.partition_point(|p| p.0 < settle)..],
                    label: String::new(),
                    ..*s
                })
                .collect();
            error_chart(&after, theme, (settle, time.1), y_desc, &steady)?;
        }
        layout.draw(area, theme, legend, pw / 2, ph - legend_h + theme.px(4.0))?;
    }
    Ok(())
}

/// One chart of the error figure: `signals` over `time`, a zero line, "no followers" if empty.
fn error_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    theme: &Theme,
    time: (f64, f64),
    y_desc: &str,
    signals: &[Signal<'_>],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let (y0, y1) = value_range(signals);
    let yl = y_label_width(area, theme, (y0, y1), area.dim_in_pixel().1 as i32)?;
    let mut chart = ChartBuilder::on(area)
        .margin(theme.px(12.0))
        .x_label_area_size(x_label_height(theme))
        .y_label_area_size(yl)
        .build_cartesian_2d(time.0..time.1, y0..y1)?;
    configure_axes(&mut chart, theme, &Axes { x_desc: "t [s]", y_desc })?;
    if y0 < 0.0 && y1 > 0.0 && !signals.is_empty() {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(time.0, 0.0), (time.1, 0.0)],
            BLACK.mix(0.45).stroke_width(1),
        )))?;
    }
    for s in signals.iter().rev() {
        draw_curve(&mut chart, theme, s.points, robot_color(s.robot).to_rgba(), theme.line(), s.stroke)?;
    }
    if signals.is_empty() {
        let (cw, chh) = chart.plotting_area().dim_in_pixel();
        chart.plotting_area().strip_coord_spec().draw(&Text::new(
            "no followers",
            (cw as i32 / 2, chh as i32 / 3),
            theme.desc_font().color(&BLACK).pos(Pos::new(HPos::Center, VPos::Center)),
        ))?;
    }
    Ok(())
}

/// Time axis of the error figure: the errors' times, else the trajectory's, else 0–1 s.
fn time_range(data: &RunData) -> (f64, f64) {
    let mut b = Bounds::EMPTY;
    for e in &data.errors {
        for p in e.d_err.iter().chain(&e.beta_err).chain(&e.gamma) {
            b.include(*p);
        }
    }
    let (t0, t1) = if b.is_empty() { data.time_span.unwrap_or((0.0, 1.0)) } else { (b.x0, b.x1) };
    if t1 > t0 { sane_range(t0, t1) } else { sane_range(t0 - 0.5, t0 + 0.5) }
}

/// Value axis: the signals' range with 6 % margins, never empty.
fn value_range(signals: &[Signal<'_>]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in signals {
        for p in s.points {
            lo = lo.min(p.1);
            hi = hi.max(p.1);
        }
    }
    if lo > hi {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    let magnitude = lo.abs().max(hi.abs());
    if span <= 1e-12 * magnitude || span == 0.0 {
        let d = if magnitude > 0.0 { 0.1 * magnitude } else { 1.0 };
        return (lo - d, hi + d);
    }
    sane_range(lo - 0.06 * span, hi + 0.06 * span)
}
