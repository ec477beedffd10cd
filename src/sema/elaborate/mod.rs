//! Elaboration: reads each section's fields, checks kinds, dimensions and
//! ranges, fills the documented defaults (docs/defaults.md) and builds the
//! [`ScenarioIr`].

use super::eval::{V, Val, path_str};
use super::units::Dim;
use super::{Cx, Def, DefKind, block_stmts, merge, show};
use crate::catalogue::{self as methods, OptDefault, OptKind};
use crate::diag::{Code, Diagnostic, Span, did_you_mean};
use crate::ir::*;
use crate::syntax::ast::*;
use std::collections::BTreeMap;

mod corridor;
mod fleet;
mod solver;

/// The statements of one block, with which of them were read.
pub(super) struct Fields {
    path: String,
    span: Span,
    stmts: Vec<Stmt>,
    used: Vec<bool>,
    asked: Vec<&'static str>,
}

impl Fields {
    fn new(path: impl Into<String>, span: Span, stmts: Vec<Stmt>) -> Self {
        let n = stmts.len();
        Fields { path: path.into(), span, stmts, used: vec![false; n], asked: Vec::new() }
    }
    fn get(&mut self, name: &'static str) -> Option<Stmt> {
        self.asked.push(name);
        let i = self.stmts.iter().position(|s| s.head.name == name)?;
        self.used[i] = true;
        Some(self.stmts[i].clone())
    }
    fn has(&self, name: &str) -> bool {
        self.stmts.iter().any(|s| s.head.name == name)
    }
}

pub(super) use super::fields::{Bound, CountSpec, FieldSpec};

/// The largest magnitude (SI) a physical quantity of `dim` may have: far
/// beyond any UAV mission, and small enough that squares and products in
/// the model stay finite (docs/defaults.md).
fn physical_max(dim: Dim) -> Option<f64> {
    Some(match dim {
        Dim::LENGTH => crate::limits::MAX_LENGTH_M,
        Dim::SPEED => 1e4,
        Dim::TIME => crate::limits::MAX_TIME_S,
        Dim::MASS => 1e6,
        Dim::AREA => 1e6,
        Dim::DENSITY => 1e4,
        Dim::FORCE => 1e7,
        Dim::ENERGY => 1e15,
        Dim::POWER => 1e9,
        Dim::ANGLE => 1e3,
        Dim::ANGULAR_VELOCITY => 1e6,
        Dim::NONE => 1e15,
        _ => return None,
    })
}

/// The smallest non-zero magnitude a physical quantity may have (1e-30 W
/// is -270 dBm).
const MIN_MAGNITUDE: f64 = 1e-30;

/// Derives an independent stream seed from the master seed.
fn derive_seed(master: u64, stream: u64) -> u64 {
    let mut z = master ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Cx<'_> {
    pub(super) fn elaborate(&mut self, def: &Def, items: &[Stmt]) -> Option<ScenarioIr> {
        let mut top = Fields::new("", def.name.span, items.to_vec());
        let seed = self.count_field(&mut top, &super::fields::SEED);
        let description = match top.get("description") {
            None => String::new(),
            Some(s) => match self.value(&s, &top.path, &[], None).map(|v| v.val) {
                Some(Val::Str(t)) => t,
                Some(_) => {
                    self.err(Diagnostic::wrong_kind(s.span, "`description` needs a string", "expected a string"));
                    String::new()
                }
                None => String::new(),
            },
        };
        let _ = top.get("sweeps");
        let seed_v = seed.unwrap_or(1);

        let corridor = self.section(&mut top, "corridor").and_then(|mut f| self.corridor(&mut f, seed_v));
        let devices = self.section(&mut top, "devices").and_then(|mut f| self.devices(&mut f, seed_v));
        let channel = self.section(&mut top, "channel").and_then(|mut f| self.channel(&mut f));
        let fleet = self.section(&mut top, "fleet").and_then(|mut f| self.fleet(&mut f));
        let uavs = fleet.as_ref().map(|f| f.uavs);
        let isac = self.section(&mut top, "isac").and_then(|mut f| self.isac(&mut f, uavs, seed_v));
        let objective = self.objective(&mut top);
        let solver = self.solver(&mut top);
        self.finish(top);

        let (corridor, devices, channel, fleet, isac, objective, solver) =
            (corridor?, devices?, channel?, fleet?, isac?, objective?, solver?);
        // Warnings that need several sections.
        let [w, h] = corridor.area_m;
        let inside = |p: [f64; 2]| p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= w && p[1] <= h;
        if !inside(fleet.start_m) || !inside(fleet.goal_m) {
            let span = self.from_span.unwrap_or(def.name.span);
            let which = if !inside(fleet.start_m) { "start" } else { "goal" };
            let p = if which == "start" { fleet.start_m } else { fleet.goal_m };
            self.err(
                Diagnostic::new(
                    Code::OutsideArea,
                    span,
                    format!("the {which} ({} m, {} m) is outside the corridor area {} m x {} m", p[0], p[1], w, h),
                    format!("{which} outside the area"),
                )
                .with_help("every position of a schedule must lie in the area: move the point or enlarge the area"),
            );
        }
        let max_full = crate::limits::MAX_FULL_SDR_ANTENNAS;
        if solver.lower.form == LowerForm::Full && fleet.antennas as usize > max_full {
            self.err(
                Diagnostic::out_of_range(def.name.span,
                    format!(
                        "the full L x L SDR takes at most {max_full} antennas, and this fleet has {} (its memory grows as L^4)",
                        fleet.antennas
                    ),
                    "lower { form full } with too many antennas",
                )
                .with_help("use `lower { form span }` or the default `reduced`: both give the same minimum for any L"),
            );
        }
        if objective.mission_budget_s > objective.horizon_s {
            let span = self.budget_span.unwrap_or(def.name.span);
            self.err(Diagnostic::new(
                Code::NoEffect,
                span,
                format!(
                    "the mission budget ({} s) is longer than the horizon ({} s), so it never binds",
                    objective.mission_budget_s, objective.horizon_s
                ),
                "budget beyond the horizon",
            ));
        }
        Some(ScenarioIr {
            format: IR_FORMAT.to_string(),
            scenario: def.name.name.clone(),
            instance: String::new(),
            sweep: Vec::new(),
            seed: seed_v,
            description,
            corridor,
            devices,
            channel,
            fleet,
            isac,
            objective,
            solver,
        })
    }

    /// Reports the statements of a block that nobody read.
    fn finish(&mut self, f: Fields) {
        for (s, used) in f.stmts.iter().zip(&f.used) {
            if *used {
                continue;
            }
            let place = if f.path.is_empty() { "a scenario".to_string() } else { format!("`{}`", f.path) };
            let d = Diagnostic::unknown_field(
                s.head.span,
                format!("unknown field `{}` in {place}", s.head.name),
                "unknown field",
            );
            let mut known: Vec<&str> = f.asked.clone();
            known.sort();
            known.dedup();
            let d = match did_you_mean(&s.head.name, known.iter().copied()) {
                Some(k) => d.with_help(format!("did you mean `{k}`?")),
                None => d.with_help(format!("{place} has: {}", known.join(", "))),
            };
            self.err(d);
        }
    }

    fn section(&mut self, top: &mut Fields, name: &'static str) -> Option<Fields> {
        let path = if top.path.is_empty() { name.to_string() } else { format!("{}.{name}", top.path) };
        let Some(s) = top.get(name) else {
            self.err(
                Diagnostic::missing_field(
                    top.span,
                    format!("the scenario has no `{name}` section"),
                    format!("`{name}` missing"),
                )
                .with_help(format!("add `{name} {{ ... }}`, or extend a complete scenario such as `xie2026.baseline`")),
            );
            return None;
        };
        self.section_of(&s, path)
    }

    fn section_of(&mut self, s: &Stmt, path: String) -> Option<Fields> {
        if s.arg.is_some() || !s.modifiers.is_empty() || s.block.is_none() {
            self.err(Diagnostic::wrong_kind(
                s.span,
                format!("`{}` is a section: write `{} {{ ... }}`", s.head.name, s.head.name),
                "expected a block",
            ));
            return None;
        }
        let block = s.block.as_ref()?;
        Some(Fields::new(path, s.head.span, block_stmts(block)))
    }

    fn missing(&mut self, f: &Fields, name: &str, example: &str) {
        let whose = if f.path.is_empty() { "the scenario".to_string() } else { format!("`{}`", f.path) };
        self.err(
            Diagnostic::missing_field(f.span, format!("{whose} needs `{name}`"), format!("no `{name}` here"))
                .with_help(format!("add e.g. `{name} {example}`")),
        );
    }

    /// Evaluates the argument of a statement, after checking its shape.
    fn value(&mut self, s: &Stmt, path: &str, mods: &[&str], cmp: Option<Cmp>) -> Option<V> {
        self.field = if path.is_empty() { s.head.name.clone() } else { format!("{path}.{}", s.head.name) };
        self.spans.record(&self.field, s.span);
        self.check_mods(s, mods);
        if let Some(b) = &s.block {
            self.err(Diagnostic::wrong_kind(b.span, format!("`{}` takes no block", s.head.name), "unexpected block"));
        }
        let Some(arg) = &s.arg else {
            self.err(Diagnostic::wrong_kind(s.head.span, format!("`{}` needs a value", s.head.name), "value missing"));
            return None;
        };
        self.check_cmp(arg, &s.head.name, cmp);
        self.eval_value(&arg.value)
    }

    fn check_cmp(&mut self, arg: &Arg, head: &str, want: Option<Cmp>) {
        match (arg.cmp, want) {
            (None, _) => {}
            (Some((c, _)), Some(w)) if c == w || (w == Cmp::Ge && c == Cmp::Gt) || (w == Cmp::Le && c == Cmp::Lt) => {}
            (Some((_, sp)), Some(w)) => self.err(Diagnostic::wrong_kind(
                sp,
                format!(
                    "`{head}` is {}: write `{head} {} ...`",
                    if w == Cmp::Ge { "a lower bound" } else { "an upper bound" },
                    w.as_str()
                ),
                "wrong comparison",
            )),
            (Some((c, sp)), None) => self.err(Diagnostic::wrong_kind(
                sp,
                format!("`{head}` is a value, not a bound: drop the `{}`", c.as_str()),
                "no comparison here",
            )),
        }
    }

    fn check_mods(&mut self, s: &Stmt, allowed: &[&str]) {
        let mut seen: Vec<&str> = Vec::new();
        for m in &s.modifiers {
            let k = m.keyword.name.as_str();
            if !allowed.contains(&k) {
                let d = Diagnostic::unknown_field(
                    m.keyword.span,
                    format!("`{k}` has no meaning after `{}`", s.head.name),
                    "unexpected keyword",
                );
                let d = if allowed.is_empty() {
                    d
                } else {
                    d.with_help(format!("`{}` takes: {}", s.head.name, allowed.join(", ")))
                };
                self.err(d);
            } else if seen.contains(&k) {
                self.err(Diagnostic::duplicate_field(m.keyword.span, format!("`{k}` is given twice"), "again here"));
            } else {
                seen.push(k);
                if m.arg.is_none() {
                    self.err(Diagnostic::wrong_kind(m.keyword.span, format!("`{k}` needs a value"), "value missing"));
                }
            }
        }
    }

    fn modifier(&mut self, s: &Stmt, kw: &str, path: &str) -> Option<V> {
        let m = s.modifier(kw)?;
        let arg = m.arg.as_ref()?;
        self.field = format!("{path}.{}.{kw}", s.head.name).trim_start_matches('.').to_string();
        self.spans.record(&self.field, m.keyword.span.to(arg.span));
        self.check_cmp(arg, kw, if kw == "gain" { Some(Cmp::Ge) } else { None });
        self.eval_value(&arg.value)
    }

    // ----- conversions -----

    fn read_q(&mut self, v: &V, dim: Dim, bound: Bound, what: &str) -> Option<f64> {
        let Val::Num(q) = &v.val else {
            self.err(Diagnostic::wrong_kind(
                v.span,
                format!("expected {} for {what}, found {}", dim.name(), v.describe()),
                format!("this is {}", v.describe()),
            ));
            return None;
        };
        if q.dim != dim {
            let found_unit = q.written.as_ref().map(|(_, u)| u.text.clone()).unwrap_or_default();
            let label = if found_unit.is_empty() {
                format!("this is {}", q.dim.name())
            } else {
                format!("this is {} ({found_unit})", q.dim.name())
            };
            let number =
                q.written.as_ref().map(|(x, _)| super::eval::fmt_num(*x)).unwrap_or_else(|| super::eval::fmt_num(q.si));
            let d =
                Diagnostic::wrong_dimension(v.span, format!("expected {}, found {}", dim.name(), q.dim.name()), label);
            let d = if dim == Dim::NONE {
                d.with_help(format!("{what} is a plain number: drop the unit"))
            } else if dim == Dim::POWER && q.dim == Dim::NONE && found_unit == "dB" {
                // A power written in decibels: dB is a ratio; the power
                // needs its reference, and the paper leaves it out in places.
                d.with_help(power_in_db_help(&self.field, &number))
            } else {
                d.with_help(format!("did you mean `{number} {}`?", dim.si_unit()))
            };
            self.err(d);
            return None;
        }
        let x = q.si;
        let bad = match bound {
            Bound::Any => None,
            Bound::Positive if x.is_nan() || x <= 0.0 => Some("must be positive"),
            Bound::NonNegative if x.is_nan() || x < 0.0 => Some("must not be negative"),
            Bound::Probability if !(0.0..=1.0).contains(&x) => Some("is a probability: it must lie in [0, 1]"),
            _ => None,
        };
        if let Some(msg) = bad {
            self.err(Diagnostic::out_of_range(
                v.span,
                format!("{what} {msg}, but it is {}", q.display()),
                "out of range",
            ));
            return None;
        }
        // Physical quantities stay where the model computes in floating
        // point (squares, ratios and dB of them finite and non-zero).
        let counts = dim == Dim::NONE && matches!(bound, Bound::Any);
        if let Some(max) = physical_max(dim).filter(|_| !counts) {
            let tiny = x != 0.0 && x.abs() < MIN_MAGNITUDE;
            if !x.is_finite() || x.abs() > max || tiny {
                self.err(
                    Diagnostic::out_of_range(v.span,
                        format!(
                            "{what} is {}, outside what the model can compute with ({MIN_MAGNITUDE:e} to {max:e} {} in size)",
                            if x.abs() >= 1e9 || tiny { format!("{x:e} {}", dim.si_unit()) } else { q.display() },
                            dim.si_unit()
                        ),
                        "out of range",
                    )
                    .with_help("limits per dimension are listed in docs/defaults.md"),
                );
                return None;
            }
        }
        Some(x)
    }

    fn read_count(&mut self, v: &V, min: u64, max: u64, what: &str) -> Option<u64> {
        let x = self.read_q(v, Dim::NONE, Bound::Any, what)?;
        // Integers are exact: a plain literal is read from its digits, not
        // through f64 (which merges seeds above 2^53 and clamps 2^64).
        let text = self.db.file(v.span.file).text.get(v.span.start..v.span.end).map(str::trim);
        if let Some(t) = text.filter(|t| !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit())) {
            let n = t.parse::<u64>().ok().filter(|n| (min..=max).contains(n));
            if n.is_none() {
                self.err(Diagnostic::out_of_range(
                    v.span,
                    format!("{what} must lie between {min} and {max}, but it is {t}"),
                    "out of range",
                ));
            }
            return n;
        }
        if x.abs() >= 9_007_199_254_740_992.0 {
            self.err(
                Diagnostic::out_of_range(
                    v.span,
                    format!("{what} is too large to be computed exactly ({x}); write the whole number out"),
                    "not exact",
                )
                .with_help("integers above 2^53 must be written as plain digits"),
            );
            return None;
        }
        if x.fract() != 0.0 {
            self.err(Diagnostic::wrong_kind(
                v.span,
                format!("{what} must be a whole number, found {x}"),
                "not a whole number",
            ));
            return None;
        }
        if x < min as f64 || x > max as f64 {
            let msg = if x < 0.0 {
                format!("{what} cannot be negative, but it is {x}")
            } else {
                format!("{what} must lie between {min} and {max}, but it is {x}")
            };
            self.err(Diagnostic::out_of_range(v.span, msg, "out of range"));
            return None;
        }
        Some(x as u64)
    }

    fn read_point<const N: usize>(&mut self, v: &V, what: &str) -> Option<[f64; N]> {
        let Val::Tuple(items) = &v.val else {
            let shape = if N == 2 { "(x, y)" } else { "(x, y, z)" };
            self.err(Diagnostic::wrong_kind(
                v.span,
                format!("expected a point {shape} for {what}, found {}", v.describe()),
                format!("expected {shape}"),
            ));
            return None;
        };
        if items.len() != N {
            self.err(Diagnostic::wrong_kind(
                v.span,
                format!("a point for {what} has {N} coordinates, found {}", items.len()),
                format!("expected {N} coordinates"),
            ));
            return None;
        }
        let mut out = [0.0; N];
        let mut ok = true;
        for (i, it) in items.iter().enumerate() {
            match self.read_q(it, Dim::LENGTH, Bound::Any, "a coordinate") {
                Some(x) => out[i] = x,
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    fn read_list(&self, v: &V) -> Vec<V> {
        match &v.val {
            Val::List(items) => items.clone(),
            _ => vec![v.clone()],
        }
    }

    /// A bare name or a string, or a diagnostic saying `expected`.
    fn read_word(&mut self, v: &V, expected: &str) -> Option<String> {
        match &v.val {
            Val::Path(p) if p.len() == 1 => Some(p[0].name.clone()),
            Val::Str(s) => Some(s.clone()),
            _ => {
                self.err(Diagnostic::wrong_kind(
                    v.span,
                    format!("expected {expected}, found {}", v.describe()),
                    "expected a name",
                ));
                None
            }
        }
    }

    fn read_symbol(&mut self, v: &V, allowed: &[&str], what: &str) -> Option<String> {
        let word = self.read_word(v, &format!("one of {} for {what}", allowed.join(", ")))?;
        if allowed.contains(&word.as_str()) {
            return Some(word);
        }
        let d = Diagnostic::wrong_kind(
            v.span,
            format!("unknown {what} `{word}`"),
            format!("expected {}", allowed.join(", ")),
        );
        let d = match did_you_mean(&word, allowed.iter().copied()) {
            Some(s) => d.with_help(format!("did you mean `{s}`?")),
            None => d,
        };
        self.err(d);
        None
    }

    // ----- field readers with defaults -----

    /// A count of the table in `sema/fields.rs`.
    fn count_field(&mut self, f: &mut Fields, spec: &CountSpec) -> Option<u64> {
        self.count(f, spec.name(), spec.default, spec.min, spec.max)
    }

    /// A field of the table in `sema/fields.rs`: its dimension, bound,
    /// comparison and default come from the table.
    fn field(&mut self, f: &mut Fields, spec: &FieldSpec) -> Option<f64> {
        self.qty(f, spec.name(), spec.dim, spec.bound, spec.default, spec.cmp)
    }

    fn qty(
        &mut self,
        f: &mut Fields,
        name: &'static str,
        dim: Dim,
        bound: Bound,
        default: Option<f64>,
        cmp: Option<Cmp>,
    ) -> Option<f64> {
        let Some(s) = f.get(name) else {
            if default.is_none() {
                let ex = match dim {
                    d if d == Dim::LENGTH => "80 m",
                    d if d == Dim::POWER => "100 mW",
                    d if d == Dim::SPEED => "20 m/s",
                    d if d == Dim::TIME => "1 s",
                    d if d == Dim::NONE => "1",
                    _ => "...",
                };
                let ex = match cmp {
                    Some(c) => format!("{} {ex}", c.as_str()),
                    None => ex.to_string(),
                };
                self.missing(f, name, &ex);
            }
            return default;
        };
        let what = format!("`{name}`");
        let v = self.value(&s, &f.path.clone(), &[], cmp)?;
        self.read_q(&v, dim, bound, &what)
    }

    fn count(&mut self, f: &mut Fields, name: &'static str, default: Option<u64>, min: u64, max: u64) -> Option<u64> {
        let Some(s) = f.get(name) else {
            if default.is_none() {
                self.missing(f, name, &min.max(1).to_string());
            }
            return default;
        };
        let v = self.value(&s, &f.path.clone(), &[], None)?;
        self.read_count(&v, min, max, &format!("`{name}`"))
    }

    fn sym(&mut self, f: &mut Fields, name: &'static str, allowed: &[&str], default: &str) -> Option<String> {
        let Some(s) = f.get(name) else {
            return Some(default.to_string());
        };
        let v = self.value(&s, &f.path.clone(), &[], None)?;
        self.read_symbol(&v, allowed, &format!("`{name}`"))
    }

    // ----- sections -----
}

/// The help for a power written in plain `dB`: both references, and the
/// one the paper means for this field (docs/defaults.md gives the reasons).
fn power_in_db_help(field: &str, number: &str) -> String {
    let paper = if field.ends_with(".gain") {
        "the paper's `Gamma = -4 dB` is read as dBW (the beampattern a^H R a in watts; docs/defaults.md)"
    } else if field.ends_with("noise") {
        "the paper's noise powers are in dBm (-94 dBm between UAVs, -101 dBm at the UAVs from MDs)"
    } else {
        "the paper gives its transmit powers in mW"
    };
    format!(
        "dB is a ratio; a power needs its reference: `{number} dBm` (milliwatts) or `{number} dBW` (watts); {paper}"
    )
}
