//! Range sensors: ray casts against the wall and the other robots' bodies, with noise,
//! quantisation, dropout, outliers and an optional infrared response.
//!
//! A [`RangeFinder`] is one sensor at a [`Mount`] on the body; a [`RangeRing`] is all the
//! sensors of one robot, each with its own random stream, measured together once per period.
//! The world a sensor sees is a [`RayWorld`]: the wall and the bodies (discs) of the robots.
//!
//! # Measurement model of one sensor
//!
//! With `t` the true distance from the sensor (at its mount position) to the nearest hit of its
//! rays within `max_range`, in this order (the order of the Robotarium simulator's
//! `simulate_distance_sensors`, which this generalises):
//!
//! 1. no hit within `max_range`: no return (no draw);
//! 2. linear response and `t < min_range`: no return (the sensor's blind zone; no draw);
//! 3. with probability `dropout`: no return;
//! 4. else with probability `outlier`: a distance uniform in `[min_range, max_range]`;
//! 5. else the noisy reading, [`Response::Linear`]: `t + N(0, σ²)` with
//!    `σ = noise_abs + noise_rel·t`, rounded to a multiple of `resolution` (if > 0) and clamped
//!    to `[min_range, max_range]`; [`Response::KheperaIr`]: see there.
//!
//! The returned [`WallReturn`] has the mount's angle and the distance measured **from the body
//! centre along the mount direction**: the reading plus the mount position's component along
//! that direction. (A mount off the axis through the centre has a lateral offset that a
//! `WallReturn` cannot carry; it is dropped.)
//!
//! Draws happen only where a parameter is non-zero (see [`Rng::chance`], [`Rng::gaussian`]):
//! the ideal parameters draw nothing and give exactly the cast's distance.
//!
//! # Where the rays go
//!
//! A sensor is fixed to the body, so its rays are body-frame vectors turned by the robot's
//! heading: with `h = (cos φ, sin φ)` (`Vec2::from_angle(φ)`, one `sincos` per robot and
//! measurement) and `R(h)·u = (h_x u_x − h_y u_y, h_y u_x + h_x u_y)`, a ray of a mount at angle
//! `a` points along `R(h)·(cos a, sin a)` (the unit vector of the mount angle computed once, at
//! construction) and starts at `p + R(h)·m` for a mount at `m` on a robot at `p`. The ray `j`
//! of a cone points along `R(h)·(cos(a + o_j), sin(a + o_j))`, `o_j` its offset from the axis.
//! This is the sensor of direction `φ + a`; its bits differ from `Vec2::from_angle(φ + a)`'s by
//! roundings. [`RayWorld::cast_toward`] along that direction is what the sensor sees. The turn
//! is [`Rotation::apply`] of `Rotation::new(φ)`.
//!
//! How far from unit length. A sensor's ray is the turn of a unit vector of libm's `cos` and
//! `sin` (within `2ε` of their exact values relative, `ε = 2⁻⁵³`) by another. Each product is
//! then within `5ε` of the exact one, and `|cos a cos φ| + |sin a sin φ| ≤ 1`, so each component
//! of the turn is within `6ε` of the exact unit vector at `φ + a`: `|dir| ≤ 1 + 10ε` and
//! `||dir|² − 1| ≤ 20ε`, the bounds that `hit_beyond` and `DiscFromOrigin::wide_of` allow.

use core::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI, TAU};

use swath_core::follower::RelativeMeasurement;
use swath_core::math::{Pose, Rotation, Vec2, wrap_angle};
use swath_core::servo::WallReturn;

use crate::rng::{Device, Rng, stream};
use crate::wall::{NearScratch, NearWall, Wall};
use smallvec::SmallVec;

/// Where a range sensor sits on the body and where it points.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Mount {
    /// Direction of the sensor's axis in the body frame, radians counter-clockwise from the
    /// heading.
    pub angle: f64,
    /// Position of the sensor in the body frame (x forward, y left), length unit.
    pub position: Vec2,
}

impl Mount {
    /// A sensor at the body centre.
    pub const fn at_centre(angle: f64) -> Mount {
        Mount { angle, position: Vec2::ZERO }
    }

    /// A sensor on the rim of a body of radius `radius`, pointing outward.
    pub fn on_rim(angle: f64, radius: f64) -> Mount {
        Mount { angle, position: Vec2::from_angle(angle) * radius }
    }
}

/// How the sensor's physical reading relates to distance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Response {
    /// The reading is the distance (time of flight, triangulation): noise, `resolution` and the
    /// outlier range are in length units.
    #[default]
    Linear,
    /// An active infrared proximity sensor such as the Khepera's: the reading falls off as
    /// the inverse square of distance, and the distance is recovered by inverting that.
    ///
    /// The reading, normalised to 1 at saturation, is `r(t) = (min_range / t)²` for
    /// `t > min_range` and 1 closer (saturated). Noise is added **to the reading**,
    /// `r + N(0, σ²)` with `σ = noise_abs + noise_rel·r` (both in units of the full-scale
    /// reading), then the reading is rounded to a multiple of `resolution` (also in full-scale
    /// units, e.g. 1/1023 for a 10-bit converter). A reading below `(min_range / max_range)²`,
    /// the reading at `max_range`, is no return (below the detection threshold); otherwise the
    /// distance is `min_range / √r`, and `min_range` for a saturated reading.
    ///
    /// Since `dt/dr = −t³/(2 min_range²)`, a reading error `σ` becomes a distance error of about
    /// `σ t³ / (2 min_range²)`: it grows with the cube of the distance, which is the point of
    /// the model. Sources: the reflected intensity of an emitter–receiver pair falls roughly as
    /// `1/d²`, and the Khepera's readings are commonly modelled that way; Enki's `IRSensor`
    /// (Magnenat et al.) uses the same structure — a saturating inverse-square response,
    /// Gaussian noise added to the reading, then inverted to a distance.
    KheperaIr,
}

/// Parameters of a range sensor, shared by all the mounts of a ring. All validated by the
/// scenario loader (`sensing.range.*`); [`RangeParams::ideal`] gives today's ideal sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeParams {
    /// Shortest distance that returns (linear), or the saturation distance (infrared), from the
    /// sensor, length; >= 0 (> 0 for infrared).
    pub min_range: f64,
    /// Longest distance that returns, from the sensor, length; > `min_range`.
    pub max_range: f64,
    /// Full angle of the sensor's cone, radians, in [0, 2π]; 0 is one ray.
    pub aperture: f64,
    /// Rays spread evenly over the cone, edges included; the nearest hit counts (as Enki and
    /// Webots cast several rays per sensor). 1 when `aperture` is 0, else >= 2.
    pub rays: u32,
    /// Quantisation step of the reading (length for linear, full-scale units for infrared);
    /// 0: none.
    pub resolution: f64,
    /// Gaussian noise, constant part of σ (length for linear, full-scale units for infrared).
    pub noise_abs: f64,
    /// Gaussian noise, part of σ proportional to the true distance (linear) or reading
    /// (infrared); dimensionless.
    pub noise_rel: f64,
    /// Probability that a return is lost, in [0, 1].
    pub dropout: f64,
    /// Probability that a (not dropped) return is replaced by a distance uniform in
    /// `[min_range, max_range]`, in [0, 1].
    pub outlier: f64,
    /// Linear or infrared reading.
    pub response: Response,
    /// Whether rays see the other robots' bodies (true) or the wall only (false, today's ideal
    /// behaviour).
    pub detect_robots: bool,
}

impl RangeParams {
    /// The ideal sensor of the paper's leader: one ray, no noise, the wall only, range
    /// `[0, max_range]`.
    pub const fn ideal(max_range: f64) -> RangeParams {
        RangeParams {
            min_range: 0.0,
            max_range,
            aperture: 0.0,
            rays: 1,
            resolution: 0.0,
            noise_abs: 0.0,
            noise_rel: 0.0,
            dropout: 0.0,
            outlier: 0.0,
            response: Response::Linear,
            detect_robots: false,
        }
    }
}

/// The sensors of one robot: where they are, and their common parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeSpec {
    /// The mounts, in the order of their random streams ([`Device::Range`]).
    pub mounts: Vec<Mount>,
    /// Their parameters.
    pub params: RangeParams,
}

/// What rays can hit: the wall and the robots' bodies.
#[derive(Debug, Clone, Copy)]
pub struct RayWorld<'a> {
    /// The wall, if any.
    pub wall: Option<&'a Wall>,
    /// Bodies as discs `(centre, radius)`, world frame, length unit; in chain order, so that
    /// index `i` is robot `i + 1`.
    pub bodies: &'a [(Vec2, f64)],
    /// Index in `bodies` of the sensing robot's own body, which its rays do not see.
    pub skip: Option<usize>,
}

impl RayWorld<'_> {
    /// Distance from `origin` (world frame) along the unit direction at `angle` (radians, world
    /// frame) to the nearest wall or body hit within `max_range`; bodies only if
    /// `detect_robots`. It is [`RayWorld::cast_toward`] at `Vec2::from_angle(angle)`.
    pub fn cast(&self, origin: Vec2, angle: f64, max_range: f64, detect_robots: bool) -> Option<f64> {
        self.cast_toward(origin, Vec2::from_angle(angle), max_range, detect_robots)
    }

    /// Distance from `origin` (world frame) along the unit direction `dir` (world frame) to the
    /// nearest wall or body hit within `max_range`; bodies only if `detect_robots`. A sensor's
    /// ray is the cast along its body-frame direction turned by the heading (module docs);
    /// `None` for a non-finite `dir`.
    pub fn cast_toward(&self, origin: Vec2, dir: Vec2, max_range: f64, detect_robots: bool) -> Option<f64> {
        self.cast_near(&Prepared::whole(self), origin, dir, max_range, detect_robots)
    }

    /// [`RayWorld::cast_toward`] with this world as `prepared` holds it (the same bits). One
    /// direction serves the wall ([`Wall::cast_ray_toward`]) and the bodies. Inlined into a
    /// ring's loop over its rays, which calls it once per ray.
    #[inline(always)]
    fn cast_near(
        &self,
        prepared: &Prepared<'_>,
        origin: Vec2,
        dir: Vec2,
        max_range: f64,
        detect_robots: bool,
    ) -> Option<f64> {
        if !dir.is_finite() {
            // No direction, no hit: what `Wall::cast_ray_toward` answers (`ray_disc` from
            // inside a disc would say 0 along any direction, NaN included).
            return None;
        }
        let mut best = prepared.wall.as_ref().and_then(|w| w.cast_ray_toward(origin, dir, max_range));
        // The nearest of the hits so far and `hit`, within the range.
        let nearer = |best: Option<f64>, hit: Option<f64>| match hit.filter(|t| *t <= max_range) {
            Some(t) => Some(best.map_or(t, |b: f64| b.min(t))),
            None => best,
        };
        if detect_robots {
            match prepared.discs {
                // Made from `origin` (see `Prepared::discs`).
                Some(discs) => {
                    best = nearest_disc_hit(discs.iter(), dir, best, max_range, prepared.max_disc_radius)
                }
                None => {
                    for (i, &(centre, radius)) in self.bodies.iter().enumerate() {
                        if Some(i) != self.skip {
                            best = nearer(best, ray_disc(origin, dir, centre, radius));
                        }
                    }
                }
            }
        }
        best
    }
}

/// The nearest of `best` (a hit so far, length unit) and the hits within `max_range` of the
/// ray along the unit direction `dir` with `discs` (made from its origin; radii at most
/// `max_radius`), in their order: [`RayWorld::cast_toward`]'s loop over the bodies, bit for bit.
/// The discs it skips cannot change the nearest hit ([`hit_beyond`], [`DiscFromOrigin::wide_of`]).
#[inline(always)]
fn nearest_disc_hit<'a>(
    discs: impl Iterator<Item = &'a DiscFromOrigin>,
    dir: Vec2,
    mut best: Option<f64>,
    max_range: f64,
    max_radius: f64,
) -> Option<f64> {
    let mut farther = best.map_or(f64::INFINITY, |b| hit_beyond(b, max_radius));
    for d in discs {
        // Skipped: missed by a cheaper stand-in for ray_disc's first test,
        // `DiscFromOrigin::wide_of` (it skips most of them; `cast` makes the test itself), or
        // hit beyond `best` if at all. The tests are pure, so their order changes only the work.
        if !d.wide_of(dir) && d.w_sq <= farther {
            if let Some(t) = d.cast(dir).filter(|t| *t <= max_range) {
                best = Some(best.map_or(t, |b: f64| b.min(t)));
            }
            farther = best.map_or(f64::INFINITY, |b| hit_beyond(b, max_radius));
        }
    }
    best
}

/// Each sensor's true distance (its [`RangeFinder::true_distance_near`], bit for bit) for a
/// ring of `batch`'s sensors centred on a robot at `origin` (world frame), with `heading` the
/// turn by its heading, in a world as `prepared` holds it from `origin` (its bodies as discs,
/// where any sensor sees them).
///
/// The disc-major order of [`nearest_disc_hit`]'s loop: each disc is tested against every ray
/// at once by `wide_of` ([`DiscFromOrigin::rays_not_wide`]), and only the rays it does not rule
/// out go on, each with its own nearest hit so far and bound. Every ray meets the discs in
/// their order, with the same tests and the same state as in its own loop, so its hit is the
/// same, bit for bit (a proptest compares the rings' readings with the casts).
#[inline(always)]
fn nearest_hits(
    batch: &Batch,
    prepared: &Prepared<'_>,
    origin: Vec2,
    heading: Rotation,
) -> [Option<f64>; BATCH] {
    let mut best = [None; BATCH];
    let mut rays = Rays { xs: [0.0; BATCH], ys: [0.0; BATCH], valid: 0 };
    for k in 0..BATCH {
        let dir = heading.apply(Vec2::new(batch.axes_x[k], batch.axes_y[k]));
        (rays.xs[k], rays.ys[k]) = (dir.x, dir.y);
    }
    // A ray without a direction hits nothing (`RayWorld::cast_near`). A heading's sine and
    // cosine are both within [−1, 1] or both NaN, and the axes are unit vectors: every ray of
    // the ring is finite, or none is, as ray 0 is.
    if Vec2::new(rays.xs[0], rays.ys[0]).is_finite() {
        rays.valid = batch.all;
    }
    if let Some(wall) = &prepared.wall {
        best = wall.cast_rays_toward(origin, &rays.xs, &rays.ys, &batch.max_range, rays.valid);
    }
    let Some(discs) = prepared.discs else { return best };
    let max_radius = prepared.max_disc_radius;
    let mut farther = [f64::INFINITY; BATCH];
    for (f, b) in farther.iter_mut().zip(&best) {
        *f = b.map_or(f64::INFINITY, |b| hit_beyond(b, max_radius));
    }
    rays.valid &= batch.seeing;
    for d in discs {
        for k in bits(d.rays_not_wide(&rays)) {
            let dir = Vec2::new(rays.xs[k], rays.ys[k]);
            // `nearest_disc_hit`'s tests after `wide_of`, on this ray's state.
            if d.w_sq <= farther[k] {
                if let Some(t) = d.cast(dir).filter(|t| *t <= batch.max_range[k]) {
                    best[k] = Some(best[k].map_or(t, |b: f64| b.min(t)));
                }
                farther[k] = best[k].map_or(f64::INFINITY, |b| hit_beyond(b, max_radius));
            }
        }
    }
    best
}

/// The indices of the set bits of `mask` below [`BATCH`], in increasing order.
#[inline(always)]
fn bits(mask: u32) -> impl Iterator<Item = usize> {
    crate::wall::set_bits::<BATCH>(mask)
}

/// A bound on `|w|²` (`w` = ray origin − a disc's centre, length unit squared) beyond which
/// [`DiscFromOrigin::cast`] of a disc of radius at most `max_radius` (length unit) is `None` or
/// a distance above `best` (length unit, ≥ 0), so that it cannot change a nearest hit `best`.
///
/// Why. Write `ε = 2⁻⁵³`. When the computed `|w|²` exceeds the computed `(b + R)²(1 + 10⁻⁹)`
/// (`b = best`, `R = max_radius ≥ r`), `|w| ≥ (b + r)(1 + 4·10⁻¹⁰)` (each side is within a few
/// `ε` of its exact value), so the computed `n = |w|` ([`Vec2::norm`], within `2.3·10⁻¹⁶` of it) exceeds `r`, and
/// `c = (n − r)(n + r) > 0`. The hit is `t = c/(−w·d + √(r² − |h|²))` with `|d| ≤ 1 + 10ε` (a
/// sensor's direction: see the module docs, "Where the rays go"), so its denominator is at most `(|w| + r)(1 + 14ε)` and its
/// numerator at least `(n − r)(n + r)(1 − 3ε)`:
/// `t ≥ (n − r)(1 − 19ε) ≥ b + 4·10⁻¹⁰(b + r) − 19ε(b + r) > b`.
/// (Every `ε` here is dwarfed by the 10⁻⁹.) Then `b.min(t)` is `b`, bit for bit. A disc whose
/// `|w|²` is NaN may be skipped too: its hit is NaN, never within range. A NaN bound (a NaN
/// radius) is no bound: ∞.
fn hit_beyond(best: f64, max_radius: f64) -> f64 {
    let reach = best + max_radius;
    let bound = reach * reach * (1.0 + 1e-9);
    if bound.is_nan() { f64::INFINITY } else { bound }
}

/// A [`RayWorld`] made ready for rays from one point: its wall as [`Wall::near`] that point sees
/// it (or whole), and its bodies seen from there. Casts through it give the bits of
/// [`RayWorld::cast_toward`].
struct Prepared<'a> {
    /// The world's wall, near the rays' origin or whole ([`NearWall::cast_ray_toward`] is
    /// [`Wall::cast_ray_toward`] bit for bit).
    wall: Option<NearWall<'a>>,
    /// When given, the world's bodies but the skipped one, in order, each made by
    /// [`DiscFromOrigin::new`] from the origin of every ray cast through this (a centred
    /// ring's centre): they stand for the bodies, since [`ray_disc`] is their
    /// [`DiscFromOrigin::cast`].
    discs: Option<&'a [DiscFromOrigin]>,
    /// The largest radius of `discs`, length unit (0 without).
    max_disc_radius: f64,
}

impl<'a> Prepared<'a> {
    /// Nothing prepared: the whole wall, and the bodies tested as they are.
    fn whole(world: &RayWorld<'a>) -> Prepared<'a> {
        Prepared { wall: world.wall.map(NearWall::from), discs: None, max_disc_radius: 0.0 }
    }
}

/// A uniform grid of bodies' centres, rebuilt every period, so that a ring of a crowd tests
/// the few bodies within its reach instead of every robot ([`BodyGrid::for_each_near`]).
///
/// Each body sits in the one square cell that holds its centre; the cells are stored as runs
/// of one array (a counting sort by cell), so a rebuild is `O(bodies + cells)` without
/// allocation once the arrays have grown. The grid covers the bodies' bounding box; the cell
/// side is the one asked for, enlarged when the box would need more than
/// [`BodyGrid::MAX_CELLS_PER_BODY`] cells per body (bodies spread far apart), so memory stays
/// linear in the bodies whatever their spread. Results never depend on the cell size: only the
/// work does (`crates/swath-sim/benches/step.rs`, `body_index`, compares cell sizes against a
/// scan of every body).
#[derive(Debug, Clone, Default)]
pub struct BodyGrid {
    /// Lower-left corner of cell (0, 0), world frame, length unit.
    origin: Vec2,
    /// Side of a cell, length unit.
    cell: f64,
    columns: usize,
    rows: usize,
    /// `starts[c]..starts[c + 1]` is cell `c`'s run in `entries` (cells in row-major order).
    starts: Vec<u32>,
    /// Body indices, grouped by cell; within a cell in increasing order.
    entries: Vec<u32>,
    /// Largest body radius, length unit.
    max_radius: f64,
    /// Scratch: each body's cell.
    cell_of: Vec<u32>,
}

impl BodyGrid {
    /// Most cells per body (and at least this many cells in all).
    pub const MAX_CELLS_PER_BODY: usize = 4;

    /// An empty grid ([`BodyGrid::rebuild`] fills it).
    pub fn new() -> BodyGrid {
        BodyGrid::default()
    }

    /// Side of a cell after the last rebuild, length unit.
    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    /// Puts `bodies` (discs `(centre, radius)`, world frame, length unit) into cells of side
    /// `cell` (length unit; a non-finite or non-positive value is taken as the bodies' spread).
    ///
    /// # Panics
    /// If there are more than `u32::MAX` bodies.
    pub fn rebuild(&mut self, bodies: &[(Vec2, f64)], cell: f64) {
        assert!(u32::try_from(bodies.len()).is_ok(), "at most u32::MAX bodies in a grid");
        let inf = f64::INFINITY;
        let (mut lo, mut hi) = (Vec2::new(inf, inf), Vec2::new(-inf, -inf));
        let mut max_radius = 0.0_f64;
        for &(c, r) in bodies {
            (lo.x, lo.y, hi.x, hi.y) = (lo.x.min(c.x), lo.y.min(c.y), hi.x.max(c.x), hi.y.max(c.y));
            max_radius = max_radius.max(r);
        }
        // min and max skip NaN: the box is empty (lo > hi) only without a body of finite centre.
        if lo.x > hi.x || lo.y > hi.y {
            (lo, hi) = (Vec2::ZERO, Vec2::ZERO);
        }
        let extent = (hi.x - lo.x).max(hi.y - lo.y);
        let mut cell = if cell.is_finite() && cell > 0.0 { cell } else { extent.max(1.0) };
        // Cell numbers are kept as u32.
        let max_cells =
            (Self::MAX_CELLS_PER_BODY * bodies.len()).clamp(Self::MAX_CELLS_PER_BODY, u32::MAX as usize);
        let (mut columns, mut rows);
        loop {
            // Casts saturate: an enormous spread gives a huge count, and the loop enlarges cells.
            columns = ((hi.x - lo.x) / cell) as usize + 1;
            rows = ((hi.y - lo.y) / cell) as usize + 1;
            if columns.saturating_mul(rows) <= max_cells {
                break;
            }
            cell *= 2.0;
        }
        self.origin = lo;
        self.cell = cell;
        self.columns = columns;
        self.rows = rows;
        self.max_radius = max_radius;
        let cells = columns * rows;
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        self.cell_of.clear();
        for &(c, _) in bodies {
            let k = self.cell_index(c);
            self.cell_of.push(k as u32);
            self.starts[k + 1] += 1;
        }
        for k in 0..cells {
            self.starts[k + 1] += self.starts[k];
        }
        self.entries.clear();
        self.entries.resize(bodies.len(), 0);
        // Fill each cell's run from its start; `starts[k]` is then where run `k + 1` begins,
        // and shifting back restores the starts.
        for (i, &k) in self.cell_of.iter().enumerate() {
            let slot = &mut self.starts[k as usize];
            self.entries[*slot as usize] = i as u32;
            *slot += 1;
        }
        for k in (1..=cells).rev() {
            self.starts[k] = self.starts[k - 1];
        }
        self.starts[0] = 0;
    }

    /// The cell of a point inside the grid's box (points outside are clamped to its edge).
    fn cell_index(&self, p: Vec2) -> usize {
        let (column, row) = self.cell_coordinates(p);
        row * self.columns + column
    }

    /// Column and row of a point, clamped to the grid (NaN to 0).
    fn cell_coordinates(&self, p: Vec2) -> (usize, usize) {
        let column = ((p.x - self.origin.x) / self.cell).max(0.0) as usize;
        let row = ((p.y - self.origin.y) / self.cell).max(0.0) as usize;
        (column.min(self.columns - 1), row.min(self.rows - 1))
    }

    /// Calls `visit` once with the index (in `bodies`, the slice of the last rebuild) of every
    /// body whose disc comes within `reach` (length unit) of `centre`: `|c − centre| ≤ reach + r`.
    /// It may also visit a few bodies just beyond that (by a relative 10⁻⁹ of the distances
    /// involved, for rounding), never miss one; the order is that of the cells, then of the
    /// bodies in each.
    pub fn for_each_near(
        &self,
        bodies: &[(Vec2, f64)],
        centre: Vec2,
        reach: f64,
        mut visit: impl FnMut(usize),
    ) {
        let Some(slack) = self.slack(centre, reach) else { return };
        let wide = reach + self.max_radius + slack;
        let (x0, y0) =
            ((centre.x - wide - self.origin.x) / self.cell, (centre.y - wide - self.origin.y) / self.cell);
        let (x1, y1) =
            ((centre.x + wide - self.origin.x) / self.cell, (centre.y + wide - self.origin.y) / self.cell);
        if x1 < 0.0 || y1 < 0.0 || x0 >= self.columns as f64 || y0 >= self.rows as f64 {
            return;
        }
        let (c0, r0) = (x0.max(0.0) as usize, y0.max(0.0) as usize);
        let (c1, r1) = ((x1 as usize).min(self.columns - 1), (y1 as usize).min(self.rows - 1));
        for row in r0..=r1 {
            let first = row * self.columns;
            // A row's cells c0..=c1 are one run of `entries`.
            let run = self.starts[first + c0] as usize..self.starts[first + c1 + 1] as usize;
            for &i in &self.entries[run] {
                if within(bodies, i as usize, centre, reach, slack) {
                    visit(i as usize);
                }
            }
        }
    }

    /// [`BodyGrid::for_each_near`]'s visits among the bodies `listed` (indices in `bodies`), in
    /// the list's order: the bodies of `listed` that it would visit, by the same test. When
    /// `listed` holds every body `for_each_near` visits (a list of a wider query, kept while
    /// the bodies move less than its margin), these are exactly its visits, in another order.
    pub fn for_each_listed_near(
        &self,
        bodies: &[(Vec2, f64)],
        listed: &[u32],
        centre: Vec2,
        reach: f64,
        mut visit: impl FnMut(usize),
    ) {
        let Some(slack) = self.slack(centre, reach) else { return };
        for &i in listed {
            if within(bodies, i as usize, centre, reach, slack) {
                visit(i as usize);
            }
        }
    }

    /// The rounding slack of a query of [`BodyGrid::for_each_near`] (length unit), or `None`
    /// when it visits nothing: an empty grid, a NaN or negative `reach`, a non-finite centre.
    fn slack(&self, centre: Vec2, reach: f64) -> Option<f64> {
        if self.entries.is_empty() || reach.is_nan() || reach < 0.0 || !centre.is_finite() {
            return None;
        }
        Some(1e-9 * (reach + self.max_radius + centre.x.abs() + centre.y.abs()))
    }

    /// The most [`BodyGrid::for_each_near`]'s slack can be for a reach of at most `reach` from
    /// a centre within the bodies' box (length unit; +∞ for an empty grid).
    pub fn max_slack(&self, reach: f64) -> f64 {
        if self.entries.is_empty() {
            return f64::INFINITY;
        }
        let far = Vec2::new(self.origin.x.abs(), self.origin.y.abs())
            + Vec2::new(self.columns as f64, self.rows as f64) * self.cell;
        1e-9 * (reach + self.max_radius + far.x + far.y)
    }
}

/// The test of [`BodyGrid::for_each_near`] for body `i` of `bodies`: `|c − centre| ≤ reach + r`
/// with `slack` (false for a body not in `bodies`).
fn within(bodies: &[(Vec2, f64)], i: usize, centre: Vec2, reach: f64, slack: f64) -> bool {
    let Some(&(c, r)) = bodies.get(i) else { return false };
    let d = c - centre;
    let limit = reach + r + slack;
    d.dot(d) <= limit * limit
}

/// Distance along the ray `origin + t·dir` (`dir` a unit vector), `t >= 0`, to the first point
/// of the disc of `radius` about `centre`: 0 if `origin` is inside the disc, `None` if the ray
/// misses.
///
/// Closed form: with `w = origin − centre` and `b = w·dir`, the hits are `t = −b ± √(b² − c)`,
/// `c = |w|² − r²`. Written without cancellation: `b² − c = r² − |h|²` with `h = w − b·dir`
/// the perpendicular offset, `c = (|w| − r)(|w| + r)`, and the near hit
/// `c / (−b + √(b² − c))` instead of `−b − √(b² − c)`.
///
/// Most rays of a crowd miss most discs near them, so misses are decided first without the
/// root of `|w|` ([`Vec2::norm`]): an origin clearly outside the disc (`|w|² > r²` by a relative
/// 10⁻¹², far above the rounding of `|w|²`, so `|w| > r` for certain and `c > 0`) heading away
/// (`b ≥ 0`), or whose line passes outside it (`r² − |h|² < 0`), misses — exactly the cases the
/// closed form below returns `None` for, so the results are the same bit for bit.
///
/// It is `DiscFromOrigin::new(origin, centre, radius)` then `DiscFromOrigin::cast(dir)`:
/// the work that does not depend on the direction comes first, so that the rays of a ring,
/// which share their origin, do it once per disc.
pub fn ray_disc(origin: Vec2, dir: Vec2, centre: Vec2, radius: f64) -> Option<f64> {
    DiscFromOrigin::new(origin, centre, radius).cast(dir)
}

/// A disc as the rays from one origin see it: the part of [`ray_disc`] that does not depend on
/// the ray's direction. A centred ring ([`RangeRing::measure`]) makes one per body and casts
/// all its rays against them; since [`ray_disc`] is made of these two steps, the hits are its
/// own, bit for bit.
#[derive(Debug, Clone, Copy)]
struct DiscFromOrigin {
    /// `origin − centre`, length unit.
    w: Vec2,
    /// `|w|²`, length unit squared.
    w_sq: f64,
    /// The disc's radius, length unit.
    radius: f64,
    /// A bound on `w·d` (length unit) above which the ray along `d` passes beside the disc or
    /// heads away ([`DiscFromOrigin::wide_of`]); +∞ where no such bound is kept.
    wide_above: f64,
}

impl DiscFromOrigin {
    /// The disc of `radius` about `centre` seen from `origin` (world frame, length unit).
    fn new(origin: Vec2, centre: Vec2, radius: f64) -> DiscFromOrigin {
        let w = origin - centre;
        let (w_sq, radius_sq) = (w.dot(w), radius * radius);
        // Where the origin is well outside (see `wide_of`): −√(|w|² − r²), shrunk by 10⁻⁹.
        // (`|w|²` is a sum of squares, +0 or more, +∞ or NaN: below +∞ is finite.)
        let wide_above = if w_sq * (1.0 - 1e-5) > radius_sq && w_sq < f64::INFINITY {
            -libm::sqrt(w_sq - radius_sq) * (1.0 - 1e-9)
        } else {
            f64::INFINITY
        };
        DiscFromOrigin { w, w_sq, radius, wide_above }
    }

    /// `r²`, length unit squared.
    fn radius_sq(&self) -> f64 {
        self.radius * self.radius
    }

    /// `|w|² > r²·(1 + 10⁻¹²)`: the origin is outside the disc for certain ([`ray_disc`]).
    fn clearly_outside(&self) -> bool {
        self.w_sq > self.radius_sq() * (1.0 + 1e-12)
    }

    /// Whether the ray along the unit direction `dir` surely misses, by one dot product: when
    /// `b = w·dir` exceeds `wide_above`, [`DiscFromOrigin::first_test`] finds the ray missed
    /// (so a miss is decided as before, only sooner); most rays of a ring miss most discs this
    /// way.
    ///
    /// Why. `wide_above` is finite only when the computed `|w|²` (`W`) and `r²` (`R`) have
    /// `W(1 − 10⁻⁵) > R`, so the origin is clearly outside. Write `ε = 2⁻⁵³` and `K = √(W − R)`.
    /// If `b ≥ 0`, the first test misses. Else `|b| < K(1 − 10⁻⁹)`, and with `h = w − dir·b` as
    /// `first_test` computes it from the same `b` (the same bits): the exact
    /// `|w − dir·b|²` is `|w|² − b²(2 − |dir|²) − 2bδ` with `δ = w·dir − b`, `|δ| ≤ 3ε|w|` and
    /// `||dir|² − 1| ≤ 20ε` (a sensor's direction: see the module docs, "Where the rays go"), so at least
    /// `|w|² − b² − 28ε|w|²`; rounding `h` and `h·h` costs at most another `12ε|w|²`, and
    /// `W ≤ |w|²(1 + 2ε)`. So the computed `h·h` is at least
    /// `W − K²(1 − 10⁻⁹)² − 45ε W ≥ R + 2·10⁻⁹(W − R) − 45ε W − 10⁻¹⁸W > R`, since
    /// `W − R > 10⁻⁵W` makes `2·10⁻⁹(W − R) > 2·10⁻¹⁴ W`, far above `45ε W ≈ 5·10⁻¹⁵ W`.
    /// Then `r² − h·h < 0` (the sign of a difference survives rounding): the first test
    /// misses. A NaN `b` compares false: the first test decides, as before.
    fn wide_of(&self, dir: Vec2) -> bool {
        self.w.dot(dir) > self.wide_above
    }

    /// Bit `k` set for each ray `k` of `rays` that [`DiscFromOrigin::wide_of`] does not rule
    /// out: the same test, lane by lane, on the ray directions' coordinates (`xs[k]`, `ys[k]`),
    /// which the compiler can take several at a time.
    #[inline(always)]
    fn rays_not_wide(&self, rays: &Rays) -> u32 {
        #[cfg(target_arch = "x86_64")]
        {
            use core::arch::x86_64::{
                _mm_add_pd, _mm_cmpgt_pd, _mm_loadu_pd, _mm_movemask_pd, _mm_mul_pd, _mm_set1_pd,
            };
            // Two rays a register (SSE2): the products and sum of `dot`, in its order and
            // rounding; `cmpgt` is the ordered `>` (false for a NaN).
            let mut mask = 0;
            // SAFETY: SSE2 is part of x86-64 itself; each load reads `xs[k..k + 2]` (or `ys`'s),
            // within the arrays since `k + 1 < BATCH` (BATCH is even).
            unsafe {
                let (wx, wy) = (_mm_set1_pd(self.w.x), _mm_set1_pd(self.w.y));
                let wide = _mm_set1_pd(self.wide_above);
                for k in (0..BATCH).step_by(2) {
                    // One load a pair: left to `_mm_set_pd`, the compiler rebuilt the pairs
                    // from scalars on every disc.
                    let xs = _mm_loadu_pd(rays.xs[k..k + 2].as_ptr());
                    let ys = _mm_loadu_pd(rays.ys[k..k + 2].as_ptr());
                    let dot = _mm_add_pd(_mm_mul_pd(wx, xs), _mm_mul_pd(wy, ys));
                    mask |= (_mm_movemask_pd(_mm_cmpgt_pd(dot, wide)) as u32) << k;
                }
            }
            !mask & rays.valid
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self.rays_not_wide_one_by_one(rays)
        }
    }

    /// [`DiscFromOrigin::rays_not_wide`] one ray at a time: `wide_of` itself.
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))]
    fn rays_not_wide_one_by_one(&self, rays: &Rays) -> u32 {
        let mut mask = 0;
        for k in 0..BATCH {
            mask |= u32::from(!self.wide_of(Vec2::new(rays.xs[k], rays.ys[k]))) << k;
        }
        mask & rays.valid
    }

    /// Whether [`ray_disc`]'s first test decides that the ray along the unit direction `dir`
    /// misses: from clearly outside, heading away or passing beside (then [`DiscFromOrigin::cast`]
    /// is `None`). Most rays of a ring miss most discs this way.
    #[cfg(test)]
    fn surely_missed_along(&self, dir: Vec2) -> bool {
        matches!(self.first_test(dir), FirstTest::Missed)
    }

    /// [`ray_disc`]'s first test along `dir`, with what it computed for the rest of the cast.
    #[inline(always)]
    fn first_test(&self, dir: Vec2) -> FirstTest {
        if !self.clearly_outside() {
            return FirstTest::NotClearlyOutside;
        }
        match self.open_along(dir) {
            Some((b, disc)) => FirstTest::Open { b, disc },
            None => FirstTest::Missed,
        }
    }

    /// `(b, r² − |h|²)` of the ray along `dir` (`b = w·dir`, `h = w − dir·b`), or `None` where
    /// `ray_disc` finds from them that it misses: heading away (`b ≥ 0`, or tangent going away)
    /// or passing beside (`r² − |h|² < 0`).
    #[inline(always)]
    fn open_along(&self, dir: Vec2) -> Option<(f64, f64)> {
        let w = self.w;
        let b = w.dot(dir);
        if b >= 0.0 {
            return None;
        }
        let h = w - dir * b;
        let disc = self.radius_sq() - h.dot(h);
        // Not `disc < 0`: a NaN goes on, as in `ray_disc`.
        if disc < 0.0 { None } else { Some((b, disc)) }
    }

    /// [`ray_disc`] along the unit direction `dir` from the origin it was made with. Where its
    /// first test leaves the ray open, `b = w·dir` and `r² − |h|²` are what the rest of
    /// `ray_disc` computes again (the same operations on the same values, so the same bits),
    /// and its tests of them have been made (not `b ≥ 0`, not `r² − |h|² < 0`): they are
    /// taken as they are.
    fn cast(&self, dir: Vec2) -> Option<f64> {
        let (w, radius) = (self.w, self.radius);
        let open = match self.first_test(dir) {
            FirstTest::Missed => return None,
            FirstTest::Open { b, disc } => Some((b, disc)),
            FirstTest::NotClearlyOutside => None,
        };
        let n = w.norm();
        let c = (n - radius) * (n + radius);
        if c <= 0.0 {
            return Some(0.0);
        }
        let (b, disc) = match open {
            Some(open) => open,
            None => self.open_along(dir)?,
        };
        Some(c / (-b + libm::sqrt(disc)))
    }
}

/// What [`DiscFromOrigin::first_test`] found.
enum FirstTest {
    /// The origin is not clearly outside: the test decides nothing.
    NotClearlyOutside,
    /// The ray surely misses.
    Missed,
    /// The ray may hit: `b = w·dir` is not `≥ 0` and `disc = r² − |h|²` not `< 0` (either may
    /// be NaN).
    Open { b: f64, disc: f64 },
}

/// Most sensors of a ring measured as one batch ([`RangeRing::measure`]).
const BATCH: usize = 8;

/// A ring's sensors as one batch ([`RangeRing::measure`]): centred, at most [`BATCH`] of them,
/// each of a single ray. Entries past the sensors are zero.
///
/// It also holds, beside the rays, what an exact sensor's return and
/// [`RangeRing::estimate_relative`] read of the sensors (copies of their values): a crowd's
/// period then fetches a few lines of the ring rather than a line or two of each sensor.
#[derive(Debug, Clone)]
struct Batch {
    /// Each sensor's [`RangeFinder::axis`], coordinates apart.
    axes_x: [f64; BATCH],
    axes_y: [f64; BATCH],
    /// Each sensor's range, length unit.
    max_range: [f64; BATCH],
    /// Bit `k` set for each sensor `k`, and for each that sees robots' bodies.
    all: u32,
    seeing: u32,
    /// Bit `k` set for each [`RangeFinder::exact`] sensor `k`, its return made here from its
    /// `min_range` (length unit) and mount angle ([`Batch::exact_return`]).
    exact: u32,
    min_range: [f64; BATCH],
    mount_angle: [f64; BATCH],
    /// [`RangeRing::neighbours`] and, bit `k` for sensor `k`, [`RangeRing::facing`].
    neighbours: [[u8; 2]; BATCH],
    facing: [u32; 2],
}

impl Batch {
    /// `sensors` as a batch, if they make one, with their `neighbours` and `facing`.
    fn of(
        sensors: &[RangeFinder],
        centred: bool,
        neighbours: &[[usize; 2]],
        facing: &[Vec<bool>; 2],
    ) -> Option<Batch> {
        if !centred || sensors.len() > BATCH || sensors.iter().any(|s| s.params.rays > 1) {
            return None;
        }
        let mut batch = Batch {
            axes_x: [0.0; BATCH],
            axes_y: [0.0; BATCH],
            max_range: [0.0; BATCH],
            all: 0,
            seeing: 0,
            exact: 0,
            min_range: [0.0; BATCH],
            mount_angle: [0.0; BATCH],
            neighbours: [[0; 2]; BATCH],
            facing: [0; 2],
        };
        for (k, s) in sensors.iter().enumerate() {
            (batch.axes_x[k], batch.axes_y[k], batch.max_range[k]) = (s.axis.x, s.axis.y, s.params.max_range);
            (batch.min_range[k], batch.mount_angle[k]) = (s.params.min_range, s.mount.angle);
            // Indices below BATCH = 8.
            batch.neighbours[k] = neighbours[k].map(|j| j as u8);
            batch.all |= 1 << k;
            if s.params.detect_robots {
                batch.seeing |= 1 << k;
            }
            if s.exact {
                batch.exact |= 1 << k;
            }
            for (mask, faces) in batch.facing.iter_mut().zip(facing) {
                if faces[k] {
                    *mask |= 1 << k;
                }
            }
        }
        Some(batch)
    }

    /// [`RangeFinder::return_of`] of sensor `k` for a hit at `t`, where the sensor is exact and
    /// `t` finite: its [`exact_reading`], at a mount on the centre (`along` ±0 adds nothing).
    /// `None` elsewhere, for the sensor's own.
    #[inline(always)]
    fn exact_return(&self, k: usize, t: f64) -> Option<Option<WallReturn>> {
        (self.exact >> k & 1 != 0 && t.is_finite()).then(|| {
            let range = exact_reading(t, self.min_range[k], self.max_range[k])?;
            Some(WallReturn { mount_angle: self.mount_angle[k], range })
        })
    }
}

/// The reading of an exact sensor ([`RangeFinder::exact`]) of a finite distance `t`: nothing
/// below `min_range`, else `t` clamped to the range.
#[inline(always)]
fn exact_reading(t: f64, min_range: f64, max_range: f64) -> Option<f64> {
    (t >= min_range).then(|| t.clamp(min_range, max_range))
}

/// The directions of a batch of single rays from one origin, coordinates apart, and which are
/// in use: what [`DiscFromOrigin::rays_not_wide`] tests a disc against.
struct Rays {
    xs: [f64; BATCH],
    ys: [f64; BATCH],
    /// Bit `k` set for each ray `k` in use.
    valid: u32,
}

/// One range sensor: a mount and the parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeFinder {
    mount: Mount,
    params: RangeParams,
    /// The unit vector of the mount angle, `Vec2::from_angle(mount.angle)`, body frame: its
    /// ray's direction before the turn by the heading (module docs). Fixed, computed once.
    axis: Vec2,
    /// Component of the mount position along the mount direction, length.
    along: f64,
    /// Whether [`RangeFinder::reading`] of a finite distance is the distance clamped to the
    /// range (or nothing below `min_range`), drawing nothing: a linear response without
    /// dropout, outliers, noise or quantisation ([`RangeFinder::reading_of`]).
    exact: bool,
}

impl RangeFinder {
    /// A sensor at `mount` with `params` (validated by the scenario loader).
    pub fn new(mount: Mount, params: RangeParams) -> RangeFinder {
        let axis = Vec2::from_angle(mount.angle);
        let along = mount.position.dot(axis);
        let exact = params.response == Response::Linear
            && params.dropout <= 0.0
            && params.outlier <= 0.0
            && params.noise_abs == 0.0
            && params.noise_rel == 0.0
            && params.resolution <= 0.0;
        RangeFinder { mount, params, axis, along, exact }
    }

    /// Where it is on the body.
    pub fn mount(&self) -> Mount {
        self.mount
    }

    /// Its parameters.
    pub fn params(&self) -> &RangeParams {
        &self.params
    }

    /// The true distance from the sensor to the nearest hit of its rays within `max_range`,
    /// for a robot at `pose` (world frame): what step 1 of the model starts from. The rays
    /// are the body's, turned by the heading (module docs).
    pub fn true_distance(&self, world: &RayWorld<'_>, pose: Pose) -> Option<f64> {
        self.true_distance_near(world, &Prepared::whole(world), pose, Rotation::new(pose.phi))
    }

    /// [`RangeFinder::true_distance`] with `world` as `prepared` holds it (the same bits), and
    /// `heading` the rotation by the pose's heading (`Rotation::new(pose.phi)`, taken once for
    /// all the sensors of a ring). Inlined into a ring's loop: its calls are most of a ray's
    /// cost besides the cast.
    #[inline(always)]
    fn true_distance_near(
        &self,
        world: &RayWorld<'_>,
        prepared: &Prepared<'_>,
        pose: Pose,
        heading: Rotation,
    ) -> Option<f64> {
        let p = &self.params;
        let origin = if self.mount.position == Vec2::ZERO {
            pose.position()
        } else {
            pose.position() + heading.apply(self.mount.position)
        };
        if p.rays <= 1 {
            let dir = heading.apply(self.axis);
            return world.cast_near(prepared, origin, dir, p.max_range, p.detect_robots);
        }
        let step = p.aperture / f64::from(p.rays - 1);
        (0..p.rays)
            .filter_map(|j| {
                let offset = -0.5 * p.aperture + step * f64::from(j);
                let dir = heading.apply(Vec2::from_angle(self.mount.angle + offset));
                world.cast_near(prepared, origin, dir, p.max_range, p.detect_robots)
            })
            .min_by(f64::total_cmp)
    }

    /// This period's return for a robot at `pose` (world frame), drawing from `rng` (the
    /// stream of this sensor: [`Device::Range`]). See the module docs for the model.
    pub fn measure(&self, world: &RayWorld<'_>, pose: Pose, rng: &mut Rng) -> Option<WallReturn> {
        self.measure_near(world, &Prepared::whole(world), pose, Rotation::new(pose.phi), rng)
    }

    /// [`RangeFinder::measure`] with `world` as `prepared` holds it (the same bits), and
    /// `heading` the rotation by the pose's heading.
    #[inline(always)]
    fn measure_near(
        &self,
        world: &RayWorld<'_>,
        prepared: &Prepared<'_>,
        pose: Pose,
        heading: Rotation,
        rng: &mut Rng,
    ) -> Option<WallReturn> {
        let t = self.true_distance_near(world, prepared, pose, heading)?;
        self.return_of(t, rng)
    }

    /// The return for a true distance `t` (steps 2–5 of the model, and the mount's offset).
    #[inline(always)]
    fn return_of(&self, t: f64, rng: &mut Rng) -> Option<WallReturn> {
        let reading = self.reading_of(t, rng)?;
        let range = if self.along == 0.0 { reading } else { reading + self.along };
        Some(WallReturn { mount_angle: self.mount.angle, range })
    }

    /// [`RangeFinder::reading`], bit for bit, without its call where it is [`RangeFinder::exact`].
    ///
    /// Why. There `t` is finite, so `reading` passes the blind-zone test as `t ≥ min_range`
    /// does, `chance` of a probability ≤ 0 is false without a draw (twice), `σ = 0 + 0·t` is
    /// `+0` (`0·t` is ±0, and `0 + ±0` is `+0`), so `noisy` is `t` without a draw, and
    /// `quantise` with a step that is not `> 0` returns it: `t` clamped to the range is left.
    #[inline(always)]
    fn reading_of(&self, t: f64, rng: &mut Rng) -> Option<f64> {
        let p = &self.params;
        if self.exact && t.is_finite() {
            return exact_reading(t, p.min_range, p.max_range);
        }
        self.reading(t, rng)
    }

    /// Steps 2–5 of the model: the measured distance from the sensor, given the true one.
    pub fn reading(&self, t: f64, rng: &mut Rng) -> Option<f64> {
        let p = &self.params;
        if p.response == Response::Linear && t < p.min_range {
            return None;
        }
        if rng.chance(p.dropout) {
            return None;
        }
        if rng.chance(p.outlier) {
            let d = rng.uniform_in(p.min_range, p.max_range);
            return Some(match p.response {
                Response::Linear => quantise(d, p.resolution).clamp(p.min_range, p.max_range),
                Response::KheperaIr => d,
            });
        }
        match p.response {
            Response::Linear => {
                let sigma = p.noise_abs + p.noise_rel * t;
                let noisy = if sigma == 0.0 { t } else { t + rng.gaussian(sigma) };
                Some(quantise(noisy, p.resolution).clamp(p.min_range, p.max_range))
            }
            Response::KheperaIr => {
                let r = ir_reading(t, p.min_range);
                let sigma = p.noise_abs + p.noise_rel * r;
                let noisy = if sigma == 0.0 { r } else { r + rng.gaussian(sigma) };
                let noisy = quantise(noisy, p.resolution);
                let threshold = ir_reading(p.max_range, p.min_range);
                if noisy.is_nan() || noisy < threshold {
                    return None;
                }
                let d = if noisy >= 1.0 { p.min_range } else { p.min_range / libm::sqrt(noisy) };
                Some(d.clamp(p.min_range, p.max_range))
            }
        }
    }
}

/// The normalised infrared reading `(d0 / t)²`, 1 at and below `d0` (saturation).
fn ir_reading(t: f64, d0: f64) -> f64 {
    if t <= d0 {
        1.0
    } else {
        let q = d0 / t;
        q * q
    }
}

/// `x` rounded to a multiple of `step` (`step == 0`: unchanged).
fn quantise(x: f64, step: f64) -> f64 {
    if step > 0.0 { libm::round(x / step) * step } else { x }
}

/// All the range sensors of one robot, each with its own random stream, and their latest
/// readings.
///
/// Call [`RangeRing::measure`] once per period; its readings then serve both the wall servo
/// ([`RangeRing::returns`]) and, in ring mode, the relative sensing
/// ([`RangeRing::estimate_relative`]).
#[derive(Debug, Clone)]
pub struct RangeRing {
    sensors: Vec<RangeFinder>,
    rngs: Vec<Rng>,
    /// Inline for up to [`BATCH`] sensors: written every period, they then lie with the ring
    /// rather than in a line of memory of their own (W2 +4.5 to +5.4 % on one thread,
    /// alternated runs; BENCHMARKS.md, tenth pass).
    readings: SmallVec<[Option<WallReturn>; BATCH]>,
    /// Each sensor's two neighbours on the ring by wrapped mount angle (the one before, the
    /// one after; itself for a ring of one), for [`RangeRing::estimate_relative`]: fixed, so
    /// found once.
    neighbours: Vec<[usize; 2]>,
    /// Whether every sensor sits at the body centre, so all rays start at one point.
    centred: bool,
    /// Storage for the wall segments near the robot ([`Wall::near`]).
    near: NearScratch,
    /// Storage for the bodies [`RangeRing::measure`] lists.
    scratch: RingScratch,
    /// [`RangeRing::reach`], fixed with the sensors: computed once.
    reach: f64,
    /// The longest range of the sensors, length unit (0 without): fixed, computed once.
    max_range: f64,
    /// [`RangeRing::detects_robots`], fixed with the sensors: computed once.
    detects_robots: bool,
    /// The sensors as one batch, where they make one ([`RangeRing::measure`]). Fixed, so
    /// found once.
    batch: Option<Batch>,
    /// For the bearings a formation's rings search about, `π/2` and `−π/2` (body frame),
    /// whether each sensor faces the half of the ring within `π/2` of it
    /// ([`RangeRing::estimate_relative`]): fixed, so found once.
    facing: [Vec<bool>; 2],
}

/// The bearings of [`RangeRing::facing`]: those a follower's ring searches about.
const FACING_BEARINGS: [f64; 2] = [FRAC_PI_2, -FRAC_PI_2];

/// Whether a sensor at `mount_angle` faces the half of the ring within `π/2` of
/// `expected_bearing` (radians, body frame).
fn faces(mount_angle: f64, expected_bearing: f64) -> bool {
    wrap_angle(mount_angle - expected_bearing).abs() <= FRAC_PI_2
}

impl RangeRing {
    /// The sensors of `spec` on robot `robot` (1 = leader), mount `k` drawing from
    /// `stream(seed, robot, Device::Range(k))`.
    ///
    /// # Panics
    /// If `spec` has more than 65 536 mounts (the scenario loader allows far fewer).
    pub fn new(spec: &RangeSpec, seed: u64, robot: usize) -> RangeRing {
        let sensors: Vec<RangeFinder> =
            spec.mounts.iter().map(|m| RangeFinder::new(*m, spec.params)).collect();
        let rngs = (0..sensors.len())
            .map(|k| {
                let index = u16::try_from(k).expect("at most 65536 range mounts");
                stream(seed, robot, Device::Range(index))
            })
            .collect();
        let mut order: Vec<usize> = (0..sensors.len()).collect();
        order.sort_by(|&a, &b| wrap_angle(spec.mounts[a].angle).total_cmp(&wrap_angle(spec.mounts[b].angle)));
        let n = sensors.len();
        let mut neighbours = vec![[0, 0]; n];
        for (position, &k) in order.iter().enumerate() {
            neighbours[k] = [order[(position + n - 1) % n], order[(position + 1) % n]];
        }
        let centred = spec.mounts.iter().all(|m| m.position == Vec2::ZERO);
        let reach = sensors.iter().map(|s| s.params.max_range + s.mount.position.norm()).fold(0.0, f64::max);
        let max_range = sensors.iter().map(|s| s.params.max_range).fold(0.0, f64::max);
        let detects_robots = sensors.iter().any(|s| s.params.detect_robots);
        let facing = FACING_BEARINGS.map(|b| spec.mounts.iter().map(|m| faces(m.angle, b)).collect());
        let batch = Batch::of(&sensors, centred, &neighbours, &facing);
        RangeRing {
            readings: smallvec::smallvec![None; sensors.len()],
            sensors,
            rngs,
            neighbours,
            centred,
            near: NearScratch::default(),
            scratch: RingScratch::default(),
            reach,
            max_range,
            detects_robots,
            batch,
            facing,
        }
    }

    /// The sensors, in mount order.
    pub fn sensors(&self) -> &[RangeFinder] {
        &self.sensors
    }

    /// How far from the body centre a ray of the ring can hit, length unit: the longest range
    /// plus the offset of that sensor's mount from the centre (the largest over the sensors; 0
    /// for a ring without sensors). Nothing farther can change a reading.
    pub fn reach(&self) -> f64 {
        self.reach
    }

    /// Whether the ring's rays see robots' bodies ([`RangeParams::detect_robots`]).
    pub fn detects_robots(&self) -> bool {
        self.detects_robots
    }

    /// Measures every sensor for a robot at `pose` (world frame) and keeps the readings, which
    /// it returns: entry `k` is mount `k`'s return, `None` where it returned nothing.
    ///
    /// When every sensor sits at the centre, all rays start there: the wall's segments within
    /// the longest range are found once for all of them ([`Wall::near`]), and so is the part of
    /// every body's test that does not depend on the direction (`DiscFromOrigin`); the same
    /// bits as a cast per ray. The heading's unit vector, which turns every ray (module docs),
    /// is the measurement's one `sincos` besides those of the rays of cones.
    pub fn measure(&mut self, world: &RayWorld<'_>, pose: Pose) -> &[Option<WallReturn>] {
        if !self.centred {
            let (prepared, heading) = (Prepared::whole(world), Rotation::new(pose.phi));
            for ((sensor, rng), reading) in self.sensors.iter().zip(&mut self.rngs).zip(&mut self.readings) {
                *reading = sensor.measure_near(world, &prepared, pose, heading, rng);
            }
            return &self.readings;
        }
        // The bodies but the skipped one, as two runs, in order.
        let (before, after) = match world.skip {
            Some(i) if i < world.bodies.len() => (&world.bodies[..i], &world.bodies[i + 1..]),
            _ => (world.bodies, &[][..]),
        };
        let mut scratch = core::mem::take(&mut self.scratch);
        self.measure_listed(&mut scratch, world.wall, pose, |listed| {
            for &(c, r) in before.iter().chain(after) {
                listed.push(c, r);
            }
        });
        self.scratch = scratch;
        &self.readings
    }

    /// [`RangeRing::measure`] in the world of `wall` and of the bodies `list` gives: it is called
    /// once (where the ring sees robots) to [`Listed::push`] each body, in order, and the
    /// readings are those of `measure` in a [`RayWorld`] of those bodies without a skipped one,
    /// bit for bit. A centred ring makes its discs as they come, without a list of bodies.
    ///
    /// The bodies go into `scratch`, which holds nothing between calls: one for many rings
    /// (a formation's) stays in the cache, where each ring's own would be fetched again.
    pub fn measure_listed(
        &mut self,
        scratch: &mut RingScratch,
        wall: Option<&Wall>,
        pose: Pose,
        list: impl FnOnce(&mut Listed<'_>),
    ) -> &[Option<WallReturn>] {
        if !self.centred {
            let bodies = &mut scratch.bodies;
            bodies.clear();
            if self.detects_robots {
                list(&mut Listed { into: Sink::Bodies(bodies), max_radius: 0.0 });
            }
            return self.measure(&RayWorld { wall, bodies, skip: None }, pose);
        }
        // The largest radius of the discs, where the ring sees robots.
        let mut discs = None;
        let made = &mut scratch.discs;
        if self.detects_robots {
            made.clear();
            let mut listed = Listed::discs(pose.position(), made);
            list(&mut listed);
            discs = Some(listed.max_radius);
        }
        let heading = Rotation::new(pose.phi);
        let RangeRing { sensors, rngs, readings, near, batch, max_range, .. } = self;
        let prepared = Prepared {
            wall: wall.map(|w| w.near(pose.position(), *max_range, near)),
            discs: discs.map(|_| &made[..]),
            max_disc_radius: discs.unwrap_or(0.0),
        };
        if let Some(batch) = batch {
            let hits = nearest_hits(batch, &prepared, pose.position(), heading);
            for (k, (((sensor, rng), reading), hit)) in
                sensors.iter().zip(rngs.iter_mut()).zip(readings.iter_mut()).zip(hits).enumerate()
            {
                *reading =
                    hit.and_then(|t| batch.exact_return(k, t).unwrap_or_else(|| sensor.return_of(t, rng)));
            }
        } else {
            // `prepared` holds all the world the rays see (their origin is the centre).
            let world = RayWorld { wall, bodies: &[], skip: None };
            for ((sensor, rng), reading) in sensors.iter().zip(rngs.iter_mut()).zip(readings.iter_mut()) {
                *reading = sensor.measure_near(&world, &prepared, pose, heading, rng);
            }
        }
        readings
    }

    /// The latest readings (all `None` before the first [`RangeRing::measure`]).
    pub fn readings(&self) -> &[Option<WallReturn>] {
        &self.readings
    }

    /// The latest returns, in mount order: what the wall servo takes
    /// (`ServoInput::returns`).
    pub fn returns(&self) -> impl Iterator<Item = WallReturn> + '_ {
        self.readings.iter().flatten().copied()
    }

    /// The storage of the ring's [`Wall::near`] queries: the wall segments it kept near the
    /// robot ([`Wall::distance_near`] reads them).
    pub fn near_scratch(&self) -> &NearScratch {
        &self.near
    }

    /// `(d, β)` of a robot of body radius `target_radius` derived from the latest readings
    /// alone (ring mode of the relative sensing), searching the half of the ring within π/2 of
    /// `expected_bearing` (radians, body frame: `σπ/2` for the predecessor of a follower on
    /// side σ, `−σπ/2` for the follower seen by its predecessor).
    ///
    /// The strongest return (shortest range) in that half is taken as the target's body. The
    /// bearing is the direction of the weighted sum of the unit vectors of that mount and of its
    /// two neighbours on the ring (by mount angle) that returned, with weights `1/range²` (the
    /// intensity of a reflected infrared signal); the range is the shortest return plus
    /// `target_radius`. Whatever the rays hit counts, wall included: the ring cannot tell
    /// bodies from walls. `None` if no mount in the half returned.
    pub fn estimate_relative(
        &self,
        expected_bearing: f64,
        target_radius: f64,
    ) -> Option<RelativeMeasurement> {
        // Where the bearing is one of `FACING_BEARINGS`, whether each sensor faces the half
        // was found once. A batch holds that, the neighbours and the axes beside its rays.
        let facing = FACING_BEARINGS.iter().position(|b| b.to_bits() == expected_bearing.to_bits());
        match &self.batch {
            Some(b) => self.estimate(
                expected_bearing,
                target_radius,
                facing.and_then(|i| b.facing.get(i)).map(|&mask| move |k: usize| mask >> k & 1 != 0),
                |k| b.neighbours[k].map(usize::from),
                |k| Vec2::new(b.axes_x[k], b.axes_y[k]),
            ),
            None => self.estimate(
                expected_bearing,
                target_radius,
                facing.and_then(|i| self.facing.get(i)).map(|f| |k: usize| f[k]),
                |k| self.neighbours[k],
                |k| self.sensors[k].axis,
            ),
        }
    }

    /// [`RangeRing::estimate_relative`] with sensor `k`'s facing (`None`: compute it),
    /// neighbours and axis as given.
    #[inline(always)]
    fn estimate(
        &self,
        expected_bearing: f64,
        target_radius: f64,
        facing: Option<impl Fn(usize) -> bool>,
        neighbours_of: impl Fn(usize) -> [usize; 2],
        axis_of: impl Fn(usize) -> Vec2,
    ) -> Option<RelativeMeasurement> {
        // The first of the shortest returns in the half (`Iterator::min_by` of `total_cmp`,
        // as a loop: a later return replaces the one found only when strictly shorter).
        // A reading's mount angle is its sensor's (RangeFinder::measure).
        let mut found: Option<(usize, WallReturn)> = None;
        for (k, r) in self.readings.iter().enumerate() {
            if let Some(r) = *r
                && facing.as_ref().map_or_else(|| faces(r.mount_angle, expected_bearing), |f| f(k))
                && found.is_none_or(|(_, f)| r.range.total_cmp(&f.range).is_lt())
            {
                found = Some((k, r));
            }
        }
        let (best, shortest) = found?;
        let [before, after] = neighbours_of(best);
        let neighbours = [best, before, after];
        let (mut sx, mut sy) = (0.0, 0.0);
        for (i, &k) in neighbours.iter().enumerate() {
            // The same sensor twice (rings of one or two mounts) counts once: `k` is among the
            // first `i` of the three (`neighbours[..i].contains(&k)`, written out).
            if (i >= 1 && neighbours[0] == k) || (i >= 2 && neighbours[1] == k) {
                continue;
            }
            if let Some(r) = self.readings[k] {
                // A reading's mount angle is its sensor's (RangeFinder::measure).
                let axis = axis_of(k);
                let w = 1.0 / r.range.max(1e-12).powi(2);
                sx += w * axis.x;
                sy += w * axis.y;
            }
        }
        Some(RelativeMeasurement {
            range: shortest.range + target_radius,
            bearing: wrap_angle(Vec2::new(sx, sy).angle()),
        })
    }
}

/// Storage for the bodies a [`RangeRing::measure_listed`] call is given (the discs seen from
/// a centred ring's centre, or the bodies themselves), reused from call to call.
#[derive(Debug, Clone, Default)]
pub struct RingScratch {
    discs: Vec<DiscFromOrigin>,
    bodies: Vec<(Vec2, f64)>,
}

/// Where [`RangeRing::measure_listed`] takes the bodies its list gives: each body's disc seen
/// from a centred ring's centre, or the body itself.
pub struct Listed<'a> {
    /// Where the bodies go.
    into: Sink<'a>,
    /// The largest radius pushed so far (0 before any), length unit.
    max_radius: f64,
}

/// Where [`Listed::push`] puts a body.
enum Sink<'a> {
    /// Its disc seen from `origin` (a centred ring's centre).
    Discs { origin: Vec2, discs: &'a mut Vec<DiscFromOrigin> },
    /// The body itself, as `(centre, radius)` (a ring with mounts off the centre).
    Bodies(&'a mut Vec<(Vec2, f64)>),
}

impl<'a> Listed<'a> {
    /// Discs seen from `origin`, into `discs`.
    fn discs(origin: Vec2, discs: &'a mut Vec<DiscFromOrigin>) -> Listed<'a> {
        Listed { into: Sink::Discs { origin, discs }, max_radius: 0.0 }
    }

    /// The body of `radius` about `centre` (world frame, length unit), the next in the list.
    #[inline(always)]
    pub fn push(&mut self, centre: Vec2, radius: f64) {
        match &mut self.into {
            Sink::Discs { origin, discs } => discs.push(DiscFromOrigin::new(*origin, centre, radius)),
            Sink::Bodies(bodies) => bodies.push((centre, radius)),
        }
        // `f64::max` without its NaN handling (a NaN radius leaves the largest as it is either
        // way, and the largest starts at 0 and is never NaN): a compare where `max` took eight
        // instructions a body. Only a zero's sign could differ, which `hit_beyond`'s sum with a
        // distance at least 0 does not keep.
        if radius > self.max_radius {
            self.max_radius = radius;
        }
    }
}

/// Named sets of sensor parameters (`sensing.preset`). Every explicit `sensing.*` key
/// overrides the preset's value. Lengths are in metres for all but [`Preset::Ideal`], whose
/// lengths come from the scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Preset {
    /// Today's ideal sensing: the paper's three wall sensors of the leader, exact.
    #[default]
    Ideal,
    /// A Khepera's infrared proximity ring.
    Khepera,
    /// The Robotarium GRITSbot's time-of-flight distance sensors, with the Robotarium
    /// simulator's noise model.
    Robotarium,
    /// A planar laser scanner like an RPLIDAR A1.
    Lidar,
}

/// Body radius of the Khepera, metres: 58 mm diameter (the KiKS Khepera simulator,
/// T. Storm, `KIKS_ROBOT_DIAMETER = 58`).
pub const KHEPERA_RADIUS: f64 = 0.029;

/// Encoder resolution of the Khepera, metres per tick: 0.08 mm per pulse of the position
/// counters (K-Team, Khepera user manual).
pub const KHEPERA_TICK: f64 = 0.08e-3;

/// Encoder resolution of the Robotarium's GRITSbot, metres per tick: one wheel turn
/// (`2π · 0.016` m, `WHEEL_RADIUS`) per `28 · 100.37` counts (`ENCODER_COUNTS_PER_REVOLUTION`
/// times `MOTOR_GEAR_RATIO`), from the Robotarium Python simulator's `robotarium_abc.py`.
pub const ROBOTARIUM_TICK: f64 = TAU * 0.016 / (28.0 * 100.37);

impl Preset {
    /// The preset's range sensors.
    ///
    /// `wall_sign` is σ_w (+1: wall on the left) and `ideal_max_range` the ideal sensors'
    /// range (`leader.wall_sensor_range`); both are used by [`Preset::Ideal`] only.
    pub fn range(self, wall_sign: f64, ideal_max_range: f64) -> RangeSpec {
        match self {
            // Paper section 3.1 (sensors at π/4 and π/2 toward the wall) plus the front one
            // that the paper asks for on non-convex walls: DESIGN.md §4. At the centre, exact.
            Preset::Ideal => RangeSpec {
                mounts: [0.0, wall_sign * FRAC_PI_4, wall_sign * FRAC_PI_2].map(Mount::at_centre).to_vec(),
                params: RangeParams::ideal(ideal_max_range),
            },
            // The Khepera's infrared ring, simplified to six sensors at ±π/2, ±π/4, 0 and π on the
            // rim of its 58 mm body (the real ring has eight, at 90°, 45°, ±10°, −45°, −90° and
            // two at the back near ±180°: KiKS's `KIKS_PROXIMITY_DIRECTIONS`). Range about 5 cm
            // (KiKS: `KIKS_PROXIMITY_SENSORS_RANGE = 50` mm). Inverse-square response saturating
            // at 1 cm; reading noise σ = 1 % of full scale (≈ 10 counts of the 10-bit
            // 0…1023 reading), quantised to 1/1023. The cone: 30° sampled by 3 rays, as Enki's
            // `IRSensor` (±15°, 3 rays). These give a reading of 0.04 (≈ 41 counts) at 5 cm, the
            // detection threshold, and a distance error of σ/(2r) = 8 % of the distance at 4 cm.
            Preset::Khepera => RangeSpec {
                mounts: [FRAC_PI_2, FRAC_PI_4, 0.0, -FRAC_PI_4, -FRAC_PI_2, PI]
                    .map(|a| Mount::on_rim(a, KHEPERA_RADIUS))
                    .to_vec(),
                params: RangeParams {
                    min_range: 0.01,
                    max_range: 0.05,
                    aperture: PI / 6.0,
                    rays: 3,
                    resolution: 1.0 / 1023.0,
                    noise_abs: 0.01,
                    noise_rel: 0.0,
                    dropout: 0.0,
                    outlier: 0.0,
                    response: Response::KheperaIr,
                    detect_robots: true,
                },
            },
            // The Robotarium Python simulator (robotarium_abc.py and utilities/sensors.py):
            // seven VL53L4CD time-of-flight sensors at DISTANCE_SENSORS_ORIENTATION (x, y in
            // metres, heading), range 1.2 m, DISTANCE_SENSOR_ERROR = 0.03 ("3% error based on the
            // VL53L4CD datasheet": σ = 0.03 · distance), DISTANCE_SENSOR_DROPOUT_PROB = 0.035,
            // DISTANCE_SENSOR_OUTLIER_PROB = 0.014 (uniform in [0, range]); readings clipped to
            // [0, range]; one ray each; robots are seen as discs.
            Preset::Robotarium => RangeSpec {
                mounts: [
                    (-0.04, 0.04, PI),
                    (0.0, 0.06, FRAC_PI_2),
                    (0.04, 0.05, FRAC_PI_4),
                    (0.05, 0.0, 0.0),
                    (0.04, -0.05, -FRAC_PI_4),
                    (0.0, -0.06, -FRAC_PI_2),
                    (-0.04, -0.04, -PI),
                ]
                .map(|(x, y, angle)| Mount { angle, position: Vec2::new(x, y) })
                .to_vec(),
                params: RangeParams {
                    min_range: 0.0,
                    max_range: 1.2,
                    noise_rel: 0.03,
                    dropout: 0.035,
                    outlier: 0.014,
                    detect_robots: true,
                    ..RangeParams::ideal(1.2)
                },
            },
            // RPLIDAR A1M8 datasheet (Slamtec): range 0.15–12 m, 360 samples per scan (1°
            // angular resolution at 5.5 Hz), distance resolution < 0.5 mm; ~1 cm of Gaussian
            // range noise (a typical figure for such triangulation scanners). At the centre.
            Preset::Lidar => RangeSpec {
                mounts: (0..360).map(|k| Mount::at_centre(wrap_angle(f64::from(k).to_radians()))).collect(),
                params: RangeParams {
                    min_range: 0.15,
                    max_range: 12.0,
                    resolution: 0.0005,
                    noise_abs: 0.01,
                    detect_robots: true,
                    ..RangeParams::ideal(12.0)
                },
            },
        }
    }

    /// The preset's encoder resolution, length per tick (0: ideal).
    pub fn odometry_resolution(self) -> f64 {
        match self {
            Preset::Ideal | Preset::Lidar => 0.0,
            Preset::Khepera => KHEPERA_TICK,
            Preset::Robotarium => ROBOTARIUM_TICK,
        }
    }

    /// The name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Ideal => "ideal",
            Preset::Khepera => "khepera",
            Preset::Robotarium => "robotarium",
            Preset::Lidar => "lidar",
        }
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::wall::WallShape;

    /// A centred ideal ring at `mounts`, with `params` (`min_range` 0), measured at `pose` in
    /// `world`, reads for each mount the nearest of its rays' `RayWorld::cast_toward`, bit for
    /// bit, a ray's direction being its body-frame unit vector turned by `from_angle(φ)`
    /// (written out here: the ring's turn by `Rotation::apply` is what is checked).
    fn ring_reads_the_casts(
        world: &RayWorld<'_>,
        mounts: &[f64],
        params: RangeParams,
        pose: Pose,
    ) -> Result<(), TestCaseError> {
        let spec = RangeSpec { mounts: mounts.iter().copied().map(Mount::at_centre).collect(), params };
        let mut ring = RangeRing::new(&spec, 0, 1);
        ring.measure(world, pose);
        let h = Vec2::from_angle(pose.phi);
        let ray = |angle: f64| {
            let u = Vec2::from_angle(angle);
            let dir = Vec2::new(u.x * h.x - u.y * h.y, u.y * h.x + u.x * h.y);
            world.cast_toward(pose.position(), dir, params.max_range, params.detect_robots)
        };
        for (k, (&a, reading)) in mounts.iter().zip(ring.readings()).enumerate() {
            let cast = if params.rays <= 1 {
                ray(a)
            } else {
                let step = params.aperture / f64::from(params.rays - 1);
                (0..params.rays)
                    .filter_map(|j| ray(a + (-0.5 * params.aperture + step * f64::from(j))))
                    .min_by(f64::total_cmp)
            };
            prop_assert_eq!(reading.map(|r| r.range.to_bits()), cast.map(f64::to_bits), "mount {}", k);
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// A centred ideal ring's readings (its wall patch, its bodies seen once from the
        /// centre) are `RayWorld::cast_toward` along each mount's rays, bit for bit: one ray or
        /// cones of 2 to 5, with bodies around, on the origin, overlapping it, tangent to rays,
        /// the skipped one among them, and a wall through the scene.
        #[test]
        fn centred_ring_readings_are_ray_world_casts_bit_for_bit(
            raw in proptest::collection::vec((-8.0..8.0f64, -8.0..8.0f64, 0.05..2.0f64), 0..12),
            skip in proptest::option::of(0usize..12),
            skip_own in any::<bool>(),
            touching in 0usize..4,
            phi in -PI..PI,
            mounts in proptest::collection::vec(-PI..PI, 1..12),
            range in 0.5..12.0f64,
            with_wall in any::<bool>(),
            file in proptest::collection::vec((1.0..6.0f64, 0.05..2.5f64), 0..6),
            (rays, aperture) in prop_oneof![3 => Just((1u32, 0.0)), 1 => (2u32..6, 0.01..1.5f64)],
        ) {
            let mut bodies: Vec<(Vec2, f64)> = raw.iter().map(|&(x, y, r)| (Vec2::new(x, y), r)).collect();
            // The ring's own body, usually skipped (otherwise every ray starts inside it).
            let own = bodies.len();
            bodies.push((Vec2::ZERO, 0.5));
            let skip = if skip_own { Some(own) } else { skip };
            // A body whose rim passes through the origin or within rounding of it, and one
            // whose rim the first mount's ray grazes.
            let rim = [1.0, 1.0 - 1e-13, 1.0 + 1e-13, 0.75][touching];
            bodies.push((Vec2::new(1.0, 0.0), rim));
            let ray = |a: f64| Rotation::new(phi).apply(Vec2::from_angle(a));
            let axis = ray(mounts[0]);
            bodies.push((axis * 3.0 + Vec2::new(-axis.y, axis.x), 1.0));
            // A file of bodies along the second mount's ray, some farther yet hit nearer (larger).
            let along = ray(mounts[mounts.len() / 2]);
            bodies.extend(file.iter().map(|&(d, r)| (along * d, r)));
            let wall = Wall::new(&WallShape::Polyline {
                points: vec![Vec2::new(-9.0, -3.0), Vec2::new(2.0, 6.5), Vec2::new(9.0, -1.0), Vec2::new(0.0, -9.0)],
                closed: true,
            })
            .unwrap();
            let world = RayWorld { wall: with_wall.then_some(&wall), bodies: &bodies, skip };
            let params = RangeParams { detect_robots: true, aperture, rays, ..RangeParams::ideal(range) };
            ring_reads_the_casts(&world, &mounts, params, Pose::new(0.0, 0.0, phi))?;
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// A batched ring (centred, at most 8 single rays) reads, period after period, what
        /// each of its sensors reads alone from the same generator, bit for bit: exact sensors
        /// with a blind zone or not (whose returns the batch makes itself) and sensors with
        /// each parameter that is not exact.
        #[test]
        fn batched_ring_readings_are_each_sensors_own(
            raw in proptest::collection::vec((-8.0..8.0f64, -8.0..8.0f64, 0.05..2.0f64), 0..10),
            phi in -PI..PI,
            mounts in proptest::collection::vec(-PI..PI, 1..=8),
            range in 0.5..12.0f64,
            min_range in prop_oneof![Just(0.0), 0.0..3.0f64],
            variant in 0usize..6,
            with_wall in any::<bool>(),
        ) {
            let bodies: Vec<(Vec2, f64)> = raw.iter().map(|&(x, y, r)| (Vec2::new(x, y), r)).collect();
            let wall = Wall::new(&WallShape::Polyline {
                points: vec![Vec2::new(-9.0, -3.0), Vec2::new(2.0, 6.5), Vec2::new(9.0, -1.0), Vec2::new(0.0, -9.0)],
                closed: true,
            })
            .unwrap();
            let world = RayWorld { wall: with_wall.then_some(&wall), bodies: &bodies, skip: None };
            let ideal = RangeParams { detect_robots: true, min_range: min_range.min(range), ..RangeParams::ideal(range) };
            let params = [
                ideal,
                RangeParams { resolution: 0.01, ..ideal },
                RangeParams { noise_abs: 0.1, ..ideal },
                RangeParams { dropout: 0.5, ..ideal },
                RangeParams { outlier: 0.5, ..ideal },
                RangeParams { response: Response::KheperaIr, ..ideal },
            ][variant];
            let spec = RangeSpec { mounts: mounts.iter().copied().map(Mount::at_centre).collect(), params };
            let mut ring = RangeRing::new(&spec, 3, 2);
            prop_assert!(ring.batch.is_some());
            let mut rngs: Vec<crate::rng::Rng> = (0..mounts.len()).map(|k| stream(3, 2, Device::Range(k as u16))).collect();
            for period in 0..3 {
                let pose = Pose::new(0.3 * f64::from(period), -0.2 * f64::from(period), phi + f64::from(period));
                let readings = ring.measure(&world, pose).to_vec();
                for (k, (sensor, rng)) in ring.sensors().iter().zip(&mut rngs).enumerate() {
                    let alone = sensor.measure(&world, pose, rng);
                    let bits = |r: Option<WallReturn>| r.map(|r| (r.mount_angle.to_bits(), r.range.to_bits()));
                    prop_assert_eq!(bits(readings[k]), bits(alone), "period {}, mount {}", period, k);
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(1024))]

        /// A centred ring of single rays among bodies alone, its discs pruned by
        /// `DiscFromOrigin::wide_of` and `hit_beyond`, reads each mount's
        /// `RayWorld::cast_toward` bit for bit: headings and mount angles beyond a turn, bodies
        /// whose rims the rays graze to within ulps on either side, and files of up to 14 bodies
        /// along a ray, farther ones hit nearer.
        #[test]
        fn bodies_only_ring_readings_are_casts_bit_for_bit(
            raw in proptest::collection::vec((-8.0..8.0f64, -8.0..8.0f64, 0.05..2.0f64), 0..10),
            phi in prop_oneof![-4.0..4.0f64, Just(4.0), Just(-4.0), Just(4.5), Just(-PI), Just(PI)],
            mounts in proptest::collection::vec(prop_oneof![-8.0..8.0f64, Just(8.0), Just(-8.5), Just(0.0)], 1..10),
            grazes in proptest::collection::vec(
                (0usize..10, 0.5..9.0f64, 0.01..2.0f64, prop_oneof![Just(-1.0), Just(1.0)], -64i64..64,
                 prop_oneof![Just(0.0), Just(1e-16), Just(1e-14), Just(1e-12), Just(1e-9)]),
                0..6,
            ),
            file in proptest::collection::vec((0.5..11.0f64, 0.05..3.0f64), 0..14),
            range in 0.5..12.0f64,
            detect_robots in prop_oneof![4 => Just(true), 1 => Just(false)],
        ) {
            let mut bodies: Vec<(Vec2, f64)> = raw.iter().map(|&(x, y, r)| (Vec2::new(x, y), r)).collect();
            let own = bodies.len();
            bodies.push((Vec2::ZERO, 0.5));
            let ray = |a: f64| Rotation::new(phi).apply(Vec2::from_angle(a));
            for &(k, distance, radius, side, nudge, scale) in &grazes {
                let axis = ray(mounts[k % mounts.len()]);
                let offset = radius * (1.0 + scale * nudge as f64);
                bodies.push((axis * distance + Vec2::new(-axis.y, axis.x) * (side * offset), radius));
            }
            let along = ray(mounts[0]);
            bodies.extend(file.iter().map(|&(d, r)| (along * d, r)));
            let world = RayWorld { wall: None, bodies: &bodies, skip: Some(own) };
            let params = RangeParams { detect_robots, ..RangeParams::ideal(range) };
            ring_reads_the_casts(&world, &mounts, params, Pose::new(0.0, 0.0, phi))?;
        }

        /// A ring given its bodies one by one (`measure_listed`) reads what each of its sensors
        /// reads on its own among them as a world (`RangeFinder::measure`, which no ring's
        /// batch takes part in), bit for bit: centred or on the rim, one ray or cones, with a
        /// wall or without, seeing robots or not.
        #[test]
        fn listed_bodies_read_as_a_world(
            raw in proptest::collection::vec((-8.0..8.0f64, -8.0..8.0f64, 0.05..2.0f64), 0..12),
            centre in (-2.0..2.0f64, -2.0..2.0f64),
            phi in -PI..PI,
            mounts in proptest::collection::vec(-PI..PI, 1..11),
            rim in prop_oneof![Just(0.0), 0.1..0.5f64],
            (rays, aperture) in prop_oneof![3 => Just((1u32, 0.0)), 1 => (2u32..5, 0.01..1.0f64)],
            range in 0.5..12.0f64,
            with_wall in any::<bool>(),
            detect_robots in prop_oneof![4 => Just(true), 1 => Just(false)],
        ) {
            let bodies: Vec<(Vec2, f64)> = raw.iter().map(|&(x, y, r)| (Vec2::new(x, y), r)).collect();
            let wall = Wall::new(&WallShape::Polyline {
                points: vec![Vec2::new(-9.0, -3.0), Vec2::new(2.0, 6.5), Vec2::new(9.0, -1.0), Vec2::new(0.0, -9.0)],
                closed: true,
            })
            .unwrap();
            let wall = with_wall.then_some(&wall);
            let spec = RangeSpec {
                mounts: mounts.iter().map(|&a| if rim > 0.0 { Mount::on_rim(a, rim) } else { Mount::at_centre(a) }).collect(),
                params: RangeParams { detect_robots, rays, aperture, ..RangeParams::ideal(range) },
            };
            let pose = Pose::new(centre.0, centre.1, phi);
            let mut ring = RangeRing::new(&spec, 3, 2);
            let mut listed = ring.clone();
            let world = RayWorld { wall, bodies: &bodies, skip: None };
            let expected: Vec<_> =
                ring.sensors.iter().zip(&mut ring.rngs).map(|(sensor, rng)| sensor.measure(&world, pose, rng)).collect();
            let got = listed.measure_listed(&mut RingScratch::default(), wall, pose, |list| {
                for &(c, r) in &bodies {
                    list.push(c, r);
                }
            });
            let bits = |r: &[Option<WallReturn>]| -> Vec<Option<(u64, u64)>> {
                r.iter().map(|w| w.map(|w| (w.mount_angle.to_bits(), w.range.to_bits()))).collect()
            };
            prop_assert_eq!(bits(got), bits(&expected));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4096))]

        /// `DiscFromOrigin::wide_of` decides only misses `surely_missed_along` decides too, on
        /// rays tangent to the disc to within a few ulps, on either side, from near the rim to
        /// far away, where its bound is tightest: directions of `Vec2::from_angle` and, as a
        /// sensor's, turned by a heading (`Rotation::apply`).
        #[test]
        fn wide_of_implies_surely_missed(
            centre in (-50.0..50.0f64, -50.0..50.0f64),
            radius in prop_oneof![1e-6..1e-3f64, 0.01..3.0f64],
            distance in prop_oneof![1.0..1.000_02f64, 1.000_02..1.01f64, 1.01..1e4f64],
            bearing in -PI..PI,
            side in prop_oneof![Just(-1.0), Just(1.0)],
            nudge in -64i64..64,
            scale in prop_oneof![Just(0.0), Just(1e-15), Just(1e-12), Just(1e-9)],
            heading in proptest::option::of(-7.0..7.0f64),
        ) {
            let centre = Vec2::new(centre.0, centre.1);
            let origin = centre + Vec2::from_angle(bearing) * (radius * distance);
            let disc = DiscFromOrigin::new(origin, centre, radius);
            // The tangent's direction from the origin, turned by `nudge` steps of `scale`.
            let to_centre = centre - origin;
            let half = libm::asin((radius / to_centre.norm()).min(1.0));
            let angle = libm::atan2(to_centre.y, to_centre.x) + side * half + scale * nudge as f64;
            let dir = match heading {
                None => Vec2::from_angle(angle),
                Some(phi) => Rotation::new(phi).apply(Vec2::from_angle(angle - phi)),
            };
            if disc.wide_of(dir) {
                prop_assert!(disc.surely_missed_along(dir));
                prop_assert_eq!(disc.cast(dir), None);
                prop_assert_eq!(ray_disc(origin, dir, centre, radius), None);
            }
        }

        /// `rays_not_wide` is `wide_of` ray by ray, lanes of a NaN or a zero direction and
        /// discs seen from inside (no bound) among them, and only for the rays in use.
        #[test]
        fn rays_not_wide_is_wide_of_ray_by_ray(
            centre in (-20.0..20.0f64, -20.0..20.0f64),
            radius in 0.01..3.0f64,
            angles in proptest::collection::vec(prop_oneof![8 => -PI..PI, 1 => Just(f64::NAN)], BATCH),
            valid in 0u32..(1 << BATCH),
            phi in -PI..PI,
        ) {
            let disc = DiscFromOrigin::new(Vec2::ZERO, Vec2::new(centre.0, centre.1), radius);
            let mut rays = Rays { xs: [0.0; BATCH], ys: [0.0; BATCH], valid };
            for (k, &a) in angles.iter().enumerate().skip(1) {
                let dir = Rotation::new(phi).apply(Vec2::from_angle(a));
                (rays.xs[k], rays.ys[k]) = (dir.x, dir.y);
            }
            let by_wide_of = (0..BATCH)
                .filter(|&k| valid & (1 << k) != 0 && !disc.wide_of(Vec2::new(rays.xs[k], rays.ys[k])))
                .fold(0, |m, k| m | (1 << k));
            prop_assert_eq!(disc.rays_not_wide(&rays), by_wide_of);
            prop_assert_eq!(disc.rays_not_wide_one_by_one(&rays), by_wide_of);
        }
    }

    /// [`RangeRing::estimate_relative`] as it was written before its loop: the readings
    /// filtered to the half ring, the first shortest by `min_by`, the neighbours by rank.
    fn estimate_relative_by_filter(
        ring: &RangeRing,
        expected_bearing: f64,
        target_radius: f64,
    ) -> Option<RelativeMeasurement> {
        let (best, shortest) = ring
            .readings
            .iter()
            .enumerate()
            .filter_map(|(k, r)| r.map(|r| (k, r)))
            .filter(|(_, r)| wrap_angle(r.mount_angle - expected_bearing).abs() <= FRAC_PI_2)
            .min_by(|a, b| a.1.range.total_cmp(&b.1.range))?;
        let n = ring.sensors.len();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| {
            wrap_angle(ring.sensors[a].mount.angle).total_cmp(&wrap_angle(ring.sensors[b].mount.angle))
        });
        let rank = order.iter().position(|&k| k == best).unwrap();
        let mut neighbours = [best; 3];
        if n >= 2 {
            neighbours[1] = order[(rank + n - 1) % n];
            neighbours[2] = order[(rank + 1) % n];
        }
        let (mut sx, mut sy) = (0.0, 0.0);
        for (i, &k) in neighbours.iter().enumerate() {
            if neighbours[..i].contains(&k) {
                continue;
            }
            if let Some(r) = ring.readings[k] {
                let (cos, sin) =
                    (libm::cos(ring.sensors[k].mount.angle), libm::sin(ring.sensors[k].mount.angle));
                let w = 1.0 / r.range.max(1e-12).powi(2);
                sx += w * cos;
                sy += w * sin;
            }
        }
        Some(RelativeMeasurement {
            range: shortest.range + target_radius,
            bearing: wrap_angle(libm::atan2(sy, sx)),
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2048))]

        /// The half ring's loop and the neighbours found at construction give what the
        /// filter, `min_by` and the ranks gave, bit for bit: rings of 1 to 9 mounts (some
        /// repeated, some a turn apart), readings missing, tied (±0 among them) or not.
        #[test]
        fn estimate_relative_is_the_filtered_minimum(
            mounts in proptest::collection::vec(
                prop_oneof![-7.0..7.0f64, Just(0.0), Just(FRAC_PI_2), Just(-FRAC_PI_2), Just(PI), Just(TAU)],
                1..10,
            ),
            ranges in proptest::collection::vec(
                proptest::option::of(prop_oneof![0.0..5.0f64, Just(0.0), Just(-0.0), Just(1.5), Just(1e-13)]),
                10,
            ),
            expected in prop_oneof![-7.0..7.0f64, Just(FRAC_PI_2), Just(-FRAC_PI_2)],
            target_radius in 0.0..1.0f64,
        ) {
            let spec = RangeSpec {
                mounts: mounts.iter().copied().map(Mount::at_centre).collect(),
                params: RangeParams::ideal(5.0),
            };
            let mut ring = RangeRing::new(&spec, 0, 1);
            for (k, reading) in ring.readings.iter_mut().enumerate() {
                *reading = ranges[k].map(|range| WallReturn { mount_angle: mounts[k], range });
            }
            let (fast, slow) =
                (ring.estimate_relative(expected, target_radius), estimate_relative_by_filter(&ring, expected, target_radius));
            let bits = |m: Option<RelativeMeasurement>| m.map(|m| (m.range.to_bits(), m.bearing.to_bits()));
            prop_assert_eq!(bits(fast), bits(slow));
        }
    }

    /// `reading_of` is `reading` bit for bit, the generator left as `reading` leaves it: for
    /// exact sensors (a blind zone or not) on distances in and out of range, ±0, the range's
    /// ends and non-finite ones, and for sensors with each parameter that is not exact.
    #[test]
    fn reading_of_is_reading() {
        let ideal = RangeParams::ideal(4.0);
        let variants = [
            ideal,
            RangeParams { min_range: 0.5, ..ideal },
            RangeParams { resolution: -0.0, ..ideal },
            RangeParams { resolution: 0.01, ..ideal },
            RangeParams { noise_abs: 0.1, ..ideal },
            RangeParams { noise_rel: 0.1, ..ideal },
            RangeParams { dropout: 0.5, ..ideal },
            RangeParams { outlier: 0.5, ..ideal },
            RangeParams { min_range: 0.5, response: Response::KheperaIr, ..ideal },
        ];
        let distances =
            [0.0, -0.0, 0.25, 0.5, 0.5 - 1e-16, 1.0, 4.0, 4.0 + 1e-15, 7.0, f64::INFINITY, f64::NAN, -1.0];
        for (v, params) in variants.into_iter().enumerate() {
            let sensor = RangeFinder::new(Mount::at_centre(0.0), params);
            assert_eq!(sensor.exact, v < 3, "variant {v}");
            for t in distances {
                let (mut a, mut b) = (stream(3, 2, Device::Range(0)), stream(3, 2, Device::Range(0)));
                let (fast, slow) = (sensor.reading_of(t, &mut a), sensor.reading(t, &mut b));
                assert_eq!(fast.map(f64::to_bits), slow.map(f64::to_bits), "variant {v}, t = {t}");
                assert_eq!(a, b, "variant {v}, t = {t}");
            }
        }
    }

    #[test]
    fn quantise_and_ir_reading() {
        assert_eq!(quantise(0.123, 0.0), 0.123);
        assert!((quantise(0.123, 0.01) - 0.12).abs() < 1e-15);
        assert!((quantise(0.125_000_1, 0.01) - 0.13).abs() < 1e-15);
        assert_eq!(ir_reading(0.005, 0.01), 1.0);
        assert_eq!(ir_reading(0.0, 0.01), 1.0);
        assert!((ir_reading(0.02, 0.01) - 0.25).abs() < 1e-15);
    }

    /// `ray_disc`'s closed form as written before any test was moved ahead of it: the
    /// reference for the proptest below.
    fn ray_disc_closed_form(origin: Vec2, dir: Vec2, centre: Vec2, radius: f64) -> Option<f64> {
        let w = origin - centre;
        let n = w.norm();
        let c = (n - radius) * (n + radius);
        if c <= 0.0 {
            return Some(0.0);
        }
        let b = w.dot(dir);
        if b >= 0.0 {
            return None;
        }
        let h = w - dir * b;
        let disc = radius * radius - h.dot(h);
        if disc < 0.0 {
            return None;
        }
        Some(c / (-b + libm::sqrt(disc)))
    }

    proptest! {
        /// `ray_disc` (its first test, and what that test computed reused by the rest) gives
        /// the closed form's bits: origins inside, on the rim, just outside and far, radii
        /// from subnormal to large, rays in every direction, through the centre and tangent.
        #[test]
        fn ray_disc_is_the_closed_form_bit_for_bit(
            centre in (-50.0f64..50.0, -50.0f64..50.0),
            radius in proptest::sample::select(vec![0.0, 1e-310, 1e-160, 1e-3, 0.09, 1.0, 7.5, 1e6]),
            distance in proptest::sample::select(vec![0.0, 0.5, 1.0 - 1e-13, 1.0, 1.0 + 1e-13, 1.0 + 1e-9, 1.5, 3.0, 1e3]),
            side in -PI..PI,
            heading in -PI..PI,
            aim in proptest::sample::select(vec![None, Some(0.0), Some(1.0), Some(-1.0)]),
        ) {
            let centre = Vec2::new(centre.0, centre.1);
            let origin = centre + Vec2::from_angle(side) * (distance * radius);
            // At random, or at the centre, or along a tangent on either side.
            let dir = match aim {
                None => Vec2::from_angle(heading),
                Some(s) => {
                    let to = centre - origin;
                    let ahead = if to.norm() > 0.0 { to * (1.0 / to.norm()) } else { Vec2::new(1.0, 0.0) };
                    let tangent = Vec2::new(-ahead.y, ahead.x) * s;
                    let d = ahead + tangent * (radius / (to.norm() + radius).max(f64::MIN_POSITIVE));
                    d * (1.0 / d.norm())
                }
            };
            prop_assert_eq!(
                ray_disc(origin, dir, centre, radius).map(f64::to_bits),
                ray_disc_closed_form(origin, dir, centre, radius).map(f64::to_bits)
            );
        }
    }

    #[test]
    fn ray_disc_edge_cases() {
        let x = Vec2::new(1.0, 0.0);
        // Tangent: grazes at the closest approach.
        let t = ray_disc(Vec2::ZERO, x, Vec2::new(2.0, 1.0), 1.0).unwrap();
        assert!((t - 2.0).abs() < 1e-7, "{t}");
        // On the rim, heading out: inside counts as 0 (c <= 0).
        assert_eq!(ray_disc(Vec2::new(1.0, 0.0), x, Vec2::ZERO, 1.0), Some(0.0));
        // Far away, heading at it: no cancellation.
        let t = ray_disc(Vec2::new(-1e8, 0.0), x, Vec2::ZERO, 1e-3).unwrap();
        assert!((t - (1e8 - 1e-3)).abs() <= 2e-8, "{t}");
        // Off-axis far away: the chord half-length √(r² − h²) survives.
        let t = ray_disc(Vec2::new(-1e6, 0.0), x, Vec2::new(0.0, 0.6e-3), 1e-3).unwrap();
        assert!((t - (1e6 - 0.8e-3)).abs() <= 2e-10, "{t}");
    }

    #[test]
    fn ring_neighbours_follow_the_mount_angles_not_the_list_order() {
        // Mounts listed out of order; a body in front seen by the 0 and +20° sensors (rays
        // only), so the bearing is their 1/r²-weighted mean, between 0 and 20°.
        let spec = RangeSpec {
            mounts: [0.35, -1.0, 0.0, 3.0].map(Mount::at_centre).to_vec(),
            params: RangeParams { detect_robots: true, ..RangeParams::ideal(10.0) },
        };
        let mut ring = RangeRing::new(&spec, 0, 1);
        let bodies = [(Vec2::new(2.0, 0.35), 0.5)];
        ring.measure(&RayWorld { wall: None, bodies: &bodies, skip: None }, Pose::default());
        assert!(ring.readings()[0].is_some() && ring.readings()[2].is_some());
        assert!(ring.readings()[1].is_none() && ring.readings()[3].is_none());
        let m = ring.estimate_relative(0.0, 0.5).unwrap();
        assert!(m.bearing > 0.0 && m.bearing < 0.35, "{}", m.bearing);
        assert_eq!(m.range, ring.readings()[0].unwrap().range.min(ring.readings()[2].unwrap().range) + 0.5);
        // Nothing in the half ring behind.
        assert_eq!(ring.estimate_relative(PI, 0.5), None);
    }
}
