//! The shortest pass through one disk, without a solver: the point of a
//! collection disk on the shortest path from a position through the disk
//! to a point beyond (the MDP's tour aim, the flyer's time check). Pure
//! geometry, shared by `pass` and `fly`.

use super::dist;
use crate::model::Instance;

/// The point of the disk (`c`, `r`) on the shortest path from `p` through
/// the disk to `q`, without a solver (one disk, per slot): the first point
/// of the segment inside the disk when the segment meets it, else the best
/// of 64 points of the circle refined once around the best (within
/// r * 2 pi / 512 of the optimum's angle); the centre from inside.
///
/// The MDP asks for this point several times per UAV and slot, so the
/// circle's angles come from a table ([`circle`]) and each candidate's
/// path length is first bounded with `sqrt` and computed exactly (with
/// `hypot`, as [`dist`]) only where it can be the best: the point is the
/// one a scan of every candidate with `dist` finds, bit for bit (the test
/// `through_disk_is_the_full_scan_bit_for_bit`).
pub fn through_disk(p: [f64; 2], c: [f64; 2], r: f64, q: [f64; 2]) -> [f64; 2] {
    if let Some(x) = direct_pass(p, c, r, q) {
        return x;
    }
    let table = circle();
    let at = |cs: [f64; 2]| [c[0] + r * cs[0], c[1] + r * cs[1]];
    let coarse = scan_circle(p, q, &table.coarse, at, (f64::INFINITY, 0));
    let fine = &table.fine[coarse.1 * 17..coarse.1 * 17 + 17];
    let refined = scan_circle(p, q, fine, at, (coarse.0, 8));
    at(fine[refined.1])
}

/// [`through_disk`]'s point where no search is needed: the centre from
/// inside the disk, else the first point of the segment `p`-`q` inside it
/// when the segment meets it (`None`: it does not).
fn direct_pass(p: [f64; 2], c: [f64; 2], r: f64, q: [f64; 2]) -> Option<[f64; 2]> {
    let (fx, fy) = (p[0] - c[0], p[1] - c[1]);
    if fx * fx + fy * fy <= r * r {
        return Some(c);
    }
    let (sx, sy) = (q[0] - p[0], q[1] - p[1]);
    let l2 = sx * sx + sy * sy;
    let t = if l2 > 1e-12 { (-(fx * sx + fy * sy) / l2).clamp(0.0, 1.0) } else { 0.0 };
    if dist([p[0] + t * sx, p[1] + t * sy], c) <= r {
        // |p + t s - c|^2 = r^2, the smaller root (p is outside).
        let (b, cc) = (fx * sx + fy * sy, fx * fx + fy * fy - r * r);
        let t0 = ((-b - (b * b - l2 * cc).max(0.0).sqrt()) / l2).clamp(0.0, 1.0);
        return Some([p[0] + t0 * sx, p[1] + t0 * sy]);
    }
    None
}

/// The angles [`through_disk`] tries, as `(cos, sin)`: 64 around the
/// circle, and for each of them the 17 of its refinement (`th0 + k step /
/// 8`, `k = -8..=8`; the ninth is `th0` itself), each computed from the
/// same expression the scan used before the table, so the same numbers.
struct Circle {
    coarse: [[f64; 2]; 64],
    fine: Vec<[f64; 2]>,
}

fn circle() -> &'static Circle {
    static CIRCLE: std::sync::OnceLock<Circle> = std::sync::OnceLock::new();
    CIRCLE.get_or_init(|| {
        let step = std::f64::consts::TAU / 64.0;
        let cs = |th: f64| [libm::cos(th), libm::sin(th)];
        let mut coarse = [[0.0; 2]; 64];
        let mut fine = Vec::with_capacity(64 * 17);
        for (k0, slot) in coarse.iter_mut().enumerate() {
            let th0 = k0 as f64 * step;
            *slot = cs(th0);
            fine.extend((-8..=8).map(|k| cs(th0 + k as f64 * step / 8.0)));
        }
        Circle { coarse, fine }
    })
}

/// The first of `angles` whose point (`at`) makes `dist(p, x) + dist(x,
/// q)` strictly less than `start`'s length, scanning in order (`start`
/// when none does): the length with `sqrt` bounds the exact one within
/// `slack`, and only the angles within twice that of the least bound are
/// computed exactly.
fn scan_circle(
    p: [f64; 2],
    q: [f64; 2],
    angles: &[[f64; 2]],
    at: impl Fn([f64; 2]) -> [f64; 2],
    start: (f64, usize),
) -> (f64, usize) {
    let quick = |x: [f64; 2]| {
        let (a, b) = ((x[0] - p[0], x[1] - p[1]), (q[0] - x[0], q[1] - x[1]));
        (a.0 * a.0 + a.1 * a.1).sqrt() + (b.0 * b.0 + b.1 * b.1).sqrt()
    };
    let mut bounds = [0.0; 64];
    let mut least = f64::INFINITY;
    for (b, &cs) in bounds.iter_mut().zip(angles) {
        *b = quick(at(cs));
        least = least.min(*b);
    }
    // sqrt and hypot are each within a few ulps of the true length; 1e-9
    // relative is far outside that, and 1e-100 covers squares that
    // underflow.
    let slack = 1e-9 * least + 1e-100;
    let cut = if least.is_finite() && bounds[..angles.len()].iter().all(|b| !b.is_nan()) {
        least + 2.0 * slack
    } else {
        f64::INFINITY
    };
    let mut best = start;
    for (k, &cs) in angles.iter().enumerate() {
        if bounds[k] > cut {
            continue;
        }
        let x = at(cs);
        let f = dist(p, x) + dist(x, q);
        if f < best.0 {
            best = (f, k);
        }
    }
    best
}

/// Whether a UAV at `here` with `left` slots to the budget can still
/// collect the device at `c` (collectable within `r`) and then land: the
/// shortest path from `here` through the disk to the goal fits `left`
/// steps. It is a necessary condition (collection needs a slot start
/// inside the disk, and a move is at most one step), so a target is never
/// dropped that some flight could still collect in time: a plan that
/// completes under a loose horizon flies the same under the horizon cut
/// to its own arrival. [`through_disk`]'s point is within the refinement's
/// angle of the optimum (a path at most about 1e-4 r too long), which the
/// tolerance covers.
pub fn in_time(inst: &Instance, here: [f64; 2], c: [f64; 2], r: f64, left: usize) -> bool {
    let goal = inst.goal_m;
    if r <= 0.0 {
        // Collectable from nowhere (or only at one point): never chased.
        return false;
    }
    let shortest = if dist(here, c) <= r {
        dist(here, goal)
    } else {
        let x = through_disk(here, c, r, goal);
        dist(here, x) + dist(x, goal) - 1e-3 * r
    };
    shortest <= left as f64 * inst.step_m() * (1.0 + 1e-12) + 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scan [`through_disk`] replaced: every angle's `sin` and `cos`,
    /// every length with `hypot` (the direct cases are unchanged, shared).
    fn full_scan(p: [f64; 2], c: [f64; 2], r: f64, q: [f64; 2]) -> [f64; 2] {
        if let Some(x) = super::direct_pass(p, c, r, q) {
            return x;
        }
        let at = |th: f64| [c[0] + r * libm::cos(th), c[1] + r * libm::sin(th)];
        let cost = |x: [f64; 2]| dist(p, x) + dist(x, q);
        let step = std::f64::consts::TAU / 64.0;
        let mut best = (f64::INFINITY, 0.0);
        for k in 0..64 {
            let th = k as f64 * step;
            let f = cost(at(th));
            if f < best.0 {
                best = (f, th);
            }
        }
        let th0 = best.1;
        for k in -8..=8 {
            let th = th0 + k as f64 * step / 8.0;
            let f = cost(at(th));
            if f < best.0 {
                best = (f, th);
            }
        }
        at(best.1)
    }

    proptest::proptest! {
        /// The table and the bounded scan change no bit of the point, on
        /// corridor-sized geometry and on degenerate geometry (coincident
        /// ends, tiny and huge disks, symmetric ties).
        #[test]
        fn through_disk_is_the_full_scan_bit_for_bit(
            p in proptest::array::uniform2(-3000.0f64..3000.0),
            c in proptest::array::uniform2(-3000.0f64..3000.0),
            r in proptest::prop_oneof![0.0f64..1e-6, 0.0f64..300.0, 1e3f64..1e5],
            q in proptest::array::uniform2(-3000.0f64..3000.0),
            snap in 0u8..4,
        ) {
            // Some cases on a grid of whole metres, where ties are common.
            let g = |x: [f64; 2]| if snap == 0 { [x[0].round(), x[1].round()] } else { x };
            let (p, c, q) = (g(p), g(c), if snap == 1 { g(p) } else { g(q) });
            let (a, b) = (through_disk(p, c, r, q), full_scan(p, c, r, q));
            proptest::prop_assert!(a[0].to_bits() == b[0].to_bits() && a[1].to_bits() == b[1].to_bits(), "{a:?} against {b:?}");
        }
    }

    #[test]
    fn through_disk_matches_the_full_scan_on_mirror_ties() {
        // p and q mirrored about the disk's axis: two equal optima.
        for (p, c, r, q) in [
            ([0.0, 0.0], [100.0, 50.0], 30.0, [200.0, 0.0]),
            ([-50.0, 0.0], [0.0, 80.0], 10.0, [50.0, 0.0]),
            ([0.0, 0.0], [0.0, 100.0], 20.0, [0.0, 0.0]),
        ] {
            let (a, b) = (through_disk(p, c, r, q), full_scan(p, c, r, q));
            assert_eq!((a[0].to_bits(), a[1].to_bits()), (b[0].to_bits(), b[1].to_bits()));
        }
    }

    /// The one-disk pass point is the brute-force optimum over the disk
    /// (a fine polar grid), to within the refinement's angle.
    #[test]
    fn through_disk_is_the_shortest_pass_point() {
        let d = dist;
        let cases = [
            ([0.0, 0.0], [100.0, 50.0], 30.0, [200.0, 0.0]),
            ([0.0, 0.0], [100.0, 100.0], 30.0, [0.0, 10.0]),
            ([0.0, 0.0], [100.0, 10.0], 30.0, [200.0, 0.0]),
            ([0.0, 0.0], [5.0, 5.0], 30.0, [200.0, 0.0]),
            ([0.0, 0.0], [100.0, 0.0], 30.0, [100.0, 0.0]),
        ];
        for (p, c, r, q) in cases {
            let x = through_disk(p, c, r, q);
            assert!(d(x, c) <= r + 1e-9, "{x:?} outside the disk");
            let f = d(p, x) + d(x, q);
            let mut best = f64::INFINITY;
            for i in 0..=200 {
                for k in 0..720 {
                    let (rr, th) = (r * i as f64 / 200.0, std::f64::consts::TAU * k as f64 / 720.0);
                    let y = [c[0] + rr * libm::cos(th), c[1] + rr * libm::sin(th)];
                    best = best.min(d(p, y) + d(y, q));
                }
            }
            let inside = d(p, c) <= r;
            assert!(inside || f <= best + 0.05, "{p:?} {c:?} {r} {q:?}: {f} against {best}");
        }
    }
}
