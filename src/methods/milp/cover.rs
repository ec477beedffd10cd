//! Two more ways for `milp` to close the gap to its bound: fly the order
//! bound's shortest cover (the relaxation's own routes) as one more
//! candidate, and tune the flown plan's pass points to the slots
//! (`plan::shares`).
//!
//! On Table III the relaxation's exact optimum is the proven bound, and
//! its routes, flown with the SOCP's pass points, came within 0.24 to
//! 1.12 % of it at M = 1, 2 where the MIP's and the searches' plans were
//! 1.4 to 2.2 % above (docs/milp.md, "Closing the gap").

use super::orders::{OrderStatus, order_bound};
use crate::model::Instance;
use crate::plan::pass::{Candidate, PassMode, Score, candidates, free_score};
use crate::plan::shares::refine;

/// The order bound's shortest cover within `solves` SOCPs, as `milp`'s
/// candidates under `mode` (none with `solves` 0 or no cover found), and
/// a note of what the search found.
pub fn cover_candidates(inst: &Instance, radius: &[f64], solves: u64, mode: PassMode) -> (Vec<Candidate>, String) {
    if solves == 0 {
        return (Vec::new(), "the order bound's cover: not searched (cover 0)".into());
    }
    let o = order_bound(inst, &super::radii(inst), solves);
    if o.incumbent_routes.is_empty() {
        return (
            Vec::new(),
            format!("the order bound's cover: none found in {} SOCPs ({})", o.solves, o.status.name()),
        );
    }
    let note = format!(
        "the order bound's cover: {:.0} m in whole steps, from {} SOCPs ({}{})",
        o.incumbent_m.unwrap_or(f64::NAN),
        o.solves,
        o.status.name(),
        if o.status == OrderStatus::Exact { ": the relaxation's optimum" } else { "" }
    );
    let own = None;
    // With `passes own` there are no pass points of its own to fly: the
    // SOCP's stand in (the cover is the SOCP's in the first place).
    let mode = if mode == PassMode::Own { PassMode::Socp } else { mode };
    let cands = candidates(inst, radius, "the order bound's cover", &o.incumbent_routes, own, mode);
    (cands, note)
}

/// The plan `c` with its pass points tuned per device (at most `passes`
/// passes), when that flies strictly better than `c` does (`score`): the
/// candidate and its note.
pub fn refined(
    inst: &Instance,
    radius: &[f64],
    c: &Candidate,
    score: &Score,
    passes: usize,
) -> Option<(Candidate, String)> {
    let r = refine(inst, radius, &c.routes, passes)?;
    if !r.score.beats(score) {
        return None;
    }
    debug_assert_eq!(free_score(inst, &c.routes, radius, Some(&r.points)), r.score);
    let note = format!(
        "pass points tuned to the slots ({} scratch flights, {} improving pass(es)): {:.1} J against {:.1} J",
        r.flights, r.improving_passes, r.score.energy_j, score.energy_j
    );
    Some((
        Candidate {
            name: format!("{}, pass points tuned to the slots", c.name),
            routes: c.routes.clone(),
            pass: Some(r.points),
        },
        note,
    ))
}
