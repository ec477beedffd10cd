//! `dlrc verify`: re-checks a schedule constraint by constraint.

use super::io::{ScheduleFileError, read_schedule};
use super::{EXIT_CANNOT_RUN, EXIT_INVALID, EXIT_OK, compile_checked};
use dlrc::catalogue;
use dlrc::schedule::InstanceData;
use std::path::Path;

pub fn verify(path: &Path, scenario: Option<&Path>, set: &[String]) -> i32 {
    let sched = match read_schedule(path) {
        Ok(s) => s,
        Err(ScheduleFileError::Unreadable(e)) => {
            errln!("error: {e}");
            return EXIT_CANNOT_RUN;
        }
        Err(ScheduleFileError::Malformed(e)) => {
            outln!("violation: format: {e}");
            outln!("1 violation(s)");
            return EXIT_INVALID;
        }
    };
    let expected = match scenario {
        None => None,
        Some(f) => {
            let res = match compile_checked(f, set) {
                Ok(r) => r,
                Err(code) => return code,
            };
            let Some(ir) =
                res.instances.iter().find(|i| i.scenario == sched.scenario && i.instance == sched.instance_name)
            else {
                // What the schedule was solved for, and what the file has.
                let wanted = if sched.instance_name.is_empty() {
                    format!("scenario `{}` (one instance, no sweep)", sched.scenario)
                } else {
                    format!("instance `{}` of scenario `{}`", sched.instance_name, sched.scenario)
                };
                let mut have: Vec<String> = res
                    .instances
                    .iter()
                    .map(|i| {
                        if i.instance.is_empty() {
                            format!("`{}`", i.scenario)
                        } else {
                            format!("`{}` [{}]", i.scenario, i.instance)
                        }
                    })
                    .collect();
                have.dedup();
                let shown = if have.len() > 6 {
                    format!("{}, ... ({} in all)", have[..6].join(", "), have.len())
                } else {
                    have.join(", ")
                };
                errln!(
                    "error: {} was solved for {wanted}, which {} does not have (it has {shown}); pass the scenario it was solved from",
                    path.display(),
                    f.display()
                );
                return EXIT_INVALID;
            };
            let flown = catalogue::method(&sched.method).map_or(std::borrow::Cow::Borrowed(ir), |s| s.flown(ir));
            Some(InstanceData::from_instance(&dlrc::model::Instance::from_ir(&flown)))
        }
    };
    let r = dlrc::verify::verify(&sched, expected.as_ref());
    for v in &r.violations {
        outln!("violation: {v}");
    }
    if r.ok() {
        let kind = if r.links_required { "a connected method" } else { "a disconnected method" };
        outln!(
            "ok: {} ({}, {kind}) satisfies every constraint required of it: {} UAV-slots, {} link-slots checked; energy {:.1} J",
            path.display(),
            sched.method,
            r.checked_slots,
            r.checked_links,
            r.recomputed_energy_j
        );
        if !r.not_required.is_empty() {
            outln!(
                "not required of {}: {} ({} of {} link-slots infeasible)",
                sched.method,
                r.not_required.join("; "),
                r.infeasible_link_slots,
                r.checked_links
            );
        }
        EXIT_OK
    } else {
        outln!("{} violation(s)", r.violations.len());
        EXIT_INVALID
    }
}
