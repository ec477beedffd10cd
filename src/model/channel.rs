//! Channels: the probabilistic-LoS MD uplink (eqs. 3-5) and the Rician
//! inter-UAV MIMO link with its transmit beampattern (eqs. 7-9).

use super::rng::Rng;
use num_complex::Complex64 as C;
use std::sync::OnceLock;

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
        self.nlos_sums(link, slot, out);
        self.scale_sums(d, out);
    }

    /// The drawn part of [`Self::effective_channel`]: `sum_i conj(G_ij)`
    /// per transmit antenna `j`, which does not depend on the distance.
    pub fn nlos_sums(&self, link: usize, slot: usize, out: &mut [C]) {
        let l = self.antennas;
        let mut rng = Rng::keyed(self.seed, link as u64, slot as u64);
        for o in out.iter_mut().take(l) {
            *o = C::new(0.0, 0.0);
        }
        // G is drawn row by row (i = receive antenna, j = transmit antenna).
        for _i in 0..l {
            for o in out.iter_mut().take(l) {
                *o += rng.complex_normal().conj();
            }
        }
    }

    /// Turns [`Self::nlos_sums`] in `out` into the effective channel at
    /// distance `d`, in place.
    pub fn scale_sums(&self, d: f64, out: &mut [C]) {
        let l = self.antennas;
        let k = self.rician_k;
        let los = (k / (k + 1.0)).sqrt();
        let nlos = (1.0 / (k + 1.0)).sqrt();
        let scale = self.beta.sqrt() / (d.max(1e-9) * (l as f64).sqrt());
        for o in out.iter_mut().take(l) {
            *o = (C::new(los * l as f64, 0.0) + *o * nlos) * scale;
        }
    }
}

/// The NLoS draws of an instance's links, every (link, slot) drawn at the
/// first use and kept, in one buffer, so that no slot allocates. The
/// simulator asks for the same draws in every episode of a training run
/// and in every schedule a planner tries, and drawing them (`L^2` complex
/// normals per link and slot) was a fifth of a training run's time. The
/// numbers are those [`LinkChannel::effective_channel`] draws, bit for
/// bit; the cache is shared by an instance's clones and checks the
/// parameters it was drawn with, so an instance edited after its first
/// draw draws afresh.
#[derive(Default)]
pub struct LinkDraws {
    table: OnceLock<Option<DrawTable>>,
}

struct DrawTable {
    params: LinkChannel,
    links: usize,
    slots: usize,
    /// `sums[(link * slots + slot) * L + j]`: [`LinkChannel::nlos_sums`].
    sums: Vec<C>,
}

impl LinkDraws {
    /// Instances whose table would take more complex normals than this
    /// (about a quarter of a second) draw afresh every time instead.
    const MAX_DRAWS: usize = 1 << 23;

    /// The effective channel of `at = [link, slot]` at distance `d` on
    /// `params`, from the kept draws where they are kept.
    pub fn effective_channel(
        &self,
        params: &LinkChannel,
        links: usize,
        slots: usize,
        at: [usize; 2],
        d: f64,
        out: &mut [C],
    ) {
        let [link, slot] = at;
        let l = params.antennas;
        let table = self.table.get_or_init(|| {
            let cells = links.checked_mul(slots)?;
            let numbers = cells.checked_mul(l)?;
            (numbers.checked_mul(l)? <= Self::MAX_DRAWS).then(|| {
                let mut sums = vec![C::new(0.0, 0.0); numbers];
                for (k, cell) in sums.chunks_mut(l.max(1)).enumerate().take(cells) {
                    params.nlos_sums(k / slots, k % slots, cell);
                }
                DrawTable { params: *params, links, slots, sums }
            })
        });
        match table {
            Some(t) if t.params == *params && link < t.links && slot < t.slots && out.len() >= l => {
                let k = (link * t.slots + slot) * l;
                out[..l].copy_from_slice(&t.sums[k..k + l]);
                params.scale_sums(d, out);
            }
            _ => params.effective_channel(link, slot, d, out),
        }
    }
}

impl std::fmt::Debug for LinkDraws {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kept = self.table.get().and_then(|t| t.as_ref()).map_or(0, |t| t.links * t.slots);
        write!(f, "LinkDraws({kept} kept)")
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
        assert!((p - 1.0 / (1.0 + 9.61 * libm::exp(-0.16f64 * (90.0 - 9.61)))).abs() < 1e-15);
        assert!(p > 0.9999);
        // The radians bug would give 0.028 here.
        assert!(urban().p_los(std::f64::consts::FRAC_PI_2) < 0.03);
    }

    #[test]
    fn gain_is_the_square_of_the_eq4_amplitude() {
        let c = urban();
        let (u, d) = ([100.0, 0.0, 80.0], [0.0, 0.0, 0.0]);
        let theta = libm::atan2(80.0, 100.0).to_degrees();
        let p = c.p_los(theta);
        let dist = (100.0f64 * 100.0 + 80.0 * 80.0).sqrt();
        let h = p * 1e-3 / dist + (1.0 - p) * 0.2 * 1e-3 / dist;
        assert!((c.gain(u, d) - h * h).abs() < 1e-24);
    }

    #[test]
    fn collection_radius_matches_the_notes() {
        // 5 mW, -101 dBm, 3 dB, UAV at 80 m, device on the ground: ~126 m (urban).
        let c = urban();
        let noise = libm::pow(10.0, -13.1);
        let th = libm::pow(10.0, 0.3);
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
    fn kept_draws_are_the_drawn_numbers_bit_for_bit() {
        let ch = LinkChannel { antennas: 12, rician_k: 10.0, beta: 1e-6, seed: 9 };
        let draws = LinkDraws::default();
        let (mut a, mut b) = (vec![C::new(0.0, 0.0); 12], vec![C::new(0.0, 0.0); 12]);
        let bits = |v: &[C]| v.iter().map(|z| (z.re.to_bits(), z.im.to_bits())).collect::<Vec<_>>();
        for (link, slot, d) in [(0, 0, 100.0), (1, 7, 250.5), (2, 41, 1e-12), (1, 49, 3e3)] {
            draws.effective_channel(&ch, 3, 50, [link, slot], d, &mut a);
            ch.effective_channel(link, slot, d, &mut b);
            assert_eq!(bits(&a), bits(&b), "link {link} slot {slot}");
        }
        // Beyond the table, and with other parameters: drawn afresh.
        draws.effective_channel(&ch, 3, 50, [1, 60], 100.0, &mut a);
        ch.effective_channel(1, 60, 100.0, &mut b);
        assert_eq!(bits(&a), bits(&b));
        let other = LinkChannel { seed: 10, ..ch };
        draws.effective_channel(&other, 3, 50, [1, 7], 100.0, &mut a);
        other.effective_channel(1, 7, 100.0, &mut b);
        assert_eq!(bits(&a), bits(&b));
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
