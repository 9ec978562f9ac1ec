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
//! saturating at 127), in tiles of 64 × 64 cells allocated when first touched, found through a
//! `BTreeMap` from tile to slot (deterministic order). A field of 10⁶ cells takes 245 tiles:
//! 1 003 520 bytes of cells plus about 100 bytes of map, box and slot overhead per tile,
//! ≈ 1.03 MB. At most [`MAX_TILES`] tiles (2²⁴ cells, 16 MiB) are allocated; sweeps into further
//! tiles are dropped and the metrics say so ([`CoverageMetrics::truncated`]).
//!
//! **Cost.** A period's hull is rasterised into *runs*, one per row of cells (a convex hull
//! meets each row's centre line in one interval), which come out sorted by row. The cells that
//! start a pass are this period's runs minus the robot's runs of last period, row by row (a
//! merge of two sorted lists), and each such run is counted along a tile's row of bytes, one
//! map lookup per run and tile (none while the runs stay in the tile of the last lookup). The
//! tool's ends at the end of a period are kept for the start of the next, which is the same
//! pose. Counting run by run visits the same cells, each once, as counting cell by cell; only
//! which tiles are refused at the cap could depend on the order, so a sweep that might reach
//! the cap is counted cell by cell in the order of the first implementation (sorted by column,
//! then row).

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

/// The cells `i0..i1` (`i0 < i1`) of row `j`: cell `(i, j)` is the square
/// `[i·c, (i + 1)·c) × [j·c, (j + 1)·c)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Run {
    j: i64,
    i0: i64,
    i1: i64,
}

/// Cell counts of the raster.
#[derive(Debug, Clone, Copy, Default)]
struct Counts {
    covered: u64,
    overlap: u64,
    redundant: u64,
    region_covered: u64,
    region_overlap: u64,
}

impl Counts {
    /// A new pass over `cell`: its count goes up (saturating) and the totals follow.
    fn pass(&mut self, cell: &mut u8) {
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
}

/// The coverage raster, accumulated from the robots' poses each period.
#[derive(Debug, Clone)]
pub struct Coverage {
    spec: CoverageSpec,
    /// The allocated tiles, in the order they were first touched.
    tiles: Vec<Tile>,
    /// Tile `(i.div_euclid(TILE), j.div_euclid(TILE))` → its slot in `tiles`.
    tile_index: BTreeMap<(i64, i64), usize>,
    /// The last tile looked up and its slot (a robot's runs mostly stay in one tile).
    last_tile: Option<((i64, i64), usize)>,
    /// Per robot: the runs its tool swept last period, sorted by row.
    previous: Vec<Vec<Run>>,
    /// Scratch: this period's runs, and those of them that start a pass.
    current: Vec<Run>,
    fresh: Vec<Run>,
    /// Per robot: its pose at the end of last period and its tool's ends there.
    last_ends: Vec<Option<(Pose, [Vec2; 2])>>,
    region_cells: u64,
    counts: Counts,
    total_path_length: f64,
    time_to_95: Option<f64>,
    progress: Vec<CoverageSnapshot>,
    truncated: bool,
}

impl Coverage {
    /// An empty raster for `robots` robots; the region's cells are marked now.
    pub fn new(spec: CoverageSpec, robots: usize) -> Self {
        let mut c = Coverage {
            tiles: Vec::new(),
            tile_index: BTreeMap::new(),
            last_tile: None,
            previous: vec![Vec::new(); robots],
            current: Vec::new(),
            fresh: Vec::new(),
            last_ends: vec![None; robots],
            region_cells: 0,
            counts: Counts::default(),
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
                    let mut marked = 0;
                    self.for_each_cell(Run { j, i0, i1 }, |cell| {
                        if *cell & IN_REGION == 0 {
                            *cell |= IN_REGION;
                            marked += 1;
                        }
                    });
                    self.region_cells += marked;
                }
            }
        }
        self.spec.region = region;
    }

    /// The slot of tile `key` in `tiles`, allocating it (None past [`MAX_TILES`]).
    fn tile_slot(&mut self, key: (i64, i64)) -> Option<usize> {
        if let Some((last, slot)) = self.last_tile
            && last == key
        {
            return Some(slot);
        }
        let slot = match self.tile_index.get(&key) {
            Some(&slot) => slot,
            None if self.tiles.len() >= MAX_TILES => {
                self.truncated = true;
                return None;
            }
            None => {
                self.tiles.push(Box::new([0; TILE_CELLS]));
                self.tile_index.insert(key, self.tiles.len() - 1);
                self.tiles.len() - 1
            }
        };
        self.last_tile = Some((key, slot));
        Some(slot)
    }

    /// Calls `f` on the byte of every cell of `run`, in order, allocating tiles as they are
    /// first touched: one lookup per tile the run crosses. Cells of a refused tile (past
    /// [`MAX_TILES`]) are skipped.
    fn for_each_cell(&mut self, run: Run, mut f: impl FnMut(&mut u8)) {
        let (tile_j, row) = (run.j.div_euclid(TILE), run.j.rem_euclid(TILE));
        let mut i = run.i0;
        while i < run.i1 {
            let tile_i = i.div_euclid(TILE);
            let first = i - tile_i * TILE;
            let last = (run.i1 - tile_i * TILE).min(TILE);
            if let Some(slot) = self.tile_slot((tile_i, tile_j)) {
                let start = (row * TILE) as usize;
                let bytes = &mut self.tiles[slot][start + first as usize..start + last as usize];
                bytes.iter_mut().for_each(&mut f);
            }
            i += last - first;
        }
    }

    /// Robot `robot` (0-based) moved from `from` to `to` over one period ending at time `t_end`.
    /// Call for every robot each period, in robot order.
    pub fn sweep(&mut self, robot: usize, from: Pose, to: Pose) {
        self.total_path_length += (to.position() - from.position()).norm();
        let [a, b] = match self.last_ends.get(robot).copied().flatten() {
            // The same pose (bit for bit) has the same ends.
            Some((pose, ends)) if pose.same_bits(from) => ends,
            _ => self.tool_ends(from),
        };
        let [d, e] = self.tool_ends(to);
        if let Some(slot) = self.last_ends.get_mut(robot) {
            *slot = Some((to, [d, e]));
        }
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
        let mut runs = std::mem::take(&mut self.current);
        runs.clear();
        rasterise_convex(hull, self.spec.cell, &mut runs);
        let Some(previous) = self.previous.get_mut(robot).map(std::mem::take) else {
            self.current = runs;
            return;
        };
        let mut fresh = std::mem::take(&mut self.fresh);
        fresh.clear();
        subtract_runs(&runs, &previous, &mut fresh);
        // Tiles this sweep may allocate: at most one per run and tile column it crosses.
        let new_tiles: usize =
            fresh.iter().map(|r| ((r.i1 - 1).div_euclid(TILE) - r.i0.div_euclid(TILE) + 1) as usize).sum();
        if self.tiles.len() + new_tiles <= MAX_TILES {
            let mut counts = self.counts;
            for &run in &fresh {
                self.for_each_cell(run, |cell| counts.pass(cell));
            }
            self.counts = counts;
        } else {
            self.pass_cell_by_cell(&fresh);
        }
        // This period's runs become the robot's "last period"; its old list is reused.
        self.current = previous;
        self.fresh = fresh;
        self.previous[robot] = runs;
    }

    /// Counts a pass over every cell of `runs` one cell at a time, sorted by column then row:
    /// the order in which tiles were allocated before runs, which decides the tiles refused
    /// when the cap is reached.
    fn pass_cell_by_cell(&mut self, runs: &[Run]) {
        let mut cells: Vec<(i64, i64)> = runs.iter().flat_map(|r| (r.i0..r.i1).map(|i| (i, r.j))).collect();
        cells.sort_unstable();
        let mut counts = self.counts;
        for (i, j) in cells {
            self.for_each_cell(Run { j, i0: i, i1: i + 1 }, |cell| counts.pass(cell));
        }
        self.counts = counts;
    }

    /// The two ends of the tool of a robot at `p`, world frame.
    fn tool_ends(&self, p: Pose) -> [Vec2; 2] {
        // The heading's unit vector by libm (`Pose::heading`), not the platform's sine and
        // cosine: the same swept area on every machine.
        let h = p.heading();
        let n = Vec2::new(-h.y, h.x) * (0.5 * self.spec.tool_width);
        [p.position() + n, p.position() - n]
    }

    /// Records the time once the region is 95 % covered; call after each period's sweeps.
    pub fn end_period(&mut self, t_end: f64) {
        if self.time_to_95.is_none()
            && self.region_cells > 0
            && self.counts.region_covered as f64 >= 0.95 * self.region_cells as f64
        {
            self.time_to_95 = Some(t_end);
        }
    }

    /// Covered fraction of the region (None without one).
    pub fn covered_fraction(&self) -> Option<f64> {
        (self.region_cells > 0).then(|| self.counts.region_covered as f64 / self.region_cells as f64)
    }

    fn overlap_fraction(&self) -> f64 {
        let c = &self.counts;
        let (over, covered) =
            if self.region_cells > 0 { (c.region_overlap, c.region_covered) } else { (c.overlap, c.covered) };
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
        let c = &self.counts;
        let covered_area = c.covered as f64 * a;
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
            overlap_area: c.overlap as f64 * a,
            redundant_area: c.redundant as f64 * a,
            region_area: region.map(|()| self.region_cells as f64 * a),
            region_covered_area: region.map(|()| c.region_covered as f64 * a),
            region_uncovered_area: region.map(|()| (self.region_cells - c.region_covered) as f64 * a),
            region_overlap_area: region.map(|()| c.region_overlap as f64 * a),
            covered_fraction: self.covered_fraction(),
            overlap_fraction: self.overlap_fraction(),
            outside_area: region.map(|()| (c.covered - c.region_covered) as f64 * a),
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
        self.tile_index.get(&key).map_or(0, |&slot| self.tiles[slot][index] & PASSES)
    }

    /// The raster as a binary PGM image (`P5`), one byte per cell as stored (bit 7: in the
    /// region, bits 0–6: passes), top row first, over the allocated tiles' bounding box. A
    /// comment line `# swath-coverage x0 y0 cell` gives the world position of the lower-left
    /// corner of the image and the cell side. `None` when nothing was allocated.
    pub fn to_pgm(&self) -> Option<Vec<u8>> {
        let (first, _) = self.tile_index.first_key_value()?;
        let (mut k0, mut k1) = (*first, *first);
        for &(kx, ky) in self.tile_index.keys() {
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
        for (&(kx, ky), &slot) in &self.tile_index {
            let tile = &self.tiles[slot];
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
    (ceil_to_i64(x0 / c - 0.5), ceil_to_i64(x1 / c - 0.5))
}

/// `v.ceil() as i64`, for every `v` (NaN gives 0, the ends saturate), without the library call
/// that `ceil` is on x86-64 without SSE4.1 (it was a third of the rasteriser's instructions).
///
/// The cast truncates toward zero (and saturates): that is the ceiling when `v` is an integer
/// or negative, and one below it when `v` is a positive non-integer, which is when the
/// truncation is below `v`. `t as f64` is exact, since `t` is an integer-valued double's value
/// or a saturated end.
fn ceil_to_i64(v: f64) -> i64 {
    let t = v as i64;
    if (t as f64) < v { t.saturating_add(1) } else { t }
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

/// Rows handled together by [`rasterise_convex`] (a stack buffer of their intervals): a tool
/// with the default cell (a twentieth of its width) spans about 20.
const ROW_CHUNK: usize = 32;

/// Height of the centre line of row `j`, `(j + 0.5)·c`: non-decreasing in `j` (each operation
/// rounds monotonically, and `j as f64` is exact for the rows of a raster).
fn row_centre(j: i64, c: f64) -> f64 {
    (j as f64 + 0.5) * c
}

/// The first row in `rows` whose centre line is at or above `y` (`rows.end` if none), found
/// from the ceiling and corrected by the exact test, so that rounding cannot misplace it.
fn first_row_at_or_above(y: f64, c: f64, rows: core::ops::Range<i64>) -> i64 {
    let mut j = ceil_to_i64(y / c - 0.5).clamp(rows.start, rows.end);
    while j > rows.start && row_centre(j - 1, c) >= y {
        j -= 1;
    }
    while j < rows.end && row_centre(j, c) < y {
        j += 1;
    }
    j
}

/// Appends the runs of cells whose centres lie in the convex polygon `hull` (half-open:
/// `[x_l, x_r)` in each row, rows by their centre line), one per row that has any, by row.
///
/// Row `j` (centre line `y`) spans from the least to the greatest crossing `x` of the edges
/// `(a, b)` with `(a.y ≤ y) ≠ (b.y ≤ y)`, which is `min(a.y, b.y) ≤ y < max(a.y, b.y)`: as
/// [`row_centre`] is monotone, the rows an edge crosses are a range of `j`, found once per
/// edge, so that each edge is evaluated only on its own rows (two per row for a convex hull)
/// instead of every edge being tested on every row. Each crossing is computed by the same
/// expression as a row-by-row scan, and the least and greatest of them do not depend on the
/// order they come in (finite values; ±0 give the same cells), so the runs are the same.
fn rasterise_convex(hull: &[Vec2], c: f64, out: &mut Vec<Run>) {
    if hull.len() < 3 {
        return;
    }
    let (y0, y1) =
        hull.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)));
    if !(y0.is_finite() && y1.is_finite()) {
        return;
    }
    let (j0, j1) = (ceil_to_i64(y0 / c - 0.5), ceil_to_i64(y1 / c - 0.5));
    let mut chunk_start = j0;
    while chunk_start < j1 {
        let rows = chunk_start..j1.min(chunk_start.saturating_add(ROW_CHUNK as i64));
        let mut xl = [f64::INFINITY; ROW_CHUNK];
        let mut xr = [f64::NEG_INFINITY; ROW_CHUNK];
        for (k, a) in hull.iter().enumerate() {
            let b = hull[(k + 1) % hull.len()];
            let (lo, hi) = if a.y < b.y { (a.y, b.y) } else { (b.y, a.y) };
            let first = first_row_at_or_above(lo, c, rows.clone());
            let end = first_row_at_or_above(hi, c, first..rows.end);
            for j in first..end {
                let y = row_centre(j, c);
                let x = a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x);
                let r = (j - rows.start) as usize;
                if x < xl[r] {
                    xl[r] = x;
                }
                if x > xr[r] {
                    xr[r] = x;
                }
            }
        }
        for (j, (&xl, &xr)) in rows.clone().zip(xl.iter().zip(&xr)) {
            if xl < xr {
                // `cell_span(xl, xr, c)`, with the second ceiling only for a row that has a
                // cell: `ceil(q) > i0` exactly when `q > i0`, for an integer `i0` (|i0| ≤
                // 10¹⁵ + 1 here, so `i0 as f64` is exact).
                let i0 = ceil_to_i64(xl / c - 0.5);
                let q1 = xr / c - 0.5;
                if q1 > i0 as f64 {
                    out.push(Run { j, i0, i1: ceil_to_i64(q1) });
                }
            }
        }
        chunk_start = rows.end;
    }
}

/// Appends the cells of `runs` that are not in `minus`, as runs by row then column; both are
/// sorted by row with at most one run per row.
fn subtract_runs(runs: &[Run], minus: &[Run], out: &mut Vec<Run>) {
    let mut m = minus.iter().peekable();
    for &r in runs {
        while m.next_if(|p| p.j < r.j).is_some() {}
        match m.peek() {
            Some(p) if p.j == r.j => {
                // [i0, i1) minus [p.i0, p.i1): what lies left of it, then what lies right.
                let left = Run { i1: r.i1.min(p.i0), ..r };
                let right = Run { i0: r.i0.max(p.i1), ..r };
                out.extend([left, right].into_iter().filter(|s| s.i0 < s.i1));
            }
            _ => out.push(r),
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
        assert!(cov.tiles.len() <= MAX_TILES && cov.tile_index.len() == cov.tiles.len());
    }

    /// The raster as first written (one map lookup per cell, cells sorted by column then row,
    /// membership in last period's cells by binary search): the reference the run-based raster
    /// must equal, count for count and byte for byte.
    struct Reference {
        spec: CoverageSpec,
        tiles: BTreeMap<(i64, i64), Tile>,
        previous: Vec<Vec<(i64, i64)>>,
        counts: Counts,
        truncated: bool,
    }

    impl Reference {
        fn new(spec: CoverageSpec, robots: usize) -> Self {
            Reference {
                spec,
                tiles: BTreeMap::new(),
                previous: vec![Vec::new(); robots],
                counts: Counts::default(),
                truncated: false,
            }
        }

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

        fn sweep(&mut self, robot: usize, from: Pose, to: Pose) {
            let half = 0.5 * self.spec.tool_width;
            let ends = |p: Pose| {
                let n = Vec2::new(-p.phi.sin(), p.phi.cos()) * half;
                [p.position() + n, p.position() - n]
            };
            let ([a, b], [d, e]) = (ends(from), ends(to));
            let (hull, len) = convex_hull([a, b, e, d]);
            let mut cells = Vec::new();
            reference_rasterise(&hull[..len], self.spec.cell, &mut cells);
            cells.sort_unstable();
            let previous = std::mem::take(&mut self.previous[robot]);
            for &(i, j) in &cells {
                if previous.binary_search(&(i, j)).is_ok() {
                    continue;
                }
                let mut counts = self.counts;
                if let Some(cell) = self.cell_mut(i, j) {
                    counts.pass(cell);
                }
                self.counts = counts;
            }
            self.previous[robot] = cells;
        }

        /// The passes of every allocated cell, by tile.
        fn cells(&self) -> Vec<((i64, i64), Vec<u8>)> {
            self.tiles.iter().map(|(k, t)| (*k, t.to_vec())).collect()
        }
    }

    /// The rasteriser as first written, cell by cell.
    fn reference_rasterise(hull: &[Vec2], c: f64, out: &mut Vec<(i64, i64)>) {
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
                let (i0, i1) = ((xl / c - 0.5).ceil() as i64, (xr / c - 0.5).ceil() as i64);
                out.extend((i0..i1).map(|i| (i, j)));
            }
        }
    }

    #[test]
    fn ceil_to_i64_is_ceil_then_cast() {
        let special = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.5,
            -2.5,
            4503599627370495.5,
            -4503599627370495.5,
            9007199254740993.0,
            9.223372036854775e18,
            9.3e18,
            -9.223372036854775e18,
            -9.3e18,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            1e-300,
            -1e-300,
        ];
        let near = special
            .into_iter()
            .flat_map(|v| [v, libm::nextafter(v, f64::INFINITY), libm::nextafter(v, f64::NEG_INFINITY)]);
        let sweep = (0..100_001).map(|k| -50.0 + 1e-3 * f64::from(k) + 1e-7);
        for v in near.chain(sweep) {
            assert_eq!(ceil_to_i64(v), v.ceil() as i64, "{v:e}");
        }
    }

    fn cells_of(cov: &Coverage) -> Vec<((i64, i64), Vec<u8>)> {
        cov.tile_index.iter().map(|(k, &slot)| (*k, cov.tiles[slot].to_vec())).collect()
    }

    fn assert_same(cov: &Coverage, reference: &Reference) {
        let (c, r) = (cov.counts, reference.counts);
        assert_eq!(
            (c.covered, c.overlap, c.redundant, c.region_covered, c.region_overlap),
            (r.covered, r.overlap, r.redundant, r.region_covered, r.region_overlap)
        );
        assert_eq!(cov.truncated, reference.truncated);
        assert!(cells_of(cov) == reference.cells(), "cell bytes differ");
    }

    proptest::proptest! {
        /// Random formations (turning, reversing, stopping, turning on the spot, several
        /// robots whose tools overlap) give the reference's counts and cell bytes exactly.
        #[test]
        fn runs_count_the_same_cells_as_cell_by_cell(
            moves in proptest::collection::vec((-1.0f64..1.5, -3.0f64..3.0, 0u8..6), 1..120),
            start in (-20.0f64..20.0, -20.0f64..20.0, -4.0f64..4.0),
            width in 0.3f64..5.0,
            cell in 0.05f64..0.5,
            robots in 1usize..4,
        ) {
            let spec = CoverageSpec { tool_width: width, cell, region: vec![] };
            let mut cov = Coverage::new(spec.clone(), robots);
            let mut reference = Reference::new(spec, robots);
            let mut poses: Vec<Pose> = (0..robots)
                .map(|k| Pose::new(start.0, start.1 - 0.7 * width * k as f64, start.2))
                .collect();
            for &(v, omega, kind) in &moves {
                for (k, pose) in poses.iter_mut().enumerate() {
                    // kind 0: stand still; 1: turn on the spot; else drive an arc (some long).
                    let (v, omega) = match kind {
                        0 => (0.0, 0.0),
                        1 => (0.0, omega),
                        5 => (20.0 * v, omega),
                        _ => (v * (1.0 + 0.1 * k as f64), omega),
                    };
                    let next = swath_core::math::arc_step(*pose, v, omega, 0.1);
                    cov.sweep(k, *pose, next);
                    reference.sweep(k, *pose, next);
                    *pose = next;
                }
            }
            assert_same(&cov, &reference);
        }
    }

    proptest::proptest! {
        /// The run rasteriser gives the cell-by-cell one's cells, for hulls of any shape (thin
        /// strips, triangles, points on cell centres and row lines, one-row hulls) and size.
        #[test]
        fn runs_are_the_cells_of_the_row_scan(
            corners in proptest::collection::vec((-40i32..40, -40i32..40, 0.0f64..1.0), 4),
            cell in proptest::sample::select(vec![0.1, 0.2, 0.25, 0.3, 1.0 / 3.0, 0.05]),
            jitter in proptest::sample::select(vec![0.0, 1e-12, 0.37]),
        ) {
            // Corners on multiples of half a cell (centres and edges of cells), moved off them
            // by `jitter` times a fraction.
            let p: Vec<Vec2> = corners
                .iter()
                .map(|&(x, y, f)| Vec2::new((f64::from(x) + jitter * f) * cell / 2.0, (f64::from(y) - jitter * f) * cell / 2.0))
                .collect();
            let (hull, len) = convex_hull([p[0], p[1], p[2], p[3]]);
            let mut runs = Vec::new();
            rasterise_convex(&hull[..len], cell, &mut runs);
            let mut from_runs: Vec<(i64, i64)> = runs.iter().flat_map(|r| (r.i0..r.i1).map(|i| (i, r.j))).collect();
            from_runs.sort_unstable();
            let mut cells = Vec::new();
            reference_rasterise(&hull[..len], cell, &mut cells);
            cells.sort_unstable();
            proptest::prop_assert_eq!(from_runs, cells);
        }
    }

    /// At the tile cap the cells refused depend on the order of allocation: a sweep that may
    /// reach it is counted in the reference's order, so the same tiles are refused.
    #[test]
    fn at_the_cap_the_same_tiles_are_refused() {
        let spec = CoverageSpec { tool_width: 1.0, cell: 1.0, region: vec![] };
        let mut cov = Coverage::new(spec.clone(), 1);
        let mut reference = Reference::new(spec, 1);
        // One tile per sweep along y = 0.5 until 3 short of the cap…
        for k in 0..(MAX_TILES as i64 - 3) {
            let x = (k * TILE) as f64;
            cov.sweep(0, Pose::new(x, 0.5, 0.0), Pose::new(x + 1.0, 0.5, 0.0));
            reference.sweep(0, Pose::new(x, 0.5, 0.0), Pose::new(x + 1.0, 0.5, 0.0));
        }
        // …then a 300-wide tool sweeping a diagonal across about a dozen new tiles.
        let (from, to) = (Pose::new(-500.0, 300.0, 0.3), Pose::new(-300.0, 400.0, 0.3));
        cov.spec.tool_width = 300.0;
        reference.spec.tool_width = 300.0;
        cov.sweep(0, from, to);
        reference.sweep(0, from, to);
        assert!(cov.truncated && cov.tiles.len() == MAX_TILES);
        assert_same(&cov, &reference);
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
