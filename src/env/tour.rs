//! The target-relative heading heads: the nearest device of a lane, and
//! the tour head's candidates ("next MD to visit") with their aim points.

use super::{Env, MAX_TOUR};
use crate::plan::AIM;

impl Env<'_> {
    /// The uncollected device nearest to UAV `u` (by the distance to its
    /// collection disk) that no other UAV heads for, of its own lane first
    /// when `own_lane`, and the point of the disk to aim at.
    pub fn nearest_device(&self, u: usize, own_lane: bool) -> Option<(u32, [f64; 2])> {
        if own_lane && let Some(x) = self.nearest_in(u, Some(u)) {
            return Some(x);
        }
        self.nearest_in(u, None)
    }

    pub(super) fn nearest_in(&self, u: usize, lane: Option<usize>) -> Option<(u32, [f64; 2])> {
        let p = self.sim.pos[u];
        let mut best: Option<(f64, usize)> = None;
        for (i, d) in self.inst.devices.iter().enumerate() {
            let taken = self.targets.iter().enumerate().any(|(v, t)| v != u && *t == Some(i as u32));
            if self.sim.collected[i] || taken || lane.is_some_and(|l| self.lane[i] != l) {
                continue;
            }
            let gap = libm::hypot(d.position_m[0] - p[0], d.position_m[1] - p[1]) - AIM * self.radius[i];
            if best.is_none_or(|(b, _)| gap < b) {
                best = Some((gap, i));
            }
        }
        let (_, i) = best?;
        Some((i as u32, self.aim(u, i)))
    }

    /// The point UAV `u` aims at to collect device `i`: the nearest point
    /// of the disk of `AIM` times its collection radius (the device itself
    /// from inside).
    pub(super) fn aim(&self, u: usize, i: usize) -> [f64; 2] {
        let p = self.sim.pos[u];
        let d = self.inst.devices[i].position_m;
        let (dx, dy) = (d[0] - p[0], d[1] - p[1]);
        let r = libm::hypot(dx, dy);
        let gap = r - AIM * self.radius[i];
        if gap <= 0.0 || r <= 1e-9 { [d[0], d[1]] } else { [p[0] + dx * gap / r, p[1] + dy * gap / r] }
    }

    /// The point UAV `u` aims at on its way to device `i` with `tour`: the
    /// point of the disk of `AIM` times its radius that makes the path
    /// from the UAV through it to the next stop shortest. The next stop is
    /// the nearest point of the disk of the uncollected device nearest to
    /// `i`, of `u`'s own lane while it has one (the goal when none is
    /// left): a one-step lookahead of the pass points an offline planner
    /// optimises over the whole tour.
    pub(super) fn tour_aim(&self, u: usize, i: usize) -> [f64; 2] {
        let p = self.sim.pos[u];
        let c = self.inst.devices[i].position_m;
        let r = AIM * self.radius[i];
        let mut next: Option<(bool, f64, usize)> = None;
        for (j, d) in self.inst.devices.iter().enumerate() {
            if j == i || self.sim.collected[j] {
                continue;
            }
            let other = self.lane[j] != u;
            let g = libm::hypot(d.position_m[0] - c[0], d.position_m[1] - c[1]) - AIM * self.radius[j];
            if next.is_none_or(|(o, b, _)| (other, g) < (o, b)) {
                next = Some((other, g, j));
            }
        }
        let q = match next {
            Some((_, g, j)) if g > 0.0 => {
                let d = self.inst.devices[j].position_m;
                let k = g / libm::hypot(d[0] - c[0], d[1] - c[1]).max(1e-9);
                [c[0] + (d[0] - c[0]) * k, c[1] + (d[1] - c[1]) * k]
            }
            Some(_) => [c[0], c[1]],
            None => self.inst.goal_m,
        };
        crate::plan::pass::through_disk([p[0], p[1]], [c[0], c[1]], r, q)
    }

    /// The device UAV `u` is committed to (`tour`), while uncollected.
    pub fn committed(&self, u: usize) -> Option<u32> {
        self.targets[u].filter(|&t| !self.sim.collected[t as usize])
    }

    /// UAV `u`'s candidates of the "next MD to visit" head (`tour`), each
    /// a device and the point aimed at: first its committed device, or,
    /// uncommitted, the nearest uncollected device of its own lane (of any
    /// lane when its lane is done) that no other UAV is committed to; then
    /// the next nearest such devices of any lane, by the distance to their
    /// collection disks. (The masks offer a committed UAV its first
    /// candidate alone, while that move is allowed.)
    pub fn candidates(&self, u: usize) -> [Option<(u32, [f64; 2])>; MAX_TOUR] {
        self.candidate_ids(u).map(|c| c.map(|i| (i, self.tour_aim(u, i as usize))))
    }

    /// The devices of [`Env::candidates`] without their aim points (the
    /// masks and the steps need one aim at most).
    pub(super) fn candidate_ids(&self, u: usize) -> [Option<u32>; MAX_TOUR] {
        let mut out = [None; MAX_TOUR];
        let k = self.cfg.tour.min(MAX_TOUR);
        if k == 0 || !self.sim.active(u) {
            return out;
        }
        let Some(first) = self.committed(u).or_else(|| self.nearest_device(u, true).map(|x| x.0)) else {
            return out;
        };
        out[0] = Some(first);
        // The k - 1 nearest others, by insertion into a sorted prefix.
        let p = self.sim.pos[u];
        let mut gaps = [f64::INFINITY; MAX_TOUR];
        let mut filled = 1;
        for (i, d) in self.inst.devices.iter().enumerate().filter(|_| k > 1) {
            let taken = self.targets.iter().enumerate().any(|(v, t)| v != u && *t == Some(i as u32));
            if self.sim.collected[i] || taken || i as u32 == first {
                continue;
            }
            let gap = libm::hypot(d.position_m[0] - p[0], d.position_m[1] - p[1]) - AIM * self.radius[i];
            let mut j = filled;
            if j == k {
                if gap >= gaps[k - 1] {
                    continue;
                }
                j = k - 1;
            } else {
                filled += 1;
            }
            while j > 1 && gaps[j - 1] > gap {
                gaps[j] = gaps[j - 1];
                out[j] = out[j - 1];
                j -= 1;
            }
            gaps[j] = gap;
            out[j] = Some(i as u32);
        }
        out
    }
}
