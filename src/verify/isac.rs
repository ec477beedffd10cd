//! The ISAC lower layer: sensing for every UAV, every link in every slot.

use super::*;

/// Sensing for every UAV; every link in every slot where both ends fly
/// (d, e, f, i): required of connected methods, recomputed and compared
/// with the record for all.
pub(super) fn check(s: &Schedule, tr: &Tracks, r: &mut Report) {
    let inst = &s.instance;
    let isac = &inst.isac;
    let steer = steering_matrix(isac.antennas, &isac.sense_angles_rad);
    let mut solver = Reduced::default();
    let base = LinkProblem {
        antennas: isac.antennas,
        steering: &steer,
        directions: isac.sense_angles_rad.len(),
        channel: None,
        sinr_threshold: isac.sinr_threshold,
        noise_w: isac.noise_w,
        beampattern_threshold_w: isac.beampattern_threshold_w,
        max_power_w: isac.max_power_w,
    };
    let sense = solver.solve(&base);
    let sense_ok = sense.feasible && check_beam(&base, &solver.beam(&base), 1e-6).ok;
    if !sense_ok {
        r.add(
            Kind::Sensing,
            None,
            None,
            format!(
                "sensing alone needs {:.4} W (> p_max = {} W) in every slot of every UAV",
                sense.p_min_w, isac.max_power_w
            ),
        );
    }
    if s.sensing.feasible != sense.feasible {
        r.add(
            Kind::LinkRecord,
            None,
            None,
            format!("sensing recorded as feasible = {}, recomputed {}", s.sensing.feasible, sense.feasible),
        );
    }
    compare_record(&s.sensing, &sense, None, None, "sensing", r);
    let link = LinkChannel {
        antennas: isac.antennas,
        rician_k: isac.rician_k,
        beta: isac.reference_gain,
        seed: isac.nlos_seed,
    };
    let mut g = vec![C::new(0.0, 0.0); isac.antennas];
    for (e, &[a, b]) in isac.edges.iter().enumerate() {
        let track = s.links.iter().find(|l| l.from == a && l.to == b);
        let name = format!("link UAV {} -> UAV {}", a + 1, b + 1);
        // Records for slots where the link does not exist.
        if let Some(tk) = track {
            for x in &tk.slots {
                let live = x.t < tr.slots && tr.pos[x.t][a].is_some() && tr.pos[x.t][b].is_some();
                if !live {
                    r.add(
                        Kind::LinkRecord,
                        Some(a),
                        Some(x.t),
                        format!("{name} has a record in a slot where one end is not flying"),
                    );
                }
            }
        }
        for t in 0..tr.slots {
            let (Some(pa), Some(pb)) = (tr.pos[t][a], tr.pos[t][b]) else { continue };
            let d = dist2(pa, pb).sqrt();
            link.effective_channel(e, t, d, &mut g);
            let p = LinkProblem { channel: Some(&g), ..base };
            let o = solver.solve(&p);
            r.checked_links += 1;
            if !o.feasible {
                r.infeasible_link_slots += 1;
            }
            let rec = track.and_then(|tk| tk.slots.iter().find(|x| x.t == t));
            if r.links_required {
                let beam_ok = o.feasible && check_beam(&p, &solver.beam(&p), 1e-6).ok;
                r.worst_link_excess = r.worst_link_excess.max((o.p_min_w - isac.max_power_w) / isac.max_power_w);
                if !beam_ok {
                    r.add(
                        Kind::Link,
                        Some(a),
                        Some(t),
                        format!(
                            "{name} at {d:.1} m needs {:.4} W (p_max {} W, status {:?})",
                            o.p_min_w, isac.max_power_w, o.status
                        ),
                    );
                }
            }
            // The recorded outcome must be the recomputed one (and, for a
            // connected method, be there at all).
            match rec {
                None if r.links_required => r.add(Kind::LinkRecord, Some(a), Some(t), format!("no record for {name}")),
                None => {}
                Some(x) => {
                    // A form whose certified bracket holds the cap records the
                    // link `inaccurate` and infeasible: conservative, not false.
                    let undecided = x.record.status == crate::isac::Status::Inaccurate && !x.record.feasible;
                    if x.record.feasible != o.feasible && !undecided {
                        r.add(
                            Kind::LinkRecord,
                            Some(a),
                            Some(t),
                            format!("{name} recorded feasible = {}, recomputed {}", x.record.feasible, o.feasible),
                        );
                    }
                    if (x.distance_m - d).abs() > POS_TOL.max(1e-9 * d) {
                        r.add(
                            Kind::LinkRecord,
                            Some(a),
                            Some(t),
                            format!("{name} recorded at {} m, the positions give {d} m", x.distance_m),
                        );
                    }
                    compare_record(&x.record, &o, Some(a), Some(t), &name, r);
                }
            }
        }
    }
}

/// The recorded minimum power and margin against the recomputed ones
/// (`null` stands for a number the lower layer could not give).
fn compare_record(
    x: &crate::schedule::LinkRecord,
    o: &crate::isac::LinkOutcome,
    uav: Option<usize>,
    slot: Option<usize>,
    name: &str,
    r: &mut Report,
) {
    let close = |rec: Option<f64>, want: f64, scale: f64| match rec {
        Some(x) => want.is_finite() && (x - want).abs() <= LINK_REL * scale.max(want.abs()),
        None => !want.is_finite(),
    };
    if !close(x.p_min_w, o.p_min_w, 0.0) {
        r.add(
            Kind::LinkRecord,
            uav,
            slot,
            format!("{name}: minimum power recorded as {:?} W, recomputed {} W", x.p_min_w, o.p_min_w),
        );
    }
    if !close(x.margin, o.margin, 1.0) {
        r.add(
            Kind::LinkRecord,
            uav,
            slot,
            format!("{name}: margin recorded as {:?}, recomputed {}", x.margin, o.margin),
        );
    }
}
