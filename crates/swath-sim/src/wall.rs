//! Walls: the curves the leader servos along, and the geometric queries the sensors and the
//! metrics need (ray casting, closest point, inside test).
//!
//! A scenario describes a wall by a [`WallShape`]; [`Wall::new`] validates it and builds the
//! query structure. Walls are **curves, not solids**: a ray cast from inside a closed wall hits
//! it from inside, exactly as from outside.
//!
//! - **Circle**: ray casts and closest points in closed form; [`Wall::tolerance`] 0.
//! - **Ellipse**: ray casts in closed form (affine map to the unit circle), closest points by
//!   Eberly's method (its root by bracketed Newton), exact to rounding; tolerance 0.
//! - **Polyline**: a parry [`Polyline`] whose BVH makes both queries `O(log n)`; tolerance 0.
//! - **Sine**: a parry polyline sampled so that chords stay within [`SINE_TOLERANCE`] of the
//!   curve (ray casts use it as is; closest points are refined on the true curve); the
//!   tolerance is the sampling's actual sagitta.
//!
//! [`Polyline`]: parry2d_f64::shape::Polyline
//!
//! All lengths are in the scenario's length unit, all angles in radians counter-clockwise from
//! the world +x axis.

mod chain;
mod conic;
mod sine;

use core::f64::consts::TAU;

use swath_core::math::Vec2;

use chain::{Chain, EndsBox, KeptNear, NearList};
use conic::{Conic, ConicFrom, RootTrack};
use sine::SineWall;

/// Where a robot's last closest-point search on the wall ended, to start the next one from
/// ([`Wall::distance_from`]): for a query point that moves a little between queries (a
/// robot's, once a period) an ellipse's Newton search takes about a third of the evaluations, and a
/// polyline's tree search visits fewer boxes. Any hint gives the closest point of an ellipse
/// to within rounding and of a polyline bit for bit; a hint kept for one query sequence gives
/// the same bits on every run of it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NearestHint {
    /// An ellipse's: the roots `u` of its searches (`conic::root_and_evaluations`).
    root: RootTrack,
    /// A polyline's: the index of the last closest segment.
    segment: Option<u32>,
}

/// Largest magnitude allowed for any coordinate or length of a wall, in length units.
///
/// Beyond it double precision cannot resolve the sine sampling tolerance, and squares of
/// lengths would come close to overflowing; no scenario needs more.
pub const MAX_LENGTH: f64 = 1e9;

/// Smallest radius or semi-axis allowed, in length units. With [`MAX_LENGTH`] it bounds the
/// axis ratio of an ellipse to 10¹⁸, so that every intermediate stays finite.
pub const MIN_LENGTH: f64 = 1e-9;

/// Largest sine frequency allowed, in radians per length unit.
pub const MAX_FREQUENCY: f64 = 1e9;

/// Largest perpendicular distance, in length units, between a sine wall and the polyline its
/// ray casts use: the chord's sagitta `|amplitude|·frequency²·h²/8` for an x step `h`.
pub const SINE_TOLERANCE: f64 = 1e-6;

/// Most segments a sine wall may be sampled with (about 100 MB of geometry and BVH).
/// A sine wall whose [`SINE_TOLERANCE`] would need more is refused with
/// [`WallError::SamplingTooFine`].
pub const MAX_SINE_SEGMENTS: usize = 1_000_000;

/// Most points a polyline wall may have (parry indexes vertices with `u32`).
pub const MAX_POLYLINE_POINTS: usize = u32::MAX as usize;

/// Relative size, against the largest coordinate magnitude of the wall, of the band in which a
/// ray origin counts as lying on the wall (so that [`Wall::cast_ray`] returns `Some(0.0)`), and
/// inside which a point is not strictly inside ([`Wall::contains`]).
pub const ON_WALL_RELATIVE: f64 = 1e-12;

/// Shape of a wall, as a scenario describes it. All lengths in the scenario's length unit.
#[derive(Debug, Clone, PartialEq)]
pub enum WallShape {
    /// x = cx + a cos t, y = cy + b sin t (axes aligned with the world axes).
    Ellipse {
        /// Centre `(cx, cy)`, length units.
        center: Vec2,
        /// Semi-axes `(a, b)` along world x and y, length units, both > 0.
        semi_axes: Vec2,
    },
    /// y = offset + amplitude * sin(frequency * x) for x in x_range.0 ..= x_range.1 (open curve).
    Sine {
        /// Mean height, length units.
        offset: f64,
        /// Amplitude, length units (may be 0 or negative).
        amplitude: f64,
        /// Angular frequency, radians per length unit, ≥ 0.
        frequency: f64,
        /// First and last x of the curve, length units; `x_range.1 > x_range.0`.
        x_range: (f64, f64),
    },
    /// Straight segments through points; closed joins last to first.
    Polyline {
        /// Vertices, length units, in order along the wall.
        points: Vec<Vec2>,
        /// Whether a segment joins the last point back to the first (do not repeat the first
        /// point at the end: that closing segment would have zero length).
        closed: bool,
    },
    /// A circle.
    Circle {
        /// Centre, length units.
        center: Vec2,
        /// Radius, length units, > 0.
        radius: f64,
    },
    /// Several walls at once (a wall with a gap, a room with a pillar): every query answers for
    /// the nearest part. Parts may not themselves be composite.
    Composite {
        /// The parts, at least one.
        parts: Vec<WallShape>,
    },
}

/// Why a [`WallShape`] was refused. Field names are the scenario's dotted keys.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum WallError {
    /// A number outside its allowed range (or not finite).
    #[error("{field} = {value}: {allowed}")]
    OutOfRange {
        /// Dotted scenario key, e.g. `"wall.radius"`.
        field: &'static str,
        /// The offending value (for a vector field, the offending component).
        value: f64,
        /// What is allowed, e.g. `"must be > 0 and finite"`.
        allowed: &'static str,
    },
    /// A polyline with too few points.
    #[error("{field}: {count} points, at least {min} needed")]
    TooFewPoints {
        /// Dotted scenario key (`"wall.points"`).
        field: &'static str,
        /// Number of points given.
        count: usize,
        /// Fewest points allowed (2 open, 3 closed).
        min: usize,
    },
    /// A polyline with more points than parry can index.
    #[error("{field}: {count} points, at most {max} allowed")]
    TooManyPoints {
        /// Dotted scenario key (`"wall.points"`).
        field: &'static str,
        /// Number of points given.
        count: usize,
        /// Most points allowed ([`MAX_POLYLINE_POINTS`]).
        max: usize,
    },
    /// A polyline point that is not finite or is beyond [`MAX_LENGTH`].
    #[error("{field}[{index}] = ({x}, {y}): {allowed}")]
    InvalidPoint {
        /// Dotted scenario key (`"wall.points"`).
        field: &'static str,
        /// Index of the point, from 0.
        index: usize,
        /// x of the point, length units.
        x: f64,
        /// y of the point, length units.
        y: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// Two consecutive polyline points are equal, so the segment between them has no direction.
    #[error("{field}: the segment from point {from} to point {to} has zero length")]
    DegenerateSegment {
        /// Dotted scenario key (`"wall.points"`).
        field: &'static str,
        /// Index of the segment's first point.
        from: usize,
        /// Index of the segment's second point (0 for the closing segment).
        to: usize,
    },
    /// A range whose end is not after its start.
    #[error("{field} = ({start}, {end}): the end must be greater than the start")]
    EmptyRange {
        /// Dotted scenario key (`"wall.x_range"`).
        field: &'static str,
        /// Start of the range, length units.
        start: f64,
        /// End of the range, length units.
        end: f64,
    },
    /// A composite wall without parts, or with a composite part.
    #[error("{field}: {problem}")]
    BadComposite {
        /// Dotted scenario key (`"wall.parts"`).
        field: &'static str,
        /// What is wrong.
        problem: &'static str,
    },
    /// A part of a composite wall was refused.
    #[error("wall.parts[{index}]: {source}")]
    InPart {
        /// Index of the part, from 0.
        index: usize,
        /// Why it was refused (its keys are named as for a single wall).
        source: Box<WallError>,
    },
    /// A sine wall that cannot be sampled within [`SINE_TOLERANCE`] with at most
    /// [`MAX_SINE_SEGMENTS`] segments.
    #[error(
        "{field}: sampling the sine within {tolerance} needs {segments} segments, more than \
         {max}; shorten wall.x_range or lower |wall.amplitude|·wall.frequency²"
    )]
    SamplingTooFine {
        /// Dotted scenario key (`"wall"`: the limit involves several fields).
        field: &'static str,
        /// Segments needed (may be very large).
        segments: f64,
        /// Most segments allowed.
        max: usize,
        /// The sampling tolerance, length units.
        tolerance: f64,
    },
}

/// A validated wall with its query structure.
#[derive(Debug, Clone)]
pub struct Wall {
    shape: WallShape,
    geometry: Geometry,
    /// A circle enclosing the wall: centre (length units) …
    bound_center: Vec2,
    /// … and radius (length units).
    bound_radius: f64,
}

/// Reusable storage for [`Wall::near`]: keep one per moving point (a robot's ring), so that
/// the segments found near it serve its next queries too.
#[derive(Debug, Clone, Default)]
pub struct NearScratch {
    /// The segments found near an earlier query's centre (`Chain::segments_near_kept`).
    kept: KeptNear,
    /// Those of this query, re-centred on it.
    near: NearList,
}

/// A wall seen from one point: [`Wall::near`].
#[derive(Debug, Clone, Copy)]
pub struct NearWall<'a> {
    wall: &'a Wall,
    patch: Option<Patch<'a>>,
    /// An ellipse seen from the point (a finite one, not [`beyond_far`] of it).
    conic: Option<ConicFrom<'a>>,
}

/// A polyline's segments near a point, for rays from it.
#[derive(Debug, Clone, Copy)]
struct Patch<'a> {
    chain: &'a Chain,
    /// The rays' common origin, world frame, length units.
    centre: Vec2,
    /// The longest ray the segments cover, length units.
    max_range: f64,
    /// Every segment whose BVH box a ray from `centre` of at most `max_range` can visit, and
    /// maybe more, with their side margin.
    near: &'a NearList,
}

impl<'a> From<&'a Wall> for NearWall<'a> {
    /// The whole wall: every ray takes [`Wall::cast_ray_toward`].
    fn from(wall: &'a Wall) -> NearWall<'a> {
        NearWall { wall, patch: None, conic: None }
    }
}

impl NearWall<'_> {
    /// Exactly [`Wall::cast_ray_toward`]`(origin, dir, max_range)`, bit for bit, faster for a
    /// ray from the point the wall was seen from with at most its range (others take the full
    /// cast). Each ray is tested against the nearby segments only, with the segment test of
    /// the full cast; where the answer would depend on parry's traversal order (the nearest hit
    /// outside its own box, by rounding), it takes the full cast (`Chain::cast_ray_among` says
    /// why this is exact).
    ///
    /// An ellipse seen from the point takes its rays from there without the origin's part of
    /// the cast (`Conic::seen_from`): where the origin has the point's bits, the full cast
    /// would find it finite and not far (as `near` did), and go on to `Conic::cast_ray`, which
    /// is `seen_from(origin).cast_ray(dir, max_range)`.
    ///
    /// A ray of a polyline's patch from the patch's centre (equal to it: a zero's sign aside)
    /// goes to the patch's segments (`Chain::cast_ray_among`), where that decides; else, and
    /// for any other ray, [`Wall::cast_ray_toward`] casts it. `near` made the patch only for a
    /// finite centre not `beyond_far` of the wall, so such an origin passes the cast's checks
    /// and its far test (the same subtraction up to a zero's sign), which are skipped; the
    /// direction and range are checked here. Inlined: a ring's loop calls it once per ray.
    #[inline(always)]
    pub fn cast_ray_toward(&self, origin: Vec2, dir: Vec2, max_range: f64) -> Option<f64> {
        if let Some(conic) = &self.conic
            && origin.same_bits(conic.origin())
            && castable(dir, max_range)
        {
            return conic.cast_ray(dir, max_range);
        }
        match &self.patch {
            Some(p) if origin == p.centre => {
                self.cast_in_patch(p, &p.near.ends_box(), origin, dir, max_range)
            }
            _ => self.wall.cast_ray_toward(origin, dir, max_range),
        }
    }

    /// [`NearWall::cast_ray_toward`] of a ray from `origin`, the centre of the patch `p` (equal
    /// to it, a zero's sign aside), whose box of ends is `ends`: through the patch's segments
    /// where they decide, else the full cast.
    #[inline(always)]
    fn cast_in_patch(
        &self,
        p: &Patch<'_>,
        ends: &EndsBox,
        origin: Vec2,
        dir: Vec2,
        max_range: f64,
    ) -> Option<f64> {
        if castable(dir, max_range) && max_range <= p.max_range {
            // The patch's segments all off the ray: no hit ([`EndsBox::surely_missed`]).
            if ends.surely_missed(dir) {
                return None;
            }
            if let Some(answer) = p.chain.cast_ray_among(p.near, origin, dir, max_range) {
                return answer;
            }
        }
        self.wall.cast_ray_toward(origin, dir, max_range)
    }

    /// [`NearWall::cast_ray_toward`] of each ray `k < N` whose bit is set in `valid`, along
    /// `(xs[k], ys[k])` within `max_range[k]`, from `origin`: entry `k`, the same bits (`None`
    /// for the others). From a polyline patch's centre, what `cast_ray_toward` asks of each ray
    /// is asked once for all (the patch, its centre); a ring's rays are cast so.
    #[inline(always)]
    pub fn cast_rays_toward<const N: usize>(
        &self,
        origin: Vec2,
        xs: &[f64; N],
        ys: &[f64; N],
        max_range: &[f64; N],
        valid: u32,
    ) -> [Option<f64>; N] {
        let mut out = [None; N];
        let rays = set_bits::<N>(valid);
        // `cast_ray_toward` tries the ellipse first: where there is one, ray by ray.
        let Some(p) = self.patch.filter(|p| self.conic.is_none() && origin == p.centre) else {
            for k in rays {
                out[k] = self.cast_ray_toward(origin, Vec2::new(xs[k], ys[k]), max_range[k]);
            }
            return out;
        };
        let ends = p.near.ends_box();
        for k in rays {
            out[k] = self.cast_in_patch(&p, &ends, origin, Vec2::new(xs[k], ys[k]), max_range[k]);
        }
        out
    }

    /// The wall.
    pub fn wall(&self) -> &Wall {
        self.wall
    }
}

/// The indices of the set bits of `mask` below `N` (at most 32), in increasing order.
#[inline(always)]
pub(crate) fn set_bits<const N: usize>(mask: u32) -> impl Iterator<Item = usize> {
    const { assert!(N <= 32, "a mask of u32 holds at most 32 rays") };
    let mut mask = if N >= 32 { mask } else { mask & ((1 << N) - 1) };
    core::iter::from_fn(move || {
        (mask != 0).then(|| {
            let k = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            k
        })
    })
}

/// Whether a ray along `dir` within `max_range` can be cast: a finite direction and a range
/// that is neither NaN nor negative (else every cast answers `None`).
#[inline(always)]
fn castable(dir: Vec2, max_range: f64) -> bool {
    dir.is_finite() && !(max_range.is_nan() || max_range < 0.0)
}

/// Distance, length units, beyond which a query point is so far from any valid wall
/// (1e6 × [`MAX_LENGTH`]) that it is first moved closer, so that no intermediate overflows.
const FAR: f64 = 1e15;

/// `v.norm() > FAR`, without the norm where the answer is plain: with both components within
/// `FAR/4`, `|v| ≤ √2·FAR/4 < FAR/2`, and [`Vec2::norm`] (within 2.3·10⁻¹⁶ of it, relative)
/// cannot make that exceed `FAR`. Otherwise (NaN components included) it is the norm
/// comparison itself.
fn beyond_far(v: Vec2) -> bool {
    if libm::fabs(v.x) <= 0.25 * FAR && libm::fabs(v.y) <= 0.25 * FAR {
        return false;
    }
    v.norm() > FAR
}

/// Centre and radius of a circle enclosing a validated shape.
fn bounding_circle(shape: &WallShape) -> (Vec2, f64) {
    let from_box = |lo: Vec2, hi: Vec2| ((lo + hi) * 0.5, (hi - lo).norm() * 0.5);
    match shape {
        WallShape::Ellipse { center, semi_axes } => (*center, semi_axes.x.max(semi_axes.y)),
        WallShape::Circle { center, radius } => (*center, *radius),
        WallShape::Sine { offset, amplitude, x_range, .. } => from_box(
            Vec2::new(x_range.0, offset - amplitude.abs()),
            Vec2::new(x_range.1, offset + amplitude.abs()),
        ),
        WallShape::Composite { parts } => {
            let inf = f64::INFINITY;
            let (lo, hi) = parts.iter().map(bounding_circle).fold(
                (Vec2::new(inf, inf), Vec2::new(-inf, -inf)),
                |(lo, hi), (c, r)| {
                    (
                        Vec2::new(lo.x.min(c.x - r), lo.y.min(c.y - r)),
                        Vec2::new(hi.x.max(c.x + r), hi.y.max(c.y + r)),
                    )
                },
            );
            from_box(lo, hi)
        }
        WallShape::Polyline { points, .. } => {
            let inf = f64::INFINITY;
            let (lo, hi) = points.iter().fold((Vec2::new(inf, inf), Vec2::new(-inf, -inf)), |(lo, hi), p| {
                (Vec2::new(lo.x.min(p.x), lo.y.min(p.y)), Vec2::new(hi.x.max(p.x), hi.y.max(p.y)))
            });
            from_box(lo, hi)
        }
    }
}

#[derive(Debug, Clone)]
enum Geometry {
    Conic(Conic),
    Sine(SineWall),
    Chain(Chain),
    Composite(Vec<Wall>),
}

const FINITE_POSITIVE: &str = "must be finite and within [1e-9, 1e9]";
const FINITE_BOUNDED: &str = "must be finite and within [-1e9, 1e9]";

fn check_bounded(field: &'static str, value: f64) -> Result<(), WallError> {
    if value.is_finite() && value.abs() <= MAX_LENGTH {
        Ok(())
    } else {
        Err(WallError::OutOfRange { field, value, allowed: FINITE_BOUNDED })
    }
}

fn check_positive(field: &'static str, value: f64) -> Result<(), WallError> {
    if (MIN_LENGTH..=MAX_LENGTH).contains(&value) {
        Ok(())
    } else {
        Err(WallError::OutOfRange { field, value, allowed: FINITE_POSITIVE })
    }
}

fn check_point(field: &'static str, p: Vec2) -> Result<(), WallError> {
    check_bounded(field, p.x)?;
    check_bounded(field, p.y)
}

impl Wall {
    /// Validates `shape` and builds the wall.
    ///
    /// Checks: every number finite and within ±[`MAX_LENGTH`]; radii and semi-axes within
    /// [[`MIN_LENGTH`], [`MAX_LENGTH`]]; `x_range.1 > x_range.0`; amplitude finite (may be 0);
    /// `0 ≤ frequency ≤` [`MAX_FREQUENCY`]; a sine sampling of at most [`MAX_SINE_SEGMENTS`];
    /// polyline with ≥ 2 points (≥ 3 when closed) and no zero-length segment (the closing one
    /// included).
    pub fn new(shape: &WallShape) -> Result<Wall, WallError> {
        let geometry = match *shape {
            WallShape::Ellipse { center, semi_axes } => {
                check_point("wall.center", center)?;
                check_positive("wall.semi_axes", semi_axes.x)?;
                check_positive("wall.semi_axes", semi_axes.y)?;
                Geometry::Conic(Conic::new(center, semi_axes))
            }
            WallShape::Circle { center, radius } => {
                check_point("wall.center", center)?;
                check_positive("wall.radius", radius)?;
                Geometry::Conic(Conic::new(center, Vec2::new(radius, radius)))
            }
            WallShape::Sine { offset, amplitude, frequency, x_range } => {
                check_bounded("wall.offset", offset)?;
                check_bounded("wall.amplitude", amplitude)?;
                if !(0.0..=MAX_FREQUENCY).contains(&frequency) {
                    return Err(WallError::OutOfRange {
                        field: "wall.frequency",
                        value: frequency,
                        allowed: "must be finite and within [0, 1e9]",
                    });
                }
                check_bounded("wall.x_range", x_range.0)?;
                check_bounded("wall.x_range", x_range.1)?;
                // Both ends are finite here.
                if x_range.1 <= x_range.0 {
                    return Err(WallError::EmptyRange {
                        field: "wall.x_range",
                        start: x_range.0,
                        end: x_range.1,
                    });
                }
                let segments = sine::segments_needed(amplitude, frequency, x_range);
                if segments.is_nan() || segments > MAX_SINE_SEGMENTS as f64 {
                    return Err(WallError::SamplingTooFine {
                        field: "wall",
                        segments,
                        max: MAX_SINE_SEGMENTS,
                        tolerance: SINE_TOLERANCE,
                    });
                }
                // In 1 ..= MAX_SINE_SEGMENTS, so the cast is exact.
                let n = (segments as usize).max(1);
                Geometry::Sine(SineWall::new(offset, amplitude, frequency, x_range, n))
            }
            WallShape::Polyline { ref points, closed } => {
                let min = if closed { 3 } else { 2 };
                if points.len() < min {
                    return Err(WallError::TooFewPoints { field: "wall.points", count: points.len(), min });
                }
                if points.len() > MAX_POLYLINE_POINTS {
                    return Err(WallError::TooManyPoints {
                        field: "wall.points",
                        count: points.len(),
                        max: MAX_POLYLINE_POINTS,
                    });
                }
                for (index, p) in points.iter().enumerate() {
                    if check_point("wall.points", *p).is_err() {
                        return Err(WallError::InvalidPoint {
                            field: "wall.points",
                            index,
                            x: p.x,
                            y: p.y,
                            allowed: FINITE_BOUNDED,
                        });
                    }
                }
                let n = points.len();
                let segments = if closed { n } else { n - 1 };
                for from in 0..segments {
                    let to = (from + 1) % n;
                    if points[from] == points[to] {
                        return Err(WallError::DegenerateSegment { field: "wall.points", from, to });
                    }
                }
                Geometry::Chain(Chain::new(points, closed))
            }
            WallShape::Composite { ref parts } => {
                if parts.is_empty() {
                    return Err(WallError::BadComposite {
                        field: "wall.parts",
                        problem: "needs at least one part",
                    });
                }
                let mut walls = Vec::with_capacity(parts.len());
                for (index, part) in parts.iter().enumerate() {
                    if matches!(part, WallShape::Composite { .. }) {
                        return Err(WallError::BadComposite {
                            field: "wall.parts",
                            problem: "a part may not itself be composite",
                        });
                    }
                    walls
                        .push(Wall::new(part).map_err(|e| WallError::InPart { index, source: Box::new(e) })?);
                }
                Geometry::Composite(walls)
            }
        };
        let (bound_center, bound_radius) = bounding_circle(shape);
        Ok(Wall { shape: shape.clone(), geometry, bound_center, bound_radius })
    }

    /// The shape this wall was built from.
    pub fn shape(&self) -> &WallShape {
        &self.shape
    }

    /// Whether the wall is a closed curve (ellipse, circle, closed polyline).
    pub fn is_closed(&self) -> bool {
        match &self.geometry {
            Geometry::Conic(_) => true,
            Geometry::Sine(_) => false,
            Geometry::Chain(c) => c.is_closed(),
            Geometry::Composite(_) => false,
        }
    }

    /// The nearest part to `p` (the wall itself unless composite).
    fn nearest_part(&self, p: Vec2) -> &Wall {
        match &self.geometry {
            Geometry::Composite(parts) => {
                parts.iter().min_by(|a, b| a.distance(p).total_cmp(&b.distance(p))).unwrap_or(self)
            }
            _ => self,
        }
    }

    /// Distance along the ray from `origin` (world frame, length units) in direction `angle`
    /// (radians, counter-clockwise from world +x) to the first wall hit, if at most `max_range`
    /// (length units; `f64::INFINITY` for no limit) away.
    ///
    /// The wall is a curve, so a ray from inside a closed wall hits it from inside. An origin on
    /// the wall returns `Some(0.0)`, whatever the direction (not the next hit): precisely, a
    /// crossing of the ray's line within `snap` of the origin, on either side, counts as a hit
    /// at 0, with `snap` = [`ON_WALL_RELATIVE`] × the wall's largest coordinate magnitude.
    ///
    /// Exact for circles, ellipses and polylines; for sines, the hit is on a polyline within
    /// [`Wall::tolerance`] of the curve. Walls of many segments cost `O(log n)` per ray.
    /// Returns `None` for a non-finite origin or angle, and for a NaN or negative `max_range`.
    pub fn cast_ray(&self, origin: Vec2, angle: f64, max_range: f64) -> Option<f64> {
        if !angle.is_finite() {
            return None;
        }
        self.cast_ray_toward(origin, Vec2::from_angle(angle), max_range)
    }

    /// [`Wall::cast_ray`] for a ray whose direction the caller already has: `dir` is the unit
    /// vector at the ray's angle, and `cast_ray(origin, angle, r)` is exactly
    /// `cast_ray_toward(origin, Vec2::from_angle(angle), r)` (one `sincos` fewer). Returns
    /// `None` for a non-finite origin or direction, and for a NaN or negative `max_range`.
    pub fn cast_ray_toward(&self, origin: Vec2, dir: Vec2, max_range: f64) -> Option<f64> {
        if !origin.is_finite() || !castable(dir, max_range) {
            return None;
        }
        let to_wall = self.bound_center - origin;
        if beyond_far(to_wall) {
            // Far outside the bounding circle: only the stretch of the ray from 2 radii before
            // its closest approach to the centre can hit. Start there (the huge origin's own
            // rounding dominates the error anyway). A ray that reaches that point going away, or
            // passes more than a radius from the centre, misses.
            let shift = to_wall.dot(dir) - 2.0 * self.bound_radius;
            if shift.is_nan() || shift <= 0.0 || shift > max_range {
                return None;
            }
            let t = self.cast_ray_near(origin + dir * shift, dir, max_range - shift)?;
            return Some(shift + t).filter(|t| *t <= max_range);
        }
        self.cast_ray_near(origin, dir, max_range)
    }

    /// The wall near `centre` (world frame, length units) for rays of at most `max_range`
    /// (length units) from `centre`, such as a ring's: its segments within reach are found once
    /// (from a grid of the BVH's boxes), and [`NearWall::cast_ray_toward`] tests each ray
    /// against those only. `scratch` holds them, and those of a somewhat larger square, kept
    /// for the next queries of a point that moves little (reuse it to avoid searching and
    /// allocating again; the answers do not depend on what it held).
    pub fn near<'a>(&'a self, centre: Vec2, max_range: f64, scratch: &'a mut NearScratch) -> NearWall<'a> {
        let chain = match &self.geometry {
            Geometry::Chain(c) => c,
            Geometry::Sine(s) => s.chain(),
            // An ellipse seen from a finite point not far from it: its rays skip the origin's
            // part of the cast. Composites: the full cast (the nearest part).
            Geometry::Conic(c) if centre.is_finite() && !beyond_far(self.bound_center - centre) => {
                return NearWall { wall: self, patch: None, conic: Some(c.seen_from(centre)) };
            }
            Geometry::Conic(_) | Geometry::Composite(_) => return NearWall::from(self),
        };
        // Only a finite, bounded query near the wall: otherwise every ray takes the full cast.
        let usable = centre.is_finite()
            && max_range.is_finite()
            && max_range >= 0.0
            && !beyond_far(self.bound_center - centre);
        let patch = Some(chain).filter(|_| usable).map(|c| {
            let half_width = c.near_half_width(centre, max_range);
            c.segments_near_kept(centre, half_width, &mut scratch.kept, &mut scratch.near);
            Patch { chain: c, centre, max_range, near: &scratch.near }
        });
        NearWall { wall: self, patch, conic: None }
    }

    fn cast_ray_near(&self, origin: Vec2, dir: Vec2, max_range: f64) -> Option<f64> {
        match &self.geometry {
            Geometry::Conic(c) => c.cast_ray(origin, dir, max_range),
            Geometry::Sine(s) => s.chain().cast_ray(origin, dir, max_range),
            Geometry::Chain(c) => c.cast_ray(origin, dir, max_range),
            Geometry::Composite(parts) => {
                parts.iter().filter_map(|w| w.cast_ray_near(origin, dir, max_range)).min_by(f64::total_cmp)
            }
        }
    }

    /// Closest point on the wall to `p` (world frame, length units).
    ///
    /// Circles: closed form (the centre itself maps to the point at angle 0). Ellipses: Eberly's
    /// method, its root by Newton's method kept in a bracket, exact to rounding. Polylines: exact. Sines: the sampled polyline's
    /// closest point, refined by safeguarded Newton iterations on the true curve to about
    /// 1e-14 in x; its distance exceeds the true minimum by at most 2 × [`Wall::tolerance`]
    /// (and is exact to rounding except where `p` is near a centre of curvature).
    ///
    /// A non-finite `p` gives `(NaN, NaN)`.
    pub fn closest_point(&self, p: Vec2) -> Vec2 {
        if !p.is_finite() {
            return Vec2::new(f64::NAN, f64::NAN);
        }
        match &self.geometry {
            Geometry::Conic(c) => c.closest(p),
            Geometry::Sine(s) => s.closest_point(p),
            Geometry::Chain(c) => c.closest_point(p),
            Geometry::Composite(_) => self.nearest_part(p).closest_point(p),
        }
    }

    /// Distance from `p` to the wall, length units (see [`Wall::closest_point`] for accuracy).
    /// NaN for a non-finite `p`.
    pub fn distance(&self, p: Vec2) -> f64 {
        (p - self.closest_point(p)).norm()
    }

    /// [`Wall::distance`] for a point that moves a little between calls (a robot's, once a
    /// period), the search on an ellipse started where `hint`'s last one ended, and `hint`
    /// updated ([`NearestHint`]): the same distance to within rounding, in about a third of the
    /// evaluations; on a polyline the search bounded by the last closest segment's distance,
    /// the same bits for fewer boxes. Other shapes ignore the hint.
    pub fn distance_from(&self, p: Vec2, hint: &mut NearestHint) -> f64 {
        match &self.geometry {
            Geometry::Conic(c) if p.is_finite() => (p - c.closest_from(p, &mut hint.root)).norm(),
            Geometry::Chain(c) if p.is_finite() => (p - c.closest_point_from(p, &mut hint.segment)).norm(),
            _ => self.distance(p),
        }
    }

    /// [`Wall::distance_from`] helped by `scratch`, the storage of a ring's [`Wall::near`]
    /// queries from near `p`: on a polyline, when the segments it kept surely hold the closest
    /// one, the distance is the least among them (a few dozen, just read), which is the least
    /// over the whole chain that the BVH's search finds: the same bits either way. `hint` then
    /// names the first kept segment at that distance.
    pub fn distance_near(&self, p: Vec2, scratch: &NearScratch, hint: &mut NearestHint) -> f64 {
        if let Geometry::Chain(c) = &self.geometry
            && let Some((q, i)) = c.closest_point_kept(p, &scratch.kept, hint.segment)
        {
            hint.segment = Some(i);
            return (p - q).norm();
        }
        self.distance_from(p, hint)
    }

    /// Largest deviation, length units, between the curve the queries use and the true curve:
    /// 0 for circles, ellipses and polylines; for sines the sagitta
    /// `|amplitude|·frequency²·h²/8 ≤` [`SINE_TOLERANCE`] of the sampling step `h` (0 for a
    /// straight sine: amplitude or frequency 0).
    pub fn tolerance(&self) -> f64 {
        match &self.geometry {
            Geometry::Sine(s) => s.tolerance(),
            Geometry::Conic(_) | Geometry::Chain(_) => 0.0,
            Geometry::Composite(parts) => parts.iter().map(Wall::tolerance).fold(0.0, f64::max),
        }
    }

    /// Vertices of a polyline drawing of the wall (for plots), world frame, length units.
    /// A composite wall's parts are concatenated (see [`Wall::outlines`] to draw them apart).
    ///
    /// Closed walls repeat their first vertex at the end, so that joining consecutive vertices
    /// draws the whole curve. Circles and ellipses: 256 segments uniform in the parameter (chord
    /// sagitta below 1e-4 of the larger semi-axis). Sines: 64 segments per period (at least one,
    /// at most 100 000), sagitta below 1.3e-3 of the amplitude. Polylines: their points.
    pub fn outline(&self) -> Vec<Vec2> {
        match &self.geometry {
            Geometry::Conic(c) => {
                const N: usize = 256;
                (0..=N).map(|k| c.point_at(if k == N { 0.0 } else { TAU * k as f64 / N as f64 })).collect()
            }
            Geometry::Sine(s) => s.outline(),
            Geometry::Chain(c) => c.outline(),
            Geometry::Composite(parts) => parts.iter().flat_map(Wall::outline).collect(),
        }
    }

    /// One drawing per part ([`Wall::outline`] of each); a single-part list for simple walls.
    /// Draw these, not `outline`, to keep a composite's gaps open.
    pub fn outlines(&self) -> Vec<Vec<Vec2>> {
        match &self.geometry {
            Geometry::Composite(parts) => parts.iter().map(Wall::outline).collect(),
            _ => vec![self.outline()],
        }
    }

    /// For closed walls: whether `p` (world frame) is strictly inside. `None` for open walls
    /// (sines, open polylines) and for a non-finite `p`.
    ///
    /// Points on the wall (within [`ON_WALL_RELATIVE`] of the wall's scale) are not inside.
    /// Closed polylines use the even-odd rule (a self-crossing polyline has holes where it winds
    /// twice) and take `O(n)` in the number of points.
    pub fn contains(&self, p: Vec2) -> Option<bool> {
        if !p.is_finite() {
            return None;
        }
        match &self.geometry {
            Geometry::Conic(c) => Some(c.contains(p)),
            Geometry::Sine(_) | Geometry::Composite(_) => None,
            Geometry::Chain(c) => c.contains(p),
        }
    }

    /// Smallest radius of curvature of a smooth wall, length units: ellipse `b²/a` with `b` the
    /// smaller semi-axis, circle `r`, sine `1/(|amplitude|·frequency²)` (`f64::INFINITY` when
    /// amplitude or frequency is 0). `None` for polylines (their corners have radius 0).
    pub fn min_radius_of_curvature(&self) -> Option<f64> {
        match &self.geometry {
            Geometry::Conic(c) => Some(c.min_radius_of_curvature()),
            Geometry::Sine(s) => Some(s.min_radius_of_curvature()),
            Geometry::Chain(_) => None,
            Geometry::Composite(parts) => {
                parts.iter().filter_map(Wall::min_radius_of_curvature).min_by(f64::total_cmp)
            }
        }
    }

    /// Ellipse/circle parameter `t` of the closest point to `p`, radians in (−π, π]: the point is
    /// `(cx + a cos t, cy + b sin t)`, so `t = atan2((y − cy)/b, (x − cx)/a)`. For tests and
    /// reports. `None` for other shapes and for a non-finite `p`.
    pub fn ellipse_parameter(&self, p: Vec2) -> Option<f64> {
        match &self.geometry {
            Geometry::Conic(c) if p.is_finite() => Some(c.closest_point(p).1),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, PI};
    use proptest::prelude::*;

    /// A straight wall y = 0 with a gap for 10 < x < 18.
    fn gap_wall() -> Wall {
        let seg = |a: f64, b: f64| WallShape::Polyline {
            points: vec![Vec2::new(a, 0.0), Vec2::new(b, 0.0)],
            closed: false,
        };
        Wall::new(&WallShape::Composite { parts: vec![seg(-10.0, 10.0), seg(18.0, 40.0)] }).unwrap()
    }

    /// `beyond_far` is `norm() > FAR` wherever its shortcut answers, and at its edges.
    #[test]
    fn beyond_far_is_the_hypot_comparison() {
        let edges = [
            0.0,
            1.0,
            0.25 * FAR,
            0.5 * FAR,
            FAR / 2f64.sqrt(),
            FAR,
            2.0 * FAR,
            1e300,
            f64::INFINITY,
            f64::NAN,
        ];
        let values: Vec<f64> = edges
            .iter()
            .flat_map(|&v| [v, -v, libm::nextafter(v, f64::INFINITY), libm::nextafter(v, 0.0)])
            .collect();
        for &x in &values {
            for &y in &values {
                let v = Vec2::new(x, y);
                assert_eq!(beyond_far(v), v.norm() > FAR, "({x:e}, {y:e})");
            }
        }
    }

    #[test]
    fn composite_answers_for_the_nearest_part() {
        let w = gap_wall();
        // Rays up from below hit on either side of the gap, and miss inside it.
        assert_eq!(w.cast_ray(Vec2::new(5.0, -2.0), FRAC_PI_2, 10.0), Some(2.0));
        assert_eq!(w.cast_ray(Vec2::new(20.0, -2.0), FRAC_PI_2, 10.0), Some(2.0));
        assert_eq!(w.cast_ray(Vec2::new(14.0, -2.0), FRAC_PI_2, 10.0), None);
        // A ray along the wall's line from the left end hits the far part first at 28.
        assert_eq!(w.cast_ray(Vec2::new(-10.0, 0.0), 0.0, 100.0), Some(0.0));
        // Closest point in the gap: the nearer end.
        assert_eq!(w.closest_point(Vec2::new(13.0, -1.0)), Vec2::new(10.0, 0.0));
        assert_eq!(w.closest_point(Vec2::new(16.0, -1.0)), Vec2::new(18.0, 0.0));
        assert_eq!(w.outlines().len(), 2);
        assert!(!w.is_closed() && w.contains(Vec2::ZERO).is_none());
    }

    #[test]
    fn composite_errors_name_the_part() {
        let bad = WallShape::Composite {
            parts: vec![
                WallShape::Circle { center: Vec2::ZERO, radius: 1.0 },
                WallShape::Circle { center: Vec2::ZERO, radius: -1.0 },
            ],
        };
        let e = Wall::new(&bad).unwrap_err().to_string();
        assert!(e.starts_with("wall.parts[1]: wall.radius = -1"), "{e}");
        let empty = Wall::new(&WallShape::Composite { parts: vec![] }).unwrap_err().to_string();
        assert_eq!(empty, "wall.parts: needs at least one part");
        // Radius of curvature: the smallest over the smooth parts.
        let mixed = WallShape::Composite {
            parts: vec![
                WallShape::Circle { center: Vec2::ZERO, radius: 3.0 },
                WallShape::Circle { center: Vec2::new(10.0, 0.0), radius: 2.0 },
            ],
        };
        assert_eq!(Wall::new(&mixed).unwrap().min_radius_of_curvature(), Some(2.0));
    }

    fn ellipse(cx: f64, cy: f64, a: f64, b: f64) -> Wall {
        Wall::new(&WallShape::Ellipse { center: Vec2::new(cx, cy), semi_axes: Vec2::new(a, b) })
            .expect("valid ellipse")
    }

    fn circle(cx: f64, cy: f64, r: f64) -> Wall {
        Wall::new(&WallShape::Circle { center: Vec2::new(cx, cy), radius: r }).expect("valid")
    }

    fn sine(offset: f64, amplitude: f64, frequency: f64, x_range: (f64, f64)) -> Wall {
        Wall::new(&WallShape::Sine { offset, amplitude, frequency, x_range }).expect("valid")
    }

    fn polyline(points: &[(f64, f64)], closed: bool) -> Wall {
        let points = points.iter().map(|&(x, y)| Vec2::new(x, y)).collect();
        Wall::new(&WallShape::Polyline { points, closed }).expect("valid polyline")
    }

    /// A concave "C" opening towards +x: the notch is 1 < x < 3, 1 < y < 2.
    const C_SHAPE: [(f64, f64); 8] =
        [(0.0, 0.0), (3.0, 0.0), (3.0, 1.0), (1.0, 1.0), (1.0, 2.0), (3.0, 2.0), (3.0, 3.0), (0.0, 3.0)];

    fn square(closed: bool) -> Wall {
        polyline(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)], closed)
    }

    /// Residual of the implicit ellipse equation, ((x−cx)/a)² + ((y−cy)/b)² − 1.
    fn implicit(p: Vec2, cx: f64, cy: f64, a: f64, b: f64) -> f64 {
        ((p.x - cx) / a).powi(2) + ((p.y - cy) / b).powi(2) - 1.0
    }

    fn hit_point(origin: Vec2, angle: f64, t: f64) -> Vec2 {
        origin + Vec2::from_angle(angle) * t
    }

    #[test]
    fn ellipse_rays_from_centre_hit_the_axis_ends() {
        // a = 3, b = 2 around (1, −1): the axis ends are 3 and 2 away from the centre.
        let w = ellipse(1.0, -1.0, 3.0, 2.0);
        let c = Vec2::new(1.0, -1.0);
        for (angle, expected) in [(0.0, 3.0), (FRAC_PI_2, 2.0), (PI, 3.0), (-FRAC_PI_2, 2.0)] {
            let t = w.cast_ray(c, angle, 10.0).expect("hit from inside");
            assert!((t - expected).abs() < 1e-9, "angle {angle}: {t} vs {expected}");
        }
    }

    #[test]
    fn ellipse_ray_from_outside_matches_hand_solved_quadratic() {
        let (cx, cy, a, b) = (1.0, -1.0, 3.0, 2.0);
        let w = ellipse(cx, cy, a, b);
        // Horizontal ray along y = 0 from x = −5: relative y = 1, so x − 1 = ±3·√(1 − 1/4),
        // the near crossing at x = 1 − 3√3/2, at distance 6 − 3√3/2 = 3.401923788646684.
        let t = w.cast_ray(Vec2::new(-5.0, 0.0), 0.0, 100.0).expect("hit");
        assert!((t - (6.0 - 1.5 * 3f64.sqrt())).abs() < 1e-12, "{t}");
        // Slanted ray from (−4, 3) towards 45° below: x = −4 + s, y = 3 − s (s = t/√2).
        // ((s − 5)/3)² + ((4 − s)/2)² = 1  ⇔  4(s − 5)² + 9(4 − s)² = 36
        // ⇔ 13 s² − 112 s + 208 = 0  ⇔  s = (112 ± √(12544 − 10816))/26 = (112 ± √1728)/26.
        let s = (112.0 - 1728f64.sqrt()) / 26.0;
        let t = w.cast_ray(Vec2::new(-4.0, 3.0), -PI / 4.0, 100.0).expect("hit");
        assert!((t - s * 2f64.sqrt()).abs() < 1e-12, "{t} vs {}", s * 2f64.sqrt());
        // The same ray limited short of the wall, and the reverse ray, miss.
        assert_eq!(w.cast_ray(Vec2::new(-4.0, 3.0), -PI / 4.0, 0.9 * t), None);
        assert_eq!(w.cast_ray(Vec2::new(-4.0, 3.0), 3.0 * PI / 4.0, 100.0), None);
        // From inside (the centre) along the same direction: the far side, from inside.
        let t_in = w.cast_ray(Vec2::new(cx, cy), -PI / 4.0, 100.0).expect("hit");
        // x = 1 + u, y = −1 − u: u²/9 + u²/4 = 1 → u = 6/√13.
        assert!((t_in - 6.0 / 13f64.sqrt() * 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn circle_rays_are_exact_and_hit_from_inside() {
        let w = circle(2.0, 1.0, 1.5);
        // From (2, −3) straight up: enters at y = −0.5, 2.5 away.
        let t = w.cast_ray(Vec2::new(2.0, -3.0), FRAC_PI_2, 10.0).expect("hit");
        assert!((t - 2.5).abs() < 1e-12);
        // From (2.5, 1) (inside) towards +x: leaves at x = 3.5, 1 away.
        let t = w.cast_ray(Vec2::new(2.5, 1.0), 0.0, 10.0).expect("hit from inside");
        assert!((t - 1.0).abs() < 1e-12);
        // Tangent-missing ray: y = 2.6 passes above the top at y = 2.5.
        assert_eq!(w.cast_ray(Vec2::new(-5.0, 2.6), 0.0, 100.0), None);
    }

    #[test]
    fn ray_origin_on_the_wall_returns_zero() {
        let on_ellipse = Vec2::new(1.0 + 3.0 * 0.3f64.cos(), -1.0 + 2.0 * 0.3f64.sin());
        let w = ellipse(1.0, -1.0, 3.0, 2.0);
        for angle in [0.0, 1.0, 2.0, 3.0, -1.0, -2.5] {
            assert_eq!(w.cast_ray(on_ellipse, angle, 10.0), Some(0.0), "angle {angle}");
        }
        let sq = square(true);
        for angle in [0.5, FRAC_PI_2, 2.0, -FRAC_PI_2, 0.0, PI] {
            assert_eq!(sq.cast_ray(Vec2::new(0.5, 0.0), angle, 10.0), Some(0.0), "{angle}");
        }
        // A corner, and a ray running along a segment.
        assert_eq!(sq.cast_ray(Vec2::new(1.0, 1.0), 0.7, 10.0), Some(0.0));
        assert_eq!(sq.cast_ray(Vec2::new(0.2, 0.0), 0.0, 10.0), Some(0.0));
    }

    #[test]
    fn max_range_is_inclusive_and_bad_queries_return_none() {
        let sq = square(true);
        let o = Vec2::new(0.5, 0.5);
        assert_eq!(sq.cast_ray(o, 0.0, 0.5), Some(0.5));
        assert_eq!(sq.cast_ray(o, 0.0, 0.4999), None);
        assert_eq!(sq.cast_ray(o, 0.0, f64::INFINITY), Some(0.5));
        let c = circle(0.0, 0.0, 1.0);
        assert_eq!(c.cast_ray(Vec2::ZERO, 0.0, 1.0), Some(1.0));
        for w in [sq, c] {
            assert_eq!(w.cast_ray(o, 0.0, -1.0), None);
            assert_eq!(w.cast_ray(o, 0.0, f64::NAN), None);
            assert_eq!(w.cast_ray(o, f64::NAN, 10.0), None);
            assert_eq!(w.cast_ray(o, f64::INFINITY, 10.0), None);
            assert_eq!(w.cast_ray(Vec2::new(f64::NAN, 0.0), 0.0, 10.0), None);
            assert!(w.closest_point(Vec2::new(f64::NAN, 0.0)).x.is_nan());
            assert!(w.distance(Vec2::new(0.0, f64::INFINITY)).is_nan());
            assert_eq!(w.contains(Vec2::new(f64::NAN, 0.0)), None);
            assert_eq!(w.ellipse_parameter(Vec2::new(f64::NAN, 0.0)), None);
        }
    }

    /// Brute force: the closest of `n` points of the curve `f(s)` for `s` in `[s0, s1]`.
    fn brute_force(f: impl Fn(f64) -> Vec2, s0: f64, s1: f64, n: usize, p: Vec2) -> f64 {
        (0..=n).map(|k| (f(s0 + (s1 - s0) * k as f64 / n as f64) - p).norm()).fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn ellipse_closest_point_matches_dense_scan() {
        let (cx, cy, a, b) = (1.0, -1.0, 3.0, 2.0);
        let w = ellipse(cx, cy, a, b);
        let curve = |t: f64| Vec2::new(cx + a * t.cos(), cy + b * t.sin());
        // Outside, inside, on the axes, near the major axis inside (where the closest point
        // is off the axis: x−cx = 1 < a − b²/a = 5/3), and the centre.
        let points = [
            (5.0, 3.0),
            (-4.0, -2.0),
            (1.5, -0.5),
            (2.0, -1.0),
            (1.0, -1.0),
            (1.0, 4.0),
            (7.0, -1.0),
            (1.0, -1.2),
            (3.9, -1.1),
            (2.0, -1.0 + 1e-9),
            (1.5, -1.0 - 1e-12),
            (1.0 + 1e-11, 1.0),
        ];
        for (x, y) in points {
            let p = Vec2::new(x, y);
            let q = w.closest_point(p);
            let d = w.distance(p);
            // 400 000 samples: spacing ≤ 3·2π/4e5 ≈ 4.7e-5, so the scan overestimates the
            // distance by at most about (4.7e-5)²/(2·b²/a) ≈ 1e-9.
            let brute = brute_force(curve, -PI, PI, 400_000, p);
            assert!(d <= brute + 1e-12, "{p:?}: {d} > brute {brute}");
            assert!(d >= brute - 1e-8, "{p:?}: {d} < brute {brute}");
            assert!(implicit(q, cx, cy, a, b).abs() < 1e-14, "{q:?} off the ellipse");
            // The parameter reproduces the point.
            let t = w.ellipse_parameter(p).expect("ellipse");
            assert!((curve(t) - q).norm() < 1e-13);
        }
        // Regression: 1e-17 off the major axis, inside the evolute. Solving for Eberly's s
        // (≈ −1) instead of s + 1 lost every digit of the off-axis closest point. It must be
        // the on-axis answer below to 1e-12: cos t = 3/5, distance √3.2 from (2, 0).
        let w0 = ellipse(0.0, 0.0, a, b);
        let near_axis = w0.closest_point(Vec2::new(1.0, 1e-17));
        assert!((near_axis - Vec2::new(1.8, 1.6)).norm() < 1e-12, "{near_axis:?}");
        assert!((w0.distance(Vec2::new(1.0, 1e-300)) - 3.2f64.sqrt()).abs() < 1e-14);
        // Centre: the closest points are the minor axis ends, b = 2 away.
        assert!((w.distance(Vec2::new(cx, cy)) - 2.0).abs() < 1e-15);
        // On the x axis inside at x − cx = 1: the closest point has
        // cos t = a·1/(a² − b²) = 3/5 (from the normal condition), distance
        // √((3·0.6 − 1)² + (2·0.8)²) = √(0.64 + 2.56) = √3.2.
        let t = w.ellipse_parameter(Vec2::new(2.0, -1.0)).expect("ellipse");
        assert!((t.abs() - 0.6f64.acos()).abs() < 1e-12, "{t}");
        assert!((w.distance(Vec2::new(2.0, -1.0)) - 3.2f64.sqrt()).abs() < 1e-14);
    }

    #[test]
    fn ellipse_with_major_axis_along_y_and_circle_parameters() {
        let w = ellipse(0.0, 0.0, 1.0, 4.0);
        let curve = |t: f64| Vec2::new(t.cos(), 4.0 * t.sin());
        for (x, y) in [(0.2, 1.0), (3.0, -5.0), (0.0, 0.0), (-0.5, 3.9)] {
            let p = Vec2::new(x, y);
            let brute = brute_force(curve, -PI, PI, 400_000, p);
            let d = w.distance(p);
            assert!(d <= brute + 1e-12 && d >= brute - 1e-8, "{p:?}: {d} vs {brute}");
        }
        // (−1, −0) sits on the −x axis: the parameter is π, never −π.
        assert_eq!(w.ellipse_parameter(Vec2::new(-3.0, -0.0)), Some(PI));
        let c = circle(1.0, 1.0, 2.0);
        assert_eq!(circle(0.0, 0.0, 2.0).ellipse_parameter(Vec2::new(-3.0, -0.0)), Some(PI));
        let t = c.ellipse_parameter(Vec2::new(1.0, 5.0)).expect("circle");
        assert!((t - FRAC_PI_2).abs() < 1e-15);
        assert_eq!(c.closest_point(Vec2::new(1.0, 1.0)), Vec2::new(3.0, 1.0));
        assert!((c.distance(Vec2::new(4.0, 5.0)) - 3.0).abs() < 1e-15);
        assert_eq!(sine(0.0, 1.0, 1.0, (0.0, 1.0)).ellipse_parameter(Vec2::ZERO), None);
        assert_eq!(square(true).ellipse_parameter(Vec2::ZERO), None);
    }

    #[test]
    fn sine_closest_point_matches_dense_scan() {
        let (offset, amp, freq) = (0.5, 1.2, 0.8);
        let range = (-3.0, 9.0);
        let w = sine(offset, amp, freq, range);
        let curve = |x: f64| Vec2::new(x, offset + amp * (freq * x).sin());
        for (x, y) in [(0.0, 3.0), (2.0, 0.0), (5.9, -0.6), (-5.0, 1.0), (12.0, 4.0), (1.96, 2.5)] {
            let p = Vec2::new(x, y);
            let q = w.closest_point(p);
            // On the true curve, not only on the sampled polyline.
            assert!((q.y - curve(q.x).y).abs() < 1e-14, "{q:?} off the curve");
            assert!(q.x >= range.0 && q.x <= range.1);
            // 1.2e6 samples over 12 units: spacing 1e-5, overestimate ≲ 1e-10.
            let brute = brute_force(curve, range.0, range.1, 1_200_000, p);
            let d = w.distance(p);
            assert!(d <= brute + 1e-12 && d >= brute - 1e-9, "{p:?}: {d} vs brute {brute}");
        }
        // Beyond the end of the range, the closest point is the end of the curve.
        let q = w.closest_point(Vec2::new(20.0, 0.0));
        assert_eq!(q.x, 9.0);
    }

    #[test]
    fn sine_tolerance_and_rays() {
        let (offset, amp, freq) = (-1.0, 2.0, 1.5);
        let w = sine(offset, amp, freq, (0.0, 10.0));
        let tol = w.tolerance();
        assert!(tol > 0.0 && tol <= SINE_TOLERANCE, "{tol}");
        // Vertical rays from below hit at the curve's height within the tolerance.
        for k in 0..50 {
            let x = 0.1 + 0.19 * k as f64;
            let t = w.cast_ray(Vec2::new(x, -10.0), FRAC_PI_2, 100.0).expect("hit");
            let y = offset + amp * (freq * x).sin();
            assert!((-10.0 + t - y).abs() <= tol + 1e-12, "x = {x}");
        }
        // Beyond the range, nothing.
        assert_eq!(w.cast_ray(Vec2::new(10.5, -10.0), FRAC_PI_2, 100.0), None);
        // A straight sine is exact.
        let flat = sine(2.0, 0.0, 3.0, (0.0, 1.0));
        assert_eq!(flat.tolerance(), 0.0);
        assert_eq!(flat.cast_ray(Vec2::new(0.5, 0.0), FRAC_PI_2, 5.0), Some(2.0));
        assert_eq!(flat.min_radius_of_curvature(), Some(f64::INFINITY));
        assert_eq!(sine(2.0, 1.0, 0.0, (0.0, 1.0)).tolerance(), 0.0);
    }

    #[test]
    fn closing_segment_is_hit_only_when_closed() {
        let o = Vec2::new(0.5, 0.5);
        // Towards −x: the only segment there is the closing one, (0, 1) → (0, 0).
        assert_eq!(square(false).cast_ray(o, PI, 10.0), None);
        let t = square(true).cast_ray(o, PI, 10.0).expect("closing segment");
        assert!((t - 0.5).abs() < 1e-15);
        // The other sides are hit either way.
        assert_eq!(square(false).cast_ray(o, 0.0, 10.0), Some(0.5));
        assert_eq!(square(false).cast_ray(o, -FRAC_PI_2, 10.0), Some(0.5));
        // Closest point: (−1, 0.6) is nearest the closing segment only when closed; open, the
        // nearest is the end (0, 1), √1.16 away (the start (0, 0) is √1.36 away).
        assert_eq!(square(true).closest_point(Vec2::new(-1.0, 0.6)), Vec2::new(0.0, 0.6));
        assert_eq!(square(false).closest_point(Vec2::new(-1.0, 0.6)), Vec2::new(0.0, 1.0));
        assert!(square(true).is_closed() && !square(false).is_closed());
    }

    #[test]
    fn polyline_ray_hits_nearest_of_several_segments() {
        // A zig-zag: the ray along y = 0.5 from x = −1 crosses it first at x = 0.5.
        let w = polyline(&[(0.0, 0.0), (1.0, 1.0), (2.0, 0.0), (3.0, 1.0)], false);
        let t = w.cast_ray(Vec2::new(-1.0, 0.5), 0.0, 10.0).expect("hit");
        assert!((t - 1.5).abs() < 1e-15);
        // From x = 1.0 on y = 0.5: next crossing at x = 1.5.
        let t = w.cast_ray(Vec2::new(1.0, 0.5), 0.0, 10.0).expect("hit");
        assert!((t - 0.5).abs() < 1e-15);
        // Through a vertex exactly: (1, 1) from straight below, 4 away.
        let t = w.cast_ray(Vec2::new(1.0, -3.0), FRAC_PI_2, 10.0).expect("hit");
        assert!((t - 4.0).abs() < 1e-15, "{t}");
        assert_eq!(w.min_radius_of_curvature(), None);
        assert_eq!(w.contains(Vec2::new(1.0, 0.5)), None);
    }

    #[test]
    fn large_polyline_matches_its_circle() {
        // 100 000 segments inscribed in a unit circle: sagitta 1 − cos(π/1e5) ≈ 4.9e-10.
        let n = 100_000;
        let points: Vec<Vec2> = (0..n).map(|k| Vec2::from_angle(TAU * k as f64 / n as f64)).collect();
        let w = Wall::new(&WallShape::Polyline { points, closed: true }).expect("valid");
        for k in 0..200 {
            let angle = 0.0317 * k as f64;
            let o = Vec2::new(0.1, -0.2);
            let t = w.cast_ray(o, angle, 10.0).expect("hit from inside");
            assert!((hit_point(o, angle, t).norm() - 1.0).abs() < 1e-9);
            let far = Vec2::from_angle(angle) * 3.0;
            assert!((w.distance(far) - 2.0).abs() < 1e-9);
        }
        assert_eq!(w.contains(Vec2::new(0.7, 0.7)), Some(true));
        assert_eq!(w.contains(Vec2::new(0.8, 0.8)), Some(false));
    }

    #[test]
    fn contains_inside_outside_and_on() {
        let e = ellipse(1.0, -1.0, 3.0, 2.0);
        assert_eq!(e.contains(Vec2::new(3.0, -1.0)), Some(true));
        assert_eq!(e.contains(Vec2::new(1.0, 1.5)), Some(false));
        assert_eq!(e.contains(Vec2::new(4.0, -1.0)), Some(false), "on the wall");
        let c = circle(0.0, 0.0, 1.0);
        assert_eq!(c.contains(Vec2::new(0.0, 0.99)), Some(true));
        assert_eq!(c.contains(Vec2::new(0.0, 1.0)), Some(false));
        // A concave "C": the notch (1.5, 1.5) is outside, the bar (0.5, 1.5) inside.
        let u = polyline(&C_SHAPE, true);
        assert_eq!(u.contains(Vec2::new(0.5, 1.5)), Some(true));
        assert_eq!(u.contains(Vec2::new(1.5, 1.5)), Some(false));
        assert_eq!(u.contains(Vec2::new(2.0, 0.5)), Some(true));
        assert_eq!(u.contains(Vec2::new(-1.0, 1.0)), Some(false));
        assert_eq!(u.contains(Vec2::new(1.0, 1.5)), Some(false), "on the wall");
        assert_eq!(u.contains(Vec2::new(3.0, 1.0)), Some(false), "on a vertex");
        assert_eq!(square(false).contains(Vec2::new(0.5, 0.5)), None);
        assert_eq!(sine(0.0, 1.0, 1.0, (0.0, 1.0)).contains(Vec2::ZERO), None);
    }

    #[test]
    fn radius_of_curvature_and_outline() {
        assert_eq!(ellipse(0.0, 0.0, 3.0, 2.0).min_radius_of_curvature(), Some(4.0 / 3.0));
        assert_eq!(ellipse(0.0, 0.0, 2.0, 4.0).min_radius_of_curvature(), Some(1.0));
        assert_eq!(circle(0.0, 0.0, 2.5).min_radius_of_curvature(), Some(2.5));
        let r = sine(0.0, 0.5, 2.0, (0.0, 1.0)).min_radius_of_curvature().expect("smooth");
        assert!((r - 0.5).abs() < 1e-15);

        let e = ellipse(1.0, -1.0, 3.0, 2.0);
        let out = e.outline();
        assert_eq!(out.len(), 257);
        assert_eq!(out.first(), out.last());
        assert!(out.iter().all(|&p| implicit(p, 1.0, -1.0, 3.0, 2.0).abs() < 1e-14));
        let s = sine(0.0, 1.0, 1.0, (0.0, TAU));
        let out = s.outline();
        assert_eq!(out.len(), 65, "64 segments per period");
        assert_eq!(out[0], Vec2::new(0.0, 0.0));
        assert!(out.iter().all(|p| (p.y - p.x.sin()).abs() < 1e-15));
        let sq = square(true).outline();
        assert_eq!(sq.len(), 5);
        assert_eq!(sq.first(), sq.last());
        assert_eq!(square(false).outline().len(), 4);
    }

    #[test]
    fn every_error_case() {
        let err = |shape: WallShape| Wall::new(&shape).expect_err("must be refused");
        let v = Vec2::new;
        assert_eq!(
            err(WallShape::Circle { center: v(0.0, 0.0), radius: 0.0 }),
            WallError::OutOfRange { field: "wall.radius", value: 0.0, allowed: FINITE_POSITIVE }
        );
        assert!(matches!(
            err(WallShape::Circle { center: v(0.0, 0.0), radius: f64::INFINITY }),
            WallError::OutOfRange { field: "wall.radius", .. }
        ));
        assert!(matches!(
            err(WallShape::Circle { center: v(f64::NAN, 0.0), radius: 1.0 }),
            WallError::OutOfRange { field: "wall.center", .. }
        ));
        assert_eq!(
            err(WallShape::Ellipse { center: v(0.0, 0.0), semi_axes: v(1.0, -2.0) }),
            WallError::OutOfRange { field: "wall.semi_axes", value: -2.0, allowed: FINITE_POSITIVE }
        );
        assert!(matches!(
            err(WallShape::Ellipse { center: v(0.0, 2e9), semi_axes: v(1.0, 1.0) }),
            WallError::OutOfRange { field: "wall.center", value: 2e9, .. }
        ));
        let sine_shape =
            |offset, amplitude, frequency, x_range| WallShape::Sine { offset, amplitude, frequency, x_range };
        assert!(matches!(
            err(sine_shape(f64::NAN, 1.0, 1.0, (0.0, 1.0))),
            WallError::OutOfRange { field: "wall.offset", .. }
        ));
        assert!(matches!(
            err(sine_shape(0.0, f64::INFINITY, 1.0, (0.0, 1.0))),
            WallError::OutOfRange { field: "wall.amplitude", .. }
        ));
        assert!(matches!(
            err(sine_shape(0.0, 1.0, -0.5, (0.0, 1.0))),
            WallError::OutOfRange { field: "wall.frequency", value: -0.5, .. }
        ));
        assert!(matches!(
            err(sine_shape(0.0, 1.0, f64::NAN, (0.0, 1.0))),
            WallError::OutOfRange { field: "wall.frequency", .. }
        ));
        assert!(matches!(
            err(sine_shape(0.0, 1.0, 1.0, (0.0, f64::NAN))),
            WallError::OutOfRange { field: "wall.x_range", .. }
        ));
        assert_eq!(
            err(sine_shape(0.0, 1.0, 1.0, (2.0, 2.0))),
            WallError::EmptyRange { field: "wall.x_range", start: 2.0, end: 2.0 }
        );
        assert!(matches!(err(sine_shape(0.0, 1.0, 1.0, (3.0, 2.0))), WallError::EmptyRange { .. }));
        // 1000 units of a sine with |A|f² = 100 would need 1000·10·√(1/8e-6) ≈ 3.5e6 segments.
        let e = err(sine_shape(0.0, 1.0, 10.0, (0.0, 1000.0)));
        match e {
            WallError::SamplingTooFine { segments, max, .. } => {
                assert!((segments - 3.5355e6).abs() < 1e3, "{segments}");
                assert_eq!(max, MAX_SINE_SEGMENTS);
            }
            other => panic!("unexpected {other:?}"),
        }
        assert!(e.to_string().contains("wall.x_range"), "{e}");
        assert_eq!(
            err(WallShape::Polyline { points: vec![v(0.0, 0.0)], closed: false }),
            WallError::TooFewPoints { field: "wall.points", count: 1, min: 2 }
        );
        assert_eq!(
            err(WallShape::Polyline { points: vec![v(0.0, 0.0), v(1.0, 0.0)], closed: true }),
            WallError::TooFewPoints { field: "wall.points", count: 2, min: 3 }
        );
        assert!(matches!(
            err(WallShape::Polyline {
                points: vec![v(0.0, 0.0), v(1.0, f64::NAN), v(2.0, 0.0)],
                closed: false
            }),
            WallError::InvalidPoint { field: "wall.points", index: 1, .. }
        ));
        assert_eq!(
            err(WallShape::Polyline { points: vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 0.0)], closed: false }),
            WallError::DegenerateSegment { field: "wall.points", from: 1, to: 2 }
        );
        // Repeating the first point at the end of a closed polyline: zero-length closing segment.
        assert_eq!(
            err(WallShape::Polyline {
                points: vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 0.0)],
                closed: true
            }),
            WallError::DegenerateSegment { field: "wall.points", from: 3, to: 0 }
        );
        // Messages name the field and the rule.
        let msg = err(WallShape::Circle { center: v(0.0, 0.0), radius: -1.0 }).to_string();
        assert_eq!(msg, "wall.radius = -1: must be finite and within [1e-9, 1e9]");
        // Allowed edge cases: amplitude 0 and frequency 0, negative amplitude, open 2 points.
        assert!(Wall::new(&sine_shape(0.0, 0.0, 0.0, (0.0, 1.0))).is_ok());
        assert!(Wall::new(&sine_shape(0.0, -1.0, 1.0, (0.0, 1.0))).is_ok());
        assert!(
            Wall::new(&WallShape::Polyline { points: vec![v(0.0, 0.0), v(1.0, 0.0)], closed: false }).is_ok()
        );
    }

    #[test]
    fn shape_round_trips() {
        let shape = WallShape::Ellipse { center: Vec2::new(1.0, 2.0), semi_axes: Vec2::new(3.0, 4.0) };
        assert_eq!(Wall::new(&shape).expect("valid").shape(), &shape);
    }

    /// Walls at the validation limits answer every query without panicking, and without NaN
    /// for finite queries.
    #[test]
    fn extreme_valid_walls_answer_finite() {
        let walls = [
            ellipse(1e9 - 1e9, -1e9 + 1.0, 1e9, 1e-9),
            ellipse(0.0, 0.0, 1e-9, 1e9),
            circle(-1e9 + 1.0, 0.0, 1e-9),
            sine(1e9, 1e-9, 1e9, (0.0, 1e-3)),
            sine(0.0, 1e9, 0.0, (-1e9, 1e9)),
            sine(0.0, 1e-3, 1e-9, (-1e9, 1e9)),
            polyline(&[(-1e9, -1e9), (1e9, 1e9), (1e9, 1e9 - 1e-6)], true),
        ];
        let queries = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1e9, -1e9),
            Vec2::new(-1e300, 1e300),
            Vec2::new(1e-300, -1e-300),
            Vec2::new(3.0, 1e9),
        ];
        for w in &walls {
            for &p in &queries {
                let q = w.closest_point(p);
                assert!(q.is_finite(), "{:?} at {p:?}: {q:?}", w.shape());
                assert!(!w.distance(p).is_nan());
                let _ = w.contains(p);
                let _ = w.ellipse_parameter(p);
                for k in 0..16 {
                    let angle = -PI + TAU * k as f64 / 16.0;
                    for range in [0.0, 1.0, 1e12, f64::MAX, f64::INFINITY] {
                        if let Some(t) = w.cast_ray(p, angle, range) {
                            assert!(t.is_finite() && (0.0..=range).contains(&t));
                        }
                    }
                }
            }
            assert!(w.outline().iter().all(|p| p.is_finite()));
            assert!(w.tolerance() <= SINE_TOLERANCE);
        }
    }

    #[test]
    fn rays_from_very_far_still_hit() {
        // 1e200 away: the ray is moved to 2 radii before the wall, the distance stays exact
        // to the origin's rounding (1e200 · 1.1e-16).
        let w = circle(0.0, 0.0, 1.0);
        let t = w.cast_ray(Vec2::new(-1e200, 0.0), 0.0, f64::INFINITY).expect("hit");
        assert!((t - (1e200 - 1.0)).abs() <= 1e200 * 1.2e-16, "{t}");
        assert_eq!(w.cast_ray(Vec2::new(-1e200, 0.0), PI, f64::INFINITY), None);
        assert_eq!(w.cast_ray(Vec2::new(-1e200, 0.0), 0.0, 1e199), None);
        // Angle 0 gives an exact direction (from_angle(−π/2) is 6e-17 off vertical, 6e3 over
        // 1e20, so such a ray rightly misses).
        let sq = square(true);
        let t = sq.cast_ray(Vec2::new(-1e20, 0.5), 0.0, f64::INFINITY).expect("hit");
        assert!((t - 1e20).abs() <= 1e20 * 1.2e-16, "{t}");
        // Just inside the far limit nothing changes: exact.
        assert_eq!(sq.cast_ray(Vec2::new(-1e14, 0.5), 0.0, f64::INFINITY), Some(1e14));
    }

    /// Rays that cross a segment, or pass it by, within 10⁻⁹ … 10⁻⁶ of its end 30 away (where
    /// the side test of the nearby segments is closest to its margin): the nearby segments
    /// decide those rays as the full cast does, bit for bit.
    #[test]
    fn rays_grazing_an_end_are_decided_as_the_full_cast() {
        let mut decided = 0;
        for k in 0..60 {
            let angle = [0.3, 0.7, 1.1, 2.0, -2.5, -0.9][k % 6];
            let delta = 1e-9 * 10f64.powf(f64::from(k as u32 / 6) / 3.0) * if k % 4 < 2 { 1.0 } else { -1.0 };
            let (u, n) = (Vec2::from_angle(angle), Vec2::from_angle(angle + FRAC_PI_2));
            // A V whose tip lies `delta` off the ray's line: the ray crosses its first side
            // where `delta` > 0 and passes by otherwise.
            let tip = u * 30.0 + n * delta;
            let w = Wall::new(&WallShape::Polyline {
                points: vec![tip - n, tip, tip - n + u * 0.5],
                closed: false,
            })
            .unwrap();
            decided += near_matches_cast_ray(&w, Vec2::ZERO, 40.0, &[angle], &[40.0]);
        }
        assert_eq!(decided, 60);
    }

    /// Every ray of `angles` from `o`, with `ranges`, cast through `w.near(o, reach)` and
    /// through `cast_ray`: the same bits. Returns how many rays the nearby segments decided.
    fn near_matches_cast_ray(w: &Wall, o: Vec2, reach: f64, angles: &[f64], ranges: &[f64]) -> usize {
        let mut scratch = NearScratch::default();
        let near = w.near(o, reach, &mut scratch);
        let mut decided = 0;
        for &angle in angles {
            for &r in ranges {
                let dir = Vec2::from_angle(angle);
                let want = w.cast_ray(o, angle, r).map(f64::to_bits);
                assert_eq!(near.cast_ray_toward(o, dir, r).map(f64::to_bits), want, "{o:?} {angle} {r}");
                assert_eq!(w.cast_ray_toward(o, dir, r).map(f64::to_bits), want);
                if let Some(p) = &near.patch
                    && p.chain.cast_ray_among(p.near, o, dir, r).is_some()
                {
                    decided += 1;
                }
            }
        }
        // The same rays eight at a time, the ranges mixed among them, every third left out.
        let rays: Vec<(Vec2, f64)> =
            angles.iter().flat_map(|&a| ranges.iter().map(move |&r| (Vec2::from_angle(a), r))).collect();
        // Also from a point beside the patch's centre (every ray the full cast), with a lane
        // without a direction, and with mask bits beyond the eight lanes (ignored).
        let cases = [(o, None, 0), (o + Vec2::new(0.25, 0.0), None, 0), (o, Some(1), !0xff)];
        for (from, nan_lane, high_bits) in cases {
            for chunk in rays.chunks(8) {
                let (mut xs, mut ys, mut rs) = ([0.0; 8], [0.0; 8], [0.0; 8]);
                for (k, &(d, r)) in chunk.iter().enumerate() {
                    (xs[k], ys[k], rs[k]) = (d.x, d.y, r);
                }
                if let Some(k) = nan_lane {
                    xs[k] = f64::NAN;
                }
                let valid = ((1u32 << chunk.len()) - 1) & !0b0100_1001;
                let got = near.cast_rays_toward(from, &xs, &ys, &rs, valid | high_bits);
                for (k, got) in got.iter().enumerate() {
                    let want = (valid >> k & 1 != 0)
                        .then(|| w.cast_ray_toward(from, Vec2::new(xs[k], ys[k]), rs[k]));
                    assert_eq!(got.map(f64::to_bits), want.flatten().map(f64::to_bits), "{from:?} ray {k}");
                }
            }
        }
        decided
    }

    /// W2's wall: 1 200 segments round an ellipse; rings of 8 rays of range 12 from points near
    /// and on it, and from its vertices, give `cast_ray`'s bits, at least 90 % decided by the
    /// nearby segments (the full cast is only the exception).
    #[test]
    fn near_wall_rays_are_cast_ray_bit_for_bit_on_a_large_polygon() {
        let n = 1200;
        let points: Vec<Vec2> = (0..n)
            .map(|k| {
                let s = TAU * f64::from(k) / f64::from(n);
                Vec2::new(60.0 * libm::cos(s), 35.0 * libm::sin(s))
            })
            .collect();
        let w = Wall::new(&WallShape::Polyline { points: points.clone(), closed: true }).expect("valid");
        let angles: Vec<f64> = (0..8).map(|k| 0.3 + TAU * f64::from(k) / 8.0).collect();
        let (mut decided, mut rays) = (0, 0);
        for k in 0..400 {
            let s = 0.037 * f64::from(k);
            let scale = [0.8, 0.95, 1.0, 1.05, 1.3][k as usize % 5];
            let o = Vec2::new(60.0 * scale * libm::cos(s), 35.0 * scale * libm::sin(s));
            decided += near_matches_cast_ray(&w, o, 12.0, &angles, &[12.0, 5.0, 0.0]);
            rays += 24;
        }
        for p in points.iter().step_by(7) {
            decided += near_matches_cast_ray(&w, *p, 12.0, &angles, &[12.0]);
            rays += 8;
        }
        // Rays beyond the reach, from elsewhere, of infinite range: the full cast.
        near_matches_cast_ray(
            &w,
            Vec2::new(50.0, 0.0),
            12.0,
            &angles,
            &[20.0, f64::INFINITY, -1.0, f64::NAN],
        );
        let mut scratch = NearScratch::default();
        let near = w.near(Vec2::new(50.0, 0.0), 12.0, &mut scratch);
        for &angle in &angles {
            let dir = Vec2::from_angle(angle);
            let other = Vec2::new(55.0, 1.0);
            assert_eq!(near.cast_ray_toward(other, dir, 12.0), w.cast_ray(other, angle, 12.0));
        }
        // Non-finite directions from the centre, and the centre with a −0 for a +0: the full
        // cast's answers (the patch's own path takes only the centre's bits and valid rays).
        let o = Vec2::new(50.0, 0.0);
        for dir in [Vec2::new(f64::NAN, 0.0), Vec2::new(f64::INFINITY, 0.0), Vec2::new(0.0, -f64::INFINITY)] {
            assert_eq!(near.cast_ray_toward(o, dir, 12.0), None);
            assert_eq!(w.cast_ray_toward(o, dir, 12.0), None);
        }
        let on_axis = w.near(Vec2::new(0.0, 35.0), 12.0, &mut scratch);
        for &angle in &angles {
            let dir = Vec2::from_angle(angle);
            let minus_zero = Vec2::new(-0.0, 35.0);
            let want = w.cast_ray_toward(minus_zero, dir, 12.0).map(f64::to_bits);
            assert_eq!(on_axis.cast_ray_toward(minus_zero, dir, 12.0).map(f64::to_bits), want);
        }
        assert!(decided * 10 >= rays * 9, "{decided} of {rays}");
    }

    /// The random polylines of the proptests below: a point whose flag is set is snapped to a
    /// grid of 0.5, so that axis-aligned segments and rays through vertices happen.
    fn snapped_polyline(raw: &[(f64, f64, bool)]) -> Vec<Vec2> {
        let snap = |v: f64| (v * 2.0).round() * 0.5;
        raw.iter()
            .map(|&(x, y, grid)| if grid { Vec2::new(snap(x), snap(y)) } else { Vec2::new(x, y) })
            .collect()
    }

    /// `angles`, and the directions from `origin` to every vertex but one it stands on, and the
    /// four axes.
    fn with_vertex_rays(angles: &[f64], points: &[Vec2], origin: Vec2) -> Vec<f64> {
        let mut all = angles.to_vec();
        all.extend(points.iter().filter(|p| **p != origin).map(|p| (*p - origin).angle()));
        all.extend([0.0, FRAC_PI_2, PI, -FRAC_PI_2]);
        all
    }

    /// Rays of `angles` and `ranges` from `o` through `w.near(o, reach, scratch)` with a
    /// scratch kept from earlier queries, through a fresh scratch, and by `cast_ray`: the same
    /// bits.
    fn kept_near_matches_cast_ray(
        w: &Wall,
        o: Vec2,
        reach: f64,
        scratch: &mut NearScratch,
        angles: &[f64],
        ranges: &[f64],
    ) {
        let near = w.near(o, reach, scratch);
        let mut fresh_scratch = NearScratch::default();
        let fresh = w.near(o, reach, &mut fresh_scratch);
        for &angle in angles {
            let dir = Vec2::from_angle(angle);
            for &r in ranges {
                let want = w.cast_ray(o, angle, r).map(f64::to_bits);
                assert_eq!(near.cast_ray_toward(o, dir, r).map(f64::to_bits), want, "{o:?} {angle} {r}");
                assert_eq!(fresh.cast_ray_toward(o, dir, r).map(f64::to_bits), want, "{o:?} {angle} {r}");
            }
        }
    }

    /// W2's wall (1 200 segments on a circle of radius 200), a ring of 8 rays moving along it
    /// with one scratch (the kept segments re-centred most of the time), some rays aimed at
    /// vertices: `cast_ray`'s bits.
    #[test]
    fn kept_near_wall_rays_are_cast_ray_bit_for_bit_on_w2_wall() {
        let points = chain::tests::w2_wall_points();
        let w = Wall::new(&WallShape::Polyline { points: points.clone(), closed: true }).expect("valid");
        let mut scratch = NearScratch::default();
        for k in 0..1500 {
            let s = 0.05 / 205.0 * f64::from(k);
            let r = 205.0 + 6.0 * libm::sin(0.013 * f64::from(k));
            let o = Vec2::new(r * libm::cos(s), r * libm::sin(s));
            let mut angles: Vec<f64> = (0..8).map(|j| s + 0.1 + TAU * f64::from(j) / 8.0).collect();
            angles.extend(points[..40].iter().step_by(3).map(|p| (*p - o).angle()));
            kept_near_matches_cast_ray(&w, o, 12.0, &mut scratch, &angles, &[12.0, 7.0, 0.0]);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        /// Random polylines, an origin moving by small steps and jumps, rays of several ranges
        /// (the query's reach too, which changes), origins on vertices now and then, one
        /// scratch for the whole sequence: every ray has `cast_ray`'s bits (and a fresh
        /// scratch's).
        #[test]
        fn kept_near_wall_rays_are_cast_ray_bit_for_bit(
            raw in chain::tests::raw_points(6.0, 3..30),
            closed in any::<bool>(),
            start in (-8.0..8.0f64, -8.0..8.0f64),
            steps in proptest::collection::vec(
                (prop_oneof![4 => -0.2..0.2f64, 1 => -6.0..6.0f64], -0.2..0.2f64, 0usize..4),
                1..24,
            ),
            angles in proptest::collection::vec(-PI..PI, 1..6),
        ) {
            let points = snapped_polyline(&raw);
            let Ok(w) = Wall::new(&WallShape::Polyline { points: points.clone(), closed }) else {
                return Ok(());
            };
            let mut scratch = NearScratch::default();
            let mut o = Vec2::new(start.0, start.1);
            for (dx, dy, kind) in steps {
                o = o + Vec2::new(dx, dy);
                let (origin, reach) = match kind {
                    0 => (o, 12.0),
                    1 => (o, 4.0),
                    2 => (points[raw.len() / 2], 12.0),
                    _ => (o, 12.5),
                };
                let angles = with_vertex_rays(&angles, &points, origin);
                kept_near_matches_cast_ray(&w, origin, reach, &mut scratch, &angles, &[reach, 0.5 * reach, 0.0]);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Random polylines (some coordinates on a coarse grid, so axis-aligned segments and
        /// rays through vertices happen), random origins, on vertices and segments too, and
        /// rays aimed at vertices: `Wall::near` gives `cast_ray`'s bits.
        #[test]
        fn near_wall_rays_are_cast_ray_bit_for_bit(
            raw in chain::tests::raw_points(6.0, 3..30),
            closed in any::<bool>(),
            origin in (-8.0..8.0f64, -8.0..8.0f64),
            on in 0usize..3,
            reach in 0.0..15.0f64,
            angles in proptest::collection::vec(-PI..PI, 1..10),
        ) {
            let points = snapped_polyline(&raw);
            let Ok(w) = Wall::new(&WallShape::Polyline { points: points.clone(), closed }) else {
                return Ok(());
            };
            let o = match on {
                0 => Vec2::new(origin.0, origin.1),
                1 => points[raw.len() / 2],
                _ => points[0] + (points[1] - points[0]) * 0.375,
            };
            let angles = with_vertex_rays(&angles, &points, o);
            near_matches_cast_ray(&w, o, reach, &angles, &[reach, 0.5 * reach, 0.0]);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Ellipses and circles seen from a point (inside, outside, on the curve, at the centre,
        /// ±0 coordinates, far beyond `FAR`): `Wall::near` gives `cast_ray`'s bits, for rays of
        /// every range (0, NaN, negative, ∞ too), and rays from another origin, or along a
        /// non-finite direction, take the full cast.
        #[test]
        fn near_ellipse_rays_are_cast_ray_bit_for_bit(
            centre in (-5.0..5.0f64, -5.0..5.0f64),
            semi in (0.5..4.0f64, 0.5..4.0f64),
            circle in any::<bool>(),
            origin in (-10.0..10.0f64, -10.0..10.0f64),
            on in 0usize..5,
            angles in proptest::collection::vec(-PI..PI, 1..10),
        ) {
            let (a, b) = (semi.0, if circle { semi.0 } else { semi.1 });
            let (cx, cy) = if on == 3 { (0.0, 0.0) } else { centre };
            let w = ellipse(cx, cy, a, b);
            let o = match on {
                0 => Vec2::new(origin.0, origin.1),
                1 => Vec2::new(cx + a * libm::cos(origin.0), cy + b * libm::sin(origin.0)),
                2 => Vec2::new(cx, cy),
                3 => Vec2::new(-0.0, if origin.1 > 0.0 { 0.0 } else { -0.0 }),
                _ => Vec2::new(origin.0 * 1e15, origin.1 * 1e15),
            };
            let mut angles = angles;
            angles.extend([0.0, FRAC_PI_2, PI, -FRAC_PI_2]);
            let ranges = [0.0, 0.5, 3.0, 100.0, f64::INFINITY, f64::NAN, -1.0];
            near_matches_cast_ray(&w, o, 100.0, &angles, &ranges);
            let mut scratch = NearScratch::default();
            let near = w.near(o, 100.0, &mut scratch);
            let other = Vec2::new(o.x + 0.25, o.y);
            for &angle in &angles {
                let dir = Vec2::from_angle(angle);
                let bits = |t: Option<f64>| t.map(f64::to_bits);
                prop_assert_eq!(bits(near.cast_ray_toward(other, dir, 3.0)), bits(w.cast_ray(other, angle, 3.0)));
                for bad in [Vec2::new(f64::NAN, 0.0), Vec2::new(dir.x, f64::INFINITY)] {
                    prop_assert_eq!(near.cast_ray_toward(o, bad, 3.0), w.cast_ray_toward(o, bad, 3.0));
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// A hit point satisfies the ellipse's implicit equation (the residual of a point
        /// computed to rounding is a few ulps times the size ratio; 1e-9 leaves room for the
        /// a/b = 8 ratio drawn here).
        #[test]
        fn ellipse_ray_hits_lie_on_the_curve(
            cx in -5.0..5.0f64, cy in -5.0..5.0f64, a in 0.5..4.0f64, b in 0.5..4.0f64,
            ox in -10.0..10.0f64, oy in -10.0..10.0f64, angle in -PI..PI,
        ) {
            let w = ellipse(cx, cy, a, b);
            let o = Vec2::new(ox, oy);
            if let Some(t) = w.cast_ray(o, angle, 100.0) {
                prop_assert!(t >= 0.0);
                prop_assert!(implicit(hit_point(o, angle, t), cx, cy, a, b).abs() < 1e-9);
            }
            // A ray from inside always hits.
            let inside = Vec2::new(cx + 0.5 * a * angle.cos(), cy + 0.5 * b * angle.sin());
            let t = w.cast_ray(inside, 2.0 * angle, 100.0);
            prop_assert!(t.is_some());
        }

        #[test]
        fn circle_ray_hits_lie_on_the_curve(
            cx in -5.0..5.0f64, cy in -5.0..5.0f64, r in 0.1..4.0f64,
            ox in -10.0..10.0f64, oy in -10.0..10.0f64, angle in -PI..PI,
        ) {
            let w = circle(cx, cy, r);
            let o = Vec2::new(ox, oy);
            let hit = w.cast_ray(o, angle, 100.0);
            if let Some(t) = hit {
                let q = hit_point(o, angle, t);
                prop_assert!(((q - Vec2::new(cx, cy)).norm() - r).abs() < 1e-12);
            }
            // Hit iff the ray's line passes within r of the centre, ahead of the origin.
            let d = Vec2::from_angle(angle);
            let rel = Vec2::new(cx, cy) - o;
            let miss_distance = rel.cross(d).abs();
            let along = rel.dot(d);
            let expect_hit = rel.norm() <= r || (along > 0.0 && miss_distance < r);
            if (miss_distance - r).abs() > 1e-9 && (rel.norm() - r).abs() > 1e-9 {
                prop_assert_eq!(hit.is_some(), expect_hit);
            }
        }

        #[test]
        fn sine_ray_hits_lie_on_the_curve_within_tolerance(
            ox in -2.0..12.0f64, oy in -4.0..4.0f64, angle in -PI..PI,
        ) {
            let (offset, amp, freq) = (0.5, 1.5, 1.3);
            let w = sine(offset, amp, freq, (0.0, 10.0));
            let o = Vec2::new(ox, oy);
            if let Some(t) = w.cast_ray(o, angle, 100.0) {
                let q = hit_point(o, angle, t);
                prop_assert!((-1e-12..=10.0 + 1e-12).contains(&q.x));
                // Vertical deviation of a chord ≤ tolerance (plus rounding).
                let y = offset + amp * (freq * q.x).sin();
                prop_assert!((q.y - y).abs() <= w.tolerance() + 1e-12);
            }
        }

        #[test]
        fn polyline_ray_hits_lie_on_the_polyline(
            ox in -1.0..4.0f64, oy in -1.0..4.0f64, angle in -PI..PI,
        ) {
            let w = polyline(&C_SHAPE, true);
            let o = Vec2::new(ox, oy);
            let t = w.cast_ray(o, angle, 100.0);
            // Every ray from inside a closed wall hits it.
            if w.contains(o) == Some(true) {
                prop_assert!(t.is_some());
            }
            if let Some(t) = t {
                prop_assert!(w.distance(hit_point(o, angle, t)) < 1e-12);
                // Nothing closer along the ray: step back a little and the wall is not crossed.
                if t > 1e-6 {
                    prop_assert_eq!(w.cast_ray(o, angle, t - 1e-9), None);
                }
            }
        }

        #[test]
        fn ellipse_closest_point_is_optimal(
            a in 0.5..4.0f64, b in 0.5..4.0f64, px in -6.0..6.0f64, py in -6.0..6.0f64,
        ) {
            let w = ellipse(0.0, 0.0, a, b);
            let p = Vec2::new(px, py);
            let q = w.closest_point(p);
            prop_assert!(implicit(q, 0.0, 0.0, a, b).abs() < 1e-13);
            let d = (p - q).norm();
            // No sample of the curve is closer.
            for k in 0..720 {
                let t = TAU * k as f64 / 720.0;
                let s = Vec2::new(a * t.cos(), b * t.sin());
                prop_assert!((p - s).norm() >= d - 1e-12);
            }
        }

        #[test]
        fn sine_closest_point_is_optimal(px in -3.0..13.0f64, py in -4.0..4.0f64) {
            let (offset, amp, freq) = (0.5, 1.5, 1.3);
            let w = sine(offset, amp, freq, (0.0, 10.0));
            let p = Vec2::new(px, py);
            let q = w.closest_point(p);
            prop_assert!((0.0..=10.0).contains(&q.x));
            prop_assert!((q.y - (offset + amp * (freq * q.x).sin())).abs() < 1e-14);
            let d = (p - q).norm();
            for k in 0..=2000 {
                let x = 10.0 * k as f64 / 2000.0;
                let s = Vec2::new(x, offset + amp * (freq * x).sin());
                prop_assert!((p - s).norm() >= d - 1e-12);
            }
        }
    }
}
