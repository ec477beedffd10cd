//! `dlrc isac`: the lower layer on link problems from a JSON file.

use super::io::{read_text, write_atomic};
use super::term;
use super::{EXIT_CANNOT_RUN, EXIT_INVALID, EXIT_OK};
use std::path::Path;
use std::time::Instant;

pub fn isac(path: &Path, method: &str, out: Option<&Path>) -> i32 {
    let text = match read_text(path) {
        Ok(t) => t,
        Err(e) => {
            errln!("error: {e}");
            return EXIT_CANNOT_RUN;
        }
    };
    let parsed = match dlrc::isac::batch::parse(&text) {
        Ok(p) => p,
        Err(e) => {
            errln!("error: {}: {e}", path.display());
            return EXIT_INVALID;
        }
    };
    let mut bad = false;
    for p in &parsed {
        if let Err(e) = p {
            errln!("error: {}: {e}", path.display());
            bad = true;
        } else if let Ok(inst) = p
            && let Err(e) = dlrc::isac::batch::fits(inst, method)
        {
            errln!("error: {}: {e}", path.display());
            bad = true;
        }
    }
    if bad {
        return EXIT_INVALID;
    }
    let mut lower = match dlrc::isac::batch::solver(method) {
        Ok(l) => l,
        Err(e) => {
            errln!("error: {e}");
            return EXIT_CANNOT_RUN;
        }
    };
    let mut results = Vec::new();
    for inst in parsed.into_iter().flatten() {
        let t = Instant::now();
        let mut r = dlrc::isac::batch::solve(&inst, lower.as_mut());
        r.solve_us = t.elapsed().as_secs_f64() * 1e6;
        results.push(r);
    }
    let json = match serde_json::to_string_pretty(&results) {
        Ok(j) => j + "\n",
        Err(e) => {
            errln!("error: {e}");
            return EXIT_CANNOT_RUN;
        }
    };
    match out {
        None => {
            term::out(&json);
            EXIT_OK
        }
        Some(p) => match write_atomic(p, json.as_bytes()) {
            Ok(()) => EXIT_OK,
            Err(e) => {
                errln!("error: cannot write {}: {e}", p.display());
                EXIT_CANNOT_RUN
            }
        },
    }
}
