//! Channels: the probabilistic-LoS MD uplink (eqs. 3-5) and the Rician
//! inter-UAV MIMO link with its transmit beampattern (eqs. 7-9).

use super::rng::Rng;
use num_complex::Complex64 as C;

/// Parameters of the MD-UAV channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UplinkChannel {
    pub los_a: f64,
    pub los_b: f64,
    pub los_fixed: Option<f64>,
    pub kappa: f64,
    pub beta: f64,
}

impl UplinkChannel {
    /// Elevation angle in degrees from the device to the UAV.
    pub fn elevation_deg(uav: [f64; 3], dev: [f64; 3]) -> f64 {
        let dx = uav[0] - dev[0];
        let dy = uav[1] - dev[1];
        let dz = uav[2] - dev[2];
        libm::atan2(dz, libm::hypot(dx, dy)).to_degrees()
    }

    /// LoS probability (eq. 3), Al-Hourani's sigmoid with the angle in degrees.
    pub fn p_los(&self, theta_deg: f64) -> f64 {
        if let Some(p) = self.los_fixed {
            return p;
        }
        1.0 / (1.0 + self.los_a * libm::exp(-self.los_b * (theta_deg - self.los_a)))
    }

    /// Channel power gain `|h|^2` with `h` from eq. 4 (the expected amplitude).
    pub fn gain(&self, uav: [f64; 3], dev: [f64; 3]) -> f64 {
        let d2 = dist2(uav, dev).max(1e-12);
        let p = self.p_los(Self::elevation_deg(uav, dev));
        let amp = p + (1.0 - p) * self.kappa;
        amp * amp * self.beta / d2
    }
}

pub fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let dz = a[2] - b[2];
    dx * dx + dy * dy + dz * dz
}

/// Uplink SINR (eq. 5): `signal` received power over interference plus noise.
pub fn sinr(signal_w: f64, interference_w: f64, noise_w: f64) -> f64 {
    signal_w / (interference_w + noise_w)
}

/// The ULA steering vector `a(phi)`, `a_l = exp(j pi l sin phi)`.
pub fn steering(l: usize, phi: f64, out: &mut [C]) {
    let s = libm::sin(phi);
    for (i, o) in out.iter_mut().enumerate().take(l) {
        let (si, co) = libm::sincos(std::f64::consts::PI * i as f64 * s);
        *o = C::new(co, si);
    }
}

/// Parameters of the inter-UAV link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkChannel {
    pub antennas: usize,
    pub rician_k: f64,
    pub beta: f64,
    pub seed: u64,
}

impl LinkChannel {
    /// The effective channel `g = H^H f` of link `link` in slot `slot`, at
    /// distance `d`, with `f = 1/sqrt(L)` (eq. 8 with path loss on both
    /// parts; the NLoS matrix is drawn from the seeded stream of
    /// (seed, link, slot), so it can be recomputed exactly).
    ///
    /// `H = sqrt(beta)/d (sqrt(K/(K+1)) 1 1^T + sqrt(1/(K+1)) G)`, so
    /// `g_j = sqrt(beta)/(d sqrt(L)) (sqrt(K/(K+1)) L + sqrt(1/(K+1)) sum_i conj(G_ij))`.
    pub fn effective_channel(&self, link: usize, slot: usize, d: f64, out: &mut [C]) {
        let l = self.antennas;
        let mut rng = Rng::keyed(self.seed, link as u64, slot as u64);
        let k = self.rician_k;
        let los = (k / (k + 1.0)).sqrt();
        let nlos = (1.0 / (k + 1.0)).sqrt();
        let scale = self.beta.sqrt() / (d.max(1e-9) * (l as f64).sqrt());
        for o in out.iter_mut().take(l) {
            *o = C::new(0.0, 0.0);
        }
        // G is drawn row by row (i = receive antenna, j = transmit antenna).
        for _i in 0..l {
            for o in out.iter_mut().take(l) {
                *o += rng.complex_normal().conj();
            }
        }
        for o in out.iter_mut().take(l) {
            *o = (C::new(los * l as f64, 0.0) + *o * nlos) * scale;
        }
    }
}

/// `x^H y`.
pub fn dot(x: &[C], y: &[C]) -> C {
    x.iter().zip(y).map(|(a, b)| a.conj() * b).sum()
}

/// `x^H R x` for a Hermitian `R` stored row-major (L x L).
pub fn quad(x: &[C], r: &[C], l: usize) -> f64 {
    let mut acc = C::new(0.0, 0.0);
    for i in 0..l {
        let mut row = C::new(0.0, 0.0);
        for j in 0..l {
            row += r[i * l + j] * x[j];
        }
        acc += x[i].conj() * row;
    }
    acc.re
}

#[cfg(test)]
mod tests {
    use super::*;

    fn urban() -> UplinkChannel {
        UplinkChannel { los_a: 9.61, los_b: 0.16, los_fixed: None, kappa: 0.2, beta: 1e-6 }
    }

    #[test]
    fn elevation_and_los_probability_use_degrees() {
        assert!((UplinkChannel::elevation_deg([0.0, 0.0, 80.0], [0.0, 0.0, 0.0]) - 90.0).abs() < 1e-12);
        assert!((UplinkChannel::elevation_deg([80.0, 0.0, 80.0], [0.0, 0.0, 0.0]) - 45.0).abs() < 1e-12);
        // Straight above, urban: 1/(1 + 9.61 exp(-0.16 * 80.39)) = 0.99998...
        let p = urban().p_los(90.0);
        assert!((p - 1.0 / (1.0 + 9.61 * (-0.16f64 * (90.0 - 9.61)).exp())).abs() < 1e-15);
        assert!(p > 0.9999);
        // The radians bug would give 0.028 here.
        assert!(urban().p_los(std::f64::consts::FRAC_PI_2) < 0.03);
    }

    #[test]
    fn gain_is_the_square_of_the_eq4_amplitude() {
        let c = urban();
        let (u, d) = ([100.0, 0.0, 80.0], [0.0, 0.0, 0.0]);
        let theta = (80.0f64).atan2(100.0).to_degrees();
        let p = c.p_los(theta);
        let dist = (100.0f64 * 100.0 + 80.0 * 80.0).sqrt();
        let h = p * 1e-3 / dist + (1.0 - p) * 0.2 * 1e-3 / dist;
        assert!((c.gain(u, d) - h * h).abs() < 1e-24);
    }

    #[test]
    fn collection_radius_matches_the_notes() {
        // 5 mW, -101 dBm, 3 dB, UAV at 80 m, device on the ground: ~126 m (urban).
        let c = urban();
        let noise = 10f64.powf(-13.1);
        let th = 10f64.powf(0.3);
        let ok = |r: f64| sinr(5e-3 * c.gain([r, 0.0, 80.0], [0.0, 0.0, 0.0]), 0.0, noise) >= th;
        assert!(ok(120.0) && !ok(132.0));
        let sub = UplinkChannel { los_a: 4.88, los_b: 0.43, ..c };
        let ok = |r: f64| sinr(5e-3 * sub.gain([r, 0.0, 80.0], [0.0, 0.0, 0.0]), 0.0, noise) >= th;
        assert!(ok(155.0) && !ok(163.0));
    }

    #[test]
    fn effective_channel_is_reproducible_and_scales_with_distance() {
        let ch = LinkChannel { antennas: 12, rician_k: 10.0, beta: 1e-6, seed: 9 };
        let mut a = vec![C::new(0.0, 0.0); 12];
        let mut b = vec![C::new(0.0, 0.0); 12];
        ch.effective_channel(0, 3, 100.0, &mut a);
        ch.effective_channel(0, 3, 200.0, &mut b);
        for (x, y) in a.iter().zip(&b) {
            assert!((*x - *y * 2.0).norm() < 1e-15);
        }
        // LoS only (K -> inf): g = sqrt(beta)/d * sqrt(L) * 1.
        let los = LinkChannel { rician_k: 1e30, ..ch };
        los.effective_channel(0, 0, 100.0, &mut a);
        let want = 1e-3 / 100.0 * 12f64.sqrt();
        assert!(a.iter().all(|x| (x.re - want).abs() < 1e-9 * want && x.im.abs() < 1e-9 * want));
    }

    #[test]
    fn steering_vectors_have_unit_entries() {
        let mut a = vec![C::new(0.0, 0.0); 12];
        steering(12, 0.3, &mut a);
        assert!(a.iter().all(|x| (x.norm() - 1.0).abs() < 1e-15));
        steering(12, 0.0, &mut a);
        assert!(a.iter().all(|x| (x.re - 1.0).abs() < 1e-15));
        let r: Vec<C> = (0..144).map(|i| if i % 13 == 0 { C::new(1.0, 0.0) } else { C::new(0.0, 0.0) }).collect();
        assert!((quad(&a, &r, 12) - 12.0).abs() < 1e-12);
    }
}
