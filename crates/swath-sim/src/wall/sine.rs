//! Sine walls `y = offset + A sin(f x)`, `x ∈ [x0, x1]`: a sampled polyline for ray casts,
//! refined on the true curve for closest points.

use core::f64::consts::TAU;

use swath_core::math::Vec2;

use super::SINE_TOLERANCE;
use super::chain::Chain;

/// Segments of a uniform x sampling whose chords stay within [`SINE_TOLERANCE`] of the curve.
///
/// Linear interpolation over a step `h` is off by at most `max|y''|·h²/8 = |A| f² h²/8`
/// vertically, hence at most that perpendicularly too. So `n = ⌈w·f·√(|A|/(8·tol))⌉` segments
/// for a width `w`; 1 for a straight sine (`A = 0` or `f = 0`). May be huge or infinite: the
/// caller compares it with the allowed maximum before building anything.
pub(super) fn segments_needed(amplitude: f64, frequency: f64, x_range: (f64, f64)) -> f64 {
    if amplitude == 0.0 || frequency == 0.0 {
        return 1.0;
    }
    let width = x_range.1 - x_range.0;
    (width * frequency * (amplitude.abs() / (8.0 * SINE_TOLERANCE)).sqrt()).ceil().max(1.0)
}

/// `n + 1` uniformly spaced abscissae from `x0` to exactly `x1`.
fn abscissae(x_range: (f64, f64), n: usize) -> impl Iterator<Item = f64> {
    let (x0, x1) = x_range;
    (0..=n).map(move |k| if k == n { x1 } else { x0 + (x1 - x0) * (k as f64 / n as f64) })
}

#[derive(Debug, Clone)]
pub(super) struct SineWall {
    offset: f64,
    amplitude: f64,
    frequency: f64,
    x_range: (f64, f64),
    /// Sampling step, length units.
    step: f64,
    /// `|A| f² step²/8`, length units.
    tolerance: f64,
    chain: Chain,
}

impl SineWall {
    /// A validated sine sampled with `n ≥ 1` segments.
    pub(super) fn new(
        offset: f64,
        amplitude: f64,
        frequency: f64,
        x_range: (f64, f64),
        n: usize,
    ) -> SineWall {
        // libm's sine, not the platform's (here and below): the same wall on every machine.
        let y = |x: f64| offset + amplitude * libm::sin(frequency * x);
        let points: Vec<Vec2> = abscissae(x_range, n).map(|x| Vec2::new(x, y(x))).collect();
        let step = (x_range.1 - x_range.0) / n as f64;
        let fh = frequency * step;
        SineWall {
            offset,
            amplitude,
            frequency,
            x_range,
            step,
            tolerance: amplitude.abs() * fh * fh / 8.0,
            chain: Chain::new(&points, false),
        }
    }

    fn y(&self, x: f64) -> f64 {
        self.offset + self.amplitude * libm::sin(self.frequency * x)
    }

    pub(super) fn chain(&self) -> &Chain {
        &self.chain
    }

    pub(super) fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// `1/(|A| f²)`, infinite for a straight sine.
    pub(super) fn min_radius_of_curvature(&self) -> f64 {
        if self.amplitude == 0.0 || self.frequency == 0.0 {
            f64::INFINITY
        } else {
            1.0 / (self.amplitude.abs() * self.frequency * self.frequency)
        }
    }

    /// 64 segments per period, between 1 and 100 000.
    pub(super) fn outline(&self) -> Vec<Vec2> {
        let width = self.x_range.1 - self.x_range.0;
        let n = if self.amplitude == 0.0 || self.frequency == 0.0 {
            1
        } else {
            // Finite and ≥ 0 for validated input; the clamp bounds the cast.
            (width * self.frequency / TAU * 64.0).ceil().clamp(1.0, 100_000.0) as usize
        };
        abscissae(self.x_range, n).map(|x| Vec2::new(x, self.y(x))).collect()
    }

    /// Closest point on the true curve to `p` (finite).
    ///
    /// The sampled polyline's closest point `q` is within [`SineWall::tolerance`] of the curve
    /// and of the true minimum, so the curve point at `q.x` is within 2·tolerance of optimal.
    /// It is refined on `[q.x − 2h, q.x + 2h]` (clipped to the range, `h` the step) by
    /// minimising `φ(x) = (x − px)² + (y(x) − py)²`: its half-derivative
    /// `g = (x − px) + (y − py) y'`, `g' = 1 + y'² + (y − py) y''`, is solved by Newton steps
    /// kept inside a sign-change bracket (bisection otherwise). The best of that root, the
    /// bracket ends and `q.x` is returned, so refinement never makes the answer worse.
    pub(super) fn closest_point(&self, p: Vec2) -> Vec2 {
        let (q, _) = self.chain.closest_point_and_segment(p);
        let (x0, x1) = self.x_range;
        let xq = q.x.clamp(x0, x1);
        let lo = (xq - 2.0 * self.step).max(x0);
        let hi = (xq + 2.0 * self.step).min(x1);
        let (a, f) = (self.amplitude, self.frequency);
        let g = |x: f64| {
            let (s, c) = libm::sincos(f * x);
            let dy = self.offset + a * s - p.y;
            let slope = a * f * c;
            let curv = -a * f * f * s;
            (x - p.x + dy * slope, 1.0 + slope * slope + dy * curv)
        };
        let phi = |x: f64| {
            let dx = x - p.x;
            let dy = self.y(x) - p.y;
            dx * dx + dy * dy
        };
        let mut best = xq;
        let mut consider = |x: f64| {
            if phi(x) < phi(best) {
                best = x;
            }
        };
        consider(lo);
        consider(hi);
        let (g_lo, g_hi) = (g(lo).0, g(hi).0);
        if g_lo < 0.0 && g_hi > 0.0 {
            let (mut left, mut right) = (lo, hi);
            let mut x = xq.clamp(lo, hi);
            for _ in 0..100 {
                let (gx, dg) = g(x);
                if gx == 0.0 {
                    break;
                }
                if gx < 0.0 {
                    left = x;
                } else {
                    right = x;
                }
                let newton = x - gx / dg;
                let next =
                    if dg > 0.0 && newton > left && newton < right { newton } else { 0.5 * (left + right) };
                let done = (next - x).abs() <= 1e-15 * (x.abs() + self.step);
                x = next;
                if done || right - left <= 1e-15 * (x.abs() + self.step) {
                    break;
                }
            }
            consider(x);
        }
        Vec2::new(best, self.y(best))
    }
}
