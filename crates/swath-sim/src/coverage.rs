//! Coverage: what the formation is for (mowing, cleaning, mine sweeping).
//!
//! Every robot carries a tool: a segment of width `w` ([`CoverageSpec::tool_width`]) across its
//! heading, centred on its centre. Each control period the tool moves from the robot's pose at
//! the start of the period to its pose at the end; the area it sweeps is approximated by the
//! convex hull of the two tool segments (exact for straight motion; for an arc of length `s` and
//! radius `R` the hull differs from the swept area by `O(w s²/R)` per period) and rasterised on a
//! square grid of cell size `c` ([`CoverageSpec::cell`]): a cell is swept when its **centre** lies
//! in the hull. Areas are cell counts times `c²`, so a swept region's raster area differs from its
//! exact area by at most its perimeter times `c / 2` (a band of half a cell along the border).
//!
//! **Passes.** A *pass* over a cell is a maximal run of consecutive control periods in which the
//! same robot's tool sweeps it: a tool that crosses a cell over several periods (slow motion, a
//! turn on the spot) passes over it once; two robots whose tools overlap pass twice; a robot that
//! comes back later (the next lap, a reversal) passes again. *Covered* = at least one pass,
//! *overlap* = two or more.
//!
//! **Memory.** One byte per cell (bit 7: inside the region of interest; bits 0–6: the pass count,
//! saturating at 127), in tiles of 64 × 64 cells allocated when first touched, kept in a
//! `BTreeMap` (deterministic order). A field of 10⁶ cells takes 245 tiles: 1 003 520 bytes of
//! cells plus about 100 bytes of map and box overhead per tile, ≈ 1.03 MB. At most
//! [`MAX_TILES`] tiles (2²⁴ cells, 16 MiB) are allocated; sweeps into further tiles are dropped
//! and the metrics say so ([`CoverageMetrics::truncated`]).

use std::collections::BTreeMap;

use serde::Serialize;
use swath_core::math::{Pose, Vec2};

/// Cells per tile side.
pub const TILE: i64 = 64;
const TILE_CELLS: usize = (TILE * TILE) as usize;
/// Most tiles allocated (each 4096 bytes): 2²⁴ cells, 16 MiB.
pub const MAX_TILES: usize = 4096;
/// Bit of a cell byte set when the cell's centre is inside the region of interest.
const IN_REGION: u8 = 0x80;
/// Mask of a cell byte's pass count.
const PASSES: u8 = 0x7f;

/// What the coverage raster measures (`[coverage]` in a scenario), validated.
#[derive(Debug, Clone, PartialEq)]
pub struct CoverageSpec {
    /// Width of every robot's tool, across its heading, length unit; > 0.
    pub tool_width: f64,
    /// Side of a raster cell, length unit; > 0.
    pub cell: f64,
    /// The region of interest: polygons combined by the even-odd rule (a field, minus its
    /// holes), world frame; empty when there is none.
    pub region: Vec<Vec<Vec2>>,
}

/// Coverage at one moment: at the end of a lap or pass of a mission, or at the end of the run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoverageSnapshot {
    /// What ended here (`lap 1`, `pass 2`, `end`).
    pub segment: String,
    /// Time, seconds.
    pub t: f64,
    /// Covered fraction of the region of interest (`null` without one).
    pub covered_fraction: Option<f64>,
    /// Area covered two or more times, over the covered area (inside the region when there is one).
    pub overlap_fraction: f64,
}

/// The coverage summary in `metrics.json`. Areas in length unit², lengths in the length unit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoverageMetrics {
    /// Tool width `w` of every robot.
    pub tool_width: f64,
    /// Raster cell side `c`.
    pub cell: f64,
    /// Area swept at least once, anywhere.
    pub covered_area: f64,
    /// Area swept two or more times (in separate passes), anywhere.
    pub overlap_area: f64,
    /// Sum over cells of (passes − 1) · c²: the area swept again, counted as often as it was.
    pub redundant_area: f64,
    /// Area of the region of interest, as the raster sees it (cells whose centre is inside);
    /// `null` without a region.
    pub region_area: Option<f64>,
    /// Area of the region swept at least once.
    pub region_covered_area: Option<f64>,
    /// Area of the region never swept (`region_area − region_covered_area`).
    pub region_uncovered_area: Option<f64>,
    /// Area of the region swept two or more times.
    pub region_overlap_area: Option<f64>,
    /// `region_covered_area / region_area`.
    pub covered_fraction: Option<f64>,
    /// Overlap over covered area (inside the region when there is one; 0 when nothing is covered).
    pub overlap_fraction: f64,
    /// Swept area outside the region (work beyond the field's boundary); `null` without a region.
    pub outside_area: Option<f64>,
    /// Ideal swath width of the formation, `(n − 1)·L + w`.
    pub ideal_swath_width: f64,
    /// Achieved swath width: covered area over the leader's path length (0 when it did not move).
    pub swath_width: f64,
    /// Distance travelled by all robots together.
    pub total_path_length: f64,
    /// Time covered by the run, seconds.
    pub time: f64,
    /// First time the covered fraction of the region reached 95 %, seconds (`null`: never, or
    /// no region).
    pub time_to_95: Option<f64>,
    /// Coverage at the end of each lap and pass of a coverage mission, then at the end.
    pub progress: Vec<CoverageSnapshot>,
    /// True when the raster reached [`MAX_TILES`] and some sweeps were dropped.
    pub truncated: bool,
}

type Tile = Box<[u8; TILE_CELLS]>;

/// The coverage raster, accumulated from the robots' poses each period.
#[derive(Debug, Clone)]
pub struct Coverage {
    spec: CoverageSpec,
    tiles: BTreeMap<(i64, i64), Tile>,
    /// Per robot: the cells (packed keys) its tool swept last period, sorted; and this period's.
    previous: Vec<Vec<(i64, i64)>>,
    current: Vec<(i64, i64)>,
    region_cells: u64,
    covered: u64,
    overlap: u64,
    redundant: u64,
    region_covered: u64,
    region_overlap: u64,
    total_path_length: f64,
    time_to_95: Option<f64>,
    progress: Vec<CoverageSnapshot>,
    truncated: bool,
}

impl Coverage {
    /// An empty raster for `robots` robots; the region's cells are marked now.
    pub fn new(spec: CoverageSpec, robots: usize) -> Self {
        let mut c = Coverage {
            tiles: BTreeMap::new(),
            previous: vec![Vec::new(); robots],
            current: Vec::new(),
            region_cells: 0,
            covered: 0,
            overlap: 0,
            redundant: 0,
            region_covered: 0,
            region_overlap: 0,
            total_path_length: 0.0,
            time_to_95: None,
            progress: Vec::new(),
            truncated: false,
            spec,
        };
        c.mark_region();
        c
    }

    /// The spec.
    pub fn spec(&self) -> &CoverageSpec {
        &self.spec
    }

    /// Marks every cell whose centre is inside the region (even-odd over its polygons), row by
    /// row: the crossings of the row's centre line with the polygons' edges, sorted, bound the
    /// inside intervals.
    fn mark_region(&mut self) {
        let c = self.spec.cell;
        let region = std::mem::take(&mut self.spec.region);
        let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in region.iter().flatten() {
            y0 = y0.min(p.y);
            y1 = y1.max(p.y);
        }
        if y0 < y1 {
            let (j0, j1) = ((y0 / c - 0.5).ceil() as i64, (y1 / c - 0.5).floor() as i64);
            let mut xs = Vec::new();
            for j in j0..=j1 {
                let y = (j as f64 + 0.5) * c;
                xs.clear();
                for poly in &region {
                    for (a, b) in poly.iter().zip(poly.iter().cycle().skip(1)).take(poly.len()) {
                        // Half-open in y, so a vertex on the line counts once.
                        if (a.y <= y) != (b.y <= y) {
                            xs.push(a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x));
                        }
                    }
                }
                xs.sort_by(f64::total_cmp);
                for pair in xs.chunks_exact(2) {
                    let (i0, i1) = cell_span(pair[0], pair[1], c);
                    for i in i0..i1 {
                        if let Some(cell) = self.cell_mut(i, j)
                            && *cell & IN_REGION == 0
                        {
                            *cell |= IN_REGION;
                            self.region_cells += 1;
                        }
                    }
                }
            }
        }
        self.spec.region = region;
    }

    /// The byte of cell `(i, j)`, allocating its tile (None past [`MAX_TILES`]).
    fn cell_mut(&mut self, i: i64, j: i64) -> Option<&mut u8> {
        let key = (i.div_euclid(TILE), j.div_euclid(TILE));
        let index = (j.rem_euclid(TILE) * TILE + i.rem_euclid(TILE)) as usize;
        let full = self.tiles.len() >= MAX_TILES;
        match self.tiles.entry(key) {
            std::collections::btree_map::Entry::Occupied(t) => Some(&mut t.into_mut()[index]),
            std::collections::btree_map::Entry::Vacant(_) if full => {
                self.truncated = true;
                None
            }
            std::collections::btree_map::Entry::Vacant(v) => {
                Some(&mut v.insert(Box::new([0; TILE_CELLS]))[index])
            }
        }
    }

    /// Robot `robot` (0-based) moved from `from` to `to` over one period ending at time `t_end`.
    /// Call for every robot each period, in robot order.
    pub fn sweep(&mut self, robot: usize, from: Pose, to: Pose) {
        self.total_path_length += (to.position() - from.position()).norm();
        let half = 0.5 * self.spec.tool_width;
        let ends = |p: Pose| {
            let n = Vec2::new(-p.phi.sin(), p.phi.cos()) * half;
            [p.position() + n, p.position() - n]
        };
        let [a, b] = ends(from);
        let [d, e] = ends(to);
        let (hull, len) = convex_hull([a, b, e, d]);
        let hull = &hull[..len];
        // A sweep wider than the whole raster cap (a runaway robot, a teleport) cannot be
        // stored: it is dropped and reported, never allocated.
        let (lo, hi) = hull.iter().fold(
            (Vec2::new(f64::INFINITY, f64::INFINITY), -Vec2::new(f64::INFINITY, f64::INFINITY)),
            |(lo, hi), p| (Vec2::new(lo.x.min(p.x), lo.y.min(p.y)), Vec2::new(hi.x.max(p.x), hi.y.max(p.y))),
        );
        let cap = (MAX_TILES as i64 * TILE * TILE) as f64;
        let (span_x, span_y) = ((hi.x - lo.x) / self.spec.cell, (hi.y - lo.y) / self.spec.cell);
        if !(span_x.is_finite() && span_y.is_finite() && (span_x + 1.0) * (span_y + 1.0) <= cap)
            || [lo.x, lo.y, hi.x, hi.y].iter().any(|v| (v / self.spec.cell).abs() > 1e15)
        {
            self.truncated = true;
            if let Some(p) = self.previous.get_mut(robot) {
                p.clear();
            }
            return;
        }
        let mut cells = std::mem::take(&mut self.current);
        cells.clear();
        rasterise_convex(hull, self.spec.cell, &mut cells);
        cells.sort_unstable();
        let Some(previous) = self.previous.get_mut(robot).map(std::mem::take) else {
            self.current = cells;
            return;
        };
        for &(i, j) in &cells {
            if previous.binary_search(&(i, j)).is_ok() {
                continue; // the same pass as last period
            }
            let Some(cell) = self.cell_mut(i, j) else { continue };
            let passes = *cell & PASSES;
            let inside = *cell & IN_REGION != 0;
            if passes < PASSES {
                *cell += 1;
            }
            match passes {
                0 => {
                    self.covered += 1;
                    self.region_covered += u64::from(inside);
                }
                1 => {
                    self.overlap += 1;
                    self.region_overlap += u64::from(inside);
                    self.redundant += 1;
                }
                _ => self.redundant += 1,
            }
        }
        // This period's cells become the robot's "last period"; its old list is reused.
        self.current = previous;
        self.previous[robot] = cells;
    }

    /// Records the time once the region is 95 % covered; call after each period's sweeps.
    pub fn end_period(&mut self, t_end: f64) {
        if self.time_to_95.is_none()
            && self.region_cells > 0
            && self.region_covered as f64 >= 0.95 * self.region_cells as f64
        {
            self.time_to_95 = Some(t_end);
        }
    }

    /// Covered fraction of the region (None without one).
    pub fn covered_fraction(&self) -> Option<f64> {
        (self.region_cells > 0).then(|| self.region_covered as f64 / self.region_cells as f64)
    }

    fn overlap_fraction(&self) -> f64 {
        let (over, covered) = if self.region_cells > 0 {
            (self.region_overlap, self.region_covered)
        } else {
            (self.overlap, self.covered)
        };
        if covered == 0 { 0.0 } else { over as f64 / covered as f64 }
    }

    /// Notes the coverage at the end of a mission's segment (`lap 1`, `pass 2`).
    pub fn snapshot(&mut self, segment: &str, t: f64) {
        self.progress.push(CoverageSnapshot {
            segment: segment.to_owned(),
            t,
            covered_fraction: self.covered_fraction(),
            overlap_fraction: self.overlap_fraction(),
        });
    }

    /// The summary after `time` seconds; `leader_path_length` sets the achieved swath width and
    /// `ideal_swath_width` is `(n − 1)·L + w`.
    pub fn finish(&self, time: f64, leader_path_length: f64, ideal_swath_width: f64) -> CoverageMetrics {
        let a = self.spec.cell * self.spec.cell;
        let region = (self.region_cells > 0).then_some(());
        let covered_area = self.covered as f64 * a;
        let mut progress = self.progress.clone();
        progress.push(CoverageSnapshot {
            segment: "end".into(),
            t: time,
            covered_fraction: self.covered_fraction(),
            overlap_fraction: self.overlap_fraction(),
        });
        CoverageMetrics {
            tool_width: self.spec.tool_width,
            cell: self.spec.cell,
            covered_area,
            overlap_area: self.overlap as f64 * a,
            redundant_area: self.redundant as f64 * a,
            region_area: region.map(|()| self.region_cells as f64 * a),
            region_covered_area: region.map(|()| self.region_covered as f64 * a),
            region_uncovered_area: region.map(|()| (self.region_cells - self.region_covered) as f64 * a),
            region_overlap_area: region.map(|()| self.region_overlap as f64 * a),
            covered_fraction: self.covered_fraction(),
            overlap_fraction: self.overlap_fraction(),
            outside_area: region.map(|()| (self.covered - self.region_covered) as f64 * a),
            ideal_swath_width,
            swath_width: if leader_path_length > 0.0 { covered_area / leader_path_length } else { 0.0 },
            total_path_length: self.total_path_length,
            time,
            time_to_95: self.time_to_95,
            progress,
            truncated: self.truncated,
        }
    }

    /// Bytes of cells allocated: 4096 per tile (the map's own nodes add about 100 per tile).
    pub fn cell_bytes(&self) -> usize {
        self.tiles.len() * TILE_CELLS
    }

    /// Pass count of the cell containing `p` (0 outside the raster), for tests.
    pub fn passes_at(&self, p: Vec2) -> u8 {
        let c = self.spec.cell;
        let (i, j) = ((p.x / c).floor() as i64, (p.y / c).floor() as i64);
        let key = (i.div_euclid(TILE), j.div_euclid(TILE));
        let index = (j.rem_euclid(TILE) * TILE + i.rem_euclid(TILE)) as usize;
        self.tiles.get(&key).map_or(0, |t| t[index] & PASSES)
    }

    /// The raster as a binary PGM image (`P5`), one byte per cell as stored (bit 7: in the
    /// region, bits 0–6: passes), top row first, over the allocated tiles' bounding box. A
    /// comment line `# swath-coverage x0 y0 cell` gives the world position of the lower-left
    /// corner of the image and the cell side. `None` when nothing was allocated.
    pub fn to_pgm(&self) -> Option<Vec<u8>> {
        let (first, _) = self.tiles.first_key_value()?;
        let (mut k0, mut k1) = (*first, *first);
        for &(kx, ky) in self.tiles.keys() {
            k0 = (k0.0.min(kx), k0.1.min(ky));
            k1 = (k1.0.max(kx), k1.1.max(ky));
        }
        let (i0, j0) = (k0.0 * TILE, k0.1 * TILE);
        let (w, h) = ((k1.0 - k0.0 + 1) * TILE, (k1.1 - k0.1 + 1) * TILE);
        let c = self.spec.cell;
        let mut out = format!(
            "P5\n# swath-coverage {} {} {}\n{w} {h}\n255\n",
            ryu::Buffer::new().format(i0 as f64 * c),
            ryu::Buffer::new().format(j0 as f64 * c),
            ryu::Buffer::new().format(c)
        )
        .into_bytes();
        let mut pixels = vec![0u8; (w * h) as usize];
        for (&(kx, ky), tile) in &self.tiles {
            for r in 0..TILE {
                let j = (ky - k0.1) * TILE + r; // row from the bottom
                let row = (h - 1 - j) as usize;
                let col = ((kx - k0.0) * TILE) as usize;
                let src = &tile[(r * TILE) as usize..((r + 1) * TILE) as usize];
                pixels[row * w as usize + col..row * w as usize + col + TILE as usize].copy_from_slice(src);
            }
        }
        out.extend_from_slice(&pixels);
        Some(out)
    }
}

/// Cells `i0..i1` whose centres `(i + 0.5)·c` lie in `[x0, x1)`.
fn cell_span(x0: f64, x1: f64, c: f64) -> (i64, i64) {
    ((x0 / c - 0.5).ceil() as i64, (x1 / c - 0.5).ceil() as i64)
}

/// Convex hull of four points, counter-clockwise (Andrew's monotone chain), in a fixed array
/// with its length (no allocation: this runs for every robot every period); degenerate inputs
/// give fewer points.
fn convex_hull(mut p: [Vec2; 4]) -> ([Vec2; 8], usize) {
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let mut hull = [Vec2::ZERO; 8];
    let mut len = 0;
    for pass in 0..2 {
        let start = len;
        for k in 0..4 {
            let q = if pass == 0 { p[k] } else { p[3 - k] };
            while len >= start + 2 && (hull[len - 1] - hull[len - 2]).cross(q - hull[len - 2]) <= 0.0 {
                len -= 1;
            }
            hull[len] = q;
            len += 1;
        }
        len -= 1;
    }
    (hull, len)
}

/// Appends the cells whose centres lie in the convex polygon `hull` (half-open: `[x_l, x_r)` in
/// each row, rows by their centre line).
fn rasterise_convex(hull: &[Vec2], c: f64, out: &mut Vec<(i64, i64)>) {
    if hull.len() < 3 {
        return;
    }
    let (y0, y1) =
        hull.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    if !(y0.is_finite() && y1.is_finite()) {
        return;
    }
    let (j0, j1) = ((y0 / c - 0.5).ceil() as i64, (y1 / c - 0.5).ceil() as i64);
    for j in j0..j1 {
        let y = (j as f64 + 0.5) * c;
        let (mut xl, mut xr) = (f64::INFINITY, f64::NEG_INFINITY);
        for (a, b) in hull.iter().zip(hull.iter().cycle().skip(1)).take(hull.len()) {
            if (a.y <= y) != (b.y <= y) {
                let x = a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x);
                xl = xl.min(x);
                xr = xr.max(x);
            }
        }
        if xl < xr {
            let (i0, i1) = cell_span(xl, xr, c);
            out.extend((i0..i1).map(|i| (i, j)));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(tool_width: f64, cell: f64, region: Vec<Vec<Vec2>>) -> CoverageSpec {
        CoverageSpec { tool_width, cell, region }
    }

    /// Drives one robot straight along +x from x = 0 to `length` in `steps` periods.
    fn straight(cov: &mut Coverage, y: f64, length: f64, steps: usize) {
        for k in 0..steps {
            let x = |k: usize| length * k as f64 / steps as f64;
            cov.sweep(0, Pose::new(x(k), y, 0.0), Pose::new(x(k + 1), y, 0.0));
        }
    }

    #[test]
    fn straight_swath_area_is_exact_within_half_a_cell_of_border() {
        // 37.3 long, 4 wide, at an awkward offset: exact area 149.2; the raster may differ by
        // at most the perimeter (82.6) times c/2 = 0.05, i.e. 4.13.
        let c = 0.1;
        let mut cov = Coverage::new(spec(4.0, c, vec![]), 1);
        straight(&mut cov, 0.0123, 37.3, 3730);
        let m = cov.finish(37.3, 37.3, 4.0);
        assert!((m.covered_area - 149.2).abs() <= 82.6 * c / 2.0, "{}", m.covered_area);
        assert_eq!(m.overlap_area, 0.0, "one continuous pass");
        assert!((m.swath_width - 4.0).abs() < 0.12);
    }

    #[test]
    fn a_robot_standing_still_or_turning_on_the_spot_passes_once() {
        let mut cov = Coverage::new(spec(2.0, 0.05, vec![]), 1);
        for k in 0..157 {
            let a = |k: i32| k as f64 * 0.02;
            cov.sweep(0, Pose::new(0.0, 0.0, a(k)), Pose::new(0.0, 0.0, a(k + 1)));
        }
        let m = cov.finish(4.0, 0.0, 2.0);
        // Half a turn (3.14 rad) sweeps the disc of radius 1 (area π) once; turning on would
        // bring the tool back over cells it left long ago, which is a new pass.
        assert!((m.covered_area - core::f64::consts::PI).abs() < 0.2, "{}", m.covered_area);
        assert!(m.overlap_area < 0.05, "{}", m.overlap_area);
    }

    #[test]
    fn two_overlapping_tools_and_a_second_lap_count_twice() {
        let c = 0.1;
        let mut cov = Coverage::new(spec(4.0, c, vec![]), 2);
        // Two robots 3 apart with 4-wide tools: 1 wide overlap along 20.
        for k in 0..200 {
            let x = |k: i32| k as f64 * 0.1;
            cov.sweep(0, Pose::new(x(k), 0.0, 0.0), Pose::new(x(k + 1), 0.0, 0.0));
            cov.sweep(1, Pose::new(x(k), 3.0, 0.0), Pose::new(x(k + 1), 3.0, 0.0));
        }
        let m = cov.finish(20.0, 20.0, 7.0);
        assert!((m.covered_area - 140.0).abs() <= 54.0 * c / 2.0, "{}", m.covered_area);
        assert!((m.overlap_area - 20.0).abs() <= 42.0 * c / 2.0, "{}", m.overlap_area);
        // The first robot comes back along its own track: a second pass over 80.
        straight(&mut cov, 0.0, 20.0, 200);
        let m = cov.finish(40.0, 40.0, 7.0);
        assert!((m.overlap_area - 80.0).abs() <= 48.0 * c, "{}", m.overlap_area);
    }

    #[test]
    fn region_area_and_coverage_of_a_square_field() {
        // A 10 × 10 field swept by a 4-wide tool along y = 2: 40 of 100 covered.
        let c = 0.05;
        let square =
            vec![Vec2::new(0.0, 0.0), Vec2::new(10.0, 0.0), Vec2::new(10.0, 10.0), Vec2::new(0.0, 10.0)];
        let mut cov = Coverage::new(spec(4.0, c, vec![square]), 1);
        for k in 0..240 {
            let x = |k: i32| -1.0 + k as f64 * 0.05;
            cov.sweep(0, Pose::new(x(k), 2.0, 0.0), Pose::new(x(k + 1), 2.0, 0.0));
            cov.end_period(k as f64);
        }
        let m = cov.finish(12.0, 12.0, 4.0);
        assert!((m.region_area.unwrap() - 100.0).abs() <= 40.0 * c / 2.0);
        assert!((m.region_covered_area.unwrap() - 40.0).abs() <= 28.0 * c / 2.0);
        assert!((m.covered_fraction.unwrap() - 0.4).abs() < 0.01);
        assert!((m.outside_area.unwrap() - 8.0).abs() <= 16.0 * c / 2.0, "{:?}", m.outside_area);
        assert_eq!(m.time_to_95, None);
    }

    #[test]
    fn pgm_has_the_documented_header_and_size() {
        let mut cov = Coverage::new(spec(1.0, 0.5, vec![]), 1);
        straight(&mut cov, 0.0, 2.0, 4);
        let pgm = cov.to_pgm().unwrap();
        let header = b"P5\n# swath-coverage 0.0 -32.0 0.5\n64 128\n255\n";
        assert!(pgm.starts_with(header), "{:?}", String::from_utf8_lossy(&pgm[..50]));
        assert_eq!(pgm.len(), header.len() + 64 * 128);
    }

    #[test]
    fn tiles_past_the_cap_are_dropped_and_reported() {
        let mut cov = Coverage::new(spec(1.0, 1.0, vec![]), 1);
        for k in 0..(MAX_TILES as i64 + 10) {
            let x = (k * TILE) as f64;
            cov.sweep(0, Pose::new(x, 0.5, 0.0), Pose::new(x + 1.0, 0.5, 0.0));
        }
        assert!(cov.finish(1.0, 1.0, 1.0).truncated);
        assert!(cov.tiles.len() <= MAX_TILES);
    }

    /// Regression: a scripted leader at 1e308 per second made one period's hull span more
    /// cells than memory holds ("capacity overflow" panic); such a sweep is dropped.
    #[test]
    fn runaway_sweep_is_dropped_not_allocated() {
        let mut cov = Coverage::new(spec(2.0, 0.1, vec![]), 1);
        cov.sweep(0, Pose::new(0.0, 0.0, 0.3), Pose::new(1e306, 3e305, 0.3));
        cov.sweep(0, Pose::new(1e306, 3e305, 0.3), Pose::new(f64::INFINITY, 0.0, 0.3));
        let m = cov.finish(1.0, 1.0, 2.0);
        assert!(m.truncated && m.covered_area == 0.0);
    }
}
