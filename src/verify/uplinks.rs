//! Scheduling and uplinks: (b), (h), (c), and the recorded SINR.

use super::*;

/// (b), (h), (c), and the recorded SINR. Returns the devices collected.
pub(super) fn check(s: &Schedule, tr: &Tracks, r: &mut Report) -> usize {
    let inst = &s.instance;
    let ch = UplinkChannel {
        los_a: inst.channel.los_a,
        los_b: inst.channel.los_b,
        los_fixed: inst.channel.los_probability,
        kappa: inst.channel.nlos_attenuation,
        beta: inst.channel.reference_gain,
    };
    let mut collected = vec![false; inst.devices.len()];
    for t in 0..tr.slots {
        for m in 0..inst.uavs {
            let Some(i) = tr.sched[t][m] else { continue };
            if let Some(k) = (0..m).find(|&k| tr.sched[t][k] == Some(i)) {
                r.add(
                    Kind::DeviceTwice,
                    Some(m),
                    Some(t),
                    format!("device {} is also scheduled by UAV {}", i + 1, k + 1),
                );
            }
            let Some(q) = tr.pos[t][m] else { continue };
            let dev = &inst.devices[i as usize];
            let signal = dev.tx_power_w * ch.gain(q, dev.position_m);
            let mut interf = 0.0;
            for k in 0..inst.uavs {
                if k == m {
                    continue;
                }
                if let Some(j) = tr.sched[t][k] {
                    let dj = &inst.devices[j as usize];
                    interf += dj.tx_power_w * ch.gain(q, dj.position_m);
                }
            }
            let g = sinr(signal, interf, inst.md_noise_w);
            if g < inst.md_sinr_threshold * (1.0 - REL) {
                r.add(
                    Kind::UplinkSinr,
                    Some(m),
                    Some(t),
                    format!("device {}: SINR {:.3} dB < {:.3} dB", i + 1, db(g), db(inst.md_sinr_threshold)),
                );
            } else {
                collected[i as usize] = true;
            }
            let rec = s.uavs[m].slots.get(t).and_then(|row| row.sinr);
            match rec {
                Some(x) if (x - g).abs() <= 1e-6 * g => {}
                other => r.add(
                    Kind::SinrRecord,
                    Some(m),
                    Some(t),
                    format!("device {}: recorded SINR {other:?}, recomputed {g}", i + 1),
                ),
            }
        }
        // A SINR recorded without a scheduled device.
        for m in 0..inst.uavs {
            if tr.sched[t][m].is_none()
                && let Some(x) = s.uavs[m].slots.get(t).and_then(|row| row.sinr)
            {
                r.add(Kind::SinrRecord, Some(m), Some(t), format!("SINR {x} recorded, but no device is scheduled"));
            }
        }
    }
    for (i, c) in collected.iter().enumerate() {
        if !c {
            r.add(Kind::DeviceMissed, None, None, format!("device {} is never collected", i + 1));
        }
    }
    collected.iter().filter(|c| **c).count()
}
