//! The schedule file before any check: every size within the limits every
//! stage shares (`crate::limits`), every index in range, every number
//! finite and of the sign the model needs. Nothing is allocated from a
//! size in the file before it passes here, so a hand-edited schedule is a
//! list of format violations, never a panic or an abort.

use crate::limits;
use crate::schedule::Schedule;

/// What is wrong with the file's structure (empty when it can be checked).
pub(super) fn validate(s: &Schedule) -> Vec<String> {
    let mut out = Vec::new();
    let inst = &s.instance;
    size(&mut out, "instance.uavs", inst.uavs, 1, limits::MAX_UAVS);
    size(&mut out, "instance.slots", inst.slots, 1, limits::MAX_SLOTS);
    size(&mut out, "instance.isac.antennas", inst.isac.antennas, 1, limits::MAX_ANTENNAS);
    size(
        &mut out,
        "instance.isac.sense_angles_rad (directions)",
        inst.isac.sense_angles_rad.len(),
        0,
        limits::MAX_SENSE_DIRECTIONS,
    );
    size(&mut out, "instance.devices (count)", inst.devices.len(), 0, limits::MAX_DEVICES);
    size(&mut out, "instance.towers_m (count)", inst.towers_m.len(), 0, limits::MAX_TOWERS);
    // Scalars: finite, with the sign the model needs.
    let positive = [
        ("slot_s", s.slot_s),
        ("instance.area_m[0]", inst.area_m[0]),
        ("instance.area_m[1]", inst.area_m[1]),
        ("instance.speed_m_s", inst.speed_m_s),
        ("instance.flight_power_w", inst.flight_power_w),
        ("instance.hover_power_w", inst.hover_power_w),
        ("instance.md_noise_w", inst.md_noise_w),
        ("instance.md_sinr_threshold", inst.md_sinr_threshold),
        ("instance.mission_budget_s", inst.mission_budget_s),
        ("instance.channel.reference_gain", inst.channel.reference_gain),
        ("instance.isac.reference_gain", inst.isac.reference_gain),
        ("instance.isac.sinr_threshold", inst.isac.sinr_threshold),
        ("instance.isac.noise_w", inst.isac.noise_w),
        ("instance.isac.max_power_w", inst.isac.max_power_w),
        ("instance.isac.beampattern_threshold_w", inst.isac.beampattern_threshold_w),
    ];
    if let Some(t) = inst.target_s {
        bad(
            &mut out,
            t.is_finite() && t > 0.0,
            format!("`instance.target_s` is {t}; it must be a positive finite number"),
        );
    }
    if let Some(o) = inst.origin {
        let half = std::f64::consts::FRAC_PI_2;
        bad(
            &mut out,
            o.lat_rad.is_finite() && o.lat_rad.abs() <= half && o.lon_rad.is_finite() && o.lon_rad.abs() <= 2.0 * half,
            format!(
                "`instance.origin` is ({}, {}) rad; a latitude lies in [-pi/2, pi/2] and a longitude in [-pi, pi]",
                o.lat_rad, o.lon_rad
            ),
        );
        bad(
            &mut out,
            limits::ORIGIN_ALTITUDE_M.contains(&o.alt_m),
            format!(
                "`instance.origin.alt_m` is {} m; the ground's height lies in [{}, {}] m",
                o.alt_m,
                limits::ORIGIN_ALTITUDE_M.start(),
                limits::ORIGIN_ALTITUDE_M.end()
            ),
        );
    }
    for (name, x) in positive {
        bad(&mut out, x.is_finite() && x > 0.0, format!("`{name}` is {x}; it must be a positive finite number"));
    }
    // Times within the compiler's bound (1e9 s, about 32 years): the
    // horizon in seconds, the budget, the target; dates built from them
    // (KML's `when`) then never overflow.
    let horizon = s.slot_s * inst.slots as f64;
    for (name, t) in [
        ("slot_s x instance.slots (the horizon)", horizon),
        ("instance.mission_budget_s", inst.mission_budget_s),
        ("instance.target_s", inst.target_s.unwrap_or(0.0)),
    ] {
        bad(
            &mut out,
            t.is_nan() || t.abs() <= limits::MAX_TIME_S,
            format!("`{name}` is {t} s; times are at most {:e} s", limits::MAX_TIME_S),
        );
    }
    let non_negative = [
        ("instance.altitude_m", inst.altitude_m),
        ("instance.safe_distance_m", inst.safe_distance_m),
        ("instance.channel.los_a", inst.channel.los_a),
        ("instance.channel.los_b", inst.channel.los_b),
        ("instance.channel.nlos_attenuation", inst.channel.nlos_attenuation),
        ("instance.isac.rician_k", inst.isac.rician_k),
    ];
    for (name, x) in non_negative {
        bad(&mut out, x.is_finite() && x >= 0.0, format!("`{name}` is {x}; it must be a finite number, at least 0"));
    }
    if let Some(p) = inst.channel.los_probability {
        bad(
            &mut out,
            (0.0..=1.0).contains(&p),
            format!("`instance.channel.los_probability` is {p}; it must lie in [0, 1]"),
        );
    }
    // Finite, and within the compiler's bound on a length: every sum,
    // square and exported coordinate of it stays finite.
    let finite2 = |p: [f64; 2]| p.iter().all(|x| x.is_finite() && x.abs() <= limits::MAX_LENGTH_M);
    let finite3 = |p: [f64; 3]| p.iter().all(|x| x.is_finite() && x.abs() <= limits::MAX_LENGTH_M);
    bad(&mut out, finite2(inst.start_m), "`instance.start_m` is not finite".into());
    bad(&mut out, finite2(inst.goal_m), "`instance.goal_m` is not finite".into());
    for (k, a) in inst.isac.sense_angles_rad.iter().enumerate() {
        bad(&mut out, a.is_finite(), format!("`instance.isac.sense_angles_rad[{k}]` is not finite"));
    }
    for (k, t) in inst.towers_m.iter().enumerate() {
        bad(&mut out, finite2(*t), format!("`instance.towers_m[{k}]` is not finite"));
    }
    for (k, l) in inst.lines.iter().enumerate() {
        bad(
            &mut out,
            l[0] < inst.towers_m.len() && l[1] < inst.towers_m.len(),
            format!("`instance.lines[{k}]` = {l:?} names a tower that does not exist ({} towers)", inst.towers_m.len()),
        );
    }
    for (k, d) in inst.devices.iter().enumerate() {
        bad(&mut out, finite3(d.position_m), format!("`instance.devices[{k}].position_m` is not finite"));
        bad(
            &mut out,
            d.tx_power_w.is_finite() && d.tx_power_w > 0.0,
            format!("`instance.devices[{k}].tx_power_w` is {}; it must be positive and finite", d.tx_power_w),
        );
    }
    // Links: endpoints in range, distinct, each pair once.
    let m = inst.uavs;
    for (k, e) in inst.isac.edges.iter().enumerate() {
        if e[0] >= m || e[1] >= m {
            out.push(format!("`instance.isac.edges[{k}]` = {e:?} names a UAV that does not exist ({m} UAVs)"));
        } else if e[0] == e[1] {
            out.push(format!("`instance.isac.edges[{k}]` = {e:?} joins a UAV to itself"));
        } else if inst.isac.edges[..k].iter().any(|f| f == e || (f[0] == e[1] && f[1] == e[0])) {
            out.push(format!("`instance.isac.edges[{k}]` = {e:?} repeats a link"));
        }
    }
    if s.links.len() > inst.isac.edges.len() {
        out.push(format!("{} link tracks for {} links", s.links.len(), inst.isac.edges.len()));
    }
    for (k, l) in s.links.iter().enumerate() {
        if !inst.isac.edges.contains(&[l.from, l.to]) {
            out.push(format!(
                "`links[{k}]` is for UAV {} -> UAV {}, which is not a link of the instance",
                l.from, l.to
            ));
        }
        for (j, x) in l.slots.iter().enumerate() {
            let nums = [x.distance_m, x.record.p_min_w.unwrap_or(0.0), x.record.margin.unwrap_or(0.0)];
            if !nums.iter().all(|v| v.is_finite()) {
                out.push(format!("`links[{k}].slots[{j}]` has a number that is not finite"));
            }
        }
    }
    // Tracks: one per UAV, in order, with finite rows.
    if s.uavs.len() != m {
        out.push(format!("{} UAV tracks for {m} UAVs", s.uavs.len()));
    }
    for (k, u) in s.uavs.iter().enumerate() {
        if u.id != k {
            out.push(format!(
                "`uavs[{k}].id` is {}; tracks must be listed in order with ids 0 to {}",
                u.id,
                m.max(1) - 1
            ));
        }
        bad(&mut out, finite3(u.final_position_m), format!("`uavs[{k}].final_position_m` is not finite"));
        bad(&mut out, u.energy_j.is_finite(), format!("`uavs[{k}].energy_j` is not finite"));
        if let Some(j) = u.slots.iter().position(|r| {
            !finite3(r.position_m)
                || !r.heading_rad.is_finite()
                || !r.speed_m_s.is_finite()
                || r.speed_m_s < 0.0
                || !r.energy_j.is_finite()
                || r.sinr.is_some_and(|x| !x.is_finite())
        }) {
            out.push(format!("`uavs[{k}].slots[{j}]` has a number that is not finite (or a negative speed)"));
        }
    }
    let sm = &s.summary;
    bad(
        &mut out,
        sm.total_energy_j.is_finite()
            && sm.energy_per_uav_j.iter().all(|x| x.is_finite())
            && sm.straight_line_energy_j.is_finite()
            && sm.straight_line_time_s.is_finite()
            && sm.mission_time_s.is_none_or(f64::is_finite),
        "`summary` has a number that is not finite".into(),
    );
    out
}

fn size(out: &mut Vec<String>, name: &str, n: usize, lo: usize, hi: usize) {
    if n < lo || n > hi {
        out.push(format!("`{name}` is {n}; it must lie between {lo} and {hi}"));
    }
}

fn bad(out: &mut Vec<String>, ok: bool, msg: String) {
    if !ok {
        out.push(msg);
    }
}
