//! The wall model of the paper's section 3.1: a buffer of the last `m` wall points in the
//! semi-local frame and a least-squares quadratic `f(x) = a x² + b x + c` through them.

use alloc::vec::Vec;

use crate::math::{Pose, Rotation, Vec2};

/// `f(x) = a x² + b x + c`, the wall in the semi-local frame (length unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quadratic {
    /// Coefficient of x², 1/length.
    pub a: f64,
    /// Coefficient of x, dimensionless.
    pub b: f64,
    /// Constant term, length unit.
    pub c: f64,
}

impl Quadratic {
    /// `f(x)`.
    pub fn value(&self, x: f64) -> f64 {
        (self.a * x + self.b) * x + self.c
    }

    /// `f'(x)`.
    pub fn slope(&self, x: f64) -> f64 {
        2.0 * self.a * x + self.b
    }

    /// `f''`, constant.
    pub fn curvature_term(&self) -> f64 {
        2.0 * self.a
    }
}

/// Why a fit was refused. The caller keeps its last fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum FitError {
    /// Fewer than three distinct x values (the normal equations are singular).
    TooFewDistinctX,
    /// A point was not finite.
    NonFinite,
}

/// Least-squares `y ≈ a x² + b x + c` over `points`.
///
/// x is centred on its mean and scaled by its largest deviation before solving, so that the
/// 3×3 normal equations are well conditioned wherever the points lie in the frame; the
/// coefficients are then mapped back: with `u = (x − x̄)/s` and `y = A u² + B u + C`,
/// `a = A/s²`, `b = B/s − 2 A x̄/s²`, `c = C − B x̄/s + A x̄²/s²`.
/// Refuses (rather than returning a wild curve) when fewer than three distinct x are present:
/// the elimination then meets a pivot below `1e-9` of the data's own scale.
pub fn fit_quadratic(points: &[Vec2]) -> Result<Quadratic, FitError> {
    fit_quadratic_iter(points.iter().copied()).map(|fit| fit.quadratic)
}

/// A fit with what [`fit_quadratic_iter`] computed on the way: enough to bound its residuals
/// without visiting the points again ([`CentredFit::residuals_surely_within`]).
#[derive(Debug, Clone, Copy)]
struct CentredFit {
    /// The fit, in x.
    quadratic: Quadratic,
    /// Number of points.
    n: f64,
    /// x̄ and s of the centring `u = (x − x̄)/s`, length unit.
    mean: f64,
    scale: f64,
    /// `[C, B, A]` of `y = A u² + B u + C`.
    coef: [f64; 3],
    /// Σ u^k, k = 0..4, as summed.
    pow: [f64; 5],
    /// Σ y u^k, k = 0..2, as summed.
    rhs: [f64; 3],
    /// Σ y², as summed.
    sum_y2: f64,
}

/// [`fit_quadratic`] over the points an iterator yields (it is walked several times), so that a
/// subset can be fitted without collecting it.
fn fit_quadratic_iter(points: impl Iterator<Item = Vec2> + Clone) -> Result<CentredFit, FitError> {
    let n = points.clone().count();
    if n < 3 {
        return Err(FitError::TooFewDistinctX);
    }
    // One pass for the sums of x and of y, and the least and greatest x. A non-finite
    // coordinate makes its sum non-finite (∞ and NaN absorb every finite term, and ∞ − ∞ is
    // NaN), so finite sums clear every point; non-finite sums may also come from finite points
    // overflowing, so then each is checked. std's `sum` folds from −0.0 in the same order, so the
    // mean has the bits of `map(|p| p.x).sum()`. The least and greatest x are kept where a
    // point's x ties them (one `minsd` and one `maxsd` each, without a copy): that changes which
    // of +0 and −0 is kept, which the scale's `fabs` below does not see, and a NaN x (then kept)
    // makes the sums NaN, so the fit is refused before they are used.
    let (mut sum_x, mut sum_y) = (-0.0, -0.0);
    let (mut least_x, mut greatest_x) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in points.clone() {
        sum_x += p.x;
        sum_y += p.y;
        least_x = if least_x < p.x { least_x } else { p.x };
        greatest_x = if greatest_x > p.x { greatest_x } else { p.x };
    }
    if !(sum_x.is_finite() && sum_y.is_finite()) && points.clone().any(|p| !p.is_finite()) {
        return Err(FitError::NonFinite);
    }
    let mean = sum_x / n as f64;
    // The scale is `fold(0.0, f64::max)` of the computed |x − mean| over the points (a NaN
    // ignored, as `max` does). Every point is finite here, and rounding is monotone, so the
    // computed x − mean is least at the least x and greatest at the greatest, and its magnitude
    // is greatest at one of the two: the fold over those two is the fold over all, without a
    // pass (`scale_by_pass` in the tests is the pass).
    let mut scale = 0.0;
    for x in [greatest_x, least_x] {
        let d = libm::fabs(x - mean);
        if d > scale {
            scale = d;
        }
    }
    if scale <= 0.0 {
        return Err(FitError::TooFewDistinctX);
    }
    // Normal equations M·[C, B, A] = r with M_jk = Σ u^{j+k}, r_j = Σ y u^j. The powers are
    // built as u, u·u, (u·u)·u, ((u·u)·u)·u and summed point by point in order; Σ u⁰ is n
    // (exact) and Σ y u⁰ is Σ y.
    // Σ y² is only for the residual bound; it is summed beside the rest and changes none of it.
    // Σ y is `sum_y + 0.0`: the first pass added the same terms in the same order, from −0.0
    // instead of +0.0, and the two folds agree from the first nonzero term on (`±0 + t = t`);
    // while every term is a zero, the fold from +0.0 is +0.0 and the other ±0, which `+ 0.0`
    // makes +0.0 (leaving every other value as it is).
    let (mut pow, mut rhs, mut sum_y2) = ([n as f64, 0.0, 0.0, 0.0, 0.0], [sum_y + 0.0, 0.0, 0.0], 0.0);
    for p in points {
        let u = (p.x - mean) / scale;
        let u2 = u * u;
        let u3 = u2 * u;
        pow[1] += u;
        pow[2] += u2;
        pow[3] += u3;
        pow[4] += u3 * u;
        rhs[1] += p.y * u;
        rhs[2] += p.y * u2;
        sum_y2 += p.y * p.y;
    }
    let mut m = [
        [pow[0], pow[1], pow[2], rhs[0]],
        [pow[1], pow[2], pow[3], rhs[1]],
        [pow[2], pow[3], pow[4], rhs[2]],
    ];
    let coef = solve3(&mut m, 1e-9 * n as f64).ok_or(FitError::TooFewDistinctX)?;
    let (c0, b0, a0) = (coef[0], coef[1], coef[2]);
    let (s, s2) = (scale, scale * scale);
    let quadratic = Quadratic {
        a: a0 / s2,
        b: b0 / s - 2.0 * a0 * mean / s2,
        c: c0 - b0 * mean / s + a0 * mean * mean / s2,
    };
    Ok(CentredFit { quadratic, n: n as f64, mean, scale, coef, pow, rhs, sum_y2 })
}

impl CentredFit {
    /// True only when every residual `|y − f(x)|` of the fit's points, as
    /// [`fit_quadratic_trimmed`] computes it from [`Quadratic::value`], is `≤ gate`: then its
    /// gate pass over the points would find them all inliers. Judged from the sums alone
    /// (a few dozen operations instead of a pass over the points); false when it cannot tell.
    ///
    /// With `u_i` the computed `(x_i − x̄)/s` (so `|u_i| ≤ 1`: `s` is the largest computed
    /// `|x_i − x̄|`, and the same subtraction gives `u_i`), `P(u) = A u² + B u + C` and
    /// `e_i = y_i − P(u_i)`, least squares gives, exactly in real arithmetic,
    ///
    /// `S = Σ e_i² = Σy² − 2(C·Σy + B·Σyu + A·Σyu²) + Σ_jk c_j c_k Σu^{j+k}`,
    ///
    /// so `|e_i| ≤ √S` for every point. The residual that the gate pass computes differs from
    /// `|e_i|` by rounding only, bounded as follows (ε = 2⁻⁵³ the unit roundoff, `n` points,
    /// `Σ|c| = |A| + |B| + |C|`, `m = |x̄|/s`):
    ///
    /// - the sums: each term of Σu^k, Σyu^k, Σy² carries at most 3 roundings and a sum of `n`
    ///   terms `n − 1` more, relative to the sum of the terms' magnitudes; with `|u| ≤ 1`,
    ///   `Σ|y| ≤ √(nΣy²)` and `2ab ≤ a² + b²`, every term of `S` is within
    ///   `Σy² + n(Σ|c|)²` in magnitude, so `S` as evaluated here (15 more operations) is
    ///   off by at most `4(n + 32)·ε·(Σy² + n(Σ|c|)²)`;
    /// - x against u: the stored `a, b, c` are the exact map-back of `A, B, C` (see
    ///   [`fit_quadratic`]) up to 5 roundings each, `u_i` is `(x_i − x̄)/s` up to 2, and
    ///   `Quadratic::value`'s Horner steps and the subtraction from `y` add 5 more, each
    ///   relative to terms bounded by `Σ|c|·(2m + 3)²` (as `|x|/s ≤ m + 1 + 2ε`): at most
    ///   `17ε·Σ|c|·(2m + 3)²` in all, taken as `D = 64ε·Σ|c|·(2m + 3)²`.
    ///
    /// Underflow adds at most 2⁻¹⁰⁷⁴ per operation, which the `f64::MIN_POSITIVE` terms cover.
    /// So with `R = gate·(1 − 2⁻⁴⁰) − D > 0` and `S + err ≤ R²·(1 − 2⁻⁴⁰)`, each computed
    /// residual is at most `(√S_exact + D)(1 + ε) ≤ gate`. Any NaN or infinity on the way makes
    /// a comparison false, and the caller checks the points one by one.
    fn residuals_surely_within(&self, gate: f64) -> bool {
        const EPS: f64 = f64::EPSILON / 2.0;
        const MARGIN: f64 = 1.0 - 1.0 / (1u64 << 40) as f64;
        let (n, [c0, b0, a0], pow, rhs) = (self.n, self.coef, self.pow, self.rhs);
        let quadratic_form = c0 * c0 * pow[0]
            + b0 * b0 * pow[2]
            + a0 * a0 * pow[4]
            + 2.0 * (c0 * b0 * pow[1] + c0 * a0 * pow[2] + b0 * a0 * pow[3]);
        let sum_sq = self.sum_y2 - 2.0 * (c0 * rhs[0] + b0 * rhs[1] + a0 * rhs[2]) + quadratic_form;
        let coef_abs = libm::fabs(c0) + libm::fabs(b0) + libm::fabs(a0);
        let tiny = f64::MIN_POSITIVE * (1.0 + coef_abs) * (1.0 + coef_abs);
        let sum_err = 4.0 * (n + 32.0) * (EPS * (self.sum_y2 + n * coef_abs * coef_abs) + tiny);
        let spread = 2.0 * libm::fabs(self.mean) / self.scale + 3.0;
        let shift = 64.0 * (EPS * coef_abs * spread * spread + tiny);
        let room = gate * MARGIN - shift;
        room > 0.0 && sum_sq + sum_err <= room * room * MARGIN
    }
}

/// A least-squares fit that ignores outliers: fit all points, then refit without those whose
/// residual `|y − f(x)|` exceeds `max(3 · 1.4826 · median|r|, gate)` (three robust standard
/// deviations, the MAD estimate, but never below `gate`, length unit).
///
/// Range sensors return outliers (a uniform random range, the Robotarium's 1.4 %) that drag a
/// plain least-squares quadratic far from the wall; one trimming pass removes them. With
/// `gate = 0` nothing is trimmed; a `gate` of a fraction of `d_w` leaves clean data untouched
/// (its residuals are the quadratic's own misfit, far below the gate).
///
/// `scratch` holds the residuals for the median; it is only filled when some residual exceeds
/// `gate` (the threshold is at least `gate`, so otherwise every point is an inlier and the first
/// fit is the answer), and it keeps its capacity between calls, so that a caller that passes the
/// same buffer each period allocates nothing in steady state.
pub fn fit_quadratic_trimmed(
    points: &[Vec2],
    gate: f64,
    scratch: &mut Vec<f64>,
) -> Result<Quadratic, FitError> {
    let centred = fit_quadratic_iter(points.iter().copied())?;
    // The bound decides most clean windows without a pass; it never says "within" wrongly.
    if gate.is_nan() || gate <= 0.0 || centred.residuals_surely_within(gate) {
        return Ok(centred.quadratic);
    }
    without_outliers(points, centred.quadratic, gate, scratch)
}

/// The trimming of [`fit_quadratic_trimmed`] after its first fit `first`, for a `gate > 0`: the
/// gate pass, then the refit without the outliers.
fn without_outliers(
    points: &[Vec2],
    first: Quadratic,
    gate: f64,
    scratch: &mut Vec<f64>,
) -> Result<Quadratic, FitError> {
    let residual = |p: &Vec2| libm::fabs(p.y - first.value(p.x));
    if points.iter().all(|p| residual(p) <= gate) {
        return Ok(first);
    }
    scratch.clear();
    scratch.extend(points.iter().map(residual));
    let mid = scratch.len() / 2;
    let (_, median, _) = scratch.select_nth_unstable_by(mid, f64::total_cmp);
    let threshold = (3.0 * 1.4826 * *median).max(gate);
    let inliers = points.iter().copied().filter(|p| residual(p) <= threshold);
    if inliers.clone().count() == points.len() {
        return Ok(first);
    }
    // Too few inliers left to fit: keep the first fit rather than none.
    fit_quadratic_iter(inliers).map(|fit| fit.quadratic).or(Ok(first))
}

/// Gaussian elimination with partial pivoting on an augmented 3×4 matrix; `None` when a pivot
/// falls below `min_pivot` (a rank-deficient system).
fn solve3(m: &mut [[f64; 4]; 3], min_pivot: f64) -> Option<[f64; 3]> {
    for col in 0..3 {
        let pivot_row = (col..3).max_by(|&i, &j| libm::fabs(m[i][col]).total_cmp(&libm::fabs(m[j][col])))?;
        m.swap(col, pivot_row);
        let pivot = m[col][col];
        if pivot.is_nan() || libm::fabs(pivot) <= min_pivot {
            return None;
        }
        let pivot_row = m[col];
        for row in m.iter_mut().skip(col + 1) {
            let f = row[col] / pivot;
            for (r, p) in row.iter_mut().zip(pivot_row.iter()).skip(col) {
                *r -= f * p;
            }
        }
    }
    let mut x = [0.0; 3];
    for row in (0..3).rev() {
        let mut acc = m[row][3];
        for k in row + 1..3 {
            acc -= m[row][k] * x[k];
        }
        x[row] = acc / m[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// The last `capacity` wall points, in the current semi-local frame (oldest overwritten first),
/// with the sums of their least-squares fit kept up to date as they come and go
/// ([`PointBuffer::fit_quadratic_trimmed`]).
#[derive(Debug, Clone)]
pub struct PointBuffer {
    points: Vec<Vec2>,
    next: usize,
    capacity: usize,
    moments: RunningMoments,
}

impl PointBuffer {
    /// An empty buffer that keeps at most `capacity` points (at least 1).
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        PointBuffer {
            points: Vec::with_capacity(capacity),
            next: 0,
            capacity,
            moments: RunningMoments::STALE,
        }
    }

    /// Adds a point, dropping the oldest when full.
    pub fn push(&mut self, p: Vec2) {
        if self.points.len() < self.capacity {
            self.points.push(p);
        } else {
            let old = core::mem::replace(&mut self.points[self.next], p);
            self.moments.remove(old);
        }
        self.moments.add(p, self.capacity);
        self.next = if self.next + 1 == self.capacity { 0 } else { self.next + 1 };
    }

    /// The stored points, in no particular order.
    pub fn points(&self) -> &[Vec2] {
        &self.points
    }

    /// Number of stored points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when no point is stored.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Moves every point into the frame of `new_origin` (a pose given in the current frame):
    /// `p' = R(ψ)·(p − p_R1)`, DESIGN.md §4 (translate first, then rotate). The fit's sums are
    /// taken afresh at the next fit.
    pub fn change_frame(&mut self, new_origin: Pose) {
        // `new_origin.inverse_transform_point(p)` of each point, the rotation computed once
        // (the same bits: see `Rotation`).
        let (at, to_new) = (new_origin.position(), Rotation::new(-new_origin.phi));
        for p in &mut self.points {
            *p = to_new.apply(*p - at);
        }
        self.moments = RunningMoments::STALE;
    }

    /// Forgets every point.
    pub fn clear(&mut self) {
        self.points.clear();
        self.next = 0;
        self.moments = RunningMoments::STALE;
    }

    /// [`fit_quadratic_trimmed`] of the stored points, its first fit (and the bound that spares
    /// the gate pass) from the sums of the normal equations, kept up to date as points are
    /// pushed and overwritten and taken afresh after a frame change, instead of two passes over
    /// the points each call. It agrees with [`fit_quadratic_trimmed`] up to rounding (not bit
    /// for bit); where the sums cannot settle the fit (non-finite or overflowing points, nearly
    /// coincident x, a singular system) it is [`fit_quadratic_trimmed`] itself. The refit
    /// without outliers is the same pass over the inliers.
    pub fn fit_quadratic_trimmed(
        &mut self,
        gate: f64,
        scratch: &mut Vec<f64>,
    ) -> Result<Quadratic, FitError> {
        let Some(first) = self.fit_by_moments() else {
            return fit_quadratic_trimmed(&self.points, gate, scratch);
        };
        let n = self.points.len() as f64;
        if gate.is_nan() || gate <= 0.0 || self.moments.residuals_surely_within(n, &first, gate) {
            return Ok(first);
        }
        without_outliers(&self.points, first, gate, scratch)
    }

    /// The least-squares fit from the running sums, taken afresh first when they are stale, or
    /// when they are not and cannot settle the fit; `None` when even fresh ones cannot.
    fn fit_by_moments(&mut self) -> Option<Quadratic> {
        let n = self.points.len();
        if n < 3 {
            return None;
        }
        if self.moments.stale {
            self.moments = RunningMoments::sum(&self.points);
            return self.moments.fit(n as f64);
        }
        self.moments.fit(n as f64).or_else(|| {
            self.moments = RunningMoments::sum(&self.points);
            self.moments.fit(n as f64)
        })
    }
}

/// The sums of the least-squares fit over a [`PointBuffer`]'s points, kept up to date as points
/// are pushed and overwritten: with `t = x − x_r` about a reference `x_r`,
/// `sums = [Σt, Σt², Σt³, Σt⁴, Σy, Σyt, Σyt², Σy²]`.
///
/// **The solve.** The fit shifts the sums to the present mean `x̄ = x_r + d`, `d = Σt/n`, exactly
/// in real arithmetic for any `d`: `Σ(t − d)^k = Σ_j C(k, j)(−d)^{k−j} Σt^j`, and scales by
/// `W + |d|`, `W` the largest `|t|` of any point added since the last pass: a bound on the
/// largest deviation `|x − x̄|` (that deviation itself, up to rounding, on fresh sums), so it
/// solves [`fit_quadratic`]'s centred and scaled normal equations with `|u| ≤ 1`, its pivot
/// test the same. A scale above the largest deviation only shrinks the higher moments, so
/// nearly degenerate windows are refused at least as readily; where it refuses,
/// [`fit_quadratic`] decides (as it does for non-finite or overflowing sums).
///
/// **Conditioning and drift.** `x_r` is the points' mean when the sums were last taken from
/// scratch (a pass over the points), which happens at the first fit after a frame change or a
/// clear, once `capacity` points have been pushed since (so the reference is never older than
/// one window), and whenever the kept sums are ill-conditioned (below). Each term enters a sum
/// once and leaves it once, computed with the same bits both times, so after `m` additions and
/// subtractions since the last pass a sum of at most `n` terms of magnitude at most `A` is within
/// `γ_m·n·A` of the exact sum of its present terms (`γ_m = mε/(1 − mε)`, ε = 2⁻⁵³), with
/// `m ≤ n + 2·capacity ≤ 3·capacity`: the drift is bounded by the window, not by the run. The
/// shifted k-th moment is then off by at most about `(m + 8)ε·n·(W + |d|)^k ≤ (m + 8)ε·n·(2W)^k`,
/// against its own size `n·s^k` (`s` the RMS deviation). Kept sums are used only while `W ≤ 8s`
/// (else they are taken afresh, about the mean, and used whatever their `W/s`: they are then the
/// two-pass computation), so the scaled moments are off by at most `(m + 8)ε·16⁴` relative:
/// below 2·10⁻⁸ for W1's 300 points, and in practice far less (roundings do not all add up);
/// the proptest `moment_fit_is_the_two_pass_fit_up_to_rounding` measures it.
#[derive(Debug, Clone, Copy)]
struct RunningMoments {
    /// `x_r`, length unit.
    reference: f64,
    sums: [f64; 8],
    /// The largest `|t|` and `|y|` of the points added since the last pass, those overwritten
    /// since included, length unit.
    reach_t: f64,
    reach_y: f64,
    /// Additions and subtractions of a point's terms into `sums` since the last pass, its own
    /// included.
    updates: u64,
    /// Points pushed since the last pass.
    pushes: usize,
    /// The sums are not kept (a frame change, a clear or `capacity` pushes since the last pass):
    /// the next fit takes them afresh.
    stale: bool,
}

impl RunningMoments {
    /// Sums to be taken afresh.
    const STALE: RunningMoments = RunningMoments {
        reference: 0.0,
        sums: [0.0; 8],
        reach_t: 0.0,
        reach_y: 0.0,
        updates: 0,
        pushes: 0,
        stale: true,
    };

    /// The sums over `points` about their mean (a non-finite point makes them non-finite).
    fn sum(points: &[Vec2]) -> RunningMoments {
        let reference = points.iter().map(|p| p.x).sum::<f64>() / points.len() as f64;
        let mut moments = RunningMoments { reference, stale: false, ..RunningMoments::STALE };
        for &p in points {
            moments.include(p);
        }
        moments
    }

    /// The terms of `p`: `[t, t², t³, t⁴, y, yt, yt², y²]`, the same bits each time for a point.
    fn terms(&self, p: Vec2) -> [f64; 8] {
        let t = p.x - self.reference;
        let t2 = t * t;
        let t3 = t2 * t;
        [t, t2, t3, t3 * t, p.y, p.y * t, p.y * t2, p.y * p.y]
    }

    /// Adds `p`'s terms (a point's `t` and `y` as its terms' `t` and `y`: a NaN is not kept in
    /// the reaches, but it makes the sums NaN, which then cannot be used).
    fn include(&mut self, p: Vec2) {
        let terms = self.terms(p);
        for (sum, term) in self.sums.iter_mut().zip(terms) {
            *sum += term;
        }
        let (t, y) = (libm::fabs(terms[0]), libm::fabs(p.y));
        self.reach_t = if t > self.reach_t { t } else { self.reach_t };
        self.reach_y = if y > self.reach_y { y } else { self.reach_y };
        self.updates += 1;
    }

    /// A point pushed into a buffer of `capacity`.
    fn add(&mut self, p: Vec2, capacity: usize) {
        if self.stale {
            return;
        }
        self.include(p);
        self.pushes += 1;
        if self.pushes >= capacity {
            self.stale = true;
        }
    }

    /// A point overwritten (added since the last pass, or summed by it).
    fn remove(&mut self, p: Vec2) {
        if self.stale {
            return;
        }
        let terms = self.terms(p);
        for (sum, term) in self.sums.iter_mut().zip(terms) {
            *sum -= term;
        }
        self.updates += 1;
    }

    /// The least-squares fit over the `n` points the sums are of (see the type's doc); `None`
    /// when the sums are not finite, their spread is nil, the system is singular, or (sums kept
    /// since their pass) the spread is too small against `W` for them to be well conditioned.
    fn fit(&self, n: f64) -> Option<Quadratic> {
        const CONDITIONING: f64 = 8.0;
        let [s1, s2, s3, s4, r0, r1, r2, _] = self.sums;
        let d = s1 / n;
        // Σ(t − d)^k and Σy(t − d)^k, k = 1..4, by Horner in d.
        let c1 = s1 - d * n;
        let c2 = s2 + d * (-2.0 * s1 + d * n);
        let c3 = s3 + d * (-3.0 * s2 + d * (3.0 * s1 - d * n));
        let c4 = s4 + d * (-4.0 * s3 + d * (6.0 * s2 + d * (-4.0 * s1 + d * n)));
        let y1 = r1 - d * r0;
        let y2 = r2 + d * (-2.0 * r1 + d * r0);
        // False for a NaN too. Fresh sums are about the mean (`d` is a rounding), and are taken
        // whatever their `W/s`.
        let conditioned =
            self.pushes == 0 || self.reach_t * self.reach_t * n <= CONDITIONING * CONDITIONING * c2;
        if !(c2 > 0.0 && conditioned) {
            return None;
        }
        let scale = self.reach_t + libm::fabs(d);
        let (s, s2, s3) = (scale, scale * scale, scale * scale * scale);
        let (u1, u2, u3, u4) = (c1 / s, c2 / s2, c3 / s3, c4 / (s2 * s2));
        let mut m = [[n, u1, u2, r0], [u1, u2, u3, y1 / s], [u2, u3, u4, y2 / s2]];
        let [c0, b0, a0] = solve3(&mut m, 1e-9 * n)?;
        let mean = self.reference + d;
        Some(Quadratic {
            a: a0 / s2,
            b: b0 / s - 2.0 * a0 * mean / s2,
            c: c0 - b0 * mean / s + a0 * mean * mean / s2,
        })
    }

    /// True only when every residual `|y − f(x)|` of the `n` points the sums are of, as
    /// [`fit_quadratic_trimmed`]'s gate pass computes it for `f`, is `≤ gate` (any `f`: the
    /// fit of the sums or not). From the sums alone; false when it cannot tell.
    ///
    /// With `t_i` the computed `x_i − x_r` of point i (its terms' `t`), `Q(t) = q₂t² + q₁t + q₀`
    /// any real coefficients and `e_i = y_i − Q(t_i)`, exactly in real arithmetic
    ///
    /// `S = Σ e_i² = Σy² − 2(q₀Σy + q₁Σyt + q₂Σyt²) + Σ_jk q_j q_k Σt^{j+k}`  (`Σt⁰ = n`),
    ///
    /// so `|e_i| ≤ √S` for every point. Here `q` is `f` moved to `t`, computed as
    /// `q₂ = a`, `q₁ = b + 2a·x_r`, `q₀ = c + b·x_r + a·x_r·x_r`. The bounds (ε = 2⁻⁵³,
    /// `W`, `Y` the largest `|t|`, `|y|` of every point added since the last pass, `m` the
    /// additions and subtractions since then; see [`RunningMoments`]):
    ///
    /// - the sums: a term is off by at most 3 roundings (`γ₃` of its size), and the running sum
    ///   of the present terms by `γ_m·n·A` (`A` the largest term: `W^k`, `Y·W^k`, `Y²`); weighted
    ///   by `|q|` as in `S` that is at most `γ_{m+4}·n·G²` with `G = Y + |q₀| + |q₁|W + |q₂|W²`,
    ///   and evaluating `S` (at most 10 roundings on a path, on terms whose magnitudes add up
    ///   to at most `n·G²` too) adds `γ₁₆·n·G²`: `S` is off by at most `2(m + 20)ε·n·G²`
    ///   (for `mε < 2⁻¹³`, asked below);
    /// - `t` against x: with `τ_i = x_i − x_r` exactly, `|t_i − τ_i| ≤ ε|τ_i|`, so
    ///   `|Q(t_i) − Q(τ_i)| ≤ ε|τ_i|(|q₁| + 2|q₂|W')`, `W' = W(1 + 2ε)`; `Q(τ)` is `f(x)` up to the
    ///   roundings of `q₀` (3) and `q₁` (2), and Horner's value of `f(x_i)` is off by `γ₄`.
    ///   With `X = |x_r| + W'` (so `|x_i| ≤ X`) and `F = |a|X² + |b|X + |c|`, these are at
    ///   most `(4 + 3 + 4 + 4)(1 + 2⁻⁴⁰)ε·F` in all (`|τ_i||q₁| ≤ 2F(1 + γ₂)`,
    ///   `|τ_i|·|q₂|W' ≤ F`), taken as `D = 64ε·F` (which also covers the roundings of `F`);
    ///   the subtraction from y rounds once more, relative to the residual.
    ///
    /// Underflow adds at most 2⁻¹⁰⁷⁵ per product, carried by at most two `q`s, four `X`s and
    /// two `y`s, which the `f64::MIN_POSITIVE` terms cover. So with `R = gate·(1 − 2⁻⁴⁰) − D > 0`
    /// and `S + err ≤ R²·(1 − 2⁻⁴⁰)`, each computed residual is at most
    /// `(√S_exact + D)(1 + ε) ≤ gate` (the margins 2⁻⁴⁰ cover the test's own roundings, and
    /// `F ≤ MAX/2` keeps Horner's steps finite). Any NaN or infinity on the way makes a
    /// comparison false, and the caller checks the points one by one.
    fn residuals_surely_within(&self, n: f64, f: &Quadratic, gate: f64) -> bool {
        const EPS: f64 = f64::EPSILON / 2.0;
        const MARGIN: f64 = 1.0 - 1.0 / (1u64 << 40) as f64;
        let (x_r, w, y) = (self.reference, self.reach_t, self.reach_y);
        let m = self.updates as f64;
        let [s1, s2, s3, s4, r0, r1, r2, sum_y2] = self.sums;
        let (q2, q1, q0) = (f.a, f.b + 2.0 * f.a * x_r, f.c + f.b * x_r + f.a * x_r * x_r);
        let quadratic_form =
            q0 * q0 * n + q1 * q1 * s2 + q2 * q2 * s4 + 2.0 * (q0 * q1 * s1 + q0 * q2 * s2 + q1 * q2 * s3);
        let sum_sq = sum_y2 - 2.0 * (q0 * r0 + q1 * r1 + q2 * r2) + quadratic_form;
        let x_reach = libm::fabs(x_r) + w * (1.0 + 4.0 * EPS);
        let coef_abs = libm::fabs(f.a) + libm::fabs(f.b) + libm::fabs(f.c);
        let q_abs = libm::fabs(q0) + libm::fabs(q1) + libm::fabs(q2);
        let (one_x, one_c) = (1.0 + x_reach, 1.0 + y + q_abs + coef_abs);
        let tiny = f64::MIN_POSITIVE * (one_x * one_x) * (one_x * one_x) * (one_c * one_c);
        let g = y + libm::fabs(q0) + libm::fabs(q1) * w + libm::fabs(q2) * w * w;
        let sum_err = 2.0 * (m + 20.0) * n * (EPS * g * g + tiny);
        let value_reach = (libm::fabs(f.a) * x_reach + libm::fabs(f.b)) * x_reach + libm::fabs(f.c);
        let shift = 64.0 * (EPS * value_reach + tiny);
        let room = gate * MARGIN - shift;
        m * EPS < 1.0 / 8192.0
            && value_reach <= f64::MAX / 2.0
            && sum_sq.is_finite()
            && sum_err.is_finite()
            && room > 0.0
            && sum_sq + sum_err <= room * room * MARGIN
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn exact_parabola_is_recovered_far_from_the_origin() {
        // Centring and scaling keep a parabola exact even 1e4 units from the origin.
        let q = Quadratic { a: 0.3, b: -2.0, c: 7.0 };
        let pts: Vec<Vec2> =
            (0..50).map(|i| 1e4 + 0.1 * i as f64).map(|x| Vec2::new(x, q.value(x))).collect();
        let f = fit_quadratic(&pts).unwrap();
        for x in [1e4, 1e4 + 2.5, 1e4 + 4.9] {
            assert!((f.value(x) - q.value(x)).abs() < 1e-5 * q.value(x).abs());
        }
        assert!((f.a - 0.3).abs() < 1e-6);
    }

    #[test]
    fn two_distinct_x_are_refused() {
        let pts = [Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(2.0, 3.0), Vec2::new(2.0, 3.5)];
        assert_eq!(fit_quadratic(&pts), Err(FitError::TooFewDistinctX));
        assert_eq!(fit_quadratic(&pts[..2]), Err(FitError::TooFewDistinctX));
        let nan = [Vec2::new(f64::NAN, 0.0), Vec2::new(1.0, 1.0), Vec2::new(2.0, 3.0)];
        assert_eq!(fit_quadratic(&nan), Err(FitError::NonFinite));
    }

    #[test]
    fn least_squares_line_through_noisy_symmetric_points() {
        // y = x ± 1 alternating at x = −2..2 (5 points): the best quadratic has residual
        // mean zero; by symmetry a = 0 is not forced, so check the normal equations instead.
        let pts: Vec<Vec2> =
            (-2..=2).map(|i| Vec2::new(i as f64, i as f64 + if i % 2 == 0 { 1.0 } else { -1.0 })).collect();
        let f = fit_quadratic(&pts).unwrap();
        for k in 0..3 {
            let g: f64 = pts.iter().map(|p| (f.value(p.x) - p.y) * p.x.powi(k)).sum();
            assert!(g.abs() < 1e-12, "normal equation {k}: {g}");
        }
    }

    #[test]
    fn buffer_keeps_the_last_points_and_changes_frame() {
        let mut b = PointBuffer::new(3);
        for i in 0..5 {
            b.push(Vec2::new(i as f64, 0.0));
        }
        let mut xs: Vec<f64> = b.points().iter().map(|p| p.x).collect();
        xs.sort_by(f64::total_cmp);
        assert_eq!(xs, [2.0, 3.0, 4.0]);
        // New frame at (2, 0) turned by π/2: the point (4, 0) is 2 ahead → (0, −2).
        b.change_frame(Pose::new(2.0, 0.0, core::f64::consts::FRAC_PI_2));
        assert!(b.points().iter().any(|p| (p.x - 0.0).abs() < 1e-12 && (p.y + 2.0).abs() < 1e-12));
    }

    #[test]
    fn trimmed_fit_ignores_outliers_and_leaves_clean_data_alone() {
        // The wall y = 0.05 x² sampled at 200 points, 6 of them replaced by wild ranges.
        let q = Quadratic { a: 0.05, b: 0.0, c: -2.0 };
        let mut pts: Vec<Vec2> =
            (0..200).map(|i| -5.0 + 0.05 * i as f64).map(|x| Vec2::new(x, q.value(x))).collect();
        for (k, y) in [(10, 8.0), (50, -9.0), (90, 4.0), (120, 11.0), (150, -6.0), (190, 7.5)] {
            pts[k].y = y;
        }
        let plain = fit_quadratic(&pts).unwrap();
        let robust = fit_quadratic_trimmed(&pts, 0.5, &mut Vec::new()).unwrap();
        // Plain least squares is pulled off by tenths; the trimmed fit is exact again.
        assert!((plain.value(0.0) - q.value(0.0)).abs() > 0.05);
        for x in [-5.0, 0.0, 4.9] {
            assert!((robust.value(x) - q.value(x)).abs() < 1e-9, "x = {x}");
        }
        // Clean data: the same fit as plain least squares, bit for bit.
        let clean: Vec<Vec2> = (0..50).map(|i| i as f64 * 0.1).map(|x| Vec2::new(x, q.value(x))).collect();
        assert_eq!(fit_quadratic_trimmed(&clean, 0.5, &mut Vec::new()), fit_quadratic(&clean));
    }

    /// The fit as first written (a pass per quantity, powers by a loop), for the bit-for-bit
    /// test of the fused passes.
    fn reference_fit(points: &[Vec2]) -> Result<Quadratic, FitError> {
        let n = points.len();
        if n < 3 {
            return Err(FitError::TooFewDistinctX);
        }
        if points.iter().any(|p| !p.is_finite()) {
            return Err(FitError::NonFinite);
        }
        let mean = points.iter().map(|p| p.x).sum::<f64>() / n as f64;
        let scale = points.iter().map(|p| libm::fabs(p.x - mean)).fold(0.0, f64::max);
        if scale <= 0.0 {
            return Err(FitError::TooFewDistinctX);
        }
        let mut pow = [0.0f64; 5];
        let mut rhs = [0.0f64; 3];
        for p in points {
            let u = (p.x - mean) / scale;
            let mut uk = 1.0;
            for (k, slot) in pow.iter_mut().enumerate() {
                *slot += uk;
                if k < 3 {
                    rhs[k] += p.y * uk;
                }
                uk *= u;
            }
        }
        let mut m = [
            [pow[0], pow[1], pow[2], rhs[0]],
            [pow[1], pow[2], pow[3], rhs[1]],
            [pow[2], pow[3], pow[4], rhs[2]],
        ];
        let coef = solve3(&mut m, 1e-9 * n as f64).ok_or(FitError::TooFewDistinctX)?;
        let (c0, b0, a0) = (coef[0], coef[1], coef[2]);
        let (s, s2) = (scale, scale * scale);
        Ok(Quadratic {
            a: a0 / s2,
            b: b0 / s - 2.0 * a0 * mean / s2,
            c: c0 - b0 * mean / s + a0 * mean * mean / s2,
        })
    }

    fn bits(q: Result<Quadratic, FitError>) -> Result<[u64; 3], FitError> {
        q.map(|q| [q.a.to_bits(), q.b.to_bits(), q.c.to_bits()])
    }

    proptest! {
        /// The fused passes give the reference's coefficients bit for bit (and its errors).
        #[test]
        fn fused_fit_has_the_bits_of_the_reference(
            pts in proptest::collection::vec((-30.0f64..30.0, -10.0f64..10.0), 0..400),
            repeat_x in proptest::bool::ANY,
            poison in proptest::option::of((0usize..400, proptest::sample::select(alloc::vec![
                f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308, -1e308, f64::MAX,
            ]), proptest::bool::ANY)),
        ) {
            let mut pts: Vec<Vec2> = pts.iter().map(|&(x, y)| Vec2::new(if repeat_x { libm::round(x) } else { x }, y)).collect();
            // A non-finite or huge coordinate somewhere (huge ones overflow the sums).
            if let Some((k, v, in_x)) = poison {
                let k = k % pts.len().max(1);
                if let Some(p) = pts.get_mut(k) {
                    if in_x { p.x = v } else { p.y = v }
                }
                if v.is_finite() {
                    pts.extend_from_slice(&[Vec2::new(v, v), Vec2::new(v, -v)]);
                }
            }
            prop_assert_eq!(bits(fit_quadratic(&pts)), bits(reference_fit(&pts)));
        }
    }

    /// Signed zeros, where the first pass's Σy (from −0.0) and the least and greatest x (kept
    /// on ties) could differ from the reference's: all-zero y of either sign or mixed, x with
    /// both zeros among them, ties at the extremes, and a NaN x that is not the first.
    #[test]
    fn signed_zeros_and_ties_keep_the_bits_of_the_reference() {
        let xs: [&[f64]; 4] = [
            &[-0.0, 0.0, 1.0, 2.0, -0.0],
            &[0.0, -0.0, -1.0, -1.0, 3.0],
            &[-2.0, -0.0, 0.0, 0.0, -2.0],
            &[1.0, 2.0, 2.0, 1.0, 0.5],
        ];
        let ys: [&[f64]; 5] = [
            &[-0.0; 5],
            &[0.0; 5],
            &[-0.0, 0.0, -0.0, 0.0, -0.0],
            &[0.0, -0.0, 1.0, -1.0, -0.0],
            &[3.0, -0.0, 2.5, 0.0, 1.0],
        ];
        let mut fitted = 0;
        for x in xs {
            for y in ys {
                let pts: Vec<Vec2> = x.iter().zip(y).map(|(&x, &y)| Vec2::new(x, y)).collect();
                assert_eq!(bits(fit_quadratic(&pts)), bits(reference_fit(&pts)), "{pts:?}");
                // Σy as the moments' pass would sum it from +0.0.
                let sum_y = pts.iter().fold(0.0, |sum, p| sum + p.y);
                if let Ok(fit) = fit_quadratic_iter(pts.iter().copied()) {
                    assert_eq!(fit.rhs[0].to_bits(), sum_y.to_bits(), "{pts:?}");
                    fitted += 1;
                }
                let mut poisoned = pts.clone();
                poisoned[2].x = f64::NAN;
                assert_eq!(fit_quadratic(&poisoned), Err(FitError::NonFinite));
            }
        }
        // Three of the four x sets have three distinct values.
        assert_eq!(fitted, 15);
    }

    /// The largest residual as `fit_quadratic_trimmed`'s gate pass computes it (NaN if any is).
    fn max_residual(points: &[Vec2], q: &Quadratic) -> f64 {
        let mut worst = 0.0f64;
        for p in points {
            let r = libm::fabs(p.y - q.value(p.x));
            if r.is_nan() {
                return f64::NAN;
            }
            worst = worst.max(r);
        }
        worst
    }

    #[test]
    fn residual_bound_decides_a_clean_window_and_refuses_a_tight_gate() {
        // An arc of the paper's ellipse (semi-axes 20 and 10) in a frame near it, 300 points:
        // its quadratic misfit is far below a gate of 0.2, and the bound sees that.
        let pts: Vec<Vec2> = (0..300)
            .map(|i| -1.3 + 0.01 * i as f64)
            .map(|t: f64| Vec2::new(20.0 * libm::sin(t / 5.0) - 3.0, 5.0 + 10.0 * (1.0 - libm::cos(t / 5.0))))
            .collect();
        let fit = fit_quadratic_iter(pts.iter().copied()).unwrap();
        let worst = max_residual(&pts, &fit.quadratic);
        assert!(worst < 1e-2, "misfit {worst}");
        assert!(fit.residuals_surely_within(0.2));
        // A gate below the largest residual: the bound must not claim it.
        assert!(!fit.residuals_surely_within(worst * 0.999));
    }

    proptest! {
        /// The bound never claims a window whose gate pass would find a residual above the gate
        /// (gates from far below to just above the largest residual; clean, noisy and wild data,
        /// far from the origin or not).
        #[test]
        fn residual_bound_is_never_wrong(
            coef in (-0.5f64..0.5, -3.0f64..3.0, -10.0f64..10.0),
            x0 in proptest::sample::select(alloc::vec![0.0, 3.0, -40.0, 1e3, 1e6]),
            width in proptest::sample::select(alloc::vec![1e-6, 1e-3, 1.0, 30.0]),
            noise in proptest::sample::select(alloc::vec![0.0, 1e-12, 1e-6, 1e-3, 0.1, 3.0]),
            jitter in proptest::collection::vec((0.0f64..1.0, -1.0f64..1.0), 3..400),
            gate_factor in proptest::sample::select(alloc::vec![0.5, 0.999, 1.0, 1.001, 1.5, 10.0, 1e6]),
        ) {
            let q = Quadratic { a: coef.0, b: coef.1, c: coef.2 };
            let pts: Vec<Vec2> = jitter
                .iter()
                .map(|&(t, e)| {
                    let x = x0 + width * t;
                    Vec2::new(x, q.value(x) + noise * e)
                })
                .collect();
            if let Ok(fit) = fit_quadratic_iter(pts.iter().copied()) {
                let worst = max_residual(&pts, &fit.quadratic);
                let gate = worst * gate_factor;
                if fit.residuals_surely_within(gate) {
                    prop_assert!(worst <= gate, "claimed {} within {}", worst, gate);
                }
                // The trimmed fit is what it was without the bound: the gate pass's answer.
                let slow = if worst <= gate { Ok(fit.quadratic) } else { reference_trimmed(&pts, gate) };
                if gate > 0.0 {
                    prop_assert_eq!(bits(fit_quadratic_trimmed(&pts, gate, &mut Vec::new())), bits(slow));
                }
            }
        }
    }

    /// `fit_quadratic_trimmed` without the residual bound (its points' pass only).
    fn reference_trimmed(points: &[Vec2], gate: f64) -> Result<Quadratic, FitError> {
        let first = fit_quadratic(points)?;
        let residual = |p: &Vec2| libm::fabs(p.y - first.value(p.x));
        if points.iter().all(|p| residual(p) <= gate) {
            return Ok(first);
        }
        let mut r: Vec<f64> = points.iter().map(residual).collect();
        let mid = r.len() / 2;
        let (_, median, _) = r.select_nth_unstable_by(mid, f64::total_cmp);
        let threshold = (3.0 * 1.4826 * *median).max(gate);
        let inliers: Vec<Vec2> = points.iter().copied().filter(|p| residual(p) <= threshold).collect();
        if inliers.len() == points.len() {
            return Ok(first);
        }
        fit_quadratic(&inliers).or(Ok(first))
    }

    /// The scale as a pass over the points computes it.
    fn scale_by_pass(points: &[Vec2]) -> f64 {
        let mean = points.iter().map(|p| p.x).sum::<f64>() / points.len() as f64;
        points.iter().map(|p| libm::fabs(p.x - mean)).fold(0.0, f64::max)
    }

    proptest! {
        /// The scale from the least and greatest x has the bits of the pass over every point
        /// (clustered, spread, far from the origin, ±0, one value repeated).
        #[test]
        fn scale_from_the_extremes_is_the_pass(
            xs in proptest::collection::vec(-1.0f64..1.0, 3..300),
            offset in proptest::sample::select(alloc::vec![0.0, -0.0, 1.0, -7.5, 1e8, 1e300]),
            spread in proptest::sample::select(alloc::vec![0.0, 1e-300, 1e-12, 1.0, 1e6]),
        ) {
            let pts: Vec<Vec2> = xs.iter().map(|&x| Vec2::new(offset + spread * x, x)).collect();
            let fit = fit_quadratic_iter(pts.iter().copied());
            let scale = scale_by_pass(&pts);
            match fit {
                Ok(fit) => prop_assert_eq!(fit.scale.to_bits(), scale.to_bits()),
                // Refused for no spread (or a singular system, which needs a spread).
                Err(_) => prop_assert!(scale <= 0.0 || fit_quadratic(&pts) == reference_fit(&pts)),
            }
        }
    }

    proptest! {
        #[test]
        fn fit_satisfies_normal_equations(ys in proptest::collection::vec(-10.0f64..10.0, 3..40), x0 in -100.0f64..100.0) {
            let pts: Vec<Vec2> = ys.iter().enumerate().map(|(i, &y)| Vec2::new(x0 + 0.3 * i as f64, y)).collect();
            let f = fit_quadratic(&pts).unwrap();
            for k in 0..3 {
                let g: f64 = pts.iter().map(|p| (f.value(p.x) - p.y) * (p.x - x0).powi(k)).sum();
                let scale: f64 = pts.iter().map(|p| p.y.abs() * (p.x - x0).abs().powi(k) + 1.0).sum();
                prop_assert!(g.abs() < 1e-7 * scale, "k={} g={}", k, g);
            }
        }
    }

    /// A wall stream fed to a buffer: `q`'s points, `x` advancing by `step` a point from `x0`
    /// with a jitter of `width`, `noise` on y, every `outlier_every`th y thrown `10·(1 + |q|)`
    /// off, and the frame moved at the pushes in `switches` (by a small turn and shift, as the
    /// leader's switches do). `check` sees the buffer after every push.
    #[derive(Debug)]
    struct Stream {
        q: Quadratic,
        x0: f64,
        step: f64,
        width: f64,
        noise: f64,
        outlier_every: usize,
        switches: Vec<(usize, Pose)>,
    }

    impl Stream {
        fn feed(&self, capacity: usize, jitter: &[(f64, f64)], mut check: impl FnMut(&PointBuffer, usize)) {
            let mut buffer = PointBuffer::new(capacity);
            let mut frame = Pose::new(0.0, 0.0, 0.0);
            for (k, &(t, e)) in jitter.iter().enumerate() {
                if let Some(&(_, by)) = self.switches.iter().find(|(at, _)| *at == k) {
                    buffer.change_frame(by);
                    let origin = frame.transform_point(by.position());
                    frame = Pose::new(origin.x, origin.y, frame.phi + by.phi);
                }
                let x = self.x0 + self.step * k as f64 + self.width * t;
                let off = if self.outlier_every > 0 && k % self.outlier_every == 0 {
                    10.0 * (1.0 + libm::fabs(self.q.value(x))) * e.signum()
                } else {
                    self.noise * e
                };
                buffer.push(frame.inverse_transform_point(Vec2::new(x, self.q.value(x) + off)));
                check(&buffer, k);
            }
        }
    }

    fn stream() -> impl Strategy<Value = (Stream, usize, Vec<(f64, f64)>)> {
        (
            (-0.5f64..0.5, -3.0f64..3.0, -10.0f64..10.0),
            proptest::sample::select(alloc::vec![0.0, 3.0, -40.0, 1e3, 1e5]),
            proptest::sample::select(alloc::vec![0.0, 1e-3, 0.004, 0.05]),
            proptest::sample::select(alloc::vec![1e-2, 0.1, 1.0, 5.0]),
            proptest::sample::select(alloc::vec![0.0, 1e-9, 1e-3, 0.1]),
            proptest::sample::select(alloc::vec![0usize, 7, 70]),
            proptest::collection::vec((0usize..1200, -0.5f64..0.5, -0.5f64..0.5, -0.3f64..0.3), 0..6),
            3usize..320,
            proptest::collection::vec((0.0f64..1.0, -1.0f64..1.0), 3..1200),
        )
            .prop_map(|(coef, x0, step, width, noise, outlier_every, switches, capacity, jitter)| {
                let switches =
                    switches.into_iter().map(|(k, dx, dy, dphi)| (k, Pose::new(dx, dy, dphi))).collect();
                let q = Quadratic { a: coef.0, b: coef.1, c: coef.2 };
                (Stream { q, x0, step, width, noise, outlier_every, switches }, capacity, jitter)
            })
    }

    /// The normal equations' residual of `f` over `points`, relative: the largest over k of
    /// `|Σ(f(x) − y)u^k| / Σ(|y| + F(x))|u|^k` with `u = (x − x̄)/max|x − x̄|` and
    /// `F(x) = |a|x² + |b||x| + |c|` (what rounding `f(x)` alone leaves): the backward error of
    /// a fit, whatever the conditioning of the points.
    fn normal_residual(points: &[Vec2], f: &Quadratic) -> f64 {
        let mean = points.iter().map(|p| p.x).sum::<f64>() / points.len() as f64;
        let scale = points.iter().fold(0.0f64, |m, p| m.max(libm::fabs(p.x - mean)));
        let size =
            |x: f64| (libm::fabs(f.a) * libm::fabs(x) + libm::fabs(f.b)) * libm::fabs(x) + libm::fabs(f.c);
        (0..3)
            .map(|k| {
                let (mut g, mut total) = (0.0, 0.0);
                for p in points {
                    let uk = libm::pow((p.x - mean) / scale, f64::from(k));
                    g += (f.value(p.x) - p.y) * uk;
                    total += (libm::fabs(p.y) + size(p.x)) * libm::fabs(uk);
                }
                libm::fabs(g) / total
            })
            .fold(0.0, f64::max)
    }

    /// How far apart two fits are over `points`, relative to the data's scale (`1 + max|y|`),
    /// beyond what rounding their coefficients in x already allows: `16ε(|a|x² + |b||x| + |c|)`
    /// of each (a window of width 10⁻² at x = 10⁵ has `c` of the order of `a·10¹⁰`, and the
    /// two-pass fit rounds it too).
    fn fit_gap(points: &[Vec2], f: &Quadratic, g: &Quadratic) -> f64 {
        let scale = 1.0 + points.iter().fold(0.0f64, |m, p| m.max(libm::fabs(p.y)));
        let size = |q: &Quadratic, x: f64| {
            (libm::fabs(q.a) * libm::fabs(x) + libm::fabs(q.b)) * libm::fabs(x) + libm::fabs(q.c)
        };
        let gap = |p: &Vec2| {
            libm::fabs(f.value(p.x) - g.value(p.x)) - 8.0 * f64::EPSILON * (size(f, p.x) + size(g, p.x))
        };
        points.iter().fold(0.0f64, |m, p| m.max(gap(p))) / scale
    }

    proptest! {
        /// The fit from the running sums is the two-pass fit of the same points up to rounding,
        /// after many pushes, overwrites and frame changes, for windows far from the origin too,
        /// and refused only where the two-pass fit is. Backward: its normal equations hold to
        /// 10⁻¹³ relative ([`normal_residual`]; seen up to 3.4·10⁻¹⁵ over 20 000 cases, the
        /// two-pass fit's own order). Forward: within 10⁻⁸ of the data's scale of the two-pass
        /// fit over the window ([`fit_gap`]; seen up to 1.1·10⁻¹⁰ over 20 000 cases, where a y
        /// outlier turned by a frame change lies far out in x, a window ill-conditioned for
        /// both: in the one such case checked in exact arithmetic the sums' fit was the nearer,
        /// 5.7·10⁻⁹ off against 8.1·10⁻⁹).
        #[test]
        fn moment_fit_is_the_two_pass_fit_up_to_rounding((stream, capacity, jitter) in stream()) {
            let (mut backward, mut gap) = (0.0f64, 0.0f64);
            stream.feed(capacity, &jitter, |buffer, k| {
                if k % 5 != 0 {
                    return;
                }
                let points = buffer.points();
                let by_moments = buffer.clone().fit_by_moments();
                match (by_moments, fit_quadratic(points)) {
                    (Some(f), Ok(g)) => {
                        backward = backward.max(normal_residual(points, &f));
                        gap = gap.max(fit_gap(points, &f, &g));
                    }
                    // The two-pass fit decides where the sums cannot.
                    (None, _) => {}
                    (Some(_), Err(_)) => gap = f64::INFINITY,
                }
            });
            prop_assert!(backward <= 1e-13, "backward error {:e}", backward);
            prop_assert!(gap <= 1e-8, "gap {:e}", gap);
        }

        /// The bound of the running sums never claims a window whose gate pass would find a
        /// residual above the gate, after many pushes and overwrites, with frame changes, clean,
        /// noisy and with outliers, far from the origin or not; and the buffer's trimmed fit is
        /// the gate pass's answer.
        #[test]
        fn moment_residual_bound_is_never_wrong(
            (stream, capacity, jitter) in stream(),
            gate_factor in proptest::sample::select(alloc::vec![0.5, 0.999, 1.0, 1.001, 1.5, 10.0, 1e6]),
        ) {
            let mut failure = None;
            stream.feed(capacity, &jitter, |buffer, k| {
                if k % 5 != 0 || failure.is_some() {
                    return;
                }
                let mut buffer = buffer.clone();
                let points = buffer.points().to_vec();
                let Some(first) = buffer.fit_by_moments() else { return };
                let worst = max_residual(&points, &first);
                let gate = worst * gate_factor;
                let within = worst <= gate;
                if buffer.moments.residuals_surely_within(points.len() as f64, &first, gate) && !within {
                    failure = Some(alloc::format!("claimed {worst} within {gate} at push {k}"));
                }
                if gate > 0.0 {
                    let slow = if within { Ok(first) } else { without_outliers(&points, first, gate, &mut Vec::new()) };
                    let fast = buffer.clone().fit_quadratic_trimmed(gate, &mut Vec::new());
                    if bits(fast) != bits(slow) {
                        failure = Some(alloc::format!("trimmed fit {fast:?} against {slow:?} at push {k}"));
                    }
                }
            });
            prop_assert!(failure.is_none(), "{}", failure.unwrap_or_default());
        }
    }

    /// W1's window: an arc of the paper's ellipse swept by three sensors into a buffer of 300,
    /// the frame moved now and then; the running sums' bound decides every refit at W1's gate
    /// (0.5), as the two-pass fit's does, without a gate pass.
    #[test]
    fn moment_residual_bound_decides_w1_windows() {
        let mut buffer = PointBuffer::new(300);
        let mut frame = Pose::new(0.0, 0.0, 0.0);
        let mut decided = 0;
        for k in 0..3000 {
            if k % 600 == 599 {
                let by = Pose::new(2.4, 0.1, 0.05);
                buffer.change_frame(by);
                let origin = frame.transform_point(by.position());
                frame = Pose::new(origin.x, origin.y, frame.phi + by.phi);
            }
            let t = 0.002 * k as f64 + 0.001 * (k % 3) as f64 - 1.3;
            let wall = Vec2::new(20.0 * libm::sin(t / 5.0), 5.0 + 10.0 * (1.0 - libm::cos(t / 5.0)));
            buffer.push(frame.inverse_transform_point(wall));
            if k >= 150 && k % 15 == 0 {
                let first = buffer.fit_by_moments().unwrap();
                let misfit = max_residual(buffer.points(), &first);
                assert!(misfit < 1e-2, "push {k}: misfit {misfit}");
                assert!(buffer.moments.residuals_surely_within(buffer.len() as f64, &first, 0.5), "push {k}");
                decided += 1;
            }
        }
        assert_eq!(decided, 190);
    }

    /// A non-finite point: the buffer's fit is the slice fit's refusal while the point is kept,
    /// and a fit again once it is overwritten; the sums are taken afresh after the frame moves.
    #[test]
    fn moment_fit_falls_back_and_recovers() {
        let q = Quadratic { a: 0.05, b: 0.2, c: -5.0 };
        let mut buffer = PointBuffer::new(50);
        for k in 0..200 {
            let x = 0.02 * k as f64;
            let y = if k == 120 { f64::NAN } else { q.value(x) };
            buffer.push(Vec2::new(x, y));
            let fit = buffer.fit_quadratic_trimmed(0.5, &mut Vec::new());
            if (120..170).contains(&k) {
                assert_eq!(fit, Err(FitError::NonFinite), "push {k}");
            } else if k >= 2 {
                let fit = fit.unwrap();
                assert!(fit_gap(buffer.points(), &fit, &q) < 1e-12, "push {k}: {fit:?}");
            }
        }
        buffer.change_frame(Pose::new(3.0, -5.0, 0.1));
        assert!(buffer.moments.stale);
        let fit = buffer.fit_quadratic_trimmed(0.5, &mut Vec::new()).unwrap();
        assert!(!buffer.moments.stale && buffer.moments.pushes == 0);
        assert_eq!(bits(Ok(fit)), bits(buffer.clone().fit_by_moments().ok_or(FitError::NonFinite)));
        let reference = fit_quadratic(buffer.points()).unwrap();
        assert!(fit_gap(buffer.points(), &fit, &reference) < 1e-12);
        // Two distinct x: refused, as the two-pass fit does.
        let mut few = PointBuffer::new(10);
        for x in [1.0, 1.0, 2.0, 2.0, 2.0] {
            few.push(Vec2::new(x, x));
        }
        assert_eq!(few.fit_quadratic_trimmed(0.5, &mut Vec::new()), Err(FitError::TooFewDistinctX));
    }
}
