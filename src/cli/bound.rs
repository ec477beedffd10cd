//! `dlrc bound`: the proven lower bound of every instance.

use super::{EXIT_CANNOT_RUN, EXIT_OK, compile_checked};
use dlrc::catalogue;
use dlrc::runs;
use std::path::Path;
use std::time::Instant;

/// `dlrc bound FILE [--method NAME]`: the proven lower bound of every
/// instance, on the hardware `method` flies it with.
pub fn bound(file: &Path, method: Option<&str>, set: &[String]) -> i32 {
    let spec = match method.map(|m| (m, catalogue::method(m))) {
        None => None,
        Some((_, Some(s))) => Some(s),
        Some((m, None)) => {
            errln!(
                "error: unknown method `{m}`; methods: {}",
                catalogue::method_names().collect::<Vec<_>>().join(", ")
            );
            return EXIT_CANNOT_RUN;
        }
    };
    let res = match compile_checked(file, set) {
        Ok(r) => r,
        Err(code) => return code,
    };
    for ir in &res.instances {
        let ir = &*spec.map_or(std::borrow::Cow::Borrowed(ir), |s| s.flown(ir));
        let t = Instant::now();
        let label = runs::label_of(ir);
        let straight = dlrc::model::Instance::from_ir(ir).straight_line_bound().energy_total_j;
        match runs::bound(ir) {
            Ok(b) => outln!("{}", bound_line(&label, &b, straight, t.elapsed().as_secs_f64())),
            Err(e) => {
                errln!("error: {e}");
                return EXIT_CANNOT_RUN;
            }
        }
    }
    EXIT_OK
}

/// The line `dlrc bound` prints for one instance; an infinite bound (the
/// bound's model infeasible) says so in words, not as `inf J`.
fn bound_line(label: &str, b: &dlrc::outcome::LowerBound, straight_j: f64, secs: f64) -> String {
    if !b.value_j.is_finite() {
        return format!(
            "{label}: no lower bound: the bound's model is {} (no schedule meets its relaxation of P1, so none collects every MD in time); straight line {straight_j:.1} J ({secs:.2} s)\n  models: {}",
            b.status, b.models
        );
    }
    // `exact` is exact for the relaxation (the disks, no links, no
    // slots): a lower bound on every schedule, not a schedule.
    let status = if b.status == "exact" {
        "exact for its relaxation: a lower bound on every schedule, not a schedule".to_string()
    } else if b.gap.is_finite() && b.gap > 0.0 && !b.status.ends_with("solved") {
        format!("{}, gap {:.2e} to the model's own best cover", b.status, b.gap)
    } else {
        format!("{}: a lower bound, not tight", b.status)
    };
    format!(
        "{label}: lower bound {:.1} J ({:.4}e5 J; {status}); straight line {straight_j:.1} J ({secs:.2} s)\n  models: {}",
        b.value_j,
        b.value_j / 1e5,
        b.models
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_infeasible_bound_is_said_in_words() {
        let b = dlrc::outcome::LowerBound {
            value_j: f64::INFINITY,
            status: "infeasible".into(),
            gap: f64::INFINITY,
            models: "8 MDs: infeasible".into(),
        };
        let line = bound_line("q", &b, 25_220.9, 0.5);
        assert!(line.starts_with("q: no lower bound: the bound's model is infeasible"), "{line}");
        assert!(!line.contains("inf "), "{line}");
    }
}
