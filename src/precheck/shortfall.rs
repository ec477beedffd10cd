//! Why a finished run is incomplete: for each MD it did not collect and
//! each UAV that did not land, the reason, from the same reaches as the
//! pre-checks and the bound ([`super::reach`]). The solve line, `report.md`
//! and `run.json` carry these lines.

use super::reach::{self, DeviceReach};
use crate::model::Instance;

/// The causes of a run that collected `collected` (by MD) and landed
/// `arrival` (by UAV), one line per kind of cause; `links` says the run
/// had to keep the inter-UAV links (then the link's findings count too).
pub fn causes(inst: &Instance, collected: &[bool], arrival: &[Option<usize>], links: bool) -> Vec<String> {
    let missed: Vec<usize> = (0..collected.len()).filter(|&i| !collected[i]).collect();
    let unlanded: Vec<usize> = (0..arrival.len()).filter(|&u| arrival[u].is_none()).collect();
    if missed.is_empty() && unlanded.is_empty() {
        return Vec::new();
    }
    let all = reach::devices(inst);
    let allowed = inst.budget_slots() as f64 * inst.slot_s;
    let budget = reach::budget_m(inst);
    let mut out = Vec::new();
    let mut group = |pick: &dyn Fn(&DeviceReach) -> bool, why: &dyn Fn(&[usize]) -> String, left: &mut Vec<usize>| {
        let these: Vec<usize> = left.iter().copied().filter(|&i| pick(&all[i])).collect();
        if !these.is_empty() {
            out.push(why(&these));
            left.retain(|i| !these.contains(i));
        }
    };
    let mut left = missed.clone();
    group(
        &|r| r.radius_m <= 0.0,
        &|v| {
            format!(
                "{} not collectable right above at flight altitude (collectable from nowhere, or only farther out)",
                names(v)
            )
        },
        &mut left,
    );
    group(
        &|r| r.detour_m > budget * (1.0 + 1e-9),
        &|v| {
            let worst = v.iter().map(|&i| all[i].detour_m).fold(0.0, f64::max);
            format!(
                "{} out of reach of any flight: start -> in range -> goal is at least {worst:.0} m, {} s in whole slots, beyond the {allowed} s allowed",
                names(v),
                reach::slots_for(inst, worst) as f64 * inst.slot_s
            )
        },
        &mut left,
    );
    if links && inst.uavs > 1 {
        // The link's findings (reach below the separation, or within one
        // step of it) explain what a connected plan could not do.
        out.extend(super::check(inst).into_iter().filter(|f| f.code == crate::diag::Code::Unlinkable).map(|f| f.cause));
    }
    if !left.is_empty() {
        let least = reach::least_horizon(inst, &all);
        let worst = left.iter().map(|&i| all[i].detour_m).fold(0.0, f64::max);
        out.push(format!(
            "{} not collected by this plan within the {allowed} s allowed, though each alone is in reach (its least flight {} s at most; every MD's together need {} s or more): the plan gave them up to land in time",
            names(&left),
            reach::slots_for(inst, worst) as f64 * inst.slot_s,
            least.seconds
        ));
    }
    if !unlanded.is_empty() {
        let v: Vec<String> = unlanded.iter().map(|u| (u + 1).to_string()).collect();
        out.push(format!(
            "UAV{} {} did not reach the goal within the {allowed} s allowed",
            if v.len() == 1 { "" } else { "s" },
            v.join(", ")
        ));
    }
    out
}

/// `MD 3` or `MDs 1, 4, 7 and 2 more` (1-based).
fn names(v: &[usize]) -> String {
    let shown: Vec<String> = v.iter().take(8).map(|i| (i + 1).to_string()).collect();
    let more = if v.len() > 8 { format!(" and {} more", v.len() - 8) } else { String::new() };
    format!("MD{} {}{more}", if v.len() == 1 { "" } else { "s" }, shown.join(", "))
}
