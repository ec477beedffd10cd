//! Feasibility pre-checks: what no method can meet, found at compile time,
//! with the numbers that show it.
//!
//! The compiler front-end (`sema`) checks each value alone; these checks
//! build the instance and look at the values together:
//! - the straight flight from start to goal against the mission budget and
//!   the horizon (no schedule is shorter: an error);
//! - every device against the area (the best SNR anywhere at flight
//!   altitude, and the shortest start -> device -> goal flight: warnings,
//!   since the channel is sampled);
//! - the inter-UAV link's line-of-sight reach at the ISAC requirements
//!   against the separation (a warning: the Rician draw moves the reach
//!   by a few per cent, and the disconnected methods still fly).
//!
//! The same findings give a failed run its cause on the solve line
//! ([`causes`]).

pub mod reach;
pub mod shortfall;

use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::ir::ScenarioIr;
use crate::isac::reduced::Reduced;
use crate::limits::MAX_TRAINING_BYTES;
use crate::model::Instance;
use crate::plan::links::los_reach;
use crate::sema::CompileOutput;
use crate::sim::Sim;
use reach::{DeviceReach, LeastHorizon, db_pair};

/// One thing the scenario asks that no schedule can give.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    /// An error (no schedule exists) or a warning (none is expected to).
    pub code: Code,
    /// The fields whose statements explain it, first written first.
    pub fields: &'static [&'static str],
    pub message: String,
    pub label: &'static str,
    pub help: String,
    /// The cause, short, for the solve line of a run that fails.
    pub cause: String,
}

/// Every finding for one instance, in a fixed order.
pub fn check(inst: &Instance) -> Vec<Finding> {
    let mut out = Vec::new();
    let reach = reach::devices(inst);
    let least = reach::least_horizon(inst, &reach);
    time(inst, &least, &mut out);
    devices(inst, &reach, &least, &mut out);
    link(inst, &mut out);
    out
}

/// The time allowed (s, the shorter of the horizon and the mission
/// budget), and the fields that set it.
fn limit(inst: &Instance) -> (f64, &'static str, &'static [&'static str]) {
    let horizon = inst.slots as f64 * inst.slot_s;
    if inst.mission_budget_s < horizon {
        (inst.mission_budget_s, "mission budget", &["objective.within", "horizon"])
    } else {
        (horizon, "horizon", &["horizon"])
    }
}

/// What the least horizon is set by, for a help line.
fn least_text(least: &LeastHorizon) -> String {
    match least.binding {
        None => format!("allow at least {} s (the straight flight's whole slots)", least.seconds),
        Some(i) => format!("allow at least {} s (what the flight to device {} needs)", least.seconds, i + 1),
    }
}

/// The causes of [`check`], for a run that could not finish.
pub fn causes(inst: &Instance) -> Vec<String> {
    check(inst).into_iter().map(|f| f.cause).collect()
}

/// Adds the findings of every instance to a compilation's diagnostics, at
/// the statements that explain them; an error removes the instances, as
/// the front-end's errors do.
pub fn attach(out: &mut CompileOutput) {
    let mut diags = Diagnostics::from_items(std::mem::take(&mut out.diagnostics));
    for (ir, spans) in out.instances.iter().zip(&out.spans) {
        let inst = Instance::from_ir(ir);
        let mut found = check(&inst);
        learners(ir, &inst, &mut found);
        for f in found {
            let Some(span) = spans.first_of(f.fields) else { continue };
            let at = if ir.instance.is_empty() { String::new() } else { format!(" (instance {})", ir.instance) };
            diags.push(Diagnostic::new(f.code, span, format!("{}{at}", f.message), f.label).with_help(f.help));
        }
    }
    out.diagnostics = diags.sorted();
    if out.has_errors() {
        out.instances.clear();
        out.spans.clear();
    }
}

/// The learners the scenario runs (its method and its compare list) whose
/// training would need more memory than [`MAX_TRAINING_BYTES`] by the
/// estimate of [`training_bytes`].
fn learners(ir: &ScenarioIr, inst: &Instance, out: &mut Vec<Finding>) {
    let runs = std::iter::once(&ir.solver.method).chain(&ir.solver.compare);
    let mut seen: Vec<&str> = Vec::new();
    for name in runs {
        let Some(spec) = crate::catalogue::method(name) else { continue };
        if !spec.options.iter().any(|o| o.name == "hidden") || seen.contains(&spec.name) {
            continue;
        }
        seen.push(spec.name);
        let o = crate::catalogue::Options { spec, values: ir.solver.options.get(spec.name) };
        let (hidden, envs) = (o.int("hidden"), o.int("envs"));
        let bytes = training_bytes(inst, hidden, envs);
        if bytes > MAX_TRAINING_BYTES {
            let gib = |b: f64| b / (1u64 << 30) as f64;
            out.push(Finding {
                code: Code::TooLarge,
                fields: match spec.name {
                    "drl-sc" => &["solver.drl-sc.hidden", "solver.drl-sc.envs", "solver.method", "solver.compare"],
                    _ => &["solver.mappo.hidden", "solver.mappo.envs", "solver.method", "solver.compare"],
                },
                message: format!(
                    "training `{}` with hidden {hidden} and {envs} environments needs about {:.1} GiB (networks with their gradients and Adam moments, and one iteration's rollouts of {} slots), more than the {:.0} GiB dlrc allows",
                    spec.name,
                    gib(bytes),
                    inst.budget_slots(),
                    gib(MAX_TRAINING_BYTES)
                ),
                label: "too large to train",
                help: "lower `hidden` (the paper's is 256) or `envs`, or shorten the horizon".into(),
                cause: format!("training `{}` needs about {:.1} GiB", spec.name, gib(bytes)),
            });
        }
    }
}

/// The bytes a learner's training holds at once, estimated: the actor and
/// the critic (two hidden layers of `hidden` units each) in f32 with their
/// gradients and Adam's two moments, and one iteration's rollouts (`envs`
/// episodes of the budget's slots, each UAV's observation and the critic's
/// state in f64; the tour head's few more inputs, 4 per candidate, are
/// left out).
pub fn training_bytes(inst: &Instance, hidden: usize, envs: usize) -> f64 {
    let (m, n) = (inst.uavs as f64, inst.devices.len() as f64);
    let (obs, state) = (
        crate::env::obs_dim(inst.uavs, inst.devices.len(), 0) as f64,
        crate::env::state_dim(inst.uavs, inst.devices.len(), 0) as f64,
    );
    let h = hidden as f64;
    let heads = n + 1.0 + inst.headings as f64 + 3.0 + 2.0;
    let actor = obs * h + h * h + h * heads + 2.0 * h + heads;
    let critic = state * h + h * h + h + 2.0 * h + 1.0;
    let networks = 4.0 * 4.0 * (actor + critic);
    let steps = envs as f64 * inst.budget_slots() as f64;
    let rollouts = 8.0 * steps * (m * (obs + heads + 8.0) + state);
    networks + rollouts
}

fn time(inst: &Instance, least: &LeastHorizon, out: &mut Vec<Finding>) {
    let straight = inst.straight_line_bound();
    let (limit, what, fields) = limit(inst);
    if reach::slots_for(inst, straight.distance_m) > inst.budget_slots() {
        out.push(Finding {
            code: Code::Infeasible,
            fields,
            message: format!(
                "no schedule fits: the straight flight from start to goal is {:.0} m, {:.1} s at {} m/s, longer than the {what} of {} s",
                straight.distance_m, straight.time_s, inst.speed_m_s, limit
            ),
            label: "too short for the flight",
            help: format!("{}, fly faster, or move the start and goal closer", least_text(least)),
            cause: format!("the {what} ({limit} s) is shorter than the straight flight ({:.1} s)", straight.time_s),
        });
    }
}

fn devices(inst: &Instance, reach: &[DeviceReach], least: &LeastHorizon, out: &mut Vec<Finding>) {
    let (limit, _, limit_fields) = limit(inst);
    let budget = reach::budget_m(inst);
    let step = inst.step_m();
    let scans: Vec<Option<(f64, bool)>> =
        (0..reach.len()).map(|i| (reach[i].radius_m <= 0.0).then(|| scan(inst, i))).collect();
    let best_snr = |i: usize| match scans[i] {
        Some((best, _)) => best,
        None => snr_at(inst, i, 0.0),
    };
    // Not collectable right above the device: collectable from nowhere,
    // unless the scan finds a ring away from it (a device above the flight
    // altitude), which the planners do not aim for.
    let nowhere: Vec<usize> = (0..reach.len()).filter(|&i| scans[i].is_some_and(|(_, any)| !any)).collect();
    let ring: Vec<usize> = (0..reach.len()).filter(|&i| scans[i].is_some_and(|(_, any)| any)).collect();
    let far: Vec<usize> =
        (0..reach.len()).filter(|&i| reach[i].radius_m > 0.0 && reach[i].detour_m > budget * (1.0 + 1e-9)).collect();
    let narrow: Vec<usize> = (0..reach.len())
        .filter(|&i| reach[i].radius_m > 0.0 && reach[i].radius_m < step && !far.contains(&i))
        .collect();
    let list = |v: &[usize]| {
        let shown: Vec<String> = v.iter().take(8).map(|i| (i + 1).to_string()).collect();
        let more = if v.len() > 8 { format!(" and {} more", v.len() - 8) } else { String::new() };
        let names = format!("{}{more}", shown.join(", "));
        if v.len() == 1 { format!("device {names} is") } else { format!("devices {names} are") }
    };
    if let Some(&best) = nowhere.iter().max_by(|&&a, &&b| best_snr(a).total_cmp(&best_snr(b)).then(b.cmp(&a))) {
        let (snr, thr) = db_pair(best_snr(best), inst.md_sinr_threshold);
        out.push(Finding {
            code: Code::Uncollectable,
            fields: SNR_FIELDS,
            message: format!(
                "{} collectable from nowhere at flight altitude ({} m): the best SNR, right above the device, is {snr} dB, below the threshold of {thr} dB",
                list(&nowhere),
                inst.altitude_m,
            ),
            label: "no UAV position meets this",
            help: "raise the device power, lower the SNR threshold or the noise, or fly lower".into(),
            cause: format!("{} collectable from nowhere (best SNR {snr} dB < {thr} dB)", list(&nowhere)),
        });
    }
    if let Some(&worst) = far.iter().max_by(|&&a, &&b| reach[a].detour_m.total_cmp(&reach[b].detour_m).then(b.cmp(&a)))
    {
        let need = reach::slots_for(inst, reach[worst].detour_m) as f64 * inst.slot_s;
        out.push(Finding {
            code: Code::Uncollectable,
            fields: limit_fields,
            message: format!(
                "{} too far to collect in time: start -> in range -> goal is at least {:.0} m, {need} s in whole slots at {} m/s, longer than the {limit} s allowed",
                list(&far),
                reach[worst].detour_m,
                inst.speed_m_s
            ),
            label: "too short for the detour",
            help: format!("{}, or place the devices nearer the route", least_text(least)),
            cause: format!("{} out of reach within {limit} s (at least {need} s)", list(&far)),
        });
    }
    if !ring.is_empty() {
        out.push(Finding {
            code: Code::Uncollectable,
            fields: &["devices.height", "fleet.altitude"],
            message: format!(
                "{} not collectable right above, only farther out (a device above the flight altitude of {} m): the planners aim at the disk around a device and will not collect it",
                list(&ring),
                inst.altitude_m
            ),
            label: "collectable only away from the device",
            help: "fly above the devices, or lower them".into(),
            cause: format!("{} collectable only away from the device, which the planners do not aim for", list(&ring)),
        });
    }
    if let Some(&tight) =
        narrow.iter().min_by(|&&a, &&b| reach[a].radius_m.total_cmp(&reach[b].radius_m).then(a.cmp(&b)))
    {
        let (snr, thr) = db_pair(best_snr(tight), inst.md_sinr_threshold);
        out.push(Finding {
            code: Code::Uncollectable,
            fields: SNR_FIELDS,
            message: format!(
                "{} collectable only within {:.1} m (best SNR {snr} dB against the threshold of {thr} dB), less than one slot's step of {step} m: a UAV must end a move inside that disk, not just pass it",
                list(&narrow),
                reach[tight].radius_m,
            ),
            label: "a disk narrower than one step",
            help: "lower the SNR threshold a little, raise the device power, or use shorter slots".into(),
            cause: format!("{} collectable only within {:.1} m, less than one step ({step} m)", list(&narrow), reach[tight].radius_m),
        });
    }
}

/// The statements that set a device's SNR at flight altitude.
const SNR_FIELDS: &[&str] = &["devices.sinr", "devices.power", "devices.noise", "fleet.altitude"];

/// Samples of the horizontal distance in the collectability scan of a
/// device not collectable right above it.
const RADIAL_SAMPLES: usize = 4096;

/// The SNR of device `i` from flight altitude at horizontal distance `r`.
fn snr_at(inst: &Instance, i: usize, r: f64) -> f64 {
    let d = &inst.devices[i];
    let p = d.position_m;
    d.tx_power_w * inst.uplink.gain([p[0] + r, p[1], inst.altitude_m], p) / inst.md_noise_w
}

/// The best SNR of device `i` over the area at flight altitude (a radial
/// scan out to the farthest corner), and whether any sample meets the
/// threshold.
fn scan(inst: &Instance, i: usize) -> (f64, bool) {
    let [w, h] = inst.area_m;
    let p = inst.devices[i].position_m;
    let reach = [[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]
        .iter()
        .map(|c| crate::plan::dist(*c, [p[0], p[1]]))
        .fold(0.0, f64::max);
    let mut best = f64::NEG_INFINITY;
    let mut any = false;
    for k in 0..=RADIAL_SAMPLES {
        let s = snr_at(inst, i, reach * k as f64 / RADIAL_SAMPLES as f64);
        best = best.max(s);
        any |= s >= inst.md_sinr_threshold;
    }
    (best, any)
}

fn link(inst: &Instance, out: &mut Vec<Finding>) {
    if inst.edges.is_empty() {
        return;
    }
    let sim = Sim::new(inst);
    let mut lower = Reduced::new(1e-9, 200);
    let fields: &'static [&'static str] = &["isac.sinr", "isac.sense", "isac.power"];
    match los_reach(&sim, &mut lower) {
        None => out.push(Finding {
            code: Code::Unlinkable,
            fields,
            message: format!(
                "no inter-UAV link is feasible even at 1 m: the ISAC requirements (SINR {:.1} dB, beampattern {:.1} dBW in {} directions) exceed the {} mW power cap",
                db(inst.isac_sinr_threshold),
                db(inst.beampattern_threshold_w),
                inst.sense_angles_rad.len(),
                inst.max_power_w * 1e3
            ),
            label: "unmeetable with this power",
            help: "lower the SINR or beampattern thresholds, sense fewer directions, or raise the power cap".into(),
            cause: "no link is feasible at any distance".into(),
        }),
        Some(reach) if reach < inst.safe_distance_m => out.push(Finding {
            code: Code::Unlinkable,
            fields,
            message: format!(
                "the inter-UAV link reaches {reach:.1} m at SINR {:.1} dB (line of sight, beampattern met), below the {} m separation: no chain of {} UAVs is both linked and separated",
                db(inst.isac_sinr_threshold),
                inst.safe_distance_m,
                inst.uavs
            ),
            label: "the link's reach is too short",
            help: "lower the SINR threshold, or the separation".into(),
            cause: format!("the link reaches {reach:.1} m, below the {} m separation", inst.safe_distance_m),
        }),
        Some(reach) if reach::link_unkeepable(inst, reach) => out.push(Finding {
            code: Code::Unlinkable,
            fields,
            message: format!(
                "the inter-UAV link reaches {reach:.1} m at SINR {:.1} dB (line of sight, beampattern met), less than one slot's step ({} m): leaving the common start, two linked UAVs either end the first move a step apart or leave the take-off zone closer than the {} m separation, so no connected schedule keeps this link",
                db(inst.isac_sinr_threshold),
                inst.step_m(),
                inst.safe_distance_m
            ),
            label: "the link's reach is below one step",
            help: "lower the SINR threshold, or the slot (a shorter step)".into(),
            cause: format!(
                "the link reaches {reach:.1} m, less than one step ({} m): no connected schedule leaves the start with it kept",
                inst.step_m()
            ),
        }),
        Some(reach) if reach < inst.safe_distance_m + inst.step_m() => out.push(Finding {
            code: Code::Unlinkable,
            fields,
            message: format!(
                "the inter-UAV link reaches {reach:.1} m at SINR {:.1} dB (line of sight, beampattern met), within one slot's step ({} m) of the {} m separation: linked UAVs must stay between {} m and {reach:.1} m apart in every slot, so they can only fly in formation",
                db(inst.isac_sinr_threshold),
                inst.step_m(),
                inst.safe_distance_m,
                inst.safe_distance_m
            ),
            label: "the link's reach is barely above the separation",
            help: "lower the SINR threshold, the separation, or the slot (a shorter step)".into(),
            cause: format!(
                "the link reaches {reach:.1} m, within one step ({} m) of the {} m separation",
                inst.step_m(),
                inst.safe_distance_m
            ),
        }),
        Some(_) => {}
    }
}

fn db(x: f64) -> f64 {
    10.0 * libm::log10(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::MemoryLoader;

    /// The findings of a two-UAV baseline with `body` added to the scenario.
    fn findings(body: &str) -> Vec<Finding> {
        let src = format!(
            "import \"std/paper/xie2026\"\nscenario t extends xie2026.baseline {{\n  fleet {{ uavs 2 }}\n  {body}\n}}\n"
        );
        let out = crate::sema::compile_source("t.dlr", &src, &MemoryLoader::default(), &[]);
        assert!(!out.has_errors(), "{:?}", out.diagnostics);
        check(&Instance::from_ir(&out.instances[0]))
    }

    #[test]
    fn the_paper_baseline_has_no_finding() {
        assert_eq!(findings(""), vec![]);
    }

    #[test]
    fn a_horizon_shorter_than_the_straight_flight_is_an_error() {
        let f = findings("horizon 100 s slot 1 s\n  objective minimize energy within 100 s");
        assert_eq!(f.len(), 2, "{f:?}");
        assert_eq!(f[0].code, Code::Infeasible);
        assert!(f[0].message.contains("176.8 s") && f[0].message.contains("100 s"), "{}", f[0].message);
        assert!(f[1].message.contains("too far to collect in time"), "{}", f[1].message);
    }

    #[test]
    fn a_link_reach_below_the_separation_is_named_with_its_numbers() {
        let f = findings("isac { sinr >= 60 dB }");
        assert_eq!(f.len(), 1, "{f:?}");
        assert_eq!(f[0].code, Code::Unlinkable);
        assert!(f[0].message.contains("below the 10 m separation"), "{}", f[0].message);
        assert!(f[0].cause.starts_with("the link reaches"), "{}", f[0].cause);
    }

    /// `hidden 65536` once passed `check` and aborted training on a 34 GB
    /// allocation: the catalogue bounds `hidden` at 8192 now, and within the
    /// bounds the estimate refuses what cannot train (8192 units over 5000
    /// devices, about 11 GiB); the paper's 256 passes.
    #[test]
    fn a_learner_too_large_to_train_is_refused() {
        let compile = |hidden: u32| {
            let src = format!(
                "import \"std/paper/xie2026\"\nscenario t extends xie2026.baseline {{\n  fleet {{ uavs 2 }}\n  devices {{ count 5000 near lines within 200 m seed 7 }}\n  solver {{\n    method mappo\n    mappo {{ hidden {hidden} }}\n  }}\n}}\n"
            );
            crate::compile_source("t.dlr", &src, &MemoryLoader::default(), &[])
        };
        let big = compile(8192);
        let d: Vec<_> = big.diagnostics.iter().filter(|d| d.code == Code::TooLarge).collect();
        assert_eq!(d.len(), 1, "{:?}", big.diagnostics);
        assert!(d[0].message.contains("GiB") && big.instances.is_empty(), "{}", d[0].message);
        let paper = compile(256);
        assert!(paper.diagnostics.iter().all(|d| d.code != Code::TooLarge), "{:?}", paper.diagnostics);
    }

    /// The reach docs/defaults.md tabulates, at 8 and 14 dB.
    #[test]
    fn the_link_reach_is_the_documented_one() {
        for (sinr, want) in [(8.0, 1476.0), (14.0, 740.0)] {
            let src = format!(
                "import \"std/paper/xie2026\"\nscenario t extends xie2026.baseline {{\n  fleet {{ uavs 2 }}\n  isac {{ sinr >= {sinr} dB }}\n}}\n"
            );
            let out = crate::sema::compile_source("t.dlr", &src, &MemoryLoader::default(), &[]);
            assert!(!out.has_errors(), "{:?}", out.diagnostics);
            let inst = Instance::from_ir(&out.instances[0]);
            let reach = los_reach(&Sim::new(&inst), &mut Reduced::new(1e-9, 200)).unwrap();
            assert!((reach - want).abs() < 1.0, "{sinr} dB: {reach} m");
        }
    }

    #[test]
    fn a_device_heard_from_nowhere_is_named() {
        let f = findings("devices { sinr >= 80 dB }");
        assert!(
            f.iter().any(|f| f.code == Code::Uncollectable && f.message.contains("collectable from nowhere")),
            "{f:?}"
        );
    }
}
