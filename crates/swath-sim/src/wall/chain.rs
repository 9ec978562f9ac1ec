//! Chains of straight segments on a parry [`Polyline`], whose BVH makes ray casts and closest
//! points `O(log n)` in the number of segments.
//!
//! Only parry's BVH traversal is used; the per-segment tests are written here, so that the
//! on-wall rule and the inclusive range are the same as for the other shapes. (parry's own
//! segment ray cast treats a ray as parallel when `|d × e|²` is below an *absolute* `f64`
//! epsilon, which misses short segments hit at a grazing angle; its BVH traversal also keeps
//! only hits strictly closer than the range.)

use std::sync::atomic::{AtomicU64, Ordering};

use parry2d_f64::bounding_volume::Aabb;
use parry2d_f64::math::Vector;
use parry2d_f64::partitioning::{BvhNode, TraversalAction};
use parry2d_f64::query::{PointQuery, Ray, RayCast};
use parry2d_f64::shape::Polyline;
use swath_core::math::Vec2;

use super::ON_WALL_RELATIVE;

/// Slack on the segment parameter `u ∈ [0, 1]` of a ray hit, so that a ray through a shared
/// vertex cannot slip between two segments by rounding.
const VERTEX_SLACK: f64 = 1e-12;

/// A segment of a chain, with what [`ray_segment`] computes first.
#[derive(Debug, Clone, Copy)]
struct Segment {
    a: Vec2,
    b: Vec2,
    /// `b − a`, and its [`parallel_tolerance`].
    e: Vec2,
    parallel: f64,
    /// `|e.x| + |e.y|`, for [`side_margin`].
    e_l1: f64,
}

impl Segment {
    /// Segment `i` of `polyline`.
    fn of(polyline: &Polyline, i: u32) -> Segment {
        let s = polyline.segment(i);
        let (a, b) = (from_parry(s.a), from_parry(s.b));
        let e = b - a;
        Segment { a, b, e, parallel: parallel_tolerance(e), e_l1: e.x.abs() + e.y.abs() }
    }

    /// As a [`KeptSegment`] with index `index`.
    fn kept(&self, index: u32) -> KeptSegment {
        KeptSegment { a: self.a, b: self.b, index }
    }
}

/// A segment of a [`KeptNear`] list: a [`NearSegment`] before the query's centre is taken off.
#[derive(Debug, Clone, Copy)]
struct KeptSegment {
    a: Vec2,
    b: Vec2,
    /// [`NearSegment::index`].
    index: u32,
}

impl KeptSegment {
    /// As a [`NearSegment`] of a query round `centre`: the operations of a list found from
    /// `centre` itself on the same values, so the same bits.
    fn near(&self, centre: Vec2) -> NearSegment {
        NearSegment { pa: self.a - centre, pb: self.b - centre, index: self.index }
    }
}

/// A block of a [`KeptNear`] list: the segments found in one cell of the grid.
#[derive(Debug, Clone, Copy)]
struct KeptBlock {
    /// How many (the next ones of the list).
    len: u32,
    /// The cell's centre (world frame) and [`SegmentGrid::radius`], length units.
    cell_centre: Vec2,
    cell_radius: f64,
}

impl KeptBlock {
    /// As a [`NearBlock`] of a query round `centre`, whose segments are seen from `offset`
    /// short of it ([`NearList::offset`]).
    ///
    /// The block's segments' ends lie within the cell's radius of its centre, and the side
    /// test's `d × pa − d × offset` (and `pb`'s) and the block's centre are each within a few
    /// ulps of their exact values (of `|c|₁ + radius + |offset|₁`): covered by the 10⁻¹² of
    /// them in the reach.
    fn near(&self, centre: Vec2, offset: Vec2) -> NearBlock {
        let c = self.cell_centre - centre;
        let radius = self.cell_radius;
        let reach = radius * (1.0 + 1e-12) + 1e-12 * (c.x.abs() + c.y.abs() + radius + l1(offset));
        NearBlock { len: self.len, centre: c, reach, behind: reach + BEHIND_SLACK * (l1(c) + reach) }
    }
}

/// The segments near a point kept across queries ([`Chain::segments_near_kept`]): those whose
/// BVH leaf box meets a square somewhat larger than a query needs, found once and re-centred
/// on each later query whose square lies inside it.
#[derive(Debug, Clone, Default)]
pub(super) struct KeptNear {
    /// The [`Chain::id`] of the chain they were found on (`None`: nothing kept).
    chain: Option<u64>,
    /// Distinct for every search that filled it ([`Chain::segments_meeting`]): what a
    /// [`NearList`]'s segments were taken from.
    search: u64,
    /// The square's lower and upper corners, exactly as the search tested boxes against them.
    lo: Vec2,
    hi: Vec2,
    /// The centre they were found from, and the [`side_margin`] size of the segments seen
    /// from it (the largest `|pa|₁ + |pb|₁ + |e|₁` as [`Chain::size`] computes it).
    centre: Vec2,
    size: f64,
    /// Every segment whose leaf box meets the square, in the grid's order, …
    segments: Vec<KeptSegment>,
    /// … in blocks, which cover it.
    blocks: Vec<KeptBlock>,
    /// The corners, in order round it, of a box holding their ends with room to spare,
    /// oriented along the first segment (world frame; infinite without segments): see
    /// [`ends_box`].
    ends: [Vec2; 4],
}

/// A segment of a chain near some point: what the side test of [`Chain::cast_ray_among`] reads
/// (the rest of the segment is [`SegmentGrid::segments`]' entry at its index, read only for the
/// segments that pass it).
#[derive(Debug, Clone, Copy)]
pub(super) struct NearSegment {
    /// `a` and `b` less the centre of the search that found them ([`NearList::offset`]), for
    /// the side test of [`Chain::cast_ray_among`].
    pa: Vec2,
    pb: Vec2,
    /// The segment's index in the polyline (and in [`SegmentGrid::segments`]).
    index: u32,
}

impl NearSegment {
    /// The side test of [`Chain::cast_ray_among`]: both ends beyond `margin` on one side of the
    /// line along `dir` through the query's centre, `shift` being `dir × offset`
    /// ([`NearList::offset`]); then `ray_segment` misses (see [`side_margin`]).
    #[inline(always)]
    fn beside(&self, dir: Vec2, shift: f64, margin: f64) -> bool {
        let (sa, sb) = (dir.cross(self.pa) - shift, dir.cross(self.pb) - shift);
        (sa > margin && sb > margin) || (sa < -margin && sb < -margin)
    }
}

/// The box of a [`NearList`]'s ends with its two allowances ([`NearList::ends_box`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct EndsBox {
    corners: [Vec2; 4],
    /// The side margin plus the ends' allowance, and the same behind the start.
    beside: f64,
    behind: f64,
}

impl EndsBox {
    /// Whether the ray from the list's centre along `dir` (a sensor's direction) surely hits
    /// none of its segments: the box of their ends lies wholly beyond the margin on one side of
    /// its line, or behind its start as a block does ([`Chain::cast_ray_among`]).
    ///
    /// Why. Every end `p` lies in the box (the quadrilateral of its corners), and `d × p` and
    /// `d·p` are linear in `p`, so they lie between their values at the corners; their computed
    /// values (the side test's from the list's offset) differ from the exact ones by a few
    /// `ε(|p|₁ + |offset|₁ + |corner|₁)`, far within the allowance. So when every corner's
    /// cross exceeds the margin plus the allowance (or every one is below its negative), every
    /// end's computed cross is beyond the margin on that side, and the side test skips every
    /// segment. When every corner's `d·c` is below
    /// `−(BEHIND_SLACK·R₁ + allowance + margin)`, every end has
    /// `d·p < −(BEHIND_SLACK·|p| + margin)` (`|p| ≤ |p|₁ ≤ R₁`, `|·|₁` being convex), which is
    /// what skipping a block behind the start rests on: each segment misses. Either way
    /// `cast_ray_among` would find no hit.
    #[inline(always)]
    pub(super) fn surely_missed(&self, dir: Vec2) -> bool {
        let crosses = self.corners.map(|c| dir.cross(c));
        if crosses.iter().all(|&s| s > self.beside) || crosses.iter().all(|&s| s < -self.beside) {
            return true;
        }
        self.corners.iter().all(|&c| dir.dot(c) < -self.behind)
    }
}

/// A block of a [`NearList`]: segments whose ends lie near a point, so that a ray passing
/// far from it skips them whole ([`Chain::cast_ray_among`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct NearBlock {
    /// How many segments (the next ones of the list).
    len: u32,
    /// The point (a cell's centre) less the query's centre, and a bound on how far every end
    /// (`pa`, `pb`) of the block's segments lies from it (its rounding included), length
    /// units: see [`Chain::cast_ray_among`].
    centre: Vec2,
    reach: f64,
    /// `reach + BEHIND_SLACK·(|centre|₁ + reach)`: the block lies wholly behind the start of a
    /// ray along `d` whose `d·centre` is below `−(behind + margin)` ([`Chain::cast_ray_among`]).
    behind: f64,
}

impl NearBlock {
    /// Whether a ray from the query's centre along `dir` skips the block whole
    /// ([`Chain::cast_ray_among`] says why): beyond `margin` on one side of its line (each
    /// segment is [`NearSegment::beside`] it), or behind its start (each segment misses).
    #[inline(always)]
    fn skipped_by(&self, dir: Vec2, margin: f64) -> bool {
        self.beside(dir, margin) || self.behind(dir, margin)
    }

    /// The block beyond `margin` on one side of the line along `dir`.
    #[inline(always)]
    fn beside(&self, dir: Vec2, margin: f64) -> bool {
        dir.cross(self.centre).abs() > self.reach + margin
    }

    /// The block behind the start of the ray along `dir`.
    #[inline(always)]
    fn behind(&self, dir: Vec2, margin: f64) -> bool {
        dir.dot(self.centre) < -(self.behind + margin)
    }
}

/// The share of a block's distance (`|c|₁ + ρ`) by which it must lie behind a ray's start
/// for [`Chain::cast_ray_among`] to skip it: a bound on the error of `ray_segment`'s `t` for
/// a ray nearly parallel to a segment, relative to the segment's distance (see there).
const BEHIND_SLACK: f64 = 0.125;

/// The segments of a chain near a query's centre, in blocks, with their [`side_margin`]: what
/// [`Chain::cast_ray_among`] reads ([`Chain::segments_near_kept`] makes it).
#[derive(Debug, Clone, Default)]
pub(super) struct NearList {
    /// Seen from the centre of the search that found them, whose [`KeptNear::search`] is
    /// `search` (`None`: none yet) …
    segments: Vec<NearSegment>,
    search: Option<u64>,
    /// … which is `offset` short of the query's centre (the query's centre less it, computed):
    /// a ray's side test subtracts `d × offset` ([`Chain::cast_ray_among`]).
    offset: Vec2,
    /// They cover `segments`, in order; seen from the query's centre.
    blocks: Vec<NearBlock>,
    side_margin: f64,
    /// The corners of a box holding every end of `segments` (seen from the query's centre),
    /// their rounding allowance `10⁻¹²(Σ|corner|₁ + |offset|₁)`, and `BEHIND_SLACK·R₁` plus
    /// that allowance, `R₁` the largest `|corner|₁` ([`EndsBox::surely_missed`]).
    ends: [Vec2; 4],
    ends_slack: f64,
    ends_behind: f64,
}

impl NearList {
    /// `kept`'s segments (seen from its centre, taken once a search) and blocks (seen from
    /// `centre`) for a query round `centre` (their margin left as it is).
    fn recentre(&mut self, kept: &KeptNear, centre: Vec2) {
        if self.search != Some(kept.search) {
            self.segments.clear();
            self.segments.extend(kept.segments.iter().map(|k| k.near(kept.centre)));
            self.search = Some(kept.search);
        }
        self.offset = centre - kept.centre;
        let offset = self.offset;
        self.blocks.clear();
        self.blocks.extend(kept.blocks.iter().map(|b| b.near(centre, offset)));
        // Each difference is within an ulp of its value, for the ends and the corners alike:
        // far inside the room `ends_box` leaves.
        self.set_ends(kept.ends.map(|c| c - centre));
    }

    /// The box of the ends, from its corners (and the list's offset, which the side test's
    /// rounding grows with).
    fn set_ends(&mut self, corners: [Vec2; 4]) {
        self.ends = corners;
        self.ends_slack = 1e-12 * (corners.iter().map(|&c| l1(c)).sum::<f64>() + l1(self.offset));
        let r1 = corners.iter().map(|&c| l1(c)).fold(0.0, f64::max);
        self.ends_behind = BEHIND_SLACK * r1 + self.ends_slack;
    }

    /// [`EndsBox::surely_missed`] of the list's box of ends.
    #[cfg(test)]
    pub(super) fn surely_missed(&self, dir: Vec2) -> bool {
        self.ends_box().surely_missed(dir)
    }

    /// The box of the list's ends with its allowances, what [`EndsBox::surely_missed`] reads
    /// (taken out once for the rays of a ring).
    #[inline(always)]
    pub(super) fn ends_box(&self) -> EndsBox {
        EndsBox {
            corners: self.ends,
            beside: self.side_margin + self.ends_slack,
            behind: self.ends_behind + self.side_margin,
        }
    }

    /// Each block with its run of the segments, in order ([`runs`]).
    fn blocks(&self) -> impl Iterator<Item = (&NearBlock, &[NearSegment])> {
        runs(&self.blocks, |b| b.len, &self.segments)
    }
}

impl KeptNear {
    /// Each block with its run of the segments, in order ([`runs`]).
    fn blocks(&self) -> impl Iterator<Item = (&KeptBlock, &[KeptSegment])> {
        runs(&self.blocks, |b| b.len, &self.segments)
    }
}

/// Each of `blocks` with its run of `segments`, the next `len` of them, in order (a list's
/// blocks cover its segments; a block longer than what is left ends the walk).
fn runs<'a, B, S>(
    blocks: &'a [B],
    len: impl Fn(&B) -> u32,
    segments: &'a [S],
) -> impl Iterator<Item = (&'a B, &'a [S])> {
    let mut rest = segments;
    blocks.iter().map_while(move |block| {
        let (run, after) = rest.split_at_checked(len(block) as usize)?;
        rest = after;
        Some((block, run))
    })
}

/// A distance from a ray's line beyond which, when both ends of a segment of a list lie on one
/// side of it (judged by `d × (p − centre)`, computed as `d × (p − k) − d × (centre − k)` from
/// the centre `k` of the search that found the segment: [`NearList::offset`]), [`ray_segment`]
/// returns `None` for that ray; `size` is at least the largest `|pa|₁ + |pb|₁ + |e|₁` of the
/// list's segments ([`Chain::size`]) plus twice `|centre − k|₁`.
///
/// Why. With `α = d × (a − s)` and `β = d × (b − s)` as `ray_segment` rounds them (`s` the
/// start), its parallel branch misses when `|α| > snap`, and its other branch computes
/// `u = α/(α − β)` (to rounding `η` in `d × e ≈ β − α`): same-signed `α`, `β` put `u` below 0 or
/// above 1 by `min(|α|, |β|)/|α − β|`, which exceeds the slack `1e-12` once `min(|α|, |β|)`
/// exceeds `1e-12·|e| + 2|η|`. Every rounding here (of `a − s`, `a − k`, `centre − k`, the
/// crosses and their difference, `s` itself) is a few ulps of the lengths involved, all within
/// the sum bounded below;
/// `1e-11` of it is over a thousand times that, plus `3·snap` for the parallel branch. A larger
/// `size` makes a larger margin, which only skips less.
fn side_margin(size: f64, centre: Vec2, snap: f64) -> f64 {
    1e-11 * (size + l1(centre) + snap + 1.0) + 3.0 * snap
}

/// The corners, in order round it, of a box that holds the ends of `segments` (world frame)
/// with room to spare: its sides run along and across the first segment (a wall is nearly
/// straight over a ring's reach, so the box is thin across it), each `10⁻⁹(1 + max |p|₁)`
/// beyond the farthest end (`p` an end). Infinite without segments (or a non-finite end).
///
/// Why it holds them. With `u` the first segment's direction made about unit and `v = u⊥`,
/// each end `p` has `p = (u(u·p) + v(v·p))/|u|²` exactly, and the computed `u·p`, `v·p`, `|u|²`
/// and corners `u s + v t` are within a few `ε` of `|p|₁` (or the corners') of their values:
/// `10⁻⁹` of room is far more, so every end lies inside the quadrilateral of the computed
/// corners, by more than any rounding of a later difference with a centre.
fn ends_box(segments: &[KeptSegment]) -> [Vec2; 4] {
    let infinite = [Vec2::new(f64::INFINITY, f64::INFINITY); 4];
    let Some(first) = segments.first() else { return infinite };
    let e = first.b - first.a;
    let u = e * (1.0 / e.norm());
    let v = Vec2::new(-u.y, u.x);
    let inf = f64::INFINITY;
    let (mut s0, mut s1, mut t0, mut t1, mut far) = (inf, -inf, inf, -inf, 0.0f64);
    for p in segments.iter().flat_map(|s| [s.a, s.b]) {
        let (s, t) = (u.dot(p), v.dot(p));
        (s0, s1, t0, t1) = (s0.min(s), s1.max(s), t0.min(t), t1.max(t));
        far = far.max(l1(p));
    }
    let room = 1e-9 * (1.0 + far);
    let (s0, s1, t0, t1) = (s0 - room, s1 + room, t0 - room, t1 + room);
    let q = 1.0 / u.dot(u);
    let corner = |s: f64, t: f64| (u * s + v * t) * q;
    let corners = [corner(s0, t0), corner(s1, t0), corner(s1, t1), corner(s0, t1)];
    if corners.iter().all(|c| c.is_finite()) { corners } else { infinite }
}

/// `|v.x| + |v.y|`.
fn l1(v: Vec2) -> f64 {
    v.x.abs() + v.y.abs()
}

/// A polyline, open or closed, with at least one segment and no zero-length segment.
#[derive(Debug, Clone)]
pub(super) struct Chain {
    /// Distinct for every chain [`Chain::new`] builds (a clone, the same segments, shares it):
    /// what a [`KeptNear`] list was found on.
    id: u64,
    polyline: Polyline,
    closed: bool,
    /// On-wall band, length units (see [`ON_WALL_RELATIVE`]).
    snap: f64,
    /// The largest `|x|` or `|y|` of a vertex, length units: the size the rounding of a
    /// closest point is relative to ([`Chain::closest_point_kept`]).
    scale: f64,
    /// The BVH's leaf boxes on a grid, for [`Chain::segments_meeting`].
    grid: SegmentGrid,
}

/// The leaf boxes of a chain's BVH on a uniform grid, so that the segments whose box meets a
/// square ([`Chain::segments_meeting`]) are found in a few runs of one array instead of by a
/// traversal of the BVH.
///
/// A segment is listed in every cell its box meets, and a query reports it only from the first
/// cell (lowest column and row) that both its box and the query's square meet, so once: from a
/// cell in its box's first column or the square's, and in its box's first row or the square's
/// (a listed cell's column is at least the box's first, a visited one's at least the square's,
/// so the larger of the two firsts is the column in either of them). Cell
/// coordinates, `⌊(x − origin)/cell⌋` clamped to the grid, are monotone in `x` (every rounding
/// is), so a box `[b₀, b₁]` and a square `[q₀, q₁]` that meet (`b₀ ≤ q₁`, `q₀ ≤ b₁` on each
/// axis, the test of parry's `BvhNode::intersects`) have overlapping cell ranges: that first
/// common cell exists, and the query visits it. Each reported segment passes parry's own box
/// test, so the segments found are exactly the leaves the BVH's traversal reaches with that
/// test (it prunes only nodes whose box misses the square, and a node's box holds its
/// leaves'), in another order.
#[derive(Debug, Clone)]
struct SegmentGrid {
    /// Lower-left corner of cell (0, 0), length units.
    origin: Vec2,
    /// Side of a cell, length units.
    cell: f64,
    columns: usize,
    rows: usize,
    /// `starts[c]..starts[c + 1]` is cell `c`'s run of `entries` (cells in row-major order).
    starts: Vec<u32>,
    /// Per cell, the segments whose box meets it.
    entries: Vec<GridEntry>,
    /// Every segment, in the polyline's order, with its leaf box in the BVH exactly as its
    /// traversal tests it.
    segments: Vec<(Segment, Aabb)>,
    /// Per cell, how far the ends of its segments lie from its centre at most, length units.
    radius: Vec<f64>,
}

/// A segment listed in a cell of a [`SegmentGrid`].
#[derive(Debug, Clone, Copy, Default)]
struct GridEntry {
    /// Index in [`SegmentGrid::segments`].
    segment: u32,
    /// The cell's column.
    column: u32,
    /// Whether the cell is in the first column, and in the first row, that the box meets.
    first_column: bool,
    first_row: bool,
}

impl SegmentGrid {
    /// Cells are this many times the mean side of a segment's box (the longer one): a ring's
    /// square of a dozen segments meets a few cells, each with a few segments.
    const CELL_PER_SEGMENT: f64 = 8.0;
    /// Most cells per segment (and at least this many in all).
    const MAX_CELLS_PER_SEGMENT: usize = 4;

    /// The grid of `segments` with their leaf boxes `boxes` (the same length, in order).
    fn new(segments: Vec<Segment>, boxes: Vec<Aabb>) -> SegmentGrid {
        let inf = f64::INFINITY;
        let (mut lo, mut hi) = (Vec2::new(inf, inf), Vec2::new(-inf, -inf));
        let mut sides = 0.0;
        for b in &boxes {
            let (mins, maxs) = (from_parry(b.mins), from_parry(b.maxs));
            (lo.x, lo.y, hi.x, hi.y) =
                (lo.x.min(mins.x), lo.y.min(mins.y), hi.x.max(maxs.x), hi.y.max(maxs.y));
            sides += (maxs.x - mins.x).max(maxs.y - mins.y);
        }
        if segments.is_empty() {
            (lo, hi) = (Vec2::ZERO, Vec2::ZERO);
        }
        let mean = sides / segments.len().max(1) as f64;
        let mut cell = Self::CELL_PER_SEGMENT * mean;
        if !(cell.is_finite() && cell > 0.0) {
            cell = (hi.x - lo.x).max(hi.y - lo.y).max(1.0);
        }
        let max_cells = (Self::MAX_CELLS_PER_SEGMENT * segments.len())
            .clamp(Self::MAX_CELLS_PER_SEGMENT, u32::MAX as usize);
        let mut grid = SegmentGrid {
            origin: lo,
            cell,
            columns: 1,
            rows: 1,
            starts: Vec::new(),
            entries: Vec::new(),
            segments: Vec::new(),
            radius: Vec::new(),
        };
        loop {
            // Casts saturate: a huge spread gives a huge count, and the loop enlarges cells.
            grid.columns = ((hi.x - lo.x) / grid.cell) as usize + 1;
            grid.rows = ((hi.y - lo.y) / grid.cell) as usize + 1;
            if grid.columns.saturating_mul(grid.rows) <= max_cells {
                break;
            }
            grid.cell *= 2.0;
        }
        // A counting sort of (segment, cell) pairs by cell; within a cell, segments in order.
        let cells = grid.columns * grid.rows;
        grid.starts = vec![0; cells + 1];
        let ranges: Vec<_> = boxes.iter().map(|b| grid.cell_range(b)).collect();
        for ((c0, r0), (c1, r1)) in &ranges {
            for row in *r0..=*r1 {
                for column in *c0..=*c1 {
                    grid.starts[row * grid.columns + column + 1] += 1;
                }
            }
        }
        for k in 0..cells {
            grid.starts[k + 1] += grid.starts[k];
        }
        let mut next = grid.starts.clone();
        grid.entries = vec![GridEntry::default(); grid.starts[cells] as usize];
        for (i, &((c0, r0), (c1, r1))) in ranges.iter().enumerate() {
            for row in r0..=r1 {
                for column in c0..=c1 {
                    let slot = &mut next[row * grid.columns + column];
                    grid.entries[*slot as usize] = GridEntry {
                        segment: i as u32,
                        column: column as u32,
                        first_column: column == c0,
                        first_row: row == r0,
                    };
                    *slot += 1;
                }
            }
        }
        grid.radius = vec![0.0; cells];
        for (i, &((c0, r0), (c1, r1))) in ranges.iter().enumerate() {
            let s = &segments[i];
            for row in r0..=r1 {
                for column in c0..=c1 {
                    let centre = grid.cell_centre(column, row);
                    let far = (s.a - centre).norm().max((s.b - centre).norm());
                    let radius = &mut grid.radius[row * grid.columns + column];
                    *radius = radius.max(far);
                }
            }
        }
        grid.segments = segments.into_iter().zip(boxes).collect();
        grid
    }

    /// The centre of a cell, length units.
    fn cell_centre(&self, column: usize, row: usize) -> Vec2 {
        self.origin + Vec2::new(column as f64 + 0.5, row as f64 + 0.5) * self.cell
    }

    /// Makes `segments[head..]`, the segments found in the cell at `column` and `row`, a block
    /// of `blocks` (nothing when empty).
    fn close_block(
        &self,
        segments: &[KeptSegment],
        blocks: &mut Vec<KeptBlock>,
        head: usize,
        column: usize,
        row: usize,
    ) {
        if head < segments.len() {
            blocks.push(KeptBlock {
                len: (segments.len() - head) as u32,
                cell_centre: self.cell_centre(column, row),
                cell_radius: self.radius[row * self.columns + column],
            });
        }
    }

    /// Column and row of a point, clamped to the grid (monotone in each coordinate).
    fn cell_coordinates(&self, p: Vec2) -> (usize, usize) {
        let column = ((p.x - self.origin.x) / self.cell).max(0.0) as usize;
        let row = ((p.y - self.origin.y) / self.cell).max(0.0) as usize;
        (column.min(self.columns - 1), row.min(self.rows - 1))
    }

    /// The first and last (column, row) that a box meets.
    fn cell_range(&self, b: &Aabb) -> ((usize, usize), (usize, usize)) {
        (self.cell_coordinates(from_parry(b.mins)), self.cell_coordinates(from_parry(b.maxs)))
    }
}

/// The lower and upper corners of the square of half-side `half_width` round `centre`.
fn query_square(centre: Vec2, half_width: f64) -> (Vec2, Vec2) {
    let h = Vector::new(half_width, half_width);
    (from_parry(to_parry(centre) - h), from_parry(to_parry(centre) + h))
}

fn to_parry(v: Vec2) -> Vector {
    Vector::new(v.x, v.y)
}

fn from_parry(v: Vector) -> Vec2 {
    Vec2::new(v.x, v.y)
}

/// Closest point of the segment `a b` to `p`.
fn project_on_segment(a: Vec2, b: Vec2, p: Vec2) -> Vec2 {
    let e = b - a;
    let ee = e.dot(e);
    let u = if ee > 0.0 { (p - a).dot(e) / ee } else { 0.0 };
    // A NaN (from a subnormal `ee`) goes to the first end too.
    if u.is_nan() || u <= 0.0 {
        a
    } else if u >= 1.0 {
        b
    } else {
        a + e * u
    }
}

/// Smallest `t ≥ 0` with `o + t d` on the segment `a b` (`d` a unit vector), if any.
///
/// Solves `o + t d = a + u e` (`e = b − a`) by cross products: `t = (w × e)/(d × e)`,
/// `u = (w × d)/(d × e)` with `w = a − o`. When `|d × e| ≤ 1e-14·|e|` the ray is parallel to
/// the segment to rounding; it then hits only if the segment lies on the ray's line (within
/// `collinear`), at the nearer end ahead, or at 0 when the origin is on the segment.
fn ray_segment(o: Vec2, d: Vec2, a: Vec2, b: Vec2, collinear: f64) -> Option<f64> {
    let e = b - a;
    ray_segment_with(o, d, a, b, e, parallel_tolerance(e), collinear)
}

/// The bound on `|d × e|` below which [`ray_segment`] takes a ray as parallel to `e`.
fn parallel_tolerance(e: Vec2) -> f64 {
    1e-14 * e.norm()
}

/// [`ray_segment`] with `e = b − a` and its [`parallel_tolerance`] given (kept per segment).
fn ray_segment_with(
    o: Vec2,
    d: Vec2,
    a: Vec2,
    b: Vec2,
    e: Vec2,
    parallel: f64,
    collinear: f64,
) -> Option<f64> {
    let w = a - o;
    let denom = d.cross(e);
    if denom.abs() <= parallel {
        if d.cross(w).abs() > collinear {
            return None;
        }
        let (ta, tb) = (w.dot(d), (b - o).dot(d));
        let (lo, hi) = if ta <= tb { (ta, tb) } else { (tb, ta) };
        return (hi >= 0.0).then_some(lo.max(0.0));
    }
    let t = w.cross(e) / denom;
    let u = w.cross(d) / denom;
    (t >= 0.0 && (-VERTEX_SLACK..=1.0 + VERTEX_SLACK).contains(&u)).then_some(t)
}

impl Chain {
    /// Builds the chain; `points` must be validated (≥ 2, finite, bounded, no repeated
    /// consecutive points, ≥ 3 when closed, at most `u32::MAX` of them).
    pub(super) fn new(points: &[Vec2], closed: bool) -> Chain {
        let vertices: Vec<Vector> = points.iter().map(|&p| to_parry(p)).collect();
        let n = vertices.len() as u32;
        let mut indices: Vec<[u32; 2]> = (1..n).map(|i| [i - 1, i]).collect();
        if closed {
            indices.push([n - 1, 0]);
        }
        let scale = points.iter().fold(0.0f64, |m, p| m.max(p.x.abs()).max(p.y.abs()));
        let polyline = Polyline::new(vertices, Some(indices));
        // Every segment, with its leaf's box exactly as a traversal tests it (a leaf the
        // traversal never reached, were there one, keeps an empty box: never found).
        let segments = (0..polyline.num_segments() as u32).map(|i| Segment::of(&polyline, i)).collect();
        let mut boxes = vec![Aabb::new_invalid(); polyline.num_segments()];
        polyline.bvh().traverse(|node| {
            if let Some(b) = node.leaf_data().and_then(|i| boxes.get_mut(i as usize)) {
                *b = node.aabb();
            }
            TraversalAction::Continue
        });
        static NEXT_ID: AtomicU64 = AtomicU64::new(0);
        let id = NEXT_ID.fetch_add(1, Ordering::Relaxed);
        Chain {
            id,
            polyline,
            closed,
            snap: ON_WALL_RELATIVE * scale,
            scale,
            grid: SegmentGrid::new(segments, boxes),
        }
    }

    pub(super) fn is_closed(&self) -> bool {
        self.closed
    }

    /// The on-wall band, length units.
    #[cfg(test)]
    pub(super) fn snap(&self) -> f64 {
        self.snap
    }

    fn segment(&self, i: u32) -> (Vec2, Vec2) {
        let s = self.polyline.segment(i);
        (from_parry(s.a), from_parry(s.b))
    }

    fn segments(&self) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
        self.polyline.segments().map(|s| (from_parry(s.a), from_parry(s.b)))
    }

    /// First hit of `origin + t·dir` (`dir` a unit vector) with `0 ≤ t ≤ max_range`.
    ///
    /// The ray starts `snap` behind `origin`: segments through the origin (within the on-wall
    /// band) are then ahead of the start, found by the BVH, and reported at distance 0.
    // Not inlined into `Wall::cast_ray_near`, whose other shapes' casts (W1's ellipse) then
    // pay for its traversal's registers: +10 instructions a ray there.
    #[inline(never)]
    pub(super) fn cast_ray(&self, origin: Vec2, dir: Vec2, max_range: f64) -> Option<f64> {
        let snap = self.snap;
        let start = origin - dir * snap;
        let ray = Ray::new(to_parry(start), to_parry(dir));
        // parry keeps hits strictly below the limit: 2·snap of margin keeps `max_range` itself.
        let limit = max_range + 2.0 * snap;
        let (_, t) = self.polyline.bvh().cast_ray(&ray, limit, |i, _best| {
            let (a, b) = self.segment(i);
            ray_segment(start, dir, a, b, snap)
        })?;
        Self::finish_cast(t, snap, max_range)
    }

    /// Replaces `out` with the segments whose BVH leaf box meets the square of half-side
    /// `half_width` around `centre` (length units; parry's inclusive box test), in the grid's
    /// order: the set the BVH's traversal finds ([`SegmentGrid`] says why).
    #[cfg(test)]
    pub(super) fn segments_near(&self, centre: Vec2, half_width: f64, out: &mut NearList) {
        let (lo, hi) = query_square(centre, half_width);
        let mut kept = KeptNear { centre, ..KeptNear::default() };
        self.segments_meeting(lo, hi, &mut kept);
        out.recentre(&kept, centre);
        out.side_margin = side_margin(self.size(&out.segments), centre, self.snap);
    }

    /// The largest `|pa|₁ + |pb|₁ + |e|₁` of `segments`, for [`side_margin`].
    fn size(&self, segments: &[NearSegment]) -> f64 {
        let e_l1 =
            |s: &NearSegment| self.grid.segments.get(s.index as usize).map_or(f64::INFINITY, |(g, _)| g.e_l1);
        segments.iter().fold(0.0f64, |m, s| m.max(l1(s.pa) + l1(s.pb) + e_l1(s)))
    }

    /// Makes `out` the segments whose leaf box meets the square of half-side `half_width`
    /// around `centre`, or more (see below), through `kept`: what [`Chain::cast_ray_among`]
    /// needs for rays from `centre` (finite, as `half_width`).
    ///
    /// `kept` holds the segments whose box meets a square larger by a skin, found from the
    /// centre of an earlier query; while this query's square lies inside that one, corner by
    /// corner as the box tests compute them, every box that meets this square (`b₀ ≤ q₁ ≤ Q₁`,
    /// `Q₀ ≤ q₀ ≤ b₁` on each axis) meets the kept one: the kept segments are a superset of
    /// this query's, and only their differences with the new centre are computed afresh
    /// ([`KeptSegment::near`], [`KeptBlock::near`]: each has the bits a fresh search would
    /// give it). Otherwise (another chain, a square reaching out of it) the square of
    /// half-side `half_width + skin` round `centre` is searched and kept; it holds the query's
    /// square, rounding being monotone.
    ///
    /// The extra segments change no answer of [`Chain::cast_ray_among`] (its proof needs only
    /// that its list holds every leaf the traversal can visit), nor do the list's order and
    /// blocks (see there).
    ///
    /// The margin's size: `(S₀ + 2|c − c₀|₁)(1 + 10⁻⁹)`, `S₀` the kept size seen from the
    /// kept centre `c₀`. Exactly, `|a − c|₁ ≤ |a − c₀|₁ + |c − c₀|₁` for each end; the
    /// computed sums and differences are within a factor `(1 + ε)^10` of exact ones, far
    /// inside `1 + 10⁻⁹`: at least [`Chain::size`] of the list from `c` (a larger margin only
    /// skips less).
    pub(super) fn segments_near_kept(
        &self,
        centre: Vec2,
        half_width: f64,
        kept: &mut KeptNear,
        out: &mut NearList,
    ) {
        let (lo, hi) = query_square(centre, half_width);
        let inside = kept.chain == Some(self.id)
            && lo.x >= kept.lo.x
            && lo.y >= kept.lo.y
            && hi.x <= kept.hi.x
            && hi.y <= kept.hi.y;
        if !inside {
            (kept.lo, kept.hi) = query_square(centre, half_width + Self::skin(half_width));
            self.segments_meeting(kept.lo, kept.hi, kept);
            kept.centre = centre;
            kept.chain = Some(self.id);
        }
        out.recentre(kept, centre);
        if !inside {
            kept.size = self.size(&out.segments);
        }
        let size = (kept.size + 2.0 * l1(centre - kept.centre)) * (1.0 + 1e-9);
        out.side_margin = side_margin(size, centre, self.snap);
    }

    /// How much larger than a query's square of half-side `half_width` the kept one is
    /// ([`Chain::segments_near_kept`]), length units: larger, more segments a ray tests;
    /// smaller, more searches.
    fn skin(half_width: f64) -> f64 {
        half_width * Self::SKIN_PER_HALF_WIDTH
    }

    /// [`Chain::skin`] per half-width of the query. Measured on W2 (`Crowd::step`'s
    /// instructions over 1 000 steps, a ring's half-width ≈ 12, its robot moving 0.012 a
    /// step): 7 527·10⁶ at 1/6, 7 426 at 1/16, **7 403 at 1/32**, 7 409 at 1/64.
    const SKIN_PER_HALF_WIDTH: f64 = 1.0 / 32.0;

    /// Replaces `kept`'s segments and blocks with the segments whose BVH leaf box meets the
    /// box from `lo` to `hi` (parry's inclusive test), in the grid's order, each cell's a
    /// block.
    fn segments_meeting(&self, lo: Vec2, hi: Vec2, kept: &mut KeptNear) {
        static NEXT_SEARCH: AtomicU64 = AtomicU64::new(0);
        kept.search = NEXT_SEARCH.fetch_add(1, Ordering::Relaxed);
        let (out, blocks) = (&mut kept.segments, &mut kept.blocks);
        out.clear();
        blocks.clear();
        let query = BvhNode::leaf(Aabb::new(to_parry(lo), to_parry(hi)), 0);
        let grid = &self.grid;
        let (c0, r0) = grid.cell_coordinates(lo);
        let (c1, r1) = grid.cell_coordinates(hi);
        for row in r0..=r1 {
            // A row's cells c0..=c1 are one run of `entries`, cell after cell; each cell's
            // segments found make a block.
            let first = row * grid.columns;
            let run = grid.starts[first + c0] as usize..grid.starts[first + c1 + 1] as usize;
            let (mut head, mut column) = (out.len(), usize::MAX);
            for e in &grid.entries[run] {
                // Reported from the first cell that its box and the square both meet, once.
                let first = (e.first_column || e.column as usize == c0) && (e.first_row || row == r0);
                if let Some((s, _)) = grid
                    .segments
                    .get(e.segment as usize)
                    .filter(|(_, b)| first && BvhNode::leaf(*b, 0).intersects(&query))
                {
                    if e.column as usize != column {
                        grid.close_block(out, blocks, head, column, row);
                        (head, column) = (out.len(), e.column as usize);
                    }
                    out.push(s.kept(e.segment));
                }
            }
            grid.close_block(out, blocks, head, column, row);
        }
        kept.ends = ends_box(out);
    }

    /// `Chain::segments_near` by a traversal of the BVH (what the grid replaces), in the
    /// traversal's order.
    #[cfg(test)]
    pub(super) fn segments_near_by_bvh(&self, centre: Vec2, half_width: f64, out: &mut NearList) {
        out.segments.clear();
        (out.search, out.offset) = (None, Vec2::ZERO);
        out.blocks.clear();
        let h = Vector::new(half_width, half_width);
        let query = BvhNode::leaf(Aabb::new(to_parry(centre) - h, to_parry(centre) + h), 0);
        self.polyline.bvh().traverse(|node| {
            if !node.intersects(&query) {
                return TraversalAction::Prune;
            }
            if let Some(i) = node.leaf_data() {
                // Each its own block, never skipped whole.
                out.segments.push(Segment::of(&self.polyline, i).kept(i).near(centre));
                let (reach, behind) = (f64::INFINITY, f64::INFINITY);
                out.blocks.push(NearBlock { len: 1, centre: Vec2::ZERO, reach, behind });
            }
            TraversalAction::Continue
        });
        out.side_margin = side_margin(self.size(&out.segments), centre, self.snap);
        // No box: no ray is ruled out whole.
        out.set_ends([Vec2::new(f64::INFINITY, f64::INFINITY); 4]);
    }

    /// Half-side, length units, of a square around a ray origin that meets every BVH leaf box
    /// [`Chain::cast_ray`] can visit for a ray of `max_range` from it (see
    /// [`Chain::cast_ray_among`]).
    pub(super) fn near_half_width(&self, origin: Vec2, max_range: f64) -> f64 {
        // A visited box is entered at a parameter below `max_range + 2·snap` from the start,
        // which is `snap` behind the origin; the slab test's rounding (a few ulps of that
        // parameter) and the start's (an ulp of the origin) are far inside the margins.
        (max_range + 4.0 * self.snap) * (1.0 + 1e-9) + 1e-12 * (1.0 + origin.x.abs() + origin.y.abs())
    }

    /// [`Chain::cast_ray`] among `near` only, or `None` when that cannot be decided there (then
    /// ask [`Chain::cast_ray`]): `Some(answer)` is bit for bit the answer of [`Chain::cast_ray`].
    ///
    /// `near` must hold every segment whose leaf box meets the square of half-side
    /// [`Chain::near_half_width`]`(origin, max_range)` around `origin` (more do no harm),
    /// re-centred on `origin`, with a margin of at least their [`side_margin`]
    /// ([`Chain::segments_near_kept`]).
    ///
    /// Why it is exact. parry's traversal ([`parry2d_f64::partitioning::Bvh::find_best`]) keeps
    /// the least `t` below the running best (from `limit`) among the leaves it visits, and visits
    /// a node unless its box's entry parameter `g` (the slab test) is not below the running best.
    /// Every visited leaf has `g < limit`, so its box meets that square: it is in `near`. Let
    /// `t*` be the least hit below `limit` in `near`, at a segment whose box has `g ≤ t*`. The
    /// slab test is monotone in the box, so every ancestor of that leaf (a larger box) has an
    /// entry parameter ≤ `g`, below the running best while that best exceeds `t*`: the leaf is
    /// visited and parry's best is at most `t*`; it is at least `t*`, being one of `near`'s hits.
    /// So parry returns `t*` (the value; which of equal hits does not matter). When no segment
    /// of `near` hits below `limit`, no visited leaf does: parry finds nothing. Only when the
    /// nearest hit lies outside its own box (rounding, or the vertex slack past an end) is the
    /// traversal order needed, and this answers `None`.
    ///
    /// Nothing here uses more of `near` than that it holds every visited leaf, so segments
    /// beyond the square (a kept list, [`Chain::segments_near_kept`]) change no answer, nor
    /// does the order in which `near` lists them: of equal hits the first listed is kept, and
    /// the order decides only whether its box passes the check (else `None`: the full cast,
    /// whose answer is the same value); equal values are equal bits but for ±0, which
    /// [`Chain::finish_cast`] both turns into `+0` (a hit within `snap` of the start). An extra
    /// segment kept as the best has a box that misses the square, so `g ≥ limit > t` or no
    /// entry: `None`, the full cast.
    ///
    /// A block of `near` (a cell's segments, [`Chain::segments_meeting`]) is skipped whole when
    /// `|d × c| > ρ + margin`, `c` its centre and `ρ` its reach: its segments' ends `p`
    /// (`pa`, `pb`) have `|p − c| ≤ ρ/(1 + 10⁻¹²)` ([`KeptBlock::near`] says why), so the
    /// exact `d × p = d × c + d × (p − c)` is beyond `margin` on the same side by more than
    /// `10⁻¹²ρ` less the roundings of the two crosses (a few `ε` of `|c| + ρ`, far below the
    /// `10⁻¹²(|c|₁ + ρ)` also in `ρ`): each of its segments would be skipped by the side test,
    /// one by one (tested: `blocks_are_skipped_only_where_their_segments_are`).
    ///
    /// A block is skipped whole, too, when it lies behind the ray's start: when
    /// `d·c < −(b + margin)` with `b = ρ + k(|c|₁ + ρ)`, `k` = [`BEHIND_SLACK`]. Then every end
    /// `p` of its segments has `d·p < −(k(|c| + ρ) + margin)`, so seen from the start `s`
    /// (`snap` behind the origin, within the margin's `3·snap` and `10⁻¹¹|origin|₁`) both ends
    /// have `X = d·(a − s)` and `Y = d·(b − s)` below `−M` with `M = k·|W|`, `W = a − s`, less
    /// the margin's slack. Such a segment gives no hit. In `ray_segment`'s parallel branch both
    /// computed `w·d` and `(b − s)·d` are negative: no hit. In the other, write `N`, `U`, `D` for
    /// the computed `w × e`, `w × d`, `d × e`, and `T = N/D`, `V = U/D` for their exact
    /// quotients (the computed `t`, `u` are these rounded, with their signs). The exact
    /// `(W × e)(d·d) − (W × d)(e·d) = (W·d)(d × e)` holds for the exact crosses, whose
    /// computed values are each within `3ε|W||e|`, `3ε|W||d|` and `2ε|d||e|`
    /// (`ε = 2⁻⁵³`, `|d|² ≤ 1 + 20ε`), so `T·(d·d) = W·d + V(e·d) + δ` with
    /// `|δ| ≤ 8.1ε|W||e|/|D|`, and `|D| > 10⁻¹⁴|e|(1 − 3ε)` in this branch: `|δ| < 0.09|W|`.
    /// A hit needs `u` in `[−10⁻¹², 1 + 10⁻¹²]`, so `V` there to within `2ε`, and then
    /// `W·d + V(e·d) = (1 − V)X + V(Y + d·(a + e − b))` is at most `−M + 2·10⁻¹²|e|` (the
    /// `10⁻¹¹` of the margin covers it): `T < −M + 0.09|W| + … < 0`, so `t < 0`, no hit.
    /// (Tested with the side test's skip: `blocks_are_skipped_only_where_their_segments_are`.)
    pub(super) fn cast_ray_among(
        &self,
        near: &NearList,
        origin: Vec2,
        dir: Vec2,
        max_range: f64,
    ) -> Option<Option<f64>> {
        let snap = self.snap;
        let side_margin = near.side_margin;
        let start = origin - dir * snap;
        let limit = max_range + 2.0 * snap;
        let mut best: Option<(f64, u32)> = None;
        // The segments are seen from `offset` short of the origin (see `side_margin`).
        let shift = dir.cross(near.offset);
        for (block, segments) in near.blocks() {
            // The whole block beside the ray's line or behind its start.
            if block.skipped_by(dir, side_margin) {
                continue;
            }
            for s in segments {
                // Both ends beyond the margin on one side of the ray's line: `ray_segment`
                // misses, so skip its divisions.
                if s.beside(dir, shift, side_margin) {
                    continue;
                }
                let (seg, _) = self.grid.segments.get(s.index as usize)?;
                if let Some(t) = ray_segment_with(start, dir, seg.a, seg.b, seg.e, seg.parallel, snap)
                    && t < best.map_or(limit, |(b, _)| b)
                {
                    best = Some((t, s.index));
                }
            }
        }
        let Some((t, index)) = best else { return Some(None) };
        let ray = Ray::new(to_parry(start), to_parry(dir));
        let g = self.grid.segments.get(index as usize)?.1.cast_local_ray(&ray, limit, true)?;
        if g > t {
            return None;
        }
        Some(Self::finish_cast(t, snap, max_range))
    }

    /// From a hit `t` of the ray started `snap` behind the origin to the answer.
    fn finish_cast(t: f64, snap: f64, max_range: f64) -> Option<f64> {
        // Within the on-wall band on either side of the origin: on the wall.
        let t = t - snap;
        let t = if t <= snap { 0.0 } else { t };
        (t <= max_range).then_some(t)
    }

    /// Closest point of the chain to `p` (finite).
    pub(super) fn closest_point(&self, p: Vec2) -> Vec2 {
        self.closest_point_and_segment(p).0
    }

    /// Closest point and the index of its segment.
    pub(super) fn closest_point_and_segment(&self, p: Vec2) -> (Vec2, u32) {
        self.closest_point_below(p, f64::INFINITY).unwrap_or((self.segment(0).0, 0))
    }

    /// [`Chain::closest_point`] of a finite `p` with the search bounded by the distance to
    /// `segment`, the closest one of the last search (`None` for none yet), which it updates
    /// ([`super::NearestHint`]): the same point, bit for bit, for fewer boxes.
    ///
    /// Why the same. parry's `find_best` visits a box when its distance is below the best cost
    /// so far, which starts at the bound `B` instead of `∞`, and keeps a leaf of a cost below
    /// it. With `B` the distance `d₀` to the hinted segment (one of the leaves, so `d₀ ≥` the
    /// least cost `m`) times `1 + 10⁻¹²`, plus the least positive double: every box on the way
    /// to a leaf of cost `m` has a computed distance within a few ulps of a true distance at
    /// most the leaf's, so below `B` (the double keeps `B > 0` where `m = 0`). Below `B` the
    /// bounded best is the unbounded one or `B` itself, never above it, so the bounded search
    /// visits a subset of the unbounded one's boxes in the same order, with every box on the
    /// way to the first leaf of cost `m`, and keeps that leaf as the unbounded one does (a
    /// leaf replaces the best only when strictly below). Tested against the unbounded search
    /// (`a_hinted_closest_point_is_the_closest_point`).
    pub(super) fn closest_point_from(&self, p: Vec2, segment: &mut Option<u32>) -> Vec2 {
        let bound =
            segment.filter(|&i| (i as usize) < self.polyline.num_segments()).map(|i| self.bound_from(p, i));
        // `None` only for a stale index or a non-finite `p`: the search unbounded.
        let found = bound.and_then(|b| self.closest_point_below(p, b));
        let (q, i) = found.unwrap_or_else(|| self.closest_point_and_segment(p));
        *segment = Some(i);
        q
    }

    /// The bound of [`Chain::closest_point_from`] from segment `i`: its distance to `p`,
    /// enlarged by `10⁻¹²` of itself and the least positive double.
    fn bound_from(&self, p: Vec2, i: u32) -> f64 {
        let (a, b) = self.segment(i);
        (project_on_segment(a, b, p) - p).norm() * (1.0 + 1e-12) + f64::MIN_POSITIVE
    }

    /// The closest point and its segment among the segments nearer to `p` than `bound`.
    fn closest_point_below(&self, p: Vec2, bound: f64) -> Option<(Vec2, u32)> {
        let pp = to_parry(p);
        let best = self.polyline.bvh().find_best(
            bound,
            |node, _| node.aabb().distance_to_local_point(pp, true),
            |i, _| {
                let (a, b) = self.segment(i);
                let q = project_on_segment(a, b, p);
                Some(((q - p).norm(), q))
            },
        );
        // `None` with an infinite bound is unreachable for a chain with a segment and a finite
        // point: `closest_point_and_segment` answers with the first vertex rather than panic.
        best.map(|(i, (_, q))| (q, i))
    }

    /// The closest point of the chain to `p` and its segment, found among `kept`'s segments
    /// (a ring's, [`Chain::segments_near_kept`]) when they surely hold one of the least
    /// distance as [`Chain::closest_point_below`] computes it; `None` when they may not (a
    /// list of another chain, `p` not well inside its square, or not finite). The search
    /// starts from `hint`, the last closest segment ([`Chain::closest_point_from`]), and
    /// skips a block of the list whose cell lies farther than the best so far: one of the kept
    /// segments at the least distance, the same distance, bit for bit, as the search of the
    /// whole chain finds.
    ///
    /// Why they hold it. A segment not kept has a leaf box that misses the kept square
    /// `[lo, hi]` (parry's inclusive test, [`Chain::segments_meeting`]): on one axis every
    /// point of it lies beyond the square, so at least `m` from `p`, `m` the least distance
    /// from `p` to a side of the square. Its computed distance is that of a computed point
    /// within a few `ε·scale` of the segment (`a`, `b`, or `a + u e` with `u` in `[0, 1]`),
    /// with a relative rounding of a few `ε`: at least `m(1 − 4ε) − 8ε·scale`. So a kept
    /// distance below `m(1 − 10⁻¹²) − 10⁻¹²·scale` (`m` computed, within `ε` of itself) is
    /// below every distance not kept, and the least kept one is the least of all.
    ///
    /// Why a block skipped holds no nearer segment. Its segments lie within the cell's radius
    /// `r` of the cell's centre `c` ([`KeptBlock`]), so each is at least `|p − c| − r` from
    /// `p`, and by the bound above its computed distance exceeds `best` when
    /// `|p − c| > best(1 + 10⁻⁹) + 10⁻⁹·scale + r` (compared squared, each side computed
    /// within a few `ε` of itself). A segment whose squared distance exceeds
    /// `(best(1 + 10⁻⁹))²` (of normal size, `best > 10⁻¹⁰⁰`) is farther than `best` by far
    /// more than the roundings of the square and of the norm: its root is not taken.
    pub(super) fn closest_point_kept(
        &self,
        p: Vec2,
        kept: &KeptNear,
        hint: Option<u32>,
    ) -> Option<(Vec2, u32)> {
        if kept.chain != Some(self.id) {
            return None;
        }
        let (lo, hi) = (kept.lo, kept.hi);
        let m = (p.x - lo.x).min(hi.x - p.x).min(p.y - lo.y).min(hi.y - p.y);
        // (`min` ignores a NaN: a NaN `p` fails here on its own.)
        if !(m > 0.0 && p.is_finite()) {
            return None;
        }
        let mut best = hint.filter(|&i| (i as usize) < self.polyline.num_segments()).map(|i| {
            let (a, b) = self.segment(i);
            let q = project_on_segment(a, b, p);
            ((q - p).norm(), q, i)
        });
        let slack = 1e-9 * self.scale;
        for (block, segments) in kept.blocks() {
            if let Some((d, _, _)) = best {
                let far = d * (1.0 + 1e-9) + slack + block.cell_radius;
                let c = block.cell_centre - p;
                if c.dot(c) > far * far {
                    continue;
                }
            }
            for s in segments {
                let q = project_on_segment(s.a, s.b, p);
                let v = q - p;
                // Farther by more than rounding (a square of normal size), without the root.
                if best.is_some_and(|(b, _, _)| b > 1e-100 && v.dot(v) > (b * (1.0 + 1e-9)).powi(2)) {
                    continue;
                }
                let d = v.norm();
                if best.is_none_or(|(b, _, _)| d < b) {
                    best = Some((d, q, s.index));
                }
            }
        }
        let (d, q, index) = best?;
        (d < m * (1.0 - 1e-12) - 1e-12 * self.scale).then_some((q, index))
    }

    /// Even-odd inside test for closed chains (`None` when open); points within the on-wall
    /// band are not inside. `O(n)`.
    pub(super) fn contains(&self, p: Vec2) -> Option<bool> {
        if !self.closed {
            return None;
        }
        if (self.closest_point(p) - p).norm() <= self.snap {
            return Some(false);
        }
        let mut inside = false;
        for (a, b) in self.segments() {
            // Half-open in y, so a vertex at the height of p is counted once.
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
                if p.x < x {
                    inside = !inside;
                }
            }
        }
        Some(inside)
    }

    /// The vertices, with the first repeated at the end when closed.
    pub(super) fn outline(&self) -> Vec<Vec2> {
        let mut out: Vec<Vec2> = self.polyline.vertices().iter().map(|&v| from_parry(v)).collect();
        if self.closed
            && let Some(&first) = out.first()
        {
            out.push(first);
        }
        out
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use core::f64::consts::{PI, TAU};

    use proptest::prelude::*;

    use super::*;

    /// W2's wall as the tests here and in wall.rs build it: 1 200 vertices on a circle of
    /// radius 200 (`bench::w2_formation` writes the same circle into its scenario).
    pub(crate) fn w2_wall_points() -> Vec<Vec2> {
        (0..1200)
            .map(|k| {
                let s = TAU * f64::from(k) / 1200.0;
                Vec2::new(200.0 * libm::cos(s), 200.0 * libm::sin(s))
            })
            .collect()
    }

    /// The segments `segments_near` and the BVH's traversal find, each as its ends' bits, sorted
    /// (a segment found twice shows); every field of each of the grid's is one of the BVH's.
    fn both(chain: &Chain, centre: Vec2, half_width: f64) -> (Vec<[u64; 4]>, Vec<[u64; 4]>) {
        let key = |s: &NearSegment| {
            let (a, b) = chain.segment(s.index);
            [a.x, a.y, b.x, b.y].map(f64::to_bits)
        };
        let (mut grid, mut bvh) = (NearList::default(), NearList::default());
        chain.segments_near(centre, half_width, &mut grid);
        chain.segments_near_by_bvh(centre, half_width, &mut bvh);
        let same_fields = |s: &NearSegment, list: &[NearSegment]| {
            list.iter().any(|t| {
                key(s) == key(t)
                    && [s.pa.x, s.pa.y, s.pb.x, s.pb.y].map(f64::to_bits)
                        == [t.pa.x, t.pa.y, t.pb.x, t.pb.y].map(f64::to_bits)
                    && s.index == t.index
            })
        };
        assert!(grid.segments.iter().all(|s| same_fields(s, &bvh.segments)), "{centre:?} {half_width}");
        assert_eq!(grid.blocks.iter().map(|b| b.len as usize).sum::<usize>(), grid.segments.len());
        let (grid, bvh) = (grid.segments, bvh.segments);
        let (mut g, mut b): (Vec<_>, Vec<_>) =
            (grid.iter().map(key).collect(), bvh.iter().map(key).collect());
        g.sort_unstable();
        b.sort_unstable();
        (g, b)
    }

    /// W2's wall (1 200 segments on a circle of radius 200): the grid finds exactly the BVH's
    /// segments near points on, inside and outside it, for a ring's reach and for others.
    #[test]
    fn segment_grid_finds_the_bvh_segments_on_w2_wall() {
        let points = w2_wall_points();
        let chain = Chain::new(&points, true);
        for k in 0..500 {
            let s = 0.0137 * f64::from(k);
            let r = 200.0 + [-20.0, -5.0, 0.0, 5.0, 13.0][k as usize % 5];
            let centre = Vec2::new(r * libm::cos(s), r * libm::sin(s));
            for half_width in [0.0, 1e-9, 3.0, 12.0, 12.000_000_1, 40.0] {
                let (grid, bvh) = both(&chain, centre, half_width);
                assert_eq!(grid, bvh, "{centre:?} {half_width}");
            }
        }
        // On vertices, exactly, and far away.
        for p in points.iter().step_by(11) {
            let (grid, bvh) = both(&chain, *p, 12.0);
            assert_eq!(grid, bvh);
        }
        let (grid, bvh) = both(&chain, Vec2::new(1e6, -3e5), 12.0);
        assert!(grid.is_empty() && bvh.is_empty());
    }

    /// Whether the block tests of `cast_ray_among` skip only blocks whose every segment the
    /// side test skips (beside the ray's line) or `ray_segment` misses (behind its start), and
    /// the list's own test (`NearList::surely_missed`) only rays every segment misses, for a ray
    /// from `centre` along `dir`; returns how many blocks they skipped, beside and behind, and
    /// whether the list's test ruled the ray out.
    fn blocks_skip_only_skipped_segments(
        chain: &Chain,
        centre: Vec2,
        dir: Vec2,
        range: f64,
    ) -> (usize, usize, bool) {
        let mut near = NearList::default();
        chain.segments_near(centre, chain.near_half_width(centre, range), &mut near);
        let margin = near.side_margin;
        let start = centre - dir * chain.snap;
        let shift = dir.cross(near.offset);
        // Every segment of `segments` missed by the ray (`ray_segment` itself).
        let all_missed = |segments: &[NearSegment]| {
            for s in segments {
                let (seg, _) = &chain.grid.segments[s.index as usize];
                let hit = ray_segment_with(start, dir, seg.a, seg.b, seg.e, seg.parallel, chain.snap);
                assert_eq!(hit, None, "{centre:?} {dir:?} {s:?}");
            }
        };
        let missed = near.surely_missed(dir);
        if missed {
            all_missed(&near.segments);
        }
        let (mut beside, mut behind) = (0, 0);
        for (head, block) in near.blocks() {
            if head.beside(dir, margin) {
                beside += 1;
                for s in block {
                    assert!(s.beside(dir, shift, margin), "{centre:?} {dir:?} {s:?} {margin}");
                }
            } else if head.behind(dir, margin) {
                behind += 1;
                all_missed(block);
            }
        }
        (beside, behind, missed)
    }

    /// Rays nearly parallel to a segment behind them, where `ray_segment`'s `t` is least
    /// accurate: the blocks behind are skipped only where their segments miss.
    #[test]
    fn blocks_behind_are_skipped_only_where_their_segments_miss_near_parallel() {
        // Straight runs of short segments along y = −5 and y = −9, so that cells are small.
        let upper = (0..=20).map(|i| Vec2::new(3.0 - 0.5 * f64::from(i), -5.0));
        let lower = (0..=20).map(|i| Vec2::new(-7.0 + 0.5 * f64::from(i), -9.0));
        let points: Vec<Vec2> = upper.chain(lower).collect();
        let chain = Chain::new(&points, false);
        let (mut behind, mut rays_missed) = (0, 0);
        for k in 0..400 {
            // Directions within 10⁻¹⁴ … 10⁻² rad of the segments' own, both ways.
            let tilt = 1e-14 * 10f64.powf(f64::from(k % 100) / 8.0);
            let sign = if k / 100 % 2 == 0 { 1.0 } else { -1.0 };
            let base = if k / 200 == 0 { 0.0 } else { PI };
            let dir = Vec2::from_angle(base + sign * tilt);
            for centre in [Vec2::new(8.0, -5.0), Vec2::new(-12.0, -9.0 + 1e-9), Vec2::new(10.0, -8.0)] {
                let (_, skipped, missed) = blocks_skip_only_skipped_segments(&chain, centre, dir, 30.0);
                behind += skipped;
                rays_missed += usize::from(missed);
            }
        }
        assert!(behind > 0 && rays_missed > 0, "{behind} {rays_missed}");
    }

    /// W2's wall, rays of a ring's range from points near it, every direction in steps of
    /// 1/64 rad: a block is skipped only where each of its segments would be, and most are
    /// (beside the ray; many behind it too).
    #[test]
    fn blocks_are_skipped_only_where_their_segments_are_on_w2_wall() {
        let points = w2_wall_points();
        let chain = Chain::new(&points, true);
        let (mut skipped, mut skipped_behind, mut rays_missed) = (0, 0, 0);
        for k in 0..200 {
            let s = 0.031 * f64::from(k);
            let r = 200.0 + [-9.0, -1.0, 0.0, 1e-9, 5.0, 11.0][k as usize % 6];
            let centre = Vec2::new(r * libm::cos(s), r * libm::sin(s));
            for j in 0..403 {
                let dir = Vec2::from_angle(f64::from(j) / 64.0);
                let (beside, behind, missed) = blocks_skip_only_skipped_segments(&chain, centre, dir, 12.0);
                skipped += beside;
                skipped_behind += behind;
                rays_missed += usize::from(missed);
            }
        }
        assert!(skipped > 200 * 403, "{skipped}");
        assert!(skipped_behind > 200 * 403 / 4, "{skipped_behind}");
        assert!(rays_missed > 200 * 403 / 4, "{rays_missed}");
    }

    /// Random polyline vertices for the proptests: `len` points with coordinates within
    /// `±span`, each flagged for rounding to a grid or not (`polyline` here, `snapped_polyline`
    /// in wall.rs's tests, read the flag).
    pub(crate) fn raw_points(
        span: f64,
        len: core::ops::Range<usize>,
    ) -> impl Strategy<Value = Vec<(f64, f64, bool)>> {
        proptest::collection::vec((-span..span, -span..span, any::<bool>()), len)
    }

    /// The vertices of a random chain: points as drawn, or rounded to the unit grid where
    /// flagged (axis-aligned segments, boxes with a side of 0), repeats removed; `None` where they
    /// make no chain for the tests (too few, or the ends the same point).
    fn polyline(raw: &[(f64, f64, bool)], closed: bool) -> Option<Vec<Vec2>> {
        let mut points: Vec<Vec2> = raw
            .iter()
            .map(|&(x, y, grid)| if grid { Vec2::new(x.round(), y.round()) } else { Vec2::new(x, y) })
            .collect();
        points.dedup();
        let no_chain = points.len() < 2 || (closed && points.len() < 3) || points.first() == points.last();
        (!no_chain).then_some(points)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Random polylines and rays (origins on vertices among them): a block is skipped only
        /// where each of its segments would be.
        #[test]
        fn blocks_are_skipped_only_where_their_segments_are(
            raw in raw_points(20.0, 2..60),
            closed in any::<bool>(),
            centre in (-30.0..30.0f64, -30.0..30.0f64),
            on_vertex in any::<bool>(),
            angles in proptest::collection::vec(-PI..PI, 1..16),
            range in 0.1..30.0f64,
        ) {
            let Some(points) = polyline(&raw, closed) else { return Ok(()) };
            let chain = Chain::new(&points, closed);
            let centre = if on_vertex { points[points.len() / 2] } else { Vec2::new(centre.0, centre.1) };
            for a in angles {
                blocks_skip_only_skipped_segments(&chain, centre, Vec2::from_angle(a), range);
            }
        }
    }

    /// The next point of a walk from `p` near and on the polyline `points`: for `kind` 0 a
    /// vertex (by `stale`), for 1 the midpoint of its ends (equidistant from two segments of a
    /// closed one), else `p` moved by `(dx, dy)`.
    fn walk_on(points: &[Vec2], p: Vec2, (dx, dy, kind): (f64, f64, usize), stale: u32) -> Vec2 {
        match kind {
            0 => points[(stale as usize) % points.len()],
            1 => (points[0] + points[points.len() - 1]) * 0.5,
            _ => p + Vec2::new(dx, dy),
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Random polylines (on a grid too, where equal distances tie) and walks of points near
        /// and on them: the hinted search, its hint from the walk's last point or any segment
        /// (or a stale index), finds the unbounded search's point and segment, bit for bit.
        #[test]
        fn a_hinted_closest_point_is_the_closest_point(
            raw in raw_points(20.0, 2..60),
            closed in any::<bool>(),
            start in (-30.0..30.0f64, -30.0..30.0f64),
            walk in proptest::collection::vec((-1.0..1.0f64, -1.0..1.0f64, 0usize..4), 1..40),
            stale in 0u32..100,
        ) {
            let Some(points) = polyline(&raw, closed) else { return Ok(()) };
            let chain = Chain::new(&points, closed);
            let (mut p, mut hint) = (Vec2::new(start.0, start.1), None);
            for step in walk {
                p = walk_on(&points, p, step, stale);
                let (want, want_segment) = chain.closest_point_and_segment(p);
                // The bounded search alone, without the fallback, from any segment's bound.
                for i in [hint, Some(stale % chain.polyline.num_segments() as u32), Some(want_segment)] {
                    let Some(i) = i else { continue };
                    let found = chain.closest_point_below(p, chain.bound_from(p, i));
                    prop_assert!(found.is_some_and(|(q, j)| q.same_bits(want) && j == want_segment), "{p:?} from {i}");
                }
                for mut h in [hint, Some(stale), Some(want_segment), None] {
                    let q = chain.closest_point_from(p, &mut h);
                    prop_assert!(q.same_bits(want), "{p:?}: {q:?} vs {want:?}");
                    prop_assert_eq!(h, Some(want_segment));
                }
                hint = Some(want_segment);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Random polylines (on a grid too, where distances tie) and walks of points near and
        /// on them, each kept list found round a point of the walk and asked from the next
        /// ones: the kept lists' closest point, when they answer, is at the unbounded search's
        /// distance, bit for bit, and its segment there; they answer whenever the closest
        /// segment is well inside the square; another chain's list and a NaN never answer.
        #[test]
        fn a_kept_closest_point_is_at_the_closest_distance(
            raw in raw_points(20.0, 2..60),
            closed in any::<bool>(),
            start in (-30.0..30.0f64, -30.0..30.0f64),
            walk in proptest::collection::vec((-2.0..2.0f64, -2.0..2.0f64, 0usize..4), 1..40),
            half_width in 0.5..12.0f64,
            stale in 0u32..100,
        ) {
            let Some(points) = polyline(&raw, closed) else { return Ok(()) };
            let chain = Chain::new(&points, closed);
            let other = Chain::new(&points, closed);
            let (mut p, mut kept, mut near) = (Vec2::new(start.0, start.1), KeptNear::default(), NearList::default());
            for (k, step) in walk.into_iter().enumerate() {
                p = walk_on(&points, p, step, stale);
                if k % 3 == 0 {
                    chain.segments_near_kept(p, half_width, &mut kept, &mut near);
                }
                let (want, want_segment) = chain.closest_point_and_segment(p);
                let want_distance = (p - want).norm();
                let (lo, hi) = (kept.lo, kept.hi);
                let room = (p.x - lo.x).min(hi.x - p.x).min(p.y - lo.y).min(hi.y - p.y);
                let inside = room > 2.0 * want_distance + 1e-6;
                for hint in [None, Some(want_segment), Some(stale)] {
                    match chain.closest_point_kept(p, &kept, hint) {
                        Some((q, i)) => {
                            prop_assert_eq!((p - q).norm().to_bits(), want_distance.to_bits(), "{:?} from {:?}", p, hint);
                            let (a, b) = chain.segment(i);
                            prop_assert!(q.same_bits(project_on_segment(a, b, p)));
                        }
                        None => prop_assert!(!inside, "{:?}: inside the kept square, no answer", p),
                    }
                    prop_assert!(other.closest_point_kept(p, &kept, hint).is_none());
                }
            }
            let nan = Vec2::new(f64::NAN, 0.0);
            prop_assert!(chain.closest_point_kept(nan, &kept, Some(0)).is_none());
        }
    }

    /// One query through `kept`: its list holds every segment of a fresh search with the same
    /// bits (and maybe more, each once), its margin is at least the fresh one; returns whether
    /// the kept list was reused (no search).
    fn kept_query(chain: &Chain, centre: Vec2, half_width: f64, kept: &mut KeptNear) -> bool {
        let before = (kept.chain, kept.lo, kept.hi);
        let mut near = NearList::default();
        chain.segments_near_kept(centre, half_width, kept, &mut near);
        let reused = before == (kept.chain, kept.lo, kept.hi) && before.0.is_some();
        let mut fresh = NearList::default();
        chain.segments_near(centre, half_width, &mut fresh);
        // The list's segments are seen from the kept centre, the query `offset` short of it.
        assert_eq!(near.offset, centre - kept.centre);
        let mut listed: Vec<_> = near.segments.iter().map(|s| s.index).collect();
        for s in &near.segments {
            let (seg, _) = &chain.grid.segments[s.index as usize];
            assert_eq!((s.pa, s.pb), (seg.a - kept.centre, seg.b - kept.centre));
        }
        listed.sort_unstable();
        let count = listed.len();
        listed.dedup();
        assert_eq!(listed.len(), count, "a segment listed twice");
        for s in &fresh.segments {
            assert!(listed.binary_search(&s.index).is_ok(), "{centre:?} {half_width}: {} missing", s.index);
        }
        assert!(near.side_margin >= fresh.side_margin);
        let size = chain.size(&near.segments) + 2.0 * l1(near.offset);
        assert!(near.side_margin >= side_margin(size, centre, chain.snap()));
        // Its blocks cover the list, each within its cell's reach.
        assert_eq!(near.blocks.iter().map(|b| b.len as usize).sum::<usize>(), near.segments.len());
        for (head, block) in near.blocks() {
            for s in block {
                for p in [s.pa, s.pb] {
                    assert!((p - near.offset - head.centre).norm() <= head.reach);
                }
            }
        }
        reused
    }

    /// Centres next to `centre` whose query square's lower x edge, then upper y edge, is the
    /// kept square's exactly (when some centre rounds to it), an ulp inside and an ulp beyond.
    fn edge_probes(centre: Vec2, half_width: f64, kept: &KeptNear) -> Vec<(Vec2, bool)> {
        let mut probes = Vec::new();
        let mut x = kept.lo.x + half_width;
        for _ in 0..8 {
            let lo = query_square(Vec2::new(x, centre.y), half_width).0.x;
            x = if lo < kept.lo.x {
                x.next_up()
            } else if lo > kept.lo.x {
                x.next_down()
            } else {
                break;
            };
        }
        let on = query_square(Vec2::new(x, centre.y), half_width).0.x == kept.lo.x;
        probes.extend([x.next_down(), x, x.next_up()].map(|x| (Vec2::new(x, centre.y), on)));
        let mut y = kept.hi.y - half_width;
        for _ in 0..8 {
            let hi = query_square(Vec2::new(centre.x, y), half_width).1.y;
            y = if hi < kept.hi.y {
                y.next_up()
            } else if hi > kept.hi.y {
                y.next_down()
            } else {
                break;
            };
        }
        let on = query_square(Vec2::new(centre.x, y), half_width).1.y == kept.hi.y;
        probes.extend([y.next_up(), y, y.next_down()].map(|y| (Vec2::new(centre.x, y), on)));
        probes
    }

    /// W2's wall, a point moving along it as a robot does (0.012 a query, turning), queries of
    /// a ring's half-width through one kept list, and probes at the kept square's edges: each
    /// list holds the fresh search's segments with their bits; most queries reuse the kept
    /// list, and so does a square on its edge exactly.
    #[test]
    fn kept_segments_hold_a_fresh_search_on_w2_wall() {
        let points = w2_wall_points();
        let chain = Chain::new(&points, true);
        let mut kept = KeptNear::default();
        let (mut reused, mut on_edge) = (0, 0);
        let half_width = chain.near_half_width(Vec2::new(205.0, 0.0), 12.0);
        for k in 0..3000 {
            let s = 0.012 / 205.0 * f64::from(k);
            let r = 205.0 + 3.0 * libm::sin(0.01 * f64::from(k));
            let centre = Vec2::new(r * libm::cos(s), r * libm::sin(s));
            reused += usize::from(kept_query(&chain, centre, half_width, &mut kept));
            if k % 97 == 0 {
                let mut probe_kept = kept.clone();
                for (probe, on) in edge_probes(centre, half_width, &kept) {
                    let reuse = kept_query(&chain, probe, half_width, &mut probe_kept);
                    on_edge += usize::from(on && reuse && probe_kept.lo == kept.lo);
                    probe_kept = kept.clone();
                }
            }
        }
        assert!(reused >= 2700, "{reused}");
        assert!(on_edge >= 20, "{on_edge}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Random polylines, a point moving by random steps (small, as a robot's, and jumps),
        /// queries of several half-widths through one kept list, and probes at the kept
        /// square's edges (exactly on, an ulp inside, an ulp beyond): each query's list holds
        /// the fresh search's segments with their bits.
        #[test]
        fn kept_segments_hold_a_fresh_search(
            raw in raw_points(20.0, 2..60),
            closed in any::<bool>(),
            start in (-30.0..30.0f64, -30.0..30.0f64),
            steps in proptest::collection::vec(
                (prop_oneof![4 => -0.3..0.3f64, 1 => -10.0..10.0f64], -0.3..0.3f64, 0usize..4, any::<bool>()),
                1..40,
            ),
        ) {
            let Some(points) = polyline(&raw, closed) else { return Ok(()) };
            let chain = Chain::new(&points, closed);
            let mut kept = KeptNear::default();
            let mut centre = Vec2::new(start.0, start.1);
            for (dx, dy, w, probe) in steps {
                centre = centre + Vec2::new(dx, dy);
                let half_width = [12.0, 3.0, 12.5, 0.0][w];
                kept_query(&chain, centre, half_width, &mut kept);
                if probe {
                    for (p, _) in edge_probes(centre, half_width, &kept.clone()) {
                        kept_query(&chain, p, half_width, &mut kept);
                    }
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Random polylines (some points on a coarse grid: axis-aligned segments, boxes with a
        /// side of 0, boxes whose edges are cell edges), random squares: the grid finds exactly
        /// the segments the BVH's traversal finds.
        #[test]
        fn segment_grid_finds_the_bvh_segments(
            raw in raw_points(20.0, 2..60),
            closed in any::<bool>(),
            centre in (-30.0..30.0f64, -30.0..30.0f64),
            on_vertex in any::<bool>(),
            half_width in prop_oneof![Just(0.0), 0.0..1.0f64, 0.0..40.0f64],
        ) {
            let Some(points) = polyline(&raw, closed) else { return Ok(()) };
            let chain = Chain::new(&points, closed);
            let centre = if on_vertex { points[points.len() / 2] } else { Vec2::new(centre.0, centre.1) };
            let (grid, bvh) = both(&chain, centre, half_width);
            prop_assert_eq!(grid, bvh);
        }
    }
}
