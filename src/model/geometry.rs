//! Flight geometry of constraint (g) and of the area: where two UAVs come
//! closest during a slot, and which part of a slot is exempt because both
//! are in the take-off or landing zone.
//!
//! Within a slot every UAV flies a straight segment at constant speed, so
//! the position is `p(s) = p0 + s (p1 - p0)` for `s` in `[0, 1]`. A pair is
//! exempt from the safe distance only while **both** UAVs are within the
//! safe distance of the shared start or of the shared goal (they take off
//! and land there together); the closest approach is taken over the rest
//! of the slot, segment against segment, not only at the slot boundaries.

/// The take-off and landing zones: disks of radius `radius` around the
/// start and the goal (at flight altitude).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Zones {
    pub start: [f64; 3],
    pub goal: [f64; 3],
    pub radius: f64,
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The sub-interval of `[0, 1]` where `|p0 + s d - c| <= r`, if any.
fn disk_interval(p0: [f64; 3], p1: [f64; 3], c: [f64; 3], r: f64) -> Option<(f64, f64)> {
    let d = sub(p1, p0);
    let w = sub(p0, c);
    let a = dot(d, d);
    let b = 2.0 * dot(w, d);
    let cc = dot(w, w) - r * r;
    if a <= 0.0 {
        return (cc <= 0.0).then_some((0.0, 1.0));
    }
    let disc = b * b - 4.0 * a * cc;
    if disc < 0.0 {
        return None;
    }
    let sq = libm::sqrt(disc);
    let (lo, hi) = ((-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a));
    let (lo, hi) = (lo.max(0.0), hi.min(1.0));
    (lo <= hi).then_some((lo, hi))
}

/// Up to two intervals of `[0, 1]` where a segment is in a zone.
fn zone_intervals(p0: [f64; 3], p1: [f64; 3], z: &Zones) -> [Option<(f64, f64)>; 2] {
    [disk_interval(p0, p1, z.start, z.radius), disk_interval(p0, p1, z.goal, z.radius)]
}

/// The smallest distance between two UAVs flying `a0 -> a1` and `b0 -> b1`
/// in one slot, over the part of the slot where they are not both in a
/// zone; `None` when the whole slot is exempt.
pub fn closest_unexempt(a0: [f64; 3], a1: [f64; 3], b0: [f64; 3], b1: [f64; 3], z: &Zones) -> Option<f64> {
    // Exempt set: (Za) intersect (Zb), at most four intervals.
    let za = zone_intervals(a0, a1, z);
    let zb = zone_intervals(b0, b1, z);
    let mut exempt: [(f64, f64); 4] = [(0.0, -1.0); 4];
    let mut n = 0;
    for x in za.iter().flatten() {
        for y in zb.iter().flatten() {
            let (lo, hi) = (x.0.max(y.0), x.1.min(y.1));
            if lo <= hi {
                exempt[n] = (lo, hi);
                n += 1;
            }
        }
    }
    let ex = &mut exempt[..n];
    ex.sort_by(|p, q| p.0.total_cmp(&q.0));
    // The complement in [0, 1], closed (the infimum over an open piece is
    // reached at its ends).
    let d0 = sub(a0, b0);
    let dd = sub(sub(a1, a0), sub(b1, b0));
    let dist_on = |lo: f64, hi: f64| -> f64 {
        let a = dot(dd, dd);
        let s = if a > 0.0 { (-dot(d0, dd) / a).clamp(lo, hi) } else { lo };
        let p = [d0[0] + s * dd[0], d0[1] + s * dd[1], d0[2] + s * dd[2]];
        libm::sqrt(dot(p, p))
    };
    let mut best: Option<f64> = None;
    let mut keep = |lo: f64, hi: f64| {
        let d = dist_on(lo, hi);
        best = Some(best.map_or(d, |b: f64| b.min(d)));
    };
    let mut at = 0.0f64;
    for &(lo, hi) in ex.iter() {
        if lo > at {
            keep(at, lo);
        }
        at = at.max(hi);
    }
    if at < 1.0 {
        keep(at, 1.0);
    }
    best
}

/// Whether a horizontal position lies in the area `[0, W] x [0, H]`
/// (with `tol` metres of slack for rounding).
pub fn in_area(p: [f64; 3], area: [f64; 2], tol: f64) -> bool {
    p[0] >= -tol && p[1] >= -tol && p[0] <= area[0] + tol && p[1] <= area[1] + tol
}

#[cfg(test)]
mod tests {
    use super::*;

    const Z: Zones = Zones { start: [0.0, 0.0, 80.0], goal: [1000.0, 0.0, 80.0], radius: 10.0 };

    #[test]
    fn crossing_mid_slot_is_caught() {
        // Ends 28 m apart, paths cross in the middle.
        let d = closest_unexempt([500.0, -10.0, 80.0], [500.0, 10.0, 80.0], [490.0, 0.0, 80.0], [510.0, 0.0, 80.0], &Z)
            .unwrap();
        assert!(d < 1e-9, "{d}");
    }

    #[test]
    fn both_in_the_start_zone_is_exempt() {
        let a = closest_unexempt([0.0, 0.0, 80.0], [0.0, 5.0, 80.0], [0.0, 0.0, 80.0], [5.0, 0.0, 80.0], &Z);
        assert_eq!(a, None);
    }

    #[test]
    fn one_in_the_zone_is_not_exempt() {
        // b sits 5 m from the goal, a passes 6 m from b outside the zone.
        let b = [995.0, 0.0, 80.0];
        let d = closest_unexempt([989.0, 20.0, 80.0], [989.0, -20.0, 80.0], b, b, &Z).unwrap();
        assert!((d - 6.0).abs() < 1e-9, "{d}");
    }

    #[test]
    fn take_off_one_after_the_other_is_safe() {
        let s = Z.start;
        let d = closest_unexempt(s, [20.0, 0.0, 80.0], s, s, &Z).unwrap();
        assert!((d - 10.0).abs() < 1e-9, "{d}");
        // Both leaving together at 30 degrees apart come within 5.2 m.
        let th = 30f64.to_radians();
        let d =
            closest_unexempt(s, [20.0, 0.0, 80.0], s, [20.0 * libm::cos(th), 20.0 * libm::sin(th), 80.0], &Z).unwrap();
        assert!(d < 10.0 && d > 5.0, "{d}");
    }
}
