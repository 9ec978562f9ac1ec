//! The one family of random generators of a run (DESIGN.md §7).
//!
//! Every random draw of the simulator comes from an [`Rng`] made by [`stream`]`(seed, robot,
//! device)`: ChaCha8 keyed by the scenario's seed, with the ChaCha stream (nonce) chosen by the
//! robot and the device. Streams are independent, so adding a sensor, a robot or a device never
//! changes the draws of another one, and the order in which devices are sampled does not matter
//! (which is what makes runs identical on any thread count).
//!
//! **Stability.** Outputs depend on exactly three things, all fixed here: the key derivation
//! (SplitMix64 of the seed, below), the stream number ([`Device::id`] and the robot index), and
//! the ChaCha8 block function of `rand_chacha` (a published cipher: its output does not change
//! between versions). Uniform and Gaussian numbers are computed here from raw 64-bit words with
//! `libm`, not by a distribution crate, so they are the same on every platform and version.
//! Changing any of this changes every noisy output: treat it as a file format.
//!
//! ```
//! use swath_sim::rng::{Device, stream};
//!
//! let mut a = stream(7, 2, Device::Range(0));
//! let mut b = stream(7, 2, Device::Range(0));
//! assert_eq!(a.normal(), b.normal()); // same seed, robot and device: same numbers
//! let mut c = stream(7, 2, Device::Range(1));
//! assert_ne!(a.uniform(), c.uniform()); // another device: another stream
//! ```

use core::convert::Infallible;
use core::f64::consts::TAU;

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng as _, SeedableRng, TryRng};

/// A device of a robot that draws random numbers; each has its own stream.
///
/// The numbering ([`Device::id`]) is part of the output format: renumbering changes outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Device {
    /// The range sensor at this index of the robot's mount list (`sensing.range.mounts`, in
    /// file order). Id `0x1_0000 + index`.
    Range(u16),
    /// The relative sensor with which the robot sees its predecessor, `(d, β)`. Id `0x2_0000`.
    RelativeToPredecessor,
    /// The relative sensor with which the robot sees its follower, for `α`. Id `0x3_0000`.
    RelativeToFollower,
    /// The message link from the robot to its follower (loss draws). Id `0x4_0000`.
    LinkToFollower,
    /// The robot's wheel odometry (slip draws). Id `0x5_0000`.
    Odometry,
    /// The link on which a coverage mission's edge robot sends its track to the leader (loss
    /// draws). Id `0x6_0000`.
    TrackLink,
}

impl Device {
    /// The device's number inside its robot's block of streams (see [`stream`]).
    pub const fn id(self) -> u32 {
        match self {
            Device::Range(index) => 0x1_0000 + index as u32,
            Device::RelativeToPredecessor => 0x2_0000,
            Device::RelativeToFollower => 0x3_0000,
            Device::LinkToFollower => 0x4_0000,
            Device::Odometry => 0x5_0000,
            Device::TrackLink => 0x6_0000,
        }
    }
}

/// The generator of one device of one robot.
///
/// `robot` is the robot's index in chain order as in the output files (1 is the leader; any
/// number below 2³² is accepted). The ChaCha8 key is four SplitMix64 outputs of `seed`
/// (little-endian); the stream number is `robot << 32 | device.id()`.
pub fn stream(seed: u64, robot: usize, device: Device) -> Rng {
    let mut state = seed;
    let mut key = [0u8; 32];
    for chunk in key.chunks_exact_mut(8) {
        chunk.copy_from_slice(&splitmix64(&mut state).to_le_bytes());
    }
    let mut inner = ChaCha8Rng::from_seed(key);
    inner.set_stream(((robot as u64) << 32) | u64::from(device.id()));
    Rng { inner }
}

/// SplitMix64 (Steele, Lea and Flood, 2014), the usual expansion of a 64-bit seed.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A device's random generator: ChaCha8, with the draws the sensor models need.
///
/// Make one with [`stream`]. It also implements `rand_core`'s `TryRng` (and so `Rng`), for
/// code that wants other distributions.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rng {
    inner: ChaCha8Rng,
}

impl Rng {
    /// A raw 64-bit word.
    pub fn next_u64(&mut self) -> u64 {
        self.inner.next_u64()
    }

    /// Uniform in [0, 1): the top 53 bits of one word, times 2⁻⁵³. One word.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi): `lo + (hi − lo)·u`. One word.
    pub fn uniform_in(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Standard normal by Box–Muller: `√(−2 ln u₁)·cos(2π u₂)` with `u₁` in (0, 1]. Two words.
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(TAU * u2)
    }

    /// `sigma` times a standard normal; `sigma == 0` gives 0 **without a draw**.
    pub fn gaussian(&mut self, sigma: f64) -> f64 {
        if sigma == 0.0 { 0.0 } else { sigma * self.normal() }
    }

    /// True with probability `p`. Draws one word only when `0 < p < 1`: `p <= 0` is always
    /// false and `p >= 1` always true, without a draw.
    pub fn chance(&mut self, p: f64) -> bool {
        if p <= 0.0 {
            false
        } else if p >= 1.0 {
            true
        } else {
            self.uniform() < p
        }
    }
}

impl TryRng for Rng {
    type Error = Infallible;

    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        self.inner.try_next_u32()
    }

    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        self.inner.try_next_u64()
    }

    fn try_fill_bytes(&mut self, bytes: &mut [u8]) -> Result<(), Infallible> {
        self.inner.try_fill_bytes(bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_its_reference_output() {
        // The first outputs of SplitMix64 from state 0 (Vigna's reference implementation).
        let mut s = 0u64;
        assert_eq!(splitmix64(&mut s), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(&mut s), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn device_ids_are_distinct() {
        let ids = [
            Device::Range(0).id(),
            Device::Range(u16::MAX).id(),
            Device::RelativeToPredecessor.id(),
            Device::RelativeToFollower.id(),
            Device::LinkToFollower.id(),
            Device::Odometry.id(),
        ];
        for (i, a) in ids.iter().enumerate() {
            for b in &ids[i + 1..] {
                assert_ne!(a, b);
            }
        }
    }

    #[test]
    fn uniform_is_in_the_unit_interval_and_chance_skips_draws_at_the_ends() {
        let mut r = stream(1, 1, Device::Odometry);
        for _ in 0..1000 {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
        }
        let before = r.clone();
        assert!(!r.chance(0.0));
        assert!(r.chance(1.0));
        assert_eq!(r.gaussian(0.0), 0.0);
        assert_eq!(r, before, "no draw for p = 0, p = 1, sigma = 0");
    }
}
