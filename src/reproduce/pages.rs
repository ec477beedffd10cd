//! What `dlrc reproduce` writes from its records: the statistics over
//! layout seeds, the tables (ours beside the paper's), the findings, the
//! plots and the CSVs. Every output depends only on the records and the
//! grid, in the grid's order, so an interrupted and resumed reproduction
//! writes the same bytes as an uninterrupted one.

use super::{Experiment, Job, RunRecord, Target};
use crate::outcome::RunSummary;
use crate::report::{Figure, PlotSeries, line_plot};
use std::fmt::Write as _;

/// Mean, sample standard deviation, minimum and maximum of a few samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stat {
    pub n: usize,
    pub mean: f64,
    pub sd: f64,
    pub min: f64,
    pub max: f64,
}

impl Stat {
    pub fn of(xs: &[f64]) -> Option<Stat> {
        if xs.is_empty() {
            return None;
        }
        let n = xs.len();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = if n > 1 { xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64 } else { 0.0 };
        let min = xs.iter().copied().fold(f64::INFINITY, f64::min);
        let max = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Stat { n, mean, sd: var.sqrt(), min, max })
    }

    /// `1.034 ± 0.012` (scaled by `unit`), or the mean alone for one sample.
    fn show(&self, unit: f64, digits: usize) -> String {
        if self.n > 1 {
            format!("{:.*} ± {:.*}", digits, self.mean / unit, digits, self.sd / unit)
        } else {
            format!("{:.*}", digits, self.mean / unit)
        }
    }
}

/// The runs of one method at one x, over the layout seeds.
#[derive(Clone, Debug)]
pub struct Cell {
    pub x: f64,
    pub method: String,
    pub energy: Stat,
    /// Mission time over the runs that finish.
    pub time: Option<Stat>,
    pub runs: usize,
    pub verified: usize,
    pub target_met: usize,
    pub infeasible_link_slots: Stat,
}

/// Groups the finished records of a grid by (x, method), in the grid's
/// order.
pub fn cells(jobs: &[Job], recs: &[Option<&RunRecord>]) -> Vec<Cell> {
    let mut keys: Vec<(f64, String)> = Vec::new();
    for j in jobs {
        if !keys.iter().any(|(x, m)| *x == j.x && *m == j.label()) {
            keys.push((j.x, j.label()));
        }
    }
    let mut out = Vec::new();
    for (x, m) in keys {
        let rs: Vec<&RunRecord> = recs.iter().flatten().filter(|r| r.x == x && r.label() == m).copied().collect();
        let energies: Vec<f64> = rs.iter().map(|r| r.energy_j).collect();
        let Some(energy) = Stat::of(&energies) else { continue };
        let times: Vec<f64> = rs.iter().filter_map(|r| r.mission_time_s).collect();
        let links: Vec<f64> = rs.iter().map(|r| r.infeasible_link_slots as f64).collect();
        out.push(Cell {
            x,
            method: m,
            energy,
            time: Stat::of(&times),
            runs: rs.len(),
            verified: rs.iter().filter(|r| r.verified()).count(),
            target_met: rs.iter().filter(|r| r.target_met() == Some(true)).count(),
            infeasible_link_slots: Stat::of(&links).unwrap_or(energy),
        });
    }
    out
}

pub use crate::paper::TABLE3 as PAPER_TABLE3;

/// What the pages need to know of the model beyond the records.
#[derive(Clone, Copy, Debug)]
pub struct Context {
    pub hover_power_w: f64,
    pub flight_power_w: f64,
}

pub(super) fn fmt_x(x: f64) -> String {
    if x.fract() == 0.0 { format!("{x:.0}") } else { format!("{x}") }
}

pub(super) fn cell<'a>(cs: &'a [Cell], x: f64, m: &str) -> Option<&'a Cell> {
    cs.iter().find(|c| c.x == x && c.method == m)
}

pub(super) fn xs(cs: &[Cell]) -> Vec<f64> {
    let mut v: Vec<f64> = Vec::new();
    for c in cs {
        if !v.contains(&c.x) {
            v.push(c.x);
        }
    }
    v
}

fn methods(cs: &[Cell]) -> Vec<&str> {
    let mut v: Vec<&str> = Vec::new();
    for c in cs {
        if !v.contains(&c.method.as_str()) {
            v.push(&c.method);
        }
    }
    v
}

fn pct(a: f64, b: f64) -> String {
    format!("{:+.1} %", 100.0 * (a / b - 1.0))
}

/// The plot of a metric against the experiment's x: mean per method, with
/// the seeds' range as error bars; points with a failed verification are
/// marked.
pub fn plot(exp: &Experiment, cs: &[Cell], time: bool) -> Figure {
    let series = plot_series(cs, time);
    let what = if time { "mission time" } else { "total energy" };
    let title = match exp.reading.title {
        "" => format!("{}: {what}", exp.target.name()),
        t => format!("{}, {t}: {what}", exp.target.name()),
    };
    let y = if time { "mission time (s)" } else { "total energy (x1e5 J)" };
    line_plot(&title, exp.x_label, y, "range over seeds", &series).unwrap_or_default()
}

/// [`plot`]'s curves: per method, in its style (`report::method_style`),
/// the mean and the seeds' range at each x.
pub fn plot_series(cs: &[Cell], time: bool) -> Vec<PlotSeries> {
    methods(cs)
        .into_iter()
        .enumerate()
        .map(|(k, m)| PlotSeries {
            name: m.to_string(),
            style: crate::report::series_style(m, k),
            points: cs
                .iter()
                .filter(|c| c.method == m)
                .filter_map(|c| {
                    let s = if time { c.time? } else { c.energy };
                    let k = if time { 1.0 } else { 1e5 };
                    Some([c.x, s.mean / k, s.min / k, s.max / k])
                })
                .collect(),
            invalid: cs.iter().filter(|c| c.method == m && c.verified < c.runs).map(|c| c.x).collect(),
        })
        .collect()
}

/// The Markdown page of one experiment: how it was run, the tables, the
/// paper beside ours where the paper gives numbers, and the findings.
pub fn page(
    exp: &Experiment,
    jobs: &[Job],
    recs: &[Option<&RunRecord>],
    skipped: &[(String, String)],
    ctx: Context,
) -> String {
    let cs = cells(jobs, recs);
    let done: Vec<&RunRecord> = recs.iter().flatten().copied().collect();
    let verified = done.iter().filter(|r| r.verified()).count();
    let seeds: Vec<u64> = {
        let mut s: Vec<u64> = jobs.iter().map(|j| j.seed).collect();
        s.sort();
        s.dedup();
        s
    };
    let stem = stem(exp);
    let mut o = String::new();
    let heading = match exp.target {
        Target::Sensitivity => format!("### Reading `{}`", exp.reading.name),
        _ => format!("## {}", exp.target.title()),
    };
    let _ = writeln!(o, "{heading}\n");
    let _ = writeln!(
        o,
        "`{}`{}, {} layout seed{} (`devices.count.seed` {}){}; reading: {}.",
        exp.scenario,
        if exp.overrides.len() > 1 { format!(" with `{}`", exp.overrides[1..].join("`, `")) } else { String::new() },
        seeds.len(),
        if seeds.len() == 1 { "" } else { "s" },
        seeds.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(", "),
        if exp.quick { ", the quick grid" } else { "" },
        exp.reading.doc
    );
    let _ = writeln!(
        o,
        "{} of {} runs done; **{verified} of {} schedules verify** (every constraint required of their method).{}\n",
        done.len(),
        jobs.len(),
        done.len(),
        if skipped.is_empty() {
            String::new()
        } else {
            format!(
                " Not run: {}.",
                skipped.iter().map(|(m, why)| format!("`{m}` ({why})")).collect::<Vec<_>>().join("; ")
            )
        }
    );
    let ms = methods(&cs);
    let xv = xs(&cs);
    let spread = if seeds.len() > 1 { ", mean ± sample standard deviation over the layout seeds" } else { "" };
    if exp.target == Target::Table3 {
        table3(&mut o, &cs, &ms, &xv, spread);
        let diffs = differences(&cs, &xv, skipped);
        if !diffs.is_empty() {
            let _ = writeln!(o, "Where ours differ from the paper's Table III, and why:\n");
            for d in diffs {
                let _ = writeln!(o, "- {d}");
            }
            let _ = writeln!(o);
        }
    } else {
        let _ = writeln!(o, "Total energy (x1e5 J{spread}):\n");
        grid(&mut o, exp, &cs, &ms, &xv, |c| Some(c.energy.show(1e5, 3)));
        let _ = writeln!(o, "Mission time (s{spread}):\n");
        grid(&mut o, exp, &cs, &ms, &xv, |c| c.time.map(|t| t.show(1.0, 0)));
    }
    let _ = writeln!(
        o,
        "Inter-UAV link-slots the lower layer finds infeasible (required of connected methods only; mean over seeds):\n"
    );
    grid(&mut o, exp, &cs, &ms, &xv, |c| Some(format!("{:.1}", c.infeasible_link_slots.mean)));
    if let Some(t) = done.iter().find_map(|r| r.target_s) {
        let _ = writeln!(o, "Runs that meet the {t} s DLR target (reported, not a constraint):\n");
        grid(&mut o, exp, &cs, &ms, &xv, |c| Some(format!("{}/{}", c.target_met, c.runs)));
    }
    let _ = writeln!(o, "![{stem} energy]({stem}.svg)\n");
    if exp.target == Target::Table3 {
        let _ = writeln!(o, "![{stem} mission time]({stem}-time.svg)\n");
    }
    let _ = writeln!(o, "What the numbers show:\n");
    for f in findings(exp, &cs, ctx) {
        let _ = writeln!(o, "- {f}");
    }
    let _ = writeln!(o);
    o
}

/// The file stem of an experiment's outputs: `fig4`, `sensitivity-gamma-dbm`.
pub fn stem(exp: &Experiment) -> String {
    if exp.target == Target::Sensitivity {
        format!("sensitivity-{}", exp.reading.name)
    } else {
        exp.target.name().to_string()
    }
}

fn grid(o: &mut String, exp: &Experiment, cs: &[Cell], ms: &[&str], xv: &[f64], f: impl Fn(&Cell) -> Option<String>) {
    let _ = writeln!(o, "| {} | {} |", exp.x_label, ms.join(" | "));
    let _ = writeln!(o, "|---|{}", "---|".repeat(ms.len()));
    for &x in xv {
        let row: Vec<String> = ms
            .iter()
            .map(|m| {
                cell(cs, x, m)
                    .map(|c| {
                        let v = f(c).unwrap_or_else(|| "-".into());
                        if c.verified < c.runs { format!("{v} ({} violate)", c.runs - c.verified) } else { v }
                    })
                    .unwrap_or_else(|| "-".into())
            })
            .collect();
        let _ = writeln!(o, "| {} | {} |", fmt_x(x), row.join(" | "));
    }
    let _ = writeln!(o);
}

fn table3(o: &mut String, cs: &[Cell], ms: &[&str], xv: &[f64], spread: &str) {
    let _ = writeln!(o, "Ours beside the paper's Table III (energy in x1e5 J, time in s{spread}):\n");
    let _ = writeln!(
        o,
        "| method | metric | {} |",
        xv.iter().map(|x| format!("UAV={}", fmt_x(*x))).collect::<Vec<_>>().join(" | ")
    );
    let _ = writeln!(o, "|---|---|{}", "---|".repeat(xv.len()));
    let paper_at = |row: &[f64; 5], x: f64| {
        let i = x as usize;
        if (1..=5).contains(&i) && x.fract() == 0.0 { format!("{}", row[i - 1]) } else { "-".into() }
    };
    let mut listed: Vec<&str> = ms.to_vec();
    for (m, ..) in PAPER_TABLE3 {
        if !listed.contains(m) {
            listed.push(m);
        }
    }
    for m in listed {
        let paper = PAPER_TABLE3.iter().find(|p| p.0 == m);
        let name = paper.map(|p| format!("{m} ({})", p.1)).unwrap_or_else(|| m.to_string());
        let ours_e: Vec<String> = xv
            .iter()
            .map(|&x| cell(cs, x, m).map(|c| c.energy.show(1e5, 3)).unwrap_or_else(|| "not run".into()))
            .collect();
        let ours_t: Vec<String> = xv
            .iter()
            .map(|&x| cell(cs, x, m).and_then(|c| c.time).map(|t| t.show(1.0, 0)).unwrap_or_else(|| "not run".into()))
            .collect();
        let _ = writeln!(o, "| {name} | energy, dlrc | {} |", ours_e.join(" | "));
        if let Some(p) = paper {
            let _ = writeln!(
                o,
                "| | energy, paper | {} |",
                xv.iter().map(|&x| paper_at(&p.2, x)).collect::<Vec<_>>().join(" | ")
            );
        }
        let _ = writeln!(o, "| | time, dlrc | {} |", ours_t.join(" | "));
        if let Some(p) = paper {
            let _ = writeln!(
                o,
                "| | time, paper | {} |",
                xv.iter().map(|&x| paper_at(&p.3, x)).collect::<Vec<_>>().join(" | ")
            );
        }
    }
    let _ = writeln!(o);
}

/// Links into dlrc's documentation are written `[text](docs:page.md#anchor)`;
/// the writer of a page points them at the docs directory from where the
/// page lies, or turns them into plain text when it lies elsewhere.
pub const DOCS_LINK: &str = "docs:";

/// The disagreements with the paper's Table III, each with its size
/// (computed from the cells) and its reason, beside the table.
fn differences(cs: &[Cell], xv: &[f64], skipped: &[(String, String)]) -> Vec<String> {
    let mut out = Vec::new();
    let ours = |m: &str, x: f64| cell(cs, x, m).map(|c| c.energy.mean / 1e5);
    let paper = |m: &str, x: f64| crate::paper::table3(m, x).map(|v| v.0);
    // Greedy-online against the paper, at the fleet sizes where both are.
    let ratios: Vec<(f64, f64)> = xv
        .iter()
        .filter(|&&x| x >= 2.0)
        .filter_map(|&x| Some((x, ours("greedy-online", x)? / paper("greedy-online", x)?)))
        .collect();
    if let (Some(lo), Some(hi)) =
        (ratios.iter().map(|r| r.1).min_by(f64::total_cmp), ratios.iter().map(|r| r.1).max_by(f64::total_cmp))
    {
        out.push(format!(
            "`greedy-online` uses {lo:.2} to {hi:.2} times the paper's energy with 2 or more UAVs. The paper does not say how its Greedy-online targets devices or keeps its links; dlrc reads it as online nearest-first targeting with every chain link kept each slot, and nearest-first sends the UAVs after the same arm of the ring, where the links then hold them together ([methods.md, Greedy-online]({DOCS_LINK}methods.md#greedy-online)). `chain-offline`, which plans first and then keeps the links, is the connected reference."
        ));
    }
    // PSO and GA against Greedy-offline: ours and the paper's.
    for m in ["pso", "ga"] {
        let rel = |e: &dyn Fn(&str, f64) -> Option<f64>| -> Vec<f64> {
            xv.iter().filter_map(|&x| Some(e(m, x)? / e("greedy-offline", x)? - 1.0)).collect()
        };
        let (o, p) = (rel(&ours), rel(&paper));
        if o.is_empty() || p.is_empty() {
            continue;
        }
        let worst_ours = o.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let best_ours = o.iter().copied().fold(f64::INFINITY, f64::min);
        let (p_lo, p_hi) =
            (p.iter().copied().fold(f64::INFINITY, f64::min), p.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        if worst_ours <= 0.0 && p_hi > 0.0 {
            out.push(format!(
                "`{m}` ends {:+.1} to {:+.1} % against `greedy-offline` here, never above it, where the paper has it {:+.0} to {:+.0} % against Greedy-offline. Here the search starts from Greedy-offline's own plan, kept as the incumbent, and moves the pass points inside the collection disks as well as the order; the paper gives neither its seeding nor its settings, and a search from random plans alone ends above a greedy plan on this corridor ([methods.md, PSO-offline and GA-offline]({DOCS_LINK}methods.md#pso-offline-and-ga-offline)).",
                100.0 * best_ours,
                100.0 * worst_ours,
                100.0 * p_lo,
                100.0 * p_hi
            ));
        }
    }
    // The DRL rows.
    let drl: Vec<&str> = ["mappo", "drl-sc"].into_iter().filter(|m| cs.iter().any(|c| c.method == *m)).collect();
    let missing: Vec<&str> = ["mappo", "drl-sc"].into_iter().filter(|m| skipped.iter().any(|(s, _)| s == m)).collect();
    if !missing.is_empty() {
        out.push(format!(
            "The DRL rows ({}) are not run here: they train on every instance, and `dlrc reproduce --learners` runs them (then kept in the results file, and shown when the page is regenerated); [drl-sdr.md]({DOCS_LINK}drl-sdr.md) has their Table III runs.",
            missing.iter().map(|m| format!("`{m}`")).collect::<Vec<_>>().join(", ")
        ));
    }
    for m in drl {
        let vs: Vec<String> = xv
            .iter()
            .filter_map(|&x| Some(format!("{} at M = {}", pct(ours(m, x)?, ours("chain-offline", x)?), fmt_x(x))))
            .collect();
        if !vs.is_empty() {
            out.push(format!(
                "`{m}` against `chain-offline`: {}. The schedule flown is the best of the policy's greedy runs and its sampled training episodes (`flown best`), each scored by its tour re-flown as the planners fly a plan and polished, with the initial policy's tour re-flown beside it: much of that is search, not learning. Learning's own share is the gain over the frozen-policy control (the same run with the actor frozen) in the table of the DRL rows beside their controls; `lane-greedy` is the scripted policy the learner starts near, not a control ([drl-sdr.md]({DOCS_LINK}drl-sdr.md)).",
                vs.join(", ")
            ));
        }
    }
    out
}

/// The findings each page states, computed from the cells (none is
/// written by hand).
fn findings(exp: &Experiment, cs: &[Cell], ctx: Context) -> Vec<String> {
    let mut out = Vec::new();
    let xv = xs(cs);
    let ms = methods(cs);
    let e = |x: f64, m: &str| cell(cs, x, m).map(|c| c.energy.mean);
    let (first, last) = (xv.first().copied(), xv.last().copied());
    let best_at = |x: f64| ms.iter().filter_map(|m| Some((*m, e(x, m)?))).min_by(|a, b| a.1.total_cmp(&b.1));
    match exp.target {
        Target::Table3 => {
            let paper_w = 0.56e5 / 352.0;
            out.push(format!(
                "The paper's single-UAV DRL-SDR row (0.56e5 J over 352 s) averages {paper_w:.0} W, below the hover power of the Zeng model ({:.2} W; {:.2} W in flight at V): no schedule of this model reaches it, so the M = 1 row cannot reproduce.",
                ctx.hover_power_w, ctx.flight_power_w
            ));
            if let Some((m, best)) = xv.iter().find(|x| **x == 1.0).and_then(|&x| best_at(x)) {
                let t = cell(cs, 1.0, m).and_then(|c| c.time).map(|t| t.mean).unwrap_or(f64::NAN);
                out.push(format!(
                    "With one UAV the best method here is `{m}`: {:.3}e5 J in {t:.0} s (the paper's single-UAV rows take 352-400 s).",
                    best / 1e5
                ));
            }
            if let (Some(a), Some(b)) = (first, last) {
                for m in ["greedy-offline", "chain-offline"] {
                    if let (Some(ea), Some(eb)) = (e(a, m), e(b, m)) {
                        out.push(format!("`{m}`: energy grows from {:.3}e5 J ({} UAV) to {:.3}e5 J ({} UAVs): every UAV flies the whole corridor, so energy rises with the fleet while the mission time falls.", ea / 1e5, fmt_x(a), eb / 1e5, fmt_x(b)));
                    }
                }
            }
        }
        Target::Fig3 => {
            if let (Some(a), Some(b)) = (first, last) {
                for m in &ms {
                    if let (Some(ea), Some(eb)) = (e(a, m), e(b, m)) {
                        out.push(format!("`{m}`: {} from {} to {} MDs.", pct(eb, ea), fmt_x(a), fmt_x(b)));
                    }
                }
            }
            out.push(format!(
                "The paper reports, at 40 MDs, DRL-SDR below GA, PSO, Greedy-offline, Greedy-online and DRL-S&C by 34.60, 30.65, 15.20, 5.48 and 2.16 %; {}",
                if ms.contains(&"mappo") {
                    "compare the `mappo` row (DRL-SDR) with those above, and its control below."
                } else {
                    "the DRL rows are not on this page, so those figures are not compared here."
                }
            ));
        }
        Target::Fig4 | Target::Sensitivity => {
            for &x in &xv {
                if let (Some(free), Some(chain)) = (cell(cs, x, "greedy-offline"), cell(cs, x, "chain-offline")) {
                    out.push(format!(
                        "{} dB: keeping the links (`chain-offline`) costs {} over the disconnected `greedy-offline`, whose plans leave {:.1} link-slots infeasible on average.",
                        fmt_x(x),
                        pct(chain.energy.mean, free.energy.mean),
                        free.infeasible_link_slots.mean
                    ));
                }
            }
            if exp.target == Target::Fig4 {
                out.push(format!(
                    "The paper: DRL-S&C about 2.2 % above DRL-SDR for most thresholds, DRL-S&C better above 10 dB, and Greedy-offline better than DRL-SDR at 14 dB. {}The rows above show the cost that keeping the ISAC links adds on these scenarios, which is what those findings rest on.",
                    if ms.contains(&"mappo") {
                        ""
                    } else {
                        "The DRL rows are not on this page, so those figures are not compared here. "
                    }
                ));
            }
        }
        Target::Fig2 => {}
    }
    out
}

/// The sensitivity study's summary: per reading, from which threshold
/// keeping the links costs energy, how much at the highest threshold, and
/// how many schedules verify, so that which finding depends on which
/// reading is one table.
pub fn sensitivity_summary(readings: &[(&Experiment, Vec<Cell>)]) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "Which findings depend on which reading: the cost of keeping the links is `chain-offline` over `greedy-offline` (the same plan, with and without the links), mean over the layout seeds.\n"
    );
    let _ = writeln!(
        o,
        "| reading | the links first cost > 1 % at | cost at the highest threshold | disconnected link-slots infeasible there | schedules that verify |"
    );
    let _ = writeln!(o, "|---|---|---|---|---|");
    for (exp, cs) in readings {
        let xv = xs(cs);
        let cost = |x: f64| {
            let free = cell(cs, x, "greedy-offline")?;
            let chain = cell(cs, x, "chain-offline")?;
            Some((chain.energy.mean / free.energy.mean - 1.0, free.infeasible_link_slots.mean))
        };
        let onset = xv.iter().find(|&&x| cost(x).is_some_and(|c| c.0 > 0.01)).map(|x| format!("{} dB", fmt_x(*x)));
        let top = xv.last().and_then(|&x| cost(x).map(|c| (x, c)));
        let (runs, ok): (usize, usize) = cs.iter().fold((0, 0), |a, c| (a.0 + c.runs, a.1 + c.verified));
        let _ = writeln!(
            o,
            "| `{}`: {} | {} | {} | {} | {ok} of {runs} |",
            exp.reading.name,
            exp.reading.doc,
            onset.unwrap_or_else(|| "never".into()),
            top.map(|(x, c)| format!("{:+.1} % at {} dB", 100.0 * c.0, fmt_x(x))).unwrap_or_else(|| "-".into()),
            top.map(|(_, c)| format!("{:.1}", c.1)).unwrap_or_else(|| "-".into()),
        );
    }
    let _ = writeln!(o);
    for (exp, cs) in readings {
        let failing: Vec<String> = methods(cs)
            .into_iter()
            .filter_map(|m| {
                let (runs, ok) =
                    cs.iter().filter(|c| c.method == m).fold((0, 0), |a, c| (a.0 + c.runs, a.1 + c.verified));
                (ok < runs).then(|| format!("`{m}` ({} of {runs} fail)", runs - ok))
            })
            .collect();
        if !failing.is_empty() {
            let _ = writeln!(
                o,
                "- Under `{}`, schedules that fail the verifier: {}; the reports name each violation.",
                exp.reading.name,
                failing.join(", ")
            );
        }
    }
    let _ = writeln!(o);
    o
}

/// Every run as CSV, in the grid's order.
pub fn runs_csv(recs: &[Option<&RunRecord>]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["target", "reading", "instance", "x", "seed"];
    header.extend(RunSummary::CSV_COLUMNS);
    let _ = w.write_record(&header);
    for r in recs.iter().flatten() {
        let mut rec = vec![
            r.target.name().to_string(),
            r.reading.clone(),
            r.instance.clone(),
            r.x.to_string(),
            r.seed.to_string(),
        ];
        rec.extend(r.csv_values());
        let _ = w.write_record(&rec);
    }
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

/// The page for a target that needs a method this run does not train
/// (Fig. 2).
pub fn unavailable_page(target: Target, method: &str, why: &str) -> String {
    format!("## {}\n\nNot reproduced: it needs `{method}` ({why}).\n\n", target.title())
}

pub use super::cannot::CANNOT_REPRODUCE;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_of_a_few_seeds() {
        let s = Stat::of(&[1.0, 2.0, 3.0]).unwrap();
        assert_eq!((s.n, s.mean, s.sd, s.min, s.max), (3, 2.0, 1.0, 1.0, 3.0));
        assert_eq!(s.show(1.0, 2), "2.00 ± 1.00");
        assert_eq!(Stat::of(&[4.0]).unwrap().show(2.0, 1), "2.0");
        assert!(Stat::of(&[]).is_none());
    }
}
