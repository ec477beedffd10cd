//! Run keys: which options make a method's run. A run is keyed by the IR
//! with that method's options alone (and those of the methods it runs
//! inside), less the options its other options leave unread
//! ([`crate::catalogue::MethodSpec::reads`]), with `elite auto` as the
//! value it resolves to and, for a learner, the learner revision. Kept
//! apart from `ir` because it reads the catalogue (which reads the IR).

use crate::ir::{BOUND_ONLY, LEARNER_REVISION, LEARNERS, OptionValue, RUN_READS, ScenarioIr, elite_on, fnv1a};
use std::collections::BTreeMap;

/// A learner's `elite auto` as the value it flies as ([`elite_on`]), so
/// that a run key names what is flown: `auto` keeps the keys, and the
/// trained checkpoints, of the runs recorded with `on` or `off` before it.
fn resolve_auto(o: &mut BTreeMap<String, OptionValue>) {
    if let (Some(e), Some(p)) = (o.get("elite"), o.get("prior"))
        && e.as_str() == "auto"
    {
        let on = elite_on("auto", p.as_f64());
        o.insert("elite".into(), OptionValue::Text(if on { "on" } else { "off" }.into()));
    }
}

impl ScenarioIr {
    /// The fingerprint of one method's run: [`ScenarioIr::fingerprint`] of
    /// the IR with only that method's options and those of the methods it
    /// runs inside ([`RUN_READS`]: GA's and PSO's for `milp`), and no
    /// default method or comparison list, so that a new or changed option
    /// of one method never invalidates the finished runs of another. `method` is the
    /// registry name (aliases resolved by the caller).
    pub fn run_fingerprint(&self, method: &str) -> u64 {
        let mut ir = self.clone();
        let reads = RUN_READS.iter().find(|(m, _)| *m == method).map_or(&[][..], |(_, r)| r);
        ir.solver.options.retain(|k, _| k == method || reads.contains(&k.as_str()));
        if let Some(o) = ir.solver.options.get_mut("milp") {
            o.retain(|k, _| !BOUND_ONLY.contains(&k.as_str()));
        }
        for (m, o) in ir.solver.options.iter_mut() {
            // The options the method's others leave unread
            // (`catalogue::OptSpec::active_when`) are no part of its runs.
            if let Some(spec) = crate::catalogue::method(m) {
                let all = o.clone();
                o.retain(|k, _| spec.reads(k, Some(&all)));
            }
            resolve_auto(o);
        }
        ir.solver.method.clear();
        ir.solver.compare.clear();
        if LEARNERS.contains(&method) {
            return fnv1a(&format!("{:016x} learner revision {LEARNER_REVISION}", ir.fingerprint()));
        }
        ir.fingerprint()
    }
}
