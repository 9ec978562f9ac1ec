//! The draws of random axes: ChaCha8 keyed by `random.seed` (SplitMix64, as `swath_sim::rng`),
//! one stream per axis, and a fixed block of words per sample, so that a draw depends only on
//! (seed, axis, sample): not on the order runs are made in, the shard or the thread count.
//! Uniform and Gaussian numbers come from raw words through `libm`, the same on every machine.

use core::f64::consts::TAU;

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng as _, SeedableRng};
use toml::Value;

use crate::experiment::Distribution;

/// 32-bit words reserved per sample: two 64-bit draws (Box–Muller needs two).
const WORDS_PER_SAMPLE: u128 = 4;

/// The generator of an experiment's random axes.
#[derive(Debug, Clone)]
pub(crate) struct Draws {
    key: [u8; 32],
}

impl Draws {
    pub(crate) fn new(seed: u64) -> Draws {
        let mut state = seed;
        let mut key = [0u8; 32];
        for chunk in key.chunks_exact_mut(8) {
            chunk.copy_from_slice(&splitmix64(&mut state).to_le_bytes());
        }
        Draws { key }
    }

    /// Two uniform numbers in [0, 1) for `(axis, sample)`.
    fn uniforms(&self, axis: u64, sample: u64) -> (f64, f64) {
        let mut rng = ChaCha8Rng::from_seed(self.key);
        rng.set_stream(axis);
        rng.set_word_pos(u128::from(sample) * WORDS_PER_SAMPLE);
        let unit = |w: u64| (w >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        (unit(rng.next_u64()), unit(rng.next_u64()))
    }

    /// The value of `axis` at `sample`.
    pub(crate) fn draw(&self, axis: u64, sample: u64, d: &Distribution) -> Value {
        let (u1, u2) = self.uniforms(axis, sample);
        match d {
            Distribution::Uniform { low, high } => Value::Float(low + (high - low) * u1),
            Distribution::LogUniform { low, high } => {
                let (a, b) = (libm::log(*low), libm::log(*high));
                Value::Float(libm::exp(a + (b - a) * u1).clamp(*low, *high))
            }
            Distribution::Normal { mean, std } => {
                let n = libm::sqrt(-2.0 * libm::log(1.0 - u1)) * libm::cos(TAU * u2);
                Value::Float(mean + std * n)
            }
            Distribution::Choice(values) => {
                let i = ((u1 * values.len() as f64) as usize).min(values.len() - 1);
                values[i].clone()
            }
        }
    }
}

/// SplitMix64 (Steele, Lea and Flood, 2014).
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_draw_depends_on_seed_axis_and_sample_only() {
        let d = Draws::new(3);
        let u = Distribution::Uniform { low: -1.0, high: 1.0 };
        let a = d.draw(0, 5, &u);
        assert_eq!(a, Draws::new(3).draw(0, 5, &u));
        assert_ne!(a, d.draw(1, 5, &u));
        assert_ne!(a, d.draw(0, 6, &u));
        assert_ne!(a, Draws::new(4).draw(0, 5, &u));
    }

    #[test]
    fn draws_stay_in_their_ranges_and_the_normal_has_its_moments() {
        let d = Draws::new(1);
        let (mut sum, mut sum_sq) = (0.0, 0.0);
        let n = 20_000;
        for s in 0..n {
            let Value::Float(x) = d.draw(0, s, &Distribution::LogUniform { low: 0.01, high: 10.0 }) else {
                panic!("a float")
            };
            assert!((0.01..=10.0).contains(&x));
            let Value::Float(g) = d.draw(1, s, &Distribution::Normal { mean: 2.0, std: 0.5 }) else {
                panic!("a float")
            };
            sum += g;
            sum_sq += (g - 2.0) * (g - 2.0);
        }
        // Standard error of the mean 0.5/√20000 ≈ 0.0035: 0.02 is more than 5 of them.
        assert!((sum / n as f64 - 2.0).abs() < 0.02);
        assert!((sum_sq / n as f64 - 0.25).abs() < 0.02);
    }
}
