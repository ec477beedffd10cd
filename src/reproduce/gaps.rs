//! The certified-gap table under each page: every run's energy against the
//! proven lower bound of its instance, and where the bound says little
//! (the links bind).

use super::pages::DOCS_LINK;
use super::pages::{Cell, Stat, cell, fmt_x, xs};
use super::{BoundRecord, RunRecord};

/// The certified gaps of a grid's runs: each run's energy against the
/// proven lower bound of its instance (`energy / bound - 1`), per method
/// and x the mean over the layout seeds and the largest; a run below its
/// bound is a defect of the bound and is named as one.
pub fn gaps(recs: &[Option<&RunRecord>], bounds: &[BoundRecord], x_label: &str) -> String {
    let mut xv: Vec<f64> = Vec::new();
    let mut ms: Vec<String> = Vec::new();
    for r in recs.iter().flatten() {
        if !xv.contains(&r.x) {
            xv.push(r.x);
        }
        if !ms.contains(&r.label()) {
            ms.push(r.label());
        }
    }
    let bound_of = |r: &RunRecord| bounds.iter().find(|b| b.instance == r.instance).map(|b| b.lower_bound_j);
    let mut o = String::new();
    o.push_str("### Certified gaps\n\n");
    if bounds.is_empty() {
        o.push_str("No bounds: this build has no MILP (`dlrc bound` needs the default `milp` feature).\n\n");
        return o;
    }
    o.push_str(&format!(
        "Each run's energy against the proven lower bound on the propulsion energy of every feasible schedule of its instance \
         (`dlrc bound`, [milp.md]({DOCS_LINK}milp.md)): `energy / bound - 1`, the mean over the layout seeds [the largest]. \
         A gap is what a better plan could still save at most; the bound is not a schedule.\n\n",
    ));
    o.push_str(&format!(
        "| | {} |\n|---|{}\n",
        xv.iter().map(|x| format!("{x_label} = {}", fmt_x(*x))).collect::<Vec<_>>().join(" | "),
        "---|".repeat(xv.len())
    ));
    let row_bound: Vec<String> = xv
        .iter()
        .map(|&x| {
            let v: Vec<f64> =
                bounds.iter().filter(|b| b.x == x && b.lower_bound_j.is_finite()).map(|b| b.lower_bound_j).collect();
            Stat::of(&v).map_or("-".into(), |s| format!("{:.3}", s.mean / 1e5))
        })
        .collect();
    o.push_str(&format!("| lower bound (x1e5 J, mean) | {} |\n", row_bound.join(" | ")));
    let mut below: Vec<String> = Vec::new();
    for m in &ms {
        let row: Vec<String> = xv
            .iter()
            .map(|&x| {
                let gs: Vec<f64> = recs
                    .iter()
                    .flatten()
                    .filter(|r| r.x == x && r.label() == *m)
                    .filter_map(|r| {
                        let b = bound_of(r)?;
                        let g = r.energy_j / b - 1.0;
                        if g < 0.0 {
                            below.push(format!(
                                "{m} on {}: {:.1} J below the bound {b:.1} J",
                                r.instance,
                                b - r.energy_j
                            ));
                        }
                        b.is_finite().then_some(g)
                    })
                    .collect();
                match Stat::of(&gs) {
                    Some(s) => {
                        format!("{:.1} % [{:.1}]", 100.0 * s.mean, 100.0 * gs.iter().copied().fold(f64::MIN, f64::max))
                    }
                    None => "-".into(),
                }
            })
            .collect();
        o.push_str(&format!("| {m} | {} |\n", row.join(" | ")));
    }
    o.push('\n');
    for b in &below {
        o.push_str(&format!("**Defect: a verified schedule below its bound:** {b}.\n\n"));
    }
    o
}

/// Where the links bind (keeping them, `chain-offline`, costs more than
/// 1 % over the disconnected `greedy-offline`), a sentence under the gap
/// table: the bound ignores the links, so a connected method's gap there
/// is mostly the links' cost, not what a better plan could save.
pub fn links_bind(cs: &[Cell], x_label: &str) -> Option<String> {
    let bind: Vec<String> = xs(cs)
        .into_iter()
        .filter(|&x| {
            let (Some(free), Some(chain)) = (cell(cs, x, "greedy-offline"), cell(cs, x, "chain-offline")) else {
                return false;
            };
            chain.energy.mean > 1.01 * free.energy.mean
        })
        .map(fmt_x)
        .collect();
    (!bind.is_empty()).then(|| {
        format!(
            "The bound ignores the inter-UAV links (it relaxes ISAC, the separation and the chain): where the links bind \
             ({x_label} = {}: keeping them costs more than 1 % over the disconnected plan), a connected method's gap is \
             mostly what the links cost, not what a better plan could save.\n\n",
            bind.join(", ")
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The links bind where chain-offline costs more than 1 % over
    /// greedy-offline; the sentence names those x values only.
    #[test]
    fn the_gap_table_says_where_the_bound_ignores_binding_links() {
        let c = |x: f64, m: &str, e: f64| Cell {
            x,
            method: m.into(),
            energy: Stat::of(&[e]).unwrap(),
            time: None,
            runs: 1,
            verified: 1,
            target_met: 0,
            infeasible_link_slots: Stat::of(&[0.0]).unwrap(),
        };
        let cs = [
            c(8.0, "greedy-offline", 100.0),
            c(8.0, "chain-offline", 100.5),
            c(12.0, "greedy-offline", 100.0),
            c(12.0, "chain-offline", 107.0),
        ];
        let s = links_bind(&cs, "SINR (dB)").unwrap();
        assert!(s.contains("(SINR (dB) = 12: keeping them costs more than 1 %"), "{s}");
        assert!(!s.contains("= 8"), "{s}");
        assert!(links_bind(&cs[..2], "SINR (dB)").is_none());
    }
}
