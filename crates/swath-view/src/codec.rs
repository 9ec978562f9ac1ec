//! The compact encoding of number series embedded in `view.html`.
//!
//! A *series* is a sequence of optional numbers, each a multiple of a *quantum* `q` (a power of
//! ten) after rounding. It is written as unsigned LEB128 varints (seven bits a byte, least
//! significant group first, the high bit set on every byte but the last), one per value:
//!
//! - `0` for a missing value (an empty CSV cell);
//! - otherwise `zigzag(k − k_prev) + 1`, where `k = round(v / q)`, `k_prev` is the `k` of the
//!   previous present value (0 at the start) and `zigzag(d) = 2d` for `d ≥ 0`, `−2d − 1` for
//!   `d < 0`.
//!
//! The bytes are then base64 (standard alphabet, with padding). Every code stays below 2⁵³, so
//! the page decodes it exactly with plain JavaScript numbers: [`quantum_for`] coarsens `q` for
//! values too large for that. Smooth signals sampled finely have small deltas: a robot's `x`
//! at 1e-4 resolution takes about two bytes a sample.

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD;

/// Largest `|k|` allowed, so that deltas, zigzag and the `+ 1` stay below 2⁵³.
const MAX_QUANTA: f64 = (1u64 << 50) as f64;

/// The quantum for values up to `max_abs` in magnitude: `base`, or the smallest power-of-ten
/// multiple of it that keeps every quantised value within 2⁵⁰.
pub fn quantum_for(max_abs: f64, base: f64) -> f64 {
    let mut q = base;
    while max_abs.is_finite() && max_abs / q > MAX_QUANTA {
        q *= 10.0;
    }
    q
}

/// `v` as an integer number of quanta; divides by `1/q` when `q < 1` so that decimal quanta
/// round as they print (`12345 / 10000` is the double nearest 1.2345, `12345 · 1e-4` is not).
fn to_quanta(v: f64, q: f64) -> i64 {
    (if q < 1.0 { v * (1.0 / q).round() } else { v / q }).round() as i64
}

/// `k` quanta as a number: `k / (1/q)` for `q < 1` (see [`quantise`]), else `k · q`.
pub fn from_quanta(k: i64, q: f64) -> f64 {
    if q < 1.0 { k as f64 / (1.0 / q).round() } else { k as f64 * q }
}

/// `v` rounded to the quantum `q`: the value the page shows for `v`.
pub fn quantise(v: f64, q: f64) -> f64 {
    from_quanta(to_quanta(v, q), q)
}

/// Encodes `values` with quantum `q` as base64 text.
pub fn encode_series(values: impl IntoIterator<Item = Option<f64>>, q: f64) -> String {
    let mut bytes = Vec::new();
    let mut prev = 0i64;
    for v in values {
        let code = match v {
            None => 0,
            Some(v) => {
                let k = to_quanta(v, q);
                let d = k - prev;
                prev = k;
                (if d >= 0 { 2 * d as u64 } else { (-2 * d - 1) as u64 }) + 1
            }
        };
        push_varint(&mut bytes, code);
    }
    STANDARD.encode(&bytes)
}

/// Decodes base64 text written by [`encode_series`] with quantum `q`.
pub fn decode_series(text: &str, q: f64) -> Result<Vec<Option<f64>>, DecodeError> {
    let bytes = STANDARD.decode(text).map_err(|_| DecodeError::NotBase64)?;
    let mut out = Vec::new();
    let mut prev = 0i64;
    let mut i = 0;
    while i < bytes.len() {
        let mut code = 0u64;
        let mut shift = 0;
        loop {
            let b = *bytes.get(i).ok_or(DecodeError::Truncated)?;
            i += 1;
            if shift > 56 {
                return Err(DecodeError::TooLong);
            }
            code |= u64::from(b & 0x7f) << shift;
            shift += 7;
            if b & 0x80 == 0 {
                break;
            }
        }
        if code == 0 {
            out.push(None);
            continue;
        }
        let z = code - 1;
        let d = if z.is_multiple_of(2) { (z / 2) as i64 } else { -((z / 2) as i64) - 1 };
        prev += d;
        out.push(Some(from_quanta(prev, q)));
    }
    Ok(out)
}

/// Why [`decode_series`] failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// A character outside the base64 alphabet, or a length not a multiple of 4.
    #[error("not base64")]
    NotBase64,
    /// The last varint has its continuation bit set.
    #[error("the last number is cut off")]
    Truncated,
    /// A varint of more than 63 bits.
    #[error("a number longer than 63 bits")]
    TooLong,
}

fn push_varint(out: &mut Vec<u8>, mut v: u64) {
    loop {
        let b = (v & 0x7f) as u8;
        v >>= 7;
        if v == 0 {
            out.push(b);
            return;
        }
        out.push(b | 0x80);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_that_is_not_base64_is_an_error() {
        assert_eq!(decode_series("TW=u", 1e-4), Err(DecodeError::NotBase64));
        assert_eq!(decode_series("TWF", 1e-4), Err(DecodeError::NotBase64));
        assert_eq!(decode_series("", 1e-4), Ok(vec![]));
    }

    #[test]
    fn series_round_trip_within_half_a_quantum() {
        let values = [Some(0.0), Some(1.23456789), None, Some(-5.0), Some(1e10), None, Some(-1e10)];
        let back = decode_series(&encode_series(values, 1e-4), 1e-4).unwrap();
        assert_eq!(back.len(), values.len());
        for (a, b) in values.iter().zip(&back) {
            match (a, b) {
                (Some(a), Some(b)) => assert!((a - b).abs() <= 0.5e-4, "{a} {b}"),
                (None, None) => {}
                _ => panic!("presence differs: {a:?} {b:?}"),
            }
        }
        // 1.2346 is printed as written: the page shows exactly the decimal quantum.
        assert_eq!(back[1], Some(1.2346));
    }

    #[test]
    fn quantum_coarsens_for_huge_values() {
        assert_eq!(quantum_for(100.0, 1e-4), 1e-4);
        let q = quantum_for(1e15, 1e-4);
        assert!(1e15 / q <= MAX_QUANTA && q > 1e-4, "{q}");
    }
}
