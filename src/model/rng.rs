//! Seeded, portable random numbers: ChaCha8 for the stream, and only IEEE
//! exact arithmetic or `libm` (pure Rust) for the transforms, so the same
//! seed gives the same numbers on every machine.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};

/// A deterministic random stream.
pub struct Rng(ChaCha8Rng);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(ChaCha8Rng::seed_from_u64(seed))
    }
    /// A stream for one (seed, a, b) triple, e.g. (ISAC seed, link, slot):
    /// random access without generating the draws in between.
    pub fn keyed(seed: u64, a: u64, b: u64) -> Self {
        Rng::new(mix(mix(seed ^ 0xD1B5_4A32_D192_ED03, a), b))
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        uniform(&mut self.0)
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// A pair of independent standard normals (Box-Muller).
    pub fn normal_pair(&mut self) -> (f64, f64) {
        normal_pair(&mut self.0)
    }
    /// A circularly-symmetric complex normal CN(0, 1).
    pub fn complex_normal(&mut self) -> num_complex::Complex64 {
        let (a, b) = self.normal_pair();
        let s = std::f64::consts::FRAC_1_SQRT_2;
        num_complex::Complex64::new(a * s, b * s)
    }
}

/// Uniform in [0, 1) from any stream: the top 53 bits of a draw.
pub fn uniform(r: &mut impl RngCore) -> f64 {
    (r.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A pair of independent standard normals from any stream (Box-Muller on
/// two [`uniform`] draws, with `libm`: the same numbers on every machine).
pub fn normal_pair(r: &mut impl RngCore) -> (f64, f64) {
    let u1 = 1.0 - uniform(r); // (0, 1]
    let u2 = uniform(r);
    let rad = libm::sqrt(-2.0 * libm::log(u1));
    let (s, c) = libm::sincos(2.0 * std::f64::consts::PI * u2);
    (rad * c, rad * s)
}

/// SplitMix64 finaliser of `a` combined with `b`.
pub fn mix(a: u64, b: u64) -> u64 {
    let mut z = a ^ b.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(0x632B_E59B_D9B4_E019);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<f64> = (0..4).map(|_| Rng::new(7).uniform()).collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        let mut r = Rng::new(7);
        let x: Vec<f64> = (0..1000).map(|_| r.uniform()).collect();
        assert!(x.iter().all(|v| (0.0..1.0).contains(v)));
        let mean = x.iter().sum::<f64>() / 1000.0;
        assert!((mean - 0.5).abs() < 0.05);
        assert_ne!(Rng::keyed(1, 0, 5).uniform(), Rng::keyed(1, 0, 6).uniform());
        let mut r = Rng::new(3);
        let n: Vec<f64> = (0..4000).map(|_| r.complex_normal().norm_sqr()).collect();
        let p = n.iter().sum::<f64>() / 4000.0;
        assert!((p - 1.0).abs() < 0.08, "E|z|^2 = {p}");
    }
}
