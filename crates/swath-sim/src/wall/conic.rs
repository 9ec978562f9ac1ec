//! Axis-aligned ellipses (circles are ellipses with equal semi-axes): exact ray casting and
//! closest points.

use swath_core::math::{Vec2, wrap_angle};

use super::{FAR, ON_WALL_RELATIVE, beyond_far};

/// The ellipse `((x − cx)/a)² + ((y − cy)/b)² = 1`.
#[derive(Debug, Clone)]
pub(super) struct Conic {
    center: Vec2,
    /// `(a, b)`, length units, validated within [MIN_LENGTH, MAX_LENGTH].
    semi: Vec2,
    /// On-wall band along a ray, length units (see [`ON_WALL_RELATIVE`]).
    snap: f64,
    /// The semi-axes as [`closest_first_quadrant`] takes them, with its constants.
    ordered: OrderedAxes,
}

/// An ellipse's semi-axes larger first (`e0 ≥ e1`, `swap` when that is `(b, a)`), and the
/// constants of [`closest_first_quadrant`] that depend on them alone, computed once (the same
/// operations as in each search before: the same bits): `r0 = (e0/e1)²` and
/// `r0 − 1 = ((e0 − e1)/e1)((e0 + e1)/e1)`, without cancellation.
#[derive(Debug, Clone, Copy)]
struct OrderedAxes {
    swap: bool,
    e0: f64,
    e1: f64,
    r0: f64,
    r0m1: f64,
}

impl OrderedAxes {
    fn new(semi: Vec2) -> OrderedAxes {
        let swap = semi.y > semi.x;
        let (e0, e1) = if swap { (semi.y, semi.x) } else { (semi.x, semi.y) };
        OrderedAxes { swap, e0, e1, r0: (e0 / e1) * (e0 / e1), r0m1: ((e0 - e1) / e1) * ((e0 + e1) / e1) }
    }
}

impl Conic {
    pub(super) fn new(center: Vec2, semi: Vec2) -> Conic {
        let scale = (center.x.abs() + semi.x).max(center.y.abs() + semi.y);
        Conic { center, semi, snap: ON_WALL_RELATIVE * scale, ordered: OrderedAxes::new(semi) }
    }

    fn is_circle(&self) -> bool {
        self.semi.x == self.semi.y
    }

    /// The point of parameter `t`, `(cx + a cos t, cy + b sin t)`.
    pub(super) fn point_at(&self, t: f64) -> Vec2 {
        // libm's cosine and sine (`Vec2::from_angle`), not the platform's: the same outline,
        // and so the same validation and ray margin, on every machine.
        let u = Vec2::from_angle(t);
        Vec2::new(self.center.x + self.semi.x * u.x, self.center.y + self.semi.y * u.y)
    }

    /// `b²/a` with `b` the smaller semi-axis (`r` for a circle).
    pub(super) fn min_radius_of_curvature(&self) -> f64 {
        let (a, b) = (self.semi.x.max(self.semi.y), self.semi.x.min(self.semi.y));
        b * b / a
    }

    /// Strictly inside, with a relative band of [`ON_WALL_RELATIVE`] counted as on the wall.
    pub(super) fn contains(&self, p: Vec2) -> bool {
        let u = (p.x - self.center.x) / self.semi.x;
        let v = (p.y - self.center.y) / self.semi.y;
        u * u + v * v < 1.0 - ON_WALL_RELATIVE
    }

    /// First hit of the ray `origin + t·dir` (`dir` a unit vector), `0 ≤ t ≤ max_range`.
    ///
    /// The affine map `(x, y) ↦ ((x − cx)/a, (y − cy)/b)` takes the ellipse to the unit circle
    /// and the ray to `o' + t·d'` with `d' = (dx/a, dy/b)`, not normalised, so `t` is still the
    /// world distance. Then `|o' + t d'|² = 1` is `A t² + 2B t + C = 0` with `A = d'·d'`,
    /// `B = o'·d'`, `C = |o'|² − 1`, solved without cancellation:
    /// `q = −(B + sign(B)·√(B² − AC))`, roots `q/A` and `C/q`.
    /// A root in `[−snap, snap]` means the origin is on the wall: it counts as 0.
    pub(super) fn cast_ray(&self, origin: Vec2, dir: Vec2, max_range: f64) -> Option<f64> {
        self.seen_from(origin).cast_ray(dir, max_range)
    }

    /// The part of [`Conic::cast_ray`] from `origin` that does not depend on the direction:
    /// `o'` and `C`, for several rays from one point (a ring's).
    pub(super) fn seen_from(&self, origin: Vec2) -> ConicFrom<'_> {
        let (a, b) = (self.semi.x, self.semi.y);
        let o = Vec2::new((origin.x - self.center.x) / a, (origin.y - self.center.y) / b);
        ConicFrom { conic: self, origin, o, qc: o.dot(o) - 1.0 }
    }

    /// Closest point on the curve and its parameter `t` (radians, in (−π, π]).
    pub(super) fn closest_point(&self, p: Vec2) -> (Vec2, f64) {
        let (q, toward) = self.nearest(p, &mut RootTrack::default());
        let t = match toward {
            // The centre of a circle is equidistant from every point: take t = 0.
            None => 0.0,
            // atan2 (libm's, as everywhere) gives −π for (−x, −0); the project wraps to (−π, π].
            Some(v) => wrap_angle(v.angle()),
        };
        (q, t)
    }

    /// Closest point on the curve, without its parameter (`Wall::distance` needs no angle).
    pub(super) fn closest(&self, p: Vec2) -> Vec2 {
        self.nearest(p, &mut RootTrack::default()).0
    }

    /// [`Conic::closest`] with the search started from `root`'s roots of the last searches
    /// (none yet at first), which it extends ([`super::NearestHint`]).
    pub(super) fn closest_from(&self, p: Vec2, root: &mut RootTrack) -> Vec2 {
        self.nearest(p, root).0
    }

    /// Closest point on the curve, and a vector whose angle is its parameter `t` (`None` for
    /// the centre of a circle).
    ///
    /// A point farther than [`FAR`] from the centre is first pulled in to `FAR` along the line
    /// from the centre, so that the scaled quantities of Eberly's method cannot overflow; the
    /// closest point then moves by an angle of order `size/FAR` (at least 1e-6 rad for
    /// validated walls), which no scenario reaches.
    ///
    /// `start` holds the roots the search starts from ([`RootTrack`]; none: from its lower
    /// bound); the root found is added to it when there was one to find (else it is left as
    /// it is).
    fn nearest(&self, p: Vec2, start: &mut RootTrack) -> (Vec2, Option<Vec2>) {
        let mut rel = p - self.center;
        if beyond_far(rel) {
            let dist = rel.norm();
            // Scale each component first: `rel · (FAR/dist)` keeps huge components finite.
            rel = Vec2::new(rel.x / dist * FAR, rel.y / dist * FAR);
        }
        if self.is_circle() {
            let r = self.semi.x;
            let n = rel.norm();
            return if n > 0.0 {
                (self.center + rel * (r / n), Some(rel))
            } else {
                (self.point_at(0.0), None)
            };
        }
        // Eberly's algorithm wants the larger semi-axis first and a point in the first quadrant;
        // symmetry restores the signs.
        let axes = &self.ordered;
        let (y0, y1) = if axes.swap { (rel.y, rel.x) } else { (rel.x, rel.y) };
        let (x0, x1) = closest_first_quadrant(axes, y0.abs(), y1.abs(), start);
        let (x0, x1) = (x0.copysign(y0), x1.copysign(y1));
        let local = if axes.swap { Vec2::new(x1, x0) } else { Vec2::new(x0, x1) };
        (self.center + local, Some(Vec2::new(local.x / self.semi.x, local.y / self.semi.y)))
    }
}

/// An ellipse seen from a ray origin ([`Conic::seen_from`]): casts from there in any direction.
#[derive(Debug, Clone, Copy)]
pub(super) struct ConicFrom<'a> {
    conic: &'a Conic,
    /// The rays' origin, world frame, length units.
    origin: Vec2,
    /// `o'`, the origin in the frame where the ellipse is the unit circle.
    o: Vec2,
    /// `C = |o'|² − 1`.
    qc: f64,
}

impl ConicFrom<'_> {
    /// The rays' origin, world frame, length units.
    pub(super) fn origin(&self) -> Vec2 {
        self.origin
    }

    /// [`Conic::cast_ray`] from the origin along `dir` (a unit vector), `0 ≤ t ≤ max_range`:
    /// the same operations on the same values.
    pub(super) fn cast_ray(&self, dir: Vec2, max_range: f64) -> Option<f64> {
        let c = self.conic;
        let (a, b) = (c.semi.x, c.semi.y);
        let d = Vec2::new(dir.x / a, dir.y / b);
        let qa = d.dot(d);
        let qb = self.o.dot(d);
        let qc = self.qc;
        let disc = qb * qb - qa * qc;
        if disc.is_nan() || disc < 0.0 || qa.is_nan() || qa <= 0.0 {
            return None;
        }
        let q = -(qb + disc.sqrt().copysign(qb));
        let r1 = q / qa;
        // q = 0 only when B = 0 and B² = AC, i.e. C = 0: a tangent ray from a point on the wall.
        let r2 = if q != 0.0 { qc / q } else { r1 };
        let (near, far) = if r1 <= r2 { (r1, r2) } else { (r2, r1) };
        let t = if near >= -c.snap {
            near
        } else if far >= -c.snap {
            far
        } else {
            return None;
        };
        let t = if t <= c.snap { 0.0 } else { t };
        (t.is_finite() && t <= max_range).then_some(t)
    }
}

/// The roots of a sequence of closest-point searches (a robot's, once a period), to start the
/// next one from ([`super::NearestHint`]): the parabola through the last three roots, one step
/// on (`3(u₂ − u₁) + u₀`), or the last root alone while there are fewer, or nothing yet.
///
/// Why extrapolate. A point that moves smoothly moves the root smoothly. Round the paper's
/// path (steps of 0.012), the last root alone is off by about 10⁻⁴ of it and a line through
/// the last two by 10⁻⁷; Newton's error after a step is about the square of its start's, so
/// from those the search settles at its third evaluation (its stopping rule asks for a step
/// within 8 ulps). The parabola is off by 10⁻¹¹–10⁻⁹: the second evaluation settles it
/// (2.0 evaluations on average against 3.0 from the last root,
/// `tests::a_start_nearby_is_quicker_round_the_paper_path`), and the division chain of one
/// evaluation is most of the search's time. A poor start costs only evaluations:
/// [`root_and_evaluations`] takes a start inside its bracket or ignores it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct RootTrack {
    /// The last roots, newest first.
    roots: [Option<f64>; 3],
}

impl RootTrack {
    /// Where the next search starts (`None`: from its bracket's lower bound).
    fn start(&self) -> Option<f64> {
        match self.roots {
            [Some(u2), Some(u1), Some(u0)] => Some(3.0 * (u2 - u1) + u0),
            [last, ..] => last,
        }
    }

    /// Records a search's root.
    fn push(&mut self, u: f64) {
        self.roots = [Some(u), self.roots[0], self.roots[1]];
    }
}

/// Closest point of the ellipse `(x0/e0)² + (x1/e1)² = 1` to `(y0, y1)`, for the semi-axes
/// `axes` (`e0 ≥ e1 > 0`, with `r0` and `r0 − 1`), `y0, y1 ≥ 0`, and the search started from
/// `start`'s roots (which it extends), after D. Eberly, *Distance from a Point to an Ellipse, an Ellipsoid, or a
/// Hyperellipsoid* (Geometric Tools, 2013).
///
/// With `z = (y0/e0, y1/e1)`, `r0 = (e0/e1)²`, the closest point is
/// `x0 = r0 y0/(s + r0)`, `x1 = y1/(s + 1)` for the root `s` of
/// `(r0 z0/(s + r0))² + (z1/(s + 1))² = 1`. Eberly solves for `s`; we solve for `u = s + 1`,
/// because near the major axis `s → −1` and `s + 1` would lose all its digits (a point
/// `1e-17` off the axis of a 3 × 2 ellipse got `x1` wrong by orders of magnitude). In `u`:
/// `G(u) = (n0/(u + r0 − 1))² + (z1/u)² − 1` with `n0 = r0 z0` and `r0 − 1 = (e0² − e1²)/e1²`
/// computed without cancellation; `G` decreases on `u > 0`, and the root is bracketed by
/// `[z1, |(n0, z1)|]` outside the ellipse, `[z1, 1]` inside.
///
/// Points on an axis are the special cases: on the major axis inside the evolute
/// (`e0 y0 < e0² − e1²`) the closest point is off the axis.
fn closest_first_quadrant(axes: &OrderedAxes, y0: f64, y1: f64, start: &mut RootTrack) -> (f64, f64) {
    let OrderedAxes { e0, e1, r0, r0m1, .. } = *axes;
    let z0 = y0 / e0;
    let z1 = y1 / e1;
    // `z1` underflows to 0 only for subnormal `y1`: treat that as on the axis.
    if z1 > 0.0 {
        if z0 > 0.0 {
            let g = z0 * z0 + z1 * z1 - 1.0;
            if g == 0.0 {
                return (y0, y1);
            }
            let u = root_and_evaluations(r0 * z0, r0m1, z1, g, start.start()).0;
            start.push(u);
            (r0 * y0 / (u + r0m1), y1 / u)
        } else {
            (0.0, e1)
        }
    } else {
        let numer0 = e0 * y0;
        let denom0 = (e0 - e1) * (e0 + e1);
        if numer0 < denom0 {
            let xde0 = numer0 / denom0;
            (e0 * xde0, e1 * (1.0 - xde0 * xde0).max(0.0).sqrt())
        } else {
            (e0, 0.0)
        }
    }
}

/// Root `u > 0` of `G(u) = (n0/(u + r0m1))² + (z1/u)² − 1`, with `g` its value at `u = 1`, by
/// Newton's method kept inside a bracket (Numerical Recipes' `rtsafe`).
///
/// `G` decreases and is convex on `u > 0`, so a Newton step from below the root lands below it
/// again, closer, and one from above lands below it. Every evaluation narrows the bracket by
/// the sign of `G`; a Newton step that would leave the bracket, or that is not at most half the
/// step before it (far from the root, where `G ≈ (z1/u)²` and Newton only climbs by half of
/// `u` a step), is replaced by a bisection step: geometric while the bracket spans more than a
/// factor 4 (the root can be as small as `z1`), arithmetic after. It stops when a Newton step
/// is within rounding ([`SETTLED`]) or the bracket holds no float between its ends: 5.7
/// evaluations on average (9 at most) round the paper's offset path, against ≈ 55 for the
/// bisection alone, which this replaced (the answers agree to rounding:
/// `tests::newton_agrees_with_the_bisection`).
#[cfg(test)]
fn root(n0: f64, r0m1: f64, z1: f64, g: f64) -> f64 {
    root_and_evaluations(n0, r0m1, z1, g, None).0
}

/// The root of `root` (a test-only wrapper of this) and the number of evaluations of `G` it
/// took, the search started from `start` where it lies strictly inside the bracket (else from
/// its lower bound, as `root`).
///
/// From any start the iteration is the same safeguarded one: a start above the root makes the
/// upper bound and a Newton step below it, and from there Newton climbs as before. Started
/// near the root (from the leader's last periods' roots, [`RootTrack`]), Newton is in its
/// quadratic range at once: 2.0 evaluations on average along the paper's offset path in
/// steps of its control period (3.0 from the last root alone), against 5.7 from the bound
/// (`tests::a_start_nearby_is_quicker_round_the_paper_path`). The root it settles on agrees
/// with the cold search's to within its stopping rule ([`SETTLED`]), not bit for bit.
fn root_and_evaluations(n0: f64, r0m1: f64, z1: f64, g: f64, start: Option<f64>) -> (f64, usize) {
    // At the root `1 = (n0/w)² + (z1/u)²` with `w = u + r0m1 ≥ u`, so with `h = |(n0, z1)|`:
    // `1 ≤ h²/u²` and `1 ≥ h²/w²`, i.e. `h − r0m1 ≤ u ≤ h`; and `u ≥ z1`, and inside the
    // ellipse `u < 1` (`G(1) = g < 0`). Newton climbs from the lower bound.
    // `Vec2::norm`, not the platform's `f64::hypot`: the same bits on every machine.
    let h = Vec2::new(n0, z1).norm();
    let mut lo = z1.max(h - r0m1);
    let mut hi = if g < 0.0 { h.min(1.0) } else { h };
    let mut u = start.filter(|&s| s > lo && s < hi).unwrap_or(lo);
    let mut last_step = hi - lo;
    // A bisection alone takes about log2(log2(hi/lo)) + 53 steps: 200 is never reached.
    for evaluations in 1..=200 {
        let (q0, q1) = (n0 / (u + r0m1), z1 / u);
        let value = q0 * q0 + q1 * q1 - 1.0;
        if value > 0.0 {
            lo = u;
        } else if value < 0.0 {
            hi = u;
        } else {
            return (u, evaluations);
        }
        // G'(u) = −2 (q0²/(u + r0m1) + q1²/u) < 0.
        let slope = -2.0 * (q0 * q0 / (u + r0m1) + q1 * q1 / u);
        let newton = u - value / slope;
        // A step of a few ulps is the rounding of `G` near its root: nothing left to gain.
        if libm::fabs(newton - u) <= SETTLED * u {
            return (u, evaluations);
        }
        let next = if newton > lo && newton < hi && libm::fabs(newton - u) <= 0.5 * last_step {
            newton
        } else if hi > 4.0 * lo {
            lo.sqrt() * hi.sqrt()
        } else {
            0.5 * (lo + hi)
        };
        if next <= lo || next >= hi {
            return (u, evaluations);
        }
        last_step = libm::fabs(next - u);
        u = next;
    }
    (u, 200)
}

/// A Newton step of at most this fraction of `u` (8 ulps) ends the root's search
/// ([`root_and_evaluations`]).
const SETTLED: f64 = 8.0 * f64::EPSILON;

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The root by bisection alone, every midpoint evaluated (what [`root`] replaced).
    fn bisection_root(n0: f64, r0m1: f64, z1: f64, g: f64) -> f64 {
        let mut lo = z1;
        let mut hi = if g < 0.0 { 1.0 } else { n0.hypot(z1) };
        let mut u = hi;
        for _ in 0..200 {
            u = if hi > 4.0 * lo { lo.sqrt() * hi.sqrt() } else { 0.5 * (lo + hi) };
            if u <= lo || u >= hi {
                break;
            }
            let (q0, q1) = (n0 / (u + r0m1), z1 / u);
            let g = q0 * q0 + q1 * q1 - 1.0;
            if g > 0.0 {
                lo = u;
            } else if g < 0.0 {
                hi = u;
            } else {
                break;
            }
        }
        u
    }

    /// The inputs `closest_first_quadrant` gives [`root`] for the point `(y0, y1)`, if any.
    fn root_inputs(e0: f64, e1: f64, y0: f64, y1: f64) -> Option<(f64, f64, f64, f64)> {
        let (z0, z1) = (y0 / e0, y1 / e1);
        let g = z0 * z0 + z1 * z1 - 1.0;
        (z0 > 0.0 && z1 > 0.0 && g != 0.0).then(|| {
            let r0 = (e0 / e1) * (e0 / e1);
            (r0 * z0, ((e0 - e1) / e1) * ((e0 + e1) / e1), z1, g)
        })
    }

    /// Distance from `(y0, y1)` to the closest point the root `u` gives.
    fn distance_for(e0: f64, e1: f64, y0: f64, y1: f64, r0m1: f64, u: f64) -> f64 {
        let r0 = (e0 / e1) * (e0 / e1);
        let (x0, x1) = (r0 * y0 / (u + r0m1), y1 / u);
        (x0 - y0).hypot(x1 - y1)
    }

    /// The two roots give the same distance to within rounding of the problem's scale.
    fn agree(e0: f64, e1: f64, y0: f64, y1: f64) -> Result<(), String> {
        let Some((n0, r0m1, z1, g)) = root_inputs(e0, e1, y0, y1) else { return Ok(()) };
        let (newton, bisection) = (root(n0, r0m1, z1, g), bisection_root(n0, r0m1, z1, g));
        let d_newton = distance_for(e0, e1, y0, y1, r0m1, newton);
        let d_bisection = distance_for(e0, e1, y0, y1, r0m1, bisection);
        let scale = e0 + y0.hypot(y1);
        if (d_newton - d_bisection).abs() <= 1e-12 * scale {
            Ok(())
        } else {
            Err(format!(
                "({y0}, {y1}) on {e0} × {e1}: {d_newton} vs {d_bisection} (u {newton} vs {bisection})"
            ))
        }
    }

    #[test]
    fn newton_is_quick_round_the_paper_path() {
        // The paper's ellipse (20 × 10), from points on its normals 5 out (the offset path), and
        // a few in and far out: the bisection's answer in at most 12 evaluations (it took ≈ 55).
        let (e0, e1) = (20.0, 10.0);
        let (mut on_path, mut points) = (0, 0);
        for k in 0..=400 {
            let t = core::f64::consts::FRAC_PI_2 * k as f64 / 400.0;
            for d in [-4.0, -0.5, 1e-9, 0.5, 5.0, 50.0] {
                let (c, s) = (libm::cos(t), libm::sin(t));
                let n = Vec2::new(c / e0, s / e1);
                let n = n * (1.0 / n.norm());
                let p = Vec2::new(e0 * c, e1 * s) + n * d;
                let (y0, y1) = (p.x.abs(), p.y.abs());
                agree(e0, e1, y0, y1).unwrap();
                if let Some((n0, r0m1, z1, g)) = root_inputs(e0, e1, y0, y1) {
                    let evaluations = root_and_evaluations(n0, r0m1, z1, g, None).1;
                    if d == 5.0 {
                        on_path += evaluations;
                        points += 1;
                    }
                    assert!(evaluations <= 12, "t {t} d {d}: {evaluations}");
                }
            }
        }
        // Measured: 5.7 on average on the offset path, 9 at most (near the major axis).
        let mean = on_path as f64 / points as f64;
        assert!(mean <= 6.5, "{mean} evaluations on average on the offset path");
    }

    #[test]
    fn a_start_nearby_is_quicker_round_the_paper_path() {
        // The paper's offset path (5 out of the 20 × 10 ellipse) in steps of 0.012 (speed 1.2
        // at dt = 0.01), each search started from the last ones' roots, across the axes.
        let (e0, e1) = (20.0, 10.0);
        let conic = Conic::new(Vec2::ZERO, Vec2::new(e0, e1));
        let (mut warm, mut cold, mut points, mut start, mut hint) =
            (0, 0, 0, RootTrack::default(), RootTrack::default());
        let steps = 10_000;
        for k in 0..steps {
            let t = core::f64::consts::TAU * k as f64 / steps as f64 + 0.1;
            let (c, s) = (libm::cos(t), libm::sin(t));
            let n = Vec2::new(c / e0, s / e1);
            let p = Vec2::new(e0 * c, e1 * s) + n * (5.0 / n.norm());
            let (y0, y1) = (p.x.abs(), p.y.abs());
            let Some((n0, r0m1, z1, g)) = root_inputs(e0, e1, y0, y1) else { continue };
            let (u_warm, evaluations) = root_and_evaluations(n0, r0m1, z1, g, start.start());
            let (u_cold, cold_evaluations) = root_and_evaluations(n0, r0m1, z1, g, None);
            start.push(u_warm);
            let (d_warm, d_cold) =
                (distance_for(e0, e1, y0, y1, r0m1, u_warm), distance_for(e0, e1, y0, y1, r0m1, u_cold));
            assert!((d_warm - d_cold).abs() <= 1e-12 * 5.0, "t {t}: {d_warm} vs {d_cold}");
            // The hint through `Conic::closest_from` is the same search.
            let q = conic.closest_from(p, &mut hint);
            assert!(((p - q).norm() - d_warm).abs() <= 1e-12 * 5.0, "t {t}");
            (warm, cold, points) = (warm + evaluations, cold + cold_evaluations, points + 1);
        }
        let (warm, cold) = (warm as f64 / points as f64, cold as f64 / points as f64);
        // Measured: 2.0 from the extrapolated roots (3.0 from the last root alone), 5.7 from
        // the bound.
        assert!(warm <= 2.05 && cold >= 5.5, "{warm} vs {cold} evaluations on average");
    }

    proptest! {
        /// Newton's root gives the bisection's distance for any ellipse and point: near the
        /// axes, near the centre, on the curve, far out.
        #[test]
        fn newton_agrees_with_the_bisection(
            e in (0.01f64..100.0, 0.01f64..1.0),
            p in (0.0f64..1.0, 0.0f64..1.0),
            scale in proptest::sample::select(vec![1e-6, 0.1, 0.9, 1.0, 1.1, 2.0, 10.0, 1e4, 1e12]),
        ) {
            let (e0, e1) = (e.0, e.0 * e.1);
            let (y0, y1) = (p.0 * e0 * scale, p.1 * e1 * scale);
            for (y0, y1) in [(y0, y1), (y0, y1 * 1e-12), (y0 * 1e-12, y1), (e0 * (1.0 - 1e-15), y1 * 1e-15)] {
                agree(e0, e1, y0, y1).map_err(TestCaseError::fail)?;
            }
        }
    }
}
