//! Plain geometric types and the one angle-wrapping function used everywhere.
//!
//! All lengths are in the scenario's length unit (the paper's scenarios use an unnamed unit;
//! the Khepera presets use metres); all angles are in radians, counter-clockwise.

use core::f64::consts::{PI, TAU};
use core::ops::{Add, Mul, Neg, Sub};

/// A point or vector in the plane. Units: the scenario's length unit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec2 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
}

/// The least sum of squares that [`Vec2::norm`] takes the root of (`10⁻²⁹⁰`, about `2⁻⁹⁶³`):
/// below it a square may have underflowed by more than a negligible part of the sum.
pub const NORM_SQUARES_LEAST: f64 = 1e-290;

impl Vec2 {
    /// The zero vector.
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };

    /// A vector from its components.
    pub const fn new(x: f64, y: f64) -> Self {
        Vec2 { x, y }
    }

    /// The unit vector at `angle` radians from +x.
    #[inline]
    pub fn from_angle(angle: f64) -> Self {
        Rotation::new(angle).unit()
    }

    /// Euclidean length, `√(x² + y²)`: within `2.3·10⁻¹⁶` of the exact length, relative, and
    /// never below the larger component.
    ///
    /// Why. Where the computed `s = x² + y²` is at least [`NORM_SQUARES_LEAST`] and finite,
    /// neither square overflowed, and one that underflowed is off by at most `2⁻¹⁰⁷·s`; the
    /// three roundings make `s = (x² + y²)(1 + η)` with `|η| ≤ 2ε + ε²` (`ε = 2⁻⁵³`), so
    /// `√s` is within `(1 ± ε)` of the length and its rounding adds one more `ε`. A correctly
    /// rounded `√` of the rounded `x²` is `|x|` exactly, and adding `y² ≥ 0` can only raise it.
    /// Elsewhere (tiny, huge, infinite or NaN parts) it is `libm::hypot`, whose scaling avoids
    /// the under- and overflow (faithful: within an ulp, and `+∞` for an infinite part, NaN
    /// included). Both are the same bits on every machine (`√` is correctly rounded). This
    /// replaced an inlined copy of libm's `hypot` everywhere: W1 −7.0 %, W3 −7.6 % of the
    /// instructions (BENCHMARKS.md, eighth pass).
    #[inline]
    pub fn norm(self) -> f64 {
        let s = self.dot(self);
        if (NORM_SQUARES_LEAST..f64::INFINITY).contains(&s) {
            libm::sqrt(s)
        } else {
            hypot_scaled(self.x, self.y)
        }
    }

    /// Dot product.
    #[inline]
    pub fn dot(self, other: Vec2) -> f64 {
        self.x * other.x + self.y * other.y
    }

    /// z component of the cross product `self × other`.
    #[inline]
    pub fn cross(self, other: Vec2) -> f64 {
        self.x * other.y - self.y * other.x
    }

    /// Angle of the vector from +x, in (−π, π]: `libm::atan2(y, x)`, bit for bit, its usual
    /// case inlined ([`Vec2::angle_and_opposite`] says how).
    #[inline]
    pub fn angle(self) -> f64 {
        match self.atan2_ordinary() {
            Some((z, m)) => atan2_pick(z, m),
            None => libm::atan2(self.y, self.x),
        }
    }

    /// `(self.angle(), (-self).angle())`: the angles of the vector and of its opposite, with
    /// the bits of two `atan2` calls for the cost of about one.
    ///
    /// libm's `atan2(y, x)` (FreeBSD's `e_atan2.c`) reduces to `z = atan(|y/x|)` and then picks
    /// `z`, `−z`, `π − (z − π_lo)` or `(z − π_lo) − π` by the signs of `x` and `y`. Negating
    /// both flips both signs and leaves `|y/x|` unchanged (IEEE division is exact in sign), so
    /// the opposite's angle is the other case of the same `z`. The special cases of `atan2`
    /// (a zero, infinite or NaN component, `|x| = 1`, a ratio beyond `2^±64`) take the two
    /// calls; a test checks every case against `atan2` bit for bit.
    #[inline]
    pub fn angle_and_opposite(self) -> (f64, f64) {
        match self.atan2_ordinary() {
            // The opposite's quadrant is `m ^ 3`.
            Some((z, m)) => (atan2_pick(z, m), atan2_pick(z, m ^ 3)),
            None => (libm::atan2(self.y, self.x), libm::atan2(-self.y, -self.x)),
        }
    }

    /// libm's `atan2(y, x)` before its choice by quadrant, `(z, m)` with `z = atan(|y/x|)`
    /// and `m = 2·sign(x) + sign(y)` (1 for negative), where none of its special cases applies
    /// ([`Vec2::angle_and_opposite`]); `None` where one may.
    // Always inlined: left to LLVM, it was called out of line (W3 +4.3 % instructions).
    #[inline(always)]
    fn atan2_ordinary(self) -> Option<(f64, u32)> {
        let (y, x) = (self.y, self.x);
        let (ix, iy) = ((x.to_bits() >> 32) as u32 & 0x7fff_ffff, (y.to_bits() >> 32) as u32 & 0x7fff_ffff);
        // Normal numbers, by the exponent bits of the high words: finite and nonzero (subnormals
        // take libm's call as well, which is never wrong, only slower).
        let normal = |i: u32| i.wrapping_sub(0x0010_0000) < 0x7fe0_0000;
        let ordinary = normal(ix)
            && normal(iy)
            && libm::fabs(x) != 1.0
            && ix.wrapping_add(64 << 20) >= iy
            && iy.wrapping_add(64 << 20) >= ix;
        if !ordinary {
            return None;
        }
        // As `atan2` numbers the quadrants.
        let m = u32::from(y.is_sign_negative()) | (u32::from(x.is_sign_negative()) << 1);
        Some((atan(libm::fabs(y / x)), m))
    }

    /// The vector rotated by `angle` radians counter-clockwise.
    #[inline]
    pub fn rotated(self, angle: f64) -> Self {
        Rotation::new(angle).apply(self)
    }

    /// True when both components are finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }

    /// True when both components have the same bits as `other`'s: unlike `==`, this tells −0
    /// from 0 (whose sines and quotients differ), so a computation from one gives the bits of
    /// the same computation from the other.
    #[inline]
    pub fn same_bits(self, other: Vec2) -> bool {
        self.x.to_bits() == other.x.to_bits() && self.y.to_bits() == other.y.to_bits()
    }
}

/// A rotation by a fixed angle, its sine and cosine computed once: [`Vec2::rotated`] and
/// [`Vec2::from_angle`] are a rotation made afresh, so one kept and applied to several vectors
/// gives each the same bits for one `sincos`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rotation {
    sin: f64,
    cos: f64,
}

impl Rotation {
    /// The rotation by `angle` radians counter-clockwise.
    #[inline]
    pub fn new(angle: f64) -> Self {
        // One argument reduction for both; the same bits as `sin` and `cos` apart (libm's
        // `sincos`, its usual cases inlined).
        let (sin, cos) = sincos(angle);
        Rotation { sin, cos }
    }

    /// `v` rotated.
    #[inline]
    pub fn apply(self, v: Vec2) -> Vec2 {
        Vec2::new(self.cos * v.x - self.sin * v.y, self.sin * v.x + self.cos * v.y)
    }

    /// `v` rotated back, by the transpose: `(cos·x + sin·y, cos·y − sin·x)`, a world-frame
    /// vector in the body frame of a robot heading along [`Rotation::unit`].
    #[inline]
    pub fn apply_inverse(self, v: Vec2) -> Vec2 {
        Vec2::new(self.cos * v.x + self.sin * v.y, self.cos * v.y - self.sin * v.x)
    }

    /// The unit vector at the angle, `(cos, sin)`.
    #[inline]
    pub fn unit(self) -> Vec2 {
        Vec2::new(self.cos, self.sin)
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    #[inline]
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}

impl Sub for Vec2 {
    type Output = Vec2;
    #[inline]
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}

impl Neg for Vec2 {
    type Output = Vec2;
    #[inline]
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}

impl Mul<f64> for Vec2 {
    type Output = Vec2;
    #[inline]
    fn mul(self, k: f64) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}

/// A planar pose: position and heading.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// x position, length unit.
    pub x: f64,
    /// y position, length unit.
    pub y: f64,
    /// Heading, radians counter-clockwise from the frame's +x axis.
    pub phi: f64,
}

impl Pose {
    /// A pose from its components.
    pub const fn new(x: f64, y: f64, phi: f64) -> Self {
        Pose { x, y, phi }
    }

    /// The position part.
    #[inline]
    pub fn position(self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }

    /// Unit vector along the heading.
    #[inline]
    pub fn heading(self) -> Vec2 {
        Vec2::from_angle(self.phi)
    }

    /// A point given in this pose's body frame (x forward, y left), expressed in the pose's frame.
    #[inline]
    pub fn transform_point(self, body: Vec2) -> Vec2 {
        self.position() + body.rotated(self.phi)
    }

    /// A point given in this pose's frame, expressed in the body frame of the pose.
    ///
    /// This is the paper's frame change of section 3.2 with the order corrected
    /// (DESIGN.md §4): translate first, then rotate, `p' = R(ψ)·(p − p_R1)` with
    /// `R(ψ) = [[cos ψ, sin ψ], [−sin ψ, cos ψ]]`.
    #[inline]
    pub fn inverse_transform_point(self, p: Vec2) -> Vec2 {
        (p - self.position()).rotated(-self.phi)
    }

    /// A pose given in this pose's frame, expressed relative to this pose (`self⁻¹ ∘ other`).
    pub fn relative(self, other: Pose) -> Pose {
        let p = self.inverse_transform_point(other.position());
        Pose::new(p.x, p.y, wrap_angle(other.phi - self.phi))
    }

    /// The composition `self ∘ other`: `other` is relative to `self`.
    pub fn compose(self, other: Pose) -> Pose {
        let p = self.transform_point(other.position());
        Pose::new(p.x, p.y, wrap_angle(self.phi + other.phi))
    }

    /// True when every component is finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.phi.is_finite()
    }

    /// True when every component has the same bits as `other`'s ([`Vec2::same_bits`]).
    #[inline]
    pub fn same_bits(self, other: Pose) -> bool {
        self.position().same_bits(other.position()) && self.phi.to_bits() == other.phi.to_bits()
    }
}

/// Wraps an angle to (−π, π]. The one wrapping function of the project.
///
/// Non-finite input is returned unchanged, so that a NaN stays visible to the caller's
/// finiteness checks instead of being turned into a plausible angle.
///
/// Angles in the loop are almost always within one turn of the range (a sum or difference of
/// two wrapped angles), so those are handled by one comparison and at most one exact
/// subtraction: for `π < |angle| ≤ 3π`, `angle ∓ 2π` is exact (Sterbenz: the operands are
/// within a factor 2 of each other) and is what `remainder` returns there, so the result is the
/// same bit for bit as the general path (`wrap_far_angle`).
#[inline]
pub fn wrap_angle(angle: f64) -> f64 {
    if angle > -PI && angle <= PI {
        return angle;
    }
    if angle > PI && angle - TAU <= PI {
        return angle - TAU;
    }
    if angle <= -PI && angle + TAU > -PI {
        // `remainder` gives a zero the sign of its argument: −2π wraps to −0.
        let a = angle + TAU;
        return if a == 0.0 { -0.0 } else { a };
    }
    wrap_far_angle(angle)
}

/// [`wrap_angle`] of an angle more than one turn outside (−π, π], or not finite: the general
/// path, out of line so that the inlined fast paths stay small.
#[cold]
#[inline(never)]
fn wrap_far_angle(angle: f64) -> f64 {
    if !angle.is_finite() {
        return angle;
    }
    let mut a = libm::remainder(angle, TAU); // in [−π, π]
    if a <= -PI {
        a += TAU;
    }
    a
}

/// `libm::hypot`, for [`Vec2::norm`]'s rare parts, out of line: inlined, LLVM scheduled some
/// of its work ahead of the test that skips it (W3 +2 % instructions).
#[cold]
#[inline(never)]
fn hypot_scaled(x: f64, y: f64) -> f64 {
    libm::hypot(x, y)
}

/// libm's `atan2`'s choice by quadrant `m` ([`Vec2::atan2_ordinary`]) from `z = atan(|y/x|)`.
#[inline(always)]
fn atan2_pick(z: f64, m: u32) -> f64 {
    // π − fl(π), as libm's atan2 writes it (1.2246467991473532e-16).
    const PI_LO: f64 = f64::from_bits(0x3ca1_a626_3314_5c07);
    match m {
        0 => z,
        1 => -z,
        2 => PI - (z - PI_LO),
        _ => (z - PI_LO) - PI,
    }
}

// The usual cases of `sincos`, `sin` and `atan` below are inlined copies of the libm
// crate's code (rust-lang/libm 0.2, under MIT or Apache-2.0 as this crate is): the calls and
// the tests the usual case does not need were 6 % of the W3 step's instructions (BENCHMARKS.md,
// sixth pass; `cargo bench -p swath-sim --bench step` keeps the W3 step's benchmark). Each is
// tested against libm itself (`inlined_kernels_match_libm`), so a libm release that changes
// its bits fails the tests instead of changing ours. libm's `atan`, `k_sin`, `k_cos`
// and the first cases of `rem_pio2` are from FreeBSD's msun (`s_atan.c`, `k_sin.c`, `k_cos.c`,
// `e_rem_pio2.c`), whose notice is kept here:
//
//   Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.
//   Developed at SunPro, a Sun Microsystems, Inc. business.
//   Permission to use, copy, modify, and distribute this software is freely granted,
//   provided that this notice is preserved.

/// `libm::sincos(x)`, bit for bit, with its usual cases inlined. libm's `sincos` (FreeBSD's
/// `s_sin.c`) returns `(k_sin(x, 0, 0), k_cos(x, 0))` for `2⁻²⁷√2 ≤ |x| ≲ π/4` (the high word
/// of `|x|` in `0x3e46a09e..=0x3fe921fb`), and beyond reduces `x` to `y₀ + y₁` in [−π/4, π/4]
/// by `rem_pio2`, whose first cases, for `|x| ≲ 5π/4` (high word up to `0x400f6a7a`) not near
/// π/2 or π (low 20 bits of the high word not `0x921fb`), subtract `n·π/2` (`n` = ±1 up to
/// 3π/4, ±2 beyond) in one round of two parts; then `(k_sin(y₀, y₁, 1), k_cos(y₀, y₁))` by
/// the quadrant. [`kernel_sin`], [`kernel_sin_tail`] and [`kernel_cos`] are those kernels, and
/// the reduction below is libm's, the same floating-point operations in the same order (Rust
/// does not contract them into fused multiply-adds), so the same bits. This covers every
/// heading (within (−π, π]) and the headings of a move (`φ + ωdt/2`). Every other argument
/// goes to libm; the test `inlined_kernels_match_libm` checks the cases and their edges
/// against libm. Inlined, the first case only, as before (W3's headings): the reduced ones
/// in [`sincos_reduced`], out of line, at about half of libm's cost (≈ 60 instructions against
/// 110).
#[inline(always)]
fn sincos(x: f64) -> (f64, f64) {
    let ix = (x.to_bits() >> 32) as u32 & 0x7fff_ffff;
    if (0x3e46_a09e..=0x3fe9_21fb).contains(&ix) {
        return (kernel_sin(x), kernel_cos(x, 0.0));
    }
    sincos_reduced(x, ix)
}

/// [`sincos`] beyond its first case: `x` with the high word `ix` of `|x|`.
#[inline(never)]
fn sincos_reduced(x: f64, ix: u32) -> (f64, f64) {
    // libm's π/2 in two parts (`rem_pio2.rs`: the first 33 bits, and the next 53).
    const PIO2_1: f64 = f64::from_bits(0x3ff921fb_54400000);
    const PIO2_1T: f64 = f64::from_bits(0x3dd0b461_1a626331);
    if (0x3fe9_21fc..=0x400f_6a7a).contains(&ix) && ix & 0xfffff != 0x921fb {
        // `rem_pio2`'s cases for π/4 < |x| ≲ 5π/4: `n` = ±1 up to 3π/4, ±2 beyond, by the
        // sign (`x > 0` is its sign bit 0: x is not zero). libm writes the four cases out,
        // adding for a negative `x`; `x − (−p)` is `x + p` exactly, and `n·PIO2_1`,
        // `n·PIO2_1T` are exact (a sign and a power of two): the same operations.
        let n: i32 = if ix <= 0x4002_d97c { 1 } else { 2 };
        let n = if x > 0.0 { n } else { -n };
        let (part, tail) = (f64::from(n) * PIO2_1, f64::from(n) * PIO2_1T);
        let z = x - part;
        let y0 = z - tail;
        let y1 = (z - y0) - tail;
        let (s, c) = (kernel_sin_tail(y0, y1), kernel_cos(y0, y1));
        return match n & 3 {
            1 => (c, -s),
            2 => (-s, -c),
            3 => (-c, s),
            _ => (s, c),
        };
    }
    libm::sincos(x)
}

/// `libm::sin(x)`, bit for bit, with its usual case inlined: for `2⁻²⁶ ≤ |x| ≲ π/4` (the high
/// word of `|x|` in `0x3e500000..=0x3fe921fb`) libm's `sin` is `k_sin(x, 0, 0)`, which
/// [`kernel_sin`] is ([`sincos`] says why the bits are the same).
#[inline]
fn sin(x: f64) -> f64 {
    let ix = (x.to_bits() >> 32) as u32 & 0x7fff_ffff;
    if (0x3e50_0000..=0x3fe9_21fb).contains(&ix) {
        return kernel_sin(x);
    }
    libm::sin(x)
}

/// `libm::atan(x)`, bit for bit: libm's code (0.2, `atan.rs`, from FreeBSD's `s_atan.c`)
/// inlined, the same floating-point operations in the same order, with its tables' entries
/// picked by a `match` instead of an index (no bounds check) and without its `force_eval`s
/// (they only raise floating-point flags). A call costs about ten instructions more; the test
/// `inlined_kernels_match_libm` checks it against libm.
#[inline]
fn atan(x: f64) -> f64 {
    // libm's coefficients and tables, by their bits (as its comments give them).
    const AT: [f64; 11] = [
        f64::from_bits(0x3fd55555_5555550d),
        f64::from_bits(0xbfc99999_9998ebc4),
        f64::from_bits(0x3fc24924_920083ff),
        f64::from_bits(0xbfbc71c6_fe231671),
        f64::from_bits(0x3fb745cd_c54c206e),
        f64::from_bits(0xbfb3b0f2_af749a6d),
        f64::from_bits(0x3fb10d66_a0d03d51),
        f64::from_bits(0xbfadde2d_52defd9a),
        f64::from_bits(0x3fa97b4b_24760deb),
        f64::from_bits(0xbfa2b444_2c6a6c2f),
        f64::from_bits(0x3f90ad3a_e322da11),
    ];
    // (atan(c) high part, low part) for c = 0.5, 1, 1.5, ∞.
    const ATAN_HALF: (f64, f64) = (f64::from_bits(0x3fddac67_0561bb4f), f64::from_bits(0x3c7a2b7f_222f65e2));
    const ATAN_ONE: (f64, f64) = (f64::from_bits(0x3fe921fb_54442d18), f64::from_bits(0x3c81a626_33145c07));
    const ATAN_THREE_HALVES: (f64, f64) =
        (f64::from_bits(0x3fef730b_d281f69b), f64::from_bits(0x3c700788_7af0cbbd));
    const ATAN_INF: (f64, f64) = (f64::from_bits(0x3ff921fb_54442d18), f64::from_bits(0x3c91a626_33145c07));
    let mut x = x;
    let mut ix = (x.to_bits() >> 32) as u32;
    let sign = ix >> 31;
    ix &= 0x7fff_ffff;
    if ix >= 0x4410_0000 {
        // |x| ≥ 2⁶⁶ or NaN.
        if x.is_nan() {
            return x;
        }
        let z = ATAN_INF.0 + f64::from_bits(0x0380_0000);
        return if sign != 0 { -z } else { z };
    }
    let table = if ix < 0x3fdc_0000 {
        // |x| < 0.4375
        if ix < 0x3e40_0000 {
            // |x| < 2⁻²⁷
            return x;
        }
        None
    } else {
        x = libm::fabs(x);
        if ix < 0x3ff3_0000 {
            // |x| < 1.1875
            if ix < 0x3fe6_0000 {
                // 7/16 ≤ |x| < 11/16
                x = (2. * x - 1.) / (2. + x);
                Some(ATAN_HALF)
            } else {
                // 11/16 ≤ |x| < 19/16
                x = (x - 1.) / (x + 1.);
                Some(ATAN_ONE)
            }
        } else if ix < 0x4003_8000 {
            // |x| < 2.4375
            x = (x - 1.5) / (1. + 1.5 * x);
            Some(ATAN_THREE_HALVES)
        } else {
            // 2.4375 ≤ |x| < 2⁶⁶
            x = -1. / x;
            Some(ATAN_INF)
        }
    };
    let z = x * x;
    let w = z * z;
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    let Some((hi, lo)) = table else { return x - x * (s1 + s2) };
    let z = hi - (x * (s1 + s2) - lo - x);
    if sign != 0 { -z } else { z }
}

/// libm's `k_sin(x, 0.0, 0)`: sin(x) for |x| ≲ π/4, the tail `y` of a reduced argument 0.
#[inline]
fn kernel_sin(x: f64) -> f64 {
    let (z, v, r) = kernel_sin_terms(x);
    x + v * (S1 + z * r)
}

/// libm's `k_sin(x, y, 1)`: sin(x + y) for a reduced argument `x` (|x| ≲ π/4) with its tail
/// `y`.
#[inline]
fn kernel_sin_tail(x: f64, y: f64) -> f64 {
    let (z, v, r) = kernel_sin_terms(x);
    x - ((z * (0.5 * y - v * r) - y) - v * S1)
}

// libm's `k_sin` coefficients, by their bits (as its comments give them).
const S1: f64 = f64::from_bits(0xbfc55555_55555549);
const S2: f64 = f64::from_bits(0x3f811111_1110f8a6);
const S3: f64 = f64::from_bits(0xbf2a01a0_19c161d5);
const S4: f64 = f64::from_bits(0x3ec71de3_57b1fe7d);
const S5: f64 = f64::from_bits(0xbe5ae5e6_8a2b9ceb);
const S6: f64 = f64::from_bits(0x3de5d93a_5acfd57c);

/// `k_sin`'s `(z, v, r)` = `(x², x³, its polynomial in z)`, common to both of its ends.
#[inline]
fn kernel_sin_terms(x: f64) -> (f64, f64, f64) {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    (z, z * x, r)
}

/// libm's `k_cos(x, y)`: cos(x + y) for a reduced argument `x` (|x| ≲ π/4) with its tail `y`
/// (0 for an argument that needed no reduction; kept in the last line as libm computes it:
/// `x · 0` is a signed zero).
#[inline]
fn kernel_cos(x: f64, y: f64) -> f64 {
    // libm's coefficients, by their bits (as its comments give them).
    const C1: f64 = f64::from_bits(0x3fa55555_5555554c);
    const C2: f64 = f64::from_bits(0xbf56c16c_16c15177);
    const C3: f64 = f64::from_bits(0x3efa01a0_19cb1590);
    const C4: f64 = f64::from_bits(0xbe927e4f_809c52ad);
    const C5: f64 = f64::from_bits(0x3e21ee9e_bdb4b1c4);
    const C6: f64 = f64::from_bits(0xbda8fae9_be8838d4);
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

/// Advances a unicycle pose (paper eq. (1)) over `dt` with `(v, ω)` held constant: the exact arc.
///
/// `x += v/ω (sin(φ+ωdt) − sin φ)`, `y −= v/ω (cos(φ+ωdt) − cos φ)`, written without the
/// cancellation near ω = 0: with `h = ωdt/2`, the chord has length `v·dt·sinc(h)` and points along
/// `φ + h`, which is the same arc and tends to the straight line continuously.
// Always inlined: with the kernels inlined into it LLVM left it out of line (W3 +5 %).
#[inline(always)]
pub fn arc_step(pose: Pose, v: f64, omega: f64, dt: f64) -> Pose {
    let h = 0.5 * omega * dt;
    let sinc = if libm::fabs(h) < 1e-4 {
        // Taylor series of sin(h)/h; the next term, h⁴/120, is below 1e-18 here.
        1.0 - h * h / 6.0
    } else {
        sin(h) / h
    };
    let chord = v * dt * sinc;
    // `Vec2::from_angle`, by the inlined `sincos`: headings stay within its usual case.
    let (s, c) = sincos(pose.phi + h);
    let dir = Vec2::new(c, s);
    Pose::new(pose.x + chord * dir.x, pose.y + chord * dir.y, wrap_angle(pose.phi + omega * dt))
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, FRAC_PI_4};

    #[test]
    fn wrap_angle_range_and_edges() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5 + 4.0 * TAU) - 0.5).abs() < 1e-12);
        assert!(wrap_angle(f64::NAN).is_nan());
    }

    /// The fast paths give the bits of the general one (`remainder`), across and at their edges.
    #[test]
    fn wrap_angle_fast_paths_match_remainder() {
        let general = |a: f64| {
            let r = libm::remainder(a, TAU);
            if r <= -PI { r + TAU } else { r }
        };
        let edges = [PI, -PI, 3.0 * PI, -3.0 * PI, TAU, -TAU, 0.0, -0.0, 1e300, -1e300];
        let near_edges = edges
            .into_iter()
            .flat_map(|e| [e, libm::nextafter(e, f64::INFINITY), libm::nextafter(e, f64::NEG_INFINITY)]);
        let sweep = (0..20_001).map(|k| -4.0 * PI + 8.0 * PI * f64::from(k) / 20_000.0);
        for a in near_edges.chain(sweep) {
            assert_eq!(wrap_angle(a).to_bits(), general(a).to_bits(), "angle {a:e}");
        }
    }

    /// `sincos` (in `from_angle`) gives the bits of `sin` and `cos`, from tiny to large angles.
    #[test]
    fn from_angle_matches_sin_and_cos() {
        let tiny = (0..200).map(|k| libm::ldexp(1.0 + f64::from(k) / 200.0, -30 + k / 10));
        let sweep = (0..20_001).map(|k| -40.0 + 80.0 * f64::from(k) / 20_000.0);
        for a in tiny.clone().chain(tiny.map(|a| -a)).chain(sweep).chain([0.0, -0.0, 1e10, -3e7]) {
            let u = Vec2::from_angle(a);
            assert_eq!(
                (u.x.to_bits(), u.y.to_bits()),
                (libm::cos(a).to_bits(), libm::sin(a).to_bits()),
                "{a:e}"
            );
        }
    }

    /// The inlined `sincos`, `sin` and `atan` give libm's bits: every argument of the kernels'
    /// range on a fine grid and at random (by the bits: every binade alike), atan's ranges on
    /// a logarithmic grid and any finite double at random, every cut-off and either side of
    /// it, and arguments outside (tiny, subnormal, zeros, large, non-finite).
    #[test]
    fn inlined_kernels_match_libm() {
        let check = |x: f64| {
            let (s, c) = sincos(x);
            let (es, ec) = libm::sincos(x);
            assert!(s.to_bits() == es.to_bits() || (s.is_nan() && es.is_nan()), "sin part {x:e}");
            assert!(c.to_bits() == ec.to_bits() || (c.is_nan() && ec.is_nan()), "cos part {x:e}");
            let (s, es) = (sin(x), libm::sin(x));
            assert!(s.to_bits() == es.to_bits() || (s.is_nan() && es.is_nan()), "sin {x:e}");
            let (a, ea) = (atan(x), libm::atan(x));
            assert!(a.to_bits() == ea.to_bits() || (a.is_nan() && ea.is_nan()), "atan {x:e}");
        };
        // The kernels' cut-offs, the reduction's (3π/4, 5π/4, and π/2 and π, where libm's
        // reduction takes more rounds), then atan's.
        let edges = [
            0x3e46_a09e_u64,
            0x3e50_0000,
            0x3fe9_21fb,
            0x3fe9_21fc,
            0x3ff9_21fb,
            0x3ff9_21fc,
            0x4002_d97c,
            0x4002_d97d,
            0x4009_21fb,
            0x4009_21fc,
            0x400f_6a7a,
            0x400f_6a7b,
            0x3e40_0000,
            0x3fdc_0000,
            0x3fe6_0000,
            0x3ff3_0000,
            0x4003_8000,
            0x4410_0000,
        ]
        .map(|hi| f64::from_bits(hi << 32));
        let specials = [
            0.0,
            5e-324,
            1e-310,
            1e-20,
            0.785,
            FRAC_PI_4,
            0.8,
            1.0,
            FRAC_PI_2,
            3.0 * FRAC_PI_4,
            PI,
            5.0 * FRAC_PI_4,
            3.0,
            1e6,
            1e300,
            f64::INFINITY,
            f64::NAN,
        ];
        for v in edges.into_iter().chain(specials) {
            let mut x = v;
            for _ in 0..64 {
                check(x);
                check(-x);
                x = libm::nextafter(x, f64::INFINITY);
            }
            let mut x = v;
            for _ in 0..64 {
                check(x);
                check(-x);
                x = libm::nextafter(x, 0.0);
            }
        }
        for k in 0..=400_000 {
            check(-1.0 + f64::from(k) / 200_000.0);
            // Every heading and a little beyond, through the reduction's cases.
            check(-4.5 + f64::from(k) * (9.0 / 400_000.0));
            // atan's ranges up to 2⁶⁶ and beyond, on a logarithmic grid.
            check(libm::exp2(-30.0 + f64::from(k) * (100.0 / 400_000.0)));
        }
        // A xorshift over the bits between the tiny cut and π/4, and a little beyond.
        let (lo, hi) = (f64::from_bits(0x3e46_a09e_u64 << 32).to_bits(), 0.9f64.to_bits());
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..1_000_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let x = f64::from_bits(lo + state % (hi - lo));
            check(x);
            check(-x);
            // By the bits from π/4 to a little beyond 5π/4: the reduced arguments.
            let x = f64::from_bits(FRAC_PI_4.to_bits() + state % (4.5f64.to_bits() - FRAC_PI_4.to_bits()));
            check(x);
            check(-x);
            // Any finite positive double, for atan's every range.
            let x = f64::from_bits(state % f64::MAX.to_bits());
            check(x);
            check(-x);
        }
    }

    /// `Vec2::norm` is within 2.3·10⁻¹⁶ of the length, relative (checked against libm's
    /// `hypot`, itself within an ulp, and against the exact length where the squares are
    /// exact), never below the larger component, and libm's `hypot` itself for tiny, huge,
    /// infinite and NaN parts: parts at random over all their bits and over the usual range,
    /// either side of the cut-offs, zeros, subnormals, infinities and NaN, in every order and
    /// sign.
    #[test]
    fn norm_is_within_its_bound_of_the_length() {
        let check = |x: f64, y: f64| {
            for (a, b) in [(x, y), (y, x), (-x, y), (x, -y), (-y, -x)] {
                let (n, h) = (Vec2::new(a, b).norm(), libm::hypot(a, b));
                let s = a * a + b * b;
                if !(NORM_SQUARES_LEAST..f64::INFINITY).contains(&s) {
                    assert!(n.to_bits() == h.to_bits() || (n.is_nan() && h.is_nan()), "|({a:e}, {b:e})|");
                    continue;
                }
                // Both within their bounds of the exact length: apart by at most their sum.
                assert!((n - h).abs() <= 4.6e-16 * h, "|({a:e}, {b:e})| = {n:e}, hypot {h:e}");
                assert!(n >= a.abs().max(b.abs()), "|({a:e}, {b:e})| = {n:e} below a part");
            }
        };
        let exponent = |e: u64, mantissa: u64| f64::from_bits(e << 52 | mantissa);
        let specials =
            [0.0, 5e-324, 1e-310, 1e-146, 1e-145, 1.0, 3.0, 1e154, f64::MAX, f64::INFINITY, f64::NAN];
        for &a in &specials {
            for &b in &specials {
                check(a, b);
            }
        }
        // Exact squares and sum (small integers): the root of an exact square is exact.
        for (a, b, c) in [(3.0, 4.0, 5.0), (5.0, 12.0, 13.0), (20.0, 21.0, 29.0), (0.75, 1.0, 1.25)] {
            assert_eq!(Vec2::new(a, b).norm(), c);
        }
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..300_000 {
            let (a, b) = (next(), next());
            // Any bits; then exponents within 2^±480 (every square normal); then up to 64 apart.
            check(f64::from_bits(a), f64::from_bits(b));
            let (ea, m) = (0x21f + a % 960, a & ((1 << 52) - 1));
            check(exponent(ea, m), exponent(0x21f + b % 960, b & ((1 << 52) - 1)));
            let eb = (ea + 62 + b % 5).min(0x7fe);
            check(exponent(ea, m), exponent(eb, b & ((1 << 52) - 1)));
        }
    }

    /// `same_bits` is equality of the bits: −0 is not 0, a NaN is itself, and each component
    /// counts.
    #[test]
    fn same_bits_tells_the_zeros_apart() {
        let v = Vec2::new(0.0, 1.5);
        assert!(v.same_bits(Vec2::new(0.0, 1.5)));
        assert!(!v.same_bits(Vec2::new(-0.0, 1.5)) && v == Vec2::new(-0.0, 1.5));
        assert!(!v.same_bits(Vec2::new(0.0, 1.5000000000000002)));
        assert!(Vec2::new(f64::NAN, 0.0).same_bits(Vec2::new(f64::NAN, 0.0)));
        let p = Pose::new(1.0, 2.0, 0.0);
        assert!(p.same_bits(Pose::new(1.0, 2.0, 0.0)));
        assert!(!p.same_bits(Pose::new(1.0, 2.0, -0.0)));
        assert!(!p.same_bits(Pose::new(1.0, -2.0, 0.0)));
    }

    /// `angle` and `angle_and_opposite` give the bits of `atan2` for the vector and its
    /// opposite, over every quadrant, the axes, the special values and ratios around its
    /// `2^±64` cut-offs.
    #[test]
    fn angle_and_opposite_match_atan2() {
        let specials = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            1e-300,
            -1e-300,
            5e-324,
            1e300,
            -1e300,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            0.5,
            -2.0,
            libm::ldexp(1.0, 64),
            libm::ldexp(1.0, -64),
            libm::ldexp(1.0, 65),
            libm::ldexp(1.0, -65),
            libm::ldexp(1.5, 64),
            libm::ldexp(1.5, -64),
        ];
        let mut values: alloc::vec::Vec<f64> = specials
            .into_iter()
            .flat_map(|v| [v, libm::nextafter(v, f64::INFINITY), libm::nextafter(v, f64::NEG_INFINITY)])
            .collect();
        values.extend((0..400).map(|k| libm::sin(f64::from(k) * 0.7) * libm::exp(f64::from(k % 40) - 20.0)));
        for &x in &values {
            for &y in &values {
                let v = Vec2::new(x, y);
                let (a, b) = v.angle_and_opposite();
                let (ea, eb) = (libm::atan2(y, x), libm::atan2(-y, -x));
                assert!(a.to_bits() == ea.to_bits() || (a.is_nan() && ea.is_nan()), "({x:e}, {y:e})");
                let alone = v.angle();
                assert!(
                    alone.to_bits() == ea.to_bits() || (alone.is_nan() && ea.is_nan()),
                    "angle ({x:e}, {y:e})"
                );
                assert!(
                    b.to_bits() == eb.to_bits() || (b.is_nan() && eb.is_nan()),
                    "opposite of ({x:e}, {y:e})"
                );
            }
        }
    }

    #[test]
    fn arc_step_matches_closed_form() {
        // The textbook formula, away from ω = 0 where it is well conditioned.
        let p = Pose::new(1.0, -2.0, 0.7);
        let (v, w, dt) = (1.3, 0.9, 0.5);
        let q = arc_step(p, v, w, dt);
        let x = p.x + v / w * (libm::sin(p.phi + w * dt) - libm::sin(p.phi));
        let y = p.y - v / w * (libm::cos(p.phi + w * dt) - libm::cos(p.phi));
        assert!((q.x - x).abs() < 1e-14 && (q.y - y).abs() < 1e-14);
        assert!((q.phi - (p.phi + w * dt)).abs() < 1e-15);
    }

    #[test]
    fn arc_step_is_continuous_at_zero_turn_rate() {
        let p = Pose::new(0.0, 0.0, 0.3);
        let straight = arc_step(p, 2.0, 0.0, 0.1);
        let tiny = arc_step(p, 2.0, 1e-9, 0.1);
        assert!((straight.x - 0.2 * libm::cos(0.3)).abs() < 1e-16);
        // The arc with ω = 1e-9 bends the chord by ωdt/2 = 5e-11 rad: 0.2 · 5e-11 = 1e-11 sideways.
        let side = 0.2 * 5e-11;
        assert!((tiny.x - straight.x + side * libm::sin(0.3)).abs() < 1e-16);
        assert!((tiny.y - straight.y - side * libm::cos(0.3)).abs() < 1e-16);
    }

    #[test]
    fn relative_inverts_compose() {
        let a = Pose::new(1.0, 2.0, 2.5);
        let b = Pose::new(-3.0, 0.5, -2.9);
        let r = a.relative(b);
        let back = a.compose(r);
        assert!((back.x - b.x).abs() < 1e-12 && (back.y - b.y).abs() < 1e-12);
        assert!(wrap_angle(back.phi - b.phi).abs() < 1e-12);
    }
}
