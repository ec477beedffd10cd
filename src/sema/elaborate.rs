//! Elaboration: reads each section's fields, checks kinds, dimensions and
//! ranges, fills the documented defaults (docs/defaults.md) and builds the
//! [`ScenarioIr`].

use super::eval::{V, Val, path_str};
use super::methods::{self, OptDefault, OptKind};
use super::units::Dim;
use super::{Cx, Def, DefKind, block_stmts, merge, show};
use crate::diag::{Code, Diagnostic, Span, did_you_mean};
use crate::ir::*;
use crate::syntax::ast::*;
use std::collections::BTreeMap;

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

/// What a value must satisfy besides its dimension.
#[derive(Clone, Copy, PartialEq)]
enum Bound {
    Any,
    Positive,
    NonNegative,
    Probability,
}

/// The largest magnitude (SI) a physical quantity of `dim` may have: far
/// beyond any UAV mission, and small enough that squares and products in
/// the model stay finite (docs/defaults.md).
fn physical_max(dim: Dim) -> Option<f64> {
    Some(match dim {
        Dim::LENGTH => 1e7,
        Dim::SPEED => 1e4,
        Dim::TIME => 1e9,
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
        let seed = self.count(&mut top, "seed", Some(1), 0, u64::MAX);
        let description = match top.get("description") {
            None => String::new(),
            Some(s) => match self.value(&s, &top.path, &[], None).map(|v| v.val) {
                Some(Val::Str(t)) => t,
                Some(_) => {
                    self.err(Diagnostic::new(
                        Code::WrongKind,
                        s.span,
                        "`description` needs a string",
                        "expected a string",
                    ));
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
                Diagnostic::new(
                    Code::OutOfRange,
                    def.name.span,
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
            let d = Diagnostic::new(
                Code::UnknownField,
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
                Diagnostic::new(
                    Code::MissingField,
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
            self.err(Diagnostic::new(
                Code::WrongKind,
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
            Diagnostic::new(Code::MissingField, f.span, format!("{whose} needs `{name}`"), format!("no `{name}` here"))
                .with_help(format!("add e.g. `{name} {example}`")),
        );
    }

    /// Evaluates the argument of a statement, after checking its shape.
    fn value(&mut self, s: &Stmt, path: &str, mods: &[&str], cmp: Option<Cmp>) -> Option<V> {
        self.field = if path.is_empty() { s.head.name.clone() } else { format!("{path}.{}", s.head.name) };
        self.check_mods(s, mods);
        if let Some(b) = &s.block {
            self.err(Diagnostic::new(
                Code::WrongKind,
                b.span,
                format!("`{}` takes no block", s.head.name),
                "unexpected block",
            ));
        }
        let Some(arg) = &s.arg else {
            self.err(Diagnostic::new(
                Code::WrongKind,
                s.head.span,
                format!("`{}` needs a value", s.head.name),
                "value missing",
            ));
            return None;
        };
        self.check_cmp(arg, &s.head.name, cmp);
        self.eval_value(&arg.value)
    }

    fn check_cmp(&mut self, arg: &Arg, head: &str, want: Option<Cmp>) {
        match (arg.cmp, want) {
            (None, _) => {}
            (Some((c, _)), Some(w)) if c == w || (w == Cmp::Ge && c == Cmp::Gt) || (w == Cmp::Le && c == Cmp::Lt) => {}
            (Some((_, sp)), Some(w)) => self.err(Diagnostic::new(
                Code::WrongKind,
                sp,
                format!(
                    "`{head}` is {}: write `{head} {} ...`",
                    if w == Cmp::Ge { "a lower bound" } else { "an upper bound" },
                    w.as_str()
                ),
                "wrong comparison",
            )),
            (Some((c, sp)), None) => self.err(Diagnostic::new(
                Code::WrongKind,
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
                let d = Diagnostic::new(
                    Code::UnknownField,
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
                self.err(Diagnostic::new(
                    Code::DuplicateField,
                    m.keyword.span,
                    format!("`{k}` is given twice"),
                    "again here",
                ));
            } else {
                seen.push(k);
                if m.arg.is_none() {
                    self.err(Diagnostic::new(
                        Code::WrongKind,
                        m.keyword.span,
                        format!("`{k}` needs a value"),
                        "value missing",
                    ));
                }
            }
        }
    }

    fn modifier(&mut self, s: &Stmt, kw: &str, path: &str) -> Option<V> {
        let m = s.modifier(kw)?;
        let arg = m.arg.as_ref()?;
        self.field = format!("{path}.{}.{kw}", s.head.name).trim_start_matches('.').to_string();
        self.check_cmp(arg, kw, if kw == "gain" { Some(Cmp::Ge) } else { None });
        self.eval_value(&arg.value)
    }

    // ----- conversions -----

    fn read_q(&mut self, v: &V, dim: Dim, bound: Bound, what: &str) -> Option<f64> {
        let Val::Num(q) = &v.val else {
            self.err(Diagnostic::new(
                Code::WrongKind,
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
            let d = Diagnostic::new(
                Code::WrongDimension,
                v.span,
                format!("expected {}, found {}", dim.name(), q.dim.name()),
                label,
            );
            let d = if dim == Dim::NONE {
                d.with_help(format!("{what} is a plain number: drop the unit"))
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
            self.err(Diagnostic::new(
                Code::OutOfRange,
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
                    Diagnostic::new(
                        Code::OutOfRange,
                        v.span,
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
                self.err(Diagnostic::new(
                    Code::OutOfRange,
                    v.span,
                    format!("{what} must lie between {min} and {max}, but it is {t}"),
                    "out of range",
                ));
            }
            return n;
        }
        if x.abs() >= 9_007_199_254_740_992.0 {
            self.err(
                Diagnostic::new(
                    Code::OutOfRange,
                    v.span,
                    format!("{what} is too large to be computed exactly ({x}); write the whole number out"),
                    "not exact",
                )
                .with_help("integers above 2^53 must be written as plain digits"),
            );
            return None;
        }
        if x.fract() != 0.0 {
            self.err(Diagnostic::new(
                Code::WrongKind,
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
            self.err(Diagnostic::new(Code::OutOfRange, v.span, msg, "out of range"));
            return None;
        }
        Some(x as u64)
    }

    fn read_point<const N: usize>(&mut self, v: &V, what: &str) -> Option<[f64; N]> {
        let Val::Tuple(items) = &v.val else {
            let shape = if N == 2 { "(x, y)" } else { "(x, y, z)" };
            self.err(Diagnostic::new(
                Code::WrongKind,
                v.span,
                format!("expected a point {shape} for {what}, found {}", v.describe()),
                format!("expected {shape}"),
            ));
            return None;
        };
        if items.len() != N {
            self.err(Diagnostic::new(
                Code::WrongKind,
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

    fn read_symbol(&mut self, v: &V, allowed: &[&str], what: &str) -> Option<String> {
        let word = match &v.val {
            Val::Path(p) if p.len() == 1 => p[0].name.clone(),
            Val::Str(s) => s.clone(),
            _ => {
                self.err(Diagnostic::new(
                    Code::WrongKind,
                    v.span,
                    format!("expected one of {} for {what}, found {}", allowed.join(", "), v.describe()),
                    "expected a name",
                ));
                return None;
            }
        };
        if allowed.contains(&word.as_str()) {
            return Some(word);
        }
        let d = Diagnostic::new(
            Code::WrongKind,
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

    fn corridor(&mut self, f: &mut Fields, seed: u64) -> Option<Corridor> {
        let path = f.path.clone();
        let area = match f.get("area") {
            None => {
                self.missing(f, "area", "2.5 km x 2.5 km");
                None
            }
            Some(s) => {
                let w = self
                    .value(&s, &path, &["x"], None)
                    .and_then(|v| self.read_q(&v, Dim::LENGTH, Bound::Positive, "the area width"));
                let h = match self.modifier(&s, "x", &path) {
                    Some(v) => self.read_q(&v, Dim::LENGTH, Bound::Positive, "the area height"),
                    None => {
                        if s.modifier("x").is_none() {
                            self.err(
                                Diagnostic::new(
                                    Code::MissingField,
                                    s.span,
                                    "the area is `WIDTH x HEIGHT`",
                                    "height missing",
                                )
                                .with_help("write `area 2.5 km x 2.5 km`"),
                            );
                        }
                        None
                    }
                };
                Some([w?, h?])
            }
        };
        let towers = match f.get("towers") {
            None => {
                self.missing(f, "towers", "20 along [(0 m, 2400 m), (2500 m, 100 m)]");
                None
            }
            Some(s) => self.towers(&s, &path, seed),
        };
        let n_towers = towers.as_ref().map(|t| match t {
            Towers::Explicit { positions_m } => positions_m.len(),
            Towers::Along { count, .. } => *count as usize,
        });
        let lines = match f.get("lines") {
            None => Some(Lines::Chain),
            Some(s) => {
                let v = self.value(&s, &path, &[], None)?;
                match &v.val {
                    Val::Path(_) | Val::Str(_) => self
                        .read_symbol(&v, &["chain", "ring"], "line layout")
                        .map(|w| if w == "ring" { Lines::Ring } else { Lines::Chain }),
                    _ => self.pairs(&v, n_towers, "tower").map(|pairs| Lines::Explicit { pairs }),
                }
            }
        };
        self.finish(std::mem::replace(f, Fields::new("", f.span, vec![])));
        Some(Corridor { area_m: area?, towers: towers?, lines: lines? })
    }

    fn towers(&mut self, s: &Stmt, path: &str, seed: u64) -> Option<Towers> {
        let v = self.value(s, path, &["along", "jitter", "seed"], None)?;
        if let Val::List(items) = &v.val {
            for m in &s.modifiers {
                self.err(Diagnostic::new(
                    Code::UnknownField,
                    m.keyword.span,
                    format!("`{}` applies only to generated towers (`towers N along [...]`)", m.keyword.name),
                    "not with an explicit list",
                ));
            }
            let mut pts = Vec::new();
            for it in items {
                pts.push(self.read_point::<2>(it, "a tower")?);
            }
            if pts.is_empty() {
                self.err(Diagnostic::new(Code::OutOfRange, v.span, "there must be at least one tower", "empty list"));
                return None;
            }
            return Some(Towers::Explicit { positions_m: pts });
        }
        let count = self.read_count(&v, 1, crate::limits::MAX_TOWERS as u64, "the tower count");
        let Some(along) = self.modifier(s, "along", path) else {
            if s.modifier("along").is_none() {
                self.err(
                    Diagnostic::new(
                        Code::MissingField,
                        s.span,
                        "generated towers need a polyline: `along [(x, y), ...]`",
                        "`along` missing",
                    )
                    .with_help("or list the towers: `towers [(0 m, 0 m), (100 m, 0 m)]`"),
                );
            }
            return None;
        };
        let items = self.read_list(&along);
        let mut poly = Vec::new();
        for it in &items {
            poly.push(self.read_point::<2>(it, "a polyline vertex")?);
        }
        if poly.len() < 2 {
            self.err(Diagnostic::new(
                Code::OutOfRange,
                along.span,
                "a polyline needs at least two points",
                "too few points",
            ));
            return None;
        }
        let jitter = match self.modifier(s, "jitter", path) {
            Some(j) => self.read_q(&j, Dim::LENGTH, Bound::NonNegative, "the jitter")?,
            None => 0.0,
        };
        let tseed = match self.modifier(s, "seed", path) {
            Some(j) => self.read_count(&j, 0, u64::MAX, "the seed")?,
            None => derive_seed(seed, 1),
        };
        Some(Towers::Along { count: count? as u32, polyline_m: poly, jitter_m: jitter, seed: tseed })
    }

    /// A list of 1-based pairs `(a, b)`, checked against `n`, made 0-based.
    fn pairs(&mut self, v: &V, n: Option<usize>, what: &str) -> Option<Vec<[u32; 2]>> {
        let items = self.read_list(v);
        let mut out = Vec::new();
        let max = n.unwrap_or(100_000) as u64;
        for it in &items {
            let Val::Tuple(t) = &it.val else {
                self.err(Diagnostic::new(
                    Code::WrongKind,
                    it.span,
                    format!("expected a pair `(a, b)` of {what} numbers, found {}", it.describe()),
                    "expected (a, b)",
                ));
                return None;
            };
            if t.len() != 2 {
                self.err(Diagnostic::new(
                    Code::WrongKind,
                    it.span,
                    format!("a pair has two {what} numbers"),
                    "expected (a, b)",
                ));
                return None;
            }
            let a = self.read_count(&t[0], 1, max, &format!("a {what} number"))?;
            let b = self.read_count(&t[1], 1, max, &format!("a {what} number"))?;
            if a == b {
                self.err(Diagnostic::new(
                    Code::OutOfRange,
                    it.span,
                    format!("a pair joins two different {what}s"),
                    "same number twice",
                ));
                return None;
            }
            out.push([(a - 1) as u32, (b - 1) as u32]);
        }
        Some(out)
    }

    fn devices(&mut self, f: &mut Fields, seed: u64) -> Option<Devices> {
        let path = f.path.clone();
        let placement = match (f.has("count"), f.has("positions")) {
            (true, true) => {
                let s = f.get("positions")?;
                let _ = f.get("count");
                self.err(Diagnostic::new(
                    Code::DuplicateField,
                    s.head.span,
                    "give either `count` (generated devices) or `positions`, not both",
                    "both given",
                ));
                None
            }
            (false, false) => {
                self.missing(f, "count", "30 near lines within 100 m");
                None
            }
            (true, false) => {
                let s = f.get("count")?;
                let v = self.value(&s, &path, &["near", "within", "seed"], None);
                let count =
                    v.and_then(|v| self.read_count(&v, 0, crate::limits::MAX_DEVICES as u64, "the device count"));
                if let Some(nv) = self.modifier(&s, "near", &path) {
                    self.read_symbol(&nv, &["lines"], "placement rule");
                }
                let within = match self.modifier(&s, "within", &path) {
                    Some(w) => self.read_q(&w, Dim::LENGTH, Bound::NonNegative, "the lateral spread"),
                    None => Some(100.0),
                };
                let dseed = match self.modifier(&s, "seed", &path) {
                    Some(j) => self.read_count(&j, 0, u64::MAX, "the seed"),
                    None => Some(derive_seed(seed, 2)),
                };
                let height = match f.get("height") {
                    None => Some([0.0, 0.0]),
                    Some(h) => {
                        let lo = self
                            .value(&h, &path, &["to"], None)
                            .and_then(|v| self.read_q(&v, Dim::LENGTH, Bound::NonNegative, "the lowest device height"));
                        let hi = match self.modifier(&h, "to", &path) {
                            Some(v) => self.read_q(&v, Dim::LENGTH, Bound::NonNegative, "the highest device height"),
                            None => lo,
                        };
                        match (lo, hi) {
                            (Some(a), Some(b)) if b < a => {
                                self.err(Diagnostic::new(
                                    Code::OutOfRange,
                                    h.span,
                                    format!("the height range {a} m to {b} m is reversed"),
                                    "reversed range",
                                ));
                                None
                            }
                            (Some(a), Some(b)) => Some([a, b]),
                            _ => None,
                        }
                    }
                };
                Some(Placement::NearLines { count: count? as u32, within_m: within?, height_m: height?, seed: dseed? })
            }
            (false, true) => {
                let s = f.get("positions")?;
                let v = self.value(&s, &path, &[], None)?;
                let mut pts = Vec::new();
                for it in self.read_list(&v) {
                    pts.push(self.read_point::<3>(&it, "a device")?);
                }
                Some(Placement::Explicit { positions_m: pts })
            }
        };
        let power = self.qty(f, "power", Dim::POWER, Bound::Positive, None, None);
        let sinr = self.qty(f, "sinr", Dim::NONE, Bound::Positive, None, Some(Cmp::Ge));
        let noise = self.qty(f, "noise", Dim::POWER, Bound::Positive, None, None);
        if !f.has("count") {
            let _ = f.get("height");
        }
        self.finish(std::mem::replace(f, Fields::new("", f.span, vec![])));
        Some(Devices { placement: placement?, tx_power_w: power?, noise_w: noise?, sinr_threshold: sinr? })
    }

    fn channel(&mut self, f: &mut Fields) -> Option<Channel> {
        let path = f.path.clone();
        let mut env_name = None;
        let (mut a, mut b) = (None, None);
        let mut env_failed = false;
        if let Some(s) = f.get("environment") {
            if let Some((name, mut ef)) = self.definition(&s, &path, DefKind::Environment) {
                env_name = Some(name);
                a = self.qty(&mut ef, "los_a", Dim::NONE, Bound::Positive, None, None);
                b = self.qty(&mut ef, "los_b", Dim::NONE, Bound::Positive, None, None);
                self.finish(ef);
            } else {
                env_failed = true;
            }
        }
        if env_failed {
            // Already reported; do not add "missing los_a" on top.
            let _ = (
                f.get("los_a"),
                f.get("los_b"),
                f.get("los_probability"),
                f.get("nlos_attenuation"),
                f.get("reference_gain"),
            );
            return None;
        }
        let has_env = env_name.is_some();
        let oa = self.qty(f, "los_a", Dim::NONE, Bound::Positive, if has_env { a } else { None }, None);
        let ob = self.qty(f, "los_b", Dim::NONE, Bound::Positive, if has_env { b } else { None }, None);
        let los_probability = match f.get("los_probability") {
            None => None,
            Some(s) => {
                let v = self.value(&s, &path, &[], None);
                Some(v.and_then(|v| self.read_q(&v, Dim::NONE, Bound::Probability, "the LoS probability"))?)
            }
        };
        let kappa = self.qty(f, "nlos_attenuation", Dim::NONE, Bound::Probability, Some(0.2), None);
        let beta = self.qty(f, "reference_gain", Dim::NONE, Bound::Positive, Some(1e-6), None);
        self.finish(std::mem::replace(f, Fields::new("", f.span, vec![])));
        Some(Channel {
            environment: env_name,
            los_a: oa?,
            los_b: ob?,
            los_probability,
            nlos_attenuation: kappa?,
            reference_gain: beta?,
        })
    }

    /// Resolves `field module.name { overrides }` to the definition's fields.
    fn definition(&mut self, s: &Stmt, path: &str, kind: DefKind) -> Option<(String, Fields)> {
        self.check_mods(s, &[]);
        let Some(arg) = &s.arg else {
            self.err(Diagnostic::new(
                Code::WrongKind,
                s.head.span,
                format!("`{}` needs the name of a {}", s.head.name, kind.word()),
                "name missing",
            ));
            return None;
        };
        self.check_cmp(arg, &s.head.name, None);
        let v = self.eval_value(&arg.value)?;
        let Val::Path(p) = &v.val else {
            self.err(Diagnostic::new(
                Code::WrongKind,
                v.span,
                format!("expected the name of a {}, found {}", kind.word(), v.describe()),
                "expected a name",
            ));
            return None;
        };
        let def = self.find_def(p, kind, v.span)?;
        let mut items = def.stmt.block.as_ref().map(block_stmts).unwrap_or_default();
        if let Some(b) = &s.block {
            items = merge(items, block_stmts(b));
        }
        let fpath = format!("{path}.{}", s.head.name).trim_start_matches('.').to_string();
        Some((path_str(p), Fields::new(fpath, def.name.span, items)))
    }

    fn fleet(&mut self, f: &mut Fields) -> Option<Fleet> {
        let path = f.path.clone();
        let uavs = self.count(f, "uavs", None, 1, crate::limits::MAX_UAVS as u64);
        let model = match f.get("model") {
            None => {
                self.missing(f, "model", "zeng.rotary_wing");
                None
            }
            Some(s) => self.definition(&s, &path, DefKind::Uav).and_then(|(name, mut mf)| {
                let r = self.rotary_wing(&mut mf, name);
                self.finish(mf);
                r
            }),
        };
        let payload = self.qty(f, "payload", Dim::MASS, Bound::NonNegative, Some(0.0), None);
        let circuit = self.qty(f, "circuit_power", Dim::POWER, Bound::NonNegative, Some(0.0), None);
        let altitude = self.qty(f, "altitude", Dim::LENGTH, Bound::Positive, None, None);
        let speed = self.qty(f, "speed", Dim::SPEED, Bound::Positive, None, None);
        let (start, goal) = match f.get("from") {
            None => {
                self.missing(f, "from", "(0 m, 2500 m) to (2500 m, 0 m)");
                (None, None)
            }
            Some(s) => {
                self.from_span = Some(s.span);
                let a = self.value(&s, &path, &["to"], None).and_then(|v| self.read_point::<2>(&v, "the start"));
                let b = match self.modifier(&s, "to", &path) {
                    Some(v) => self.read_point::<2>(&v, "the goal"),
                    None => {
                        if s.modifier("to").is_none() {
                            self.err(Diagnostic::new(
                                Code::MissingField,
                                s.span,
                                "`from` needs a goal: `from (x, y) to (x, y)`",
                                "goal missing",
                            ));
                        }
                        None
                    }
                };
                (a, b)
            }
        };
        let sep = self.qty(f, "separation", Dim::LENGTH, Bound::NonNegative, None, Some(Cmp::Ge));
        let antennas = self.count(f, "antennas", None, 1, crate::limits::MAX_ANTENNAS as u64);
        let battery = self.qty(f, "battery", Dim::ENERGY, Bound::Positive, Some(300e3), None);
        let headings = self.count(f, "headings", Some(16), 2, 360);
        self.finish(std::mem::replace(f, Fields::new("", f.span, vec![])));
        Some(Fleet {
            uavs: uavs? as u32,
            model: model?,
            payload_kg: payload?,
            circuit_power_w: circuit?,
            altitude_m: altitude?,
            speed_m_s: speed?,
            start_m: start?,
            goal_m: goal?,
            safe_distance_m: sep?,
            antennas: antennas? as u32,
            battery_j: battery?,
            headings: headings? as u32,
        })
    }

    fn rotary_wing(&mut self, f: &mut Fields, name: String) -> Option<RotaryWing> {
        let weight = if f.has("mass") && !f.has("weight") {
            self.qty(f, "mass", Dim::MASS, Bound::Positive, None, None).map(|m| m * crate::ir::STANDARD_GRAVITY)
        } else {
            self.qty(f, "weight", Dim::FORCE, Bound::Positive, None, None)
        };
        let rho = self.qty(f, "air_density", Dim::DENSITY, Bound::Positive, None, None);
        let r = self.qty(f, "rotor_radius", Dim::LENGTH, Bound::Positive, None, None);
        let a = self.qty(f, "disc_area", Dim::AREA, Bound::Positive, None, None);
        let omega = self.qty(f, "blade_angular_velocity", Dim::ANGULAR_VELOCITY, Bound::Positive, None, None);
        let s = self.qty(f, "solidity", Dim::NONE, Bound::Probability, None, None);
        let sfp = self.qty(f, "fuselage_area", Dim::AREA, Bound::NonNegative, None, None);
        let k = self.qty(f, "induced_correction", Dim::NONE, Bound::NonNegative, None, None);
        let delta = self.qty(f, "profile_drag", Dim::NONE, Bound::NonNegative, None, None);
        Some(RotaryWing {
            name,
            weight_n: weight?,
            air_density_kg_m3: rho?,
            rotor_radius_m: r?,
            disc_area_m2: a?,
            blade_angular_velocity_rad_s: omega?,
            solidity: s?,
            fuselage_area_m2: sfp?,
            induced_correction: k?,
            profile_drag: delta?,
        })
    }

    fn isac(&mut self, f: &mut Fields, uavs: Option<u32>, seed: u64) -> Option<Isac> {
        let path = f.path.clone();
        let links = match f.get("links") {
            None => Some(Links::Chain),
            Some(s) => {
                let v = self.value(&s, &path, &[], None)?;
                match &v.val {
                    Val::Path(_) | Val::Str(_) => {
                        self.read_symbol(&v, &["chain"], "link topology").map(|_| Links::Chain)
                    }
                    _ => self.pairs(&v, uavs.map(|u| u as usize), "UAV").map(|edges| Links::Explicit { edges }),
                }
            }
        };
        let sinr = self.qty(f, "sinr", Dim::NONE, Bound::Positive, None, Some(Cmp::Ge));
        let noise = self.qty(f, "noise", Dim::POWER, Bound::Positive, None, None);
        let power = self.qty(f, "power", Dim::POWER, Bound::Positive, None, Some(Cmp::Le));
        let (angles, gain) = match f.get("sense") {
            None => {
                self.missing(f, "sense", "[-10 deg, 0 deg, 10 deg] gain >= -4 dBW");
                (None, None)
            }
            Some(s) => {
                let v = self.value(&s, &path, &["gain"], None);
                let angles = v.and_then(|v| {
                    let mut out = Vec::new();
                    let mut ok = true;
                    let list = self.read_list(&v);
                    let max = crate::limits::MAX_SENSE_DIRECTIONS;
                    if list.len() > max {
                        self.err(
                            Diagnostic::new(
                                Code::OutOfRange,
                                v.span,
                                format!("{} sensing directions; the lower layer takes at most {max}", list.len()),
                                "too many directions",
                            )
                            .with_help("merge nearby directions, or sense fewer of them"),
                        );
                        ok = false;
                    }
                    for a in list {
                        match self.read_q(&a, Dim::ANGLE, Bound::Any, "a sensing direction") {
                            Some(x) if x.abs() <= std::f64::consts::FRAC_PI_2 + 1e-12 => out.push(x),
                            Some(_) => {
                                self.err(Diagnostic::new(
                                    Code::OutOfRange,
                                    a.span,
                                    "a sensing direction must lie in [-90 deg, 90 deg]",
                                    "out of range",
                                ));
                                ok = false;
                            }
                            None => ok = false,
                        }
                    }
                    ok.then_some(out)
                });
                let gain = match self.modifier(&s, "gain", &path) {
                    Some(g) => self.read_q(&g, Dim::POWER, Bound::Positive, "the beampattern gain threshold"),
                    None => {
                        if s.modifier("gain").is_none() {
                            self.err(
                                Diagnostic::new(
                                    Code::MissingField,
                                    s.span,
                                    "`sense` needs a gain threshold",
                                    "`gain` missing",
                                )
                                .with_help("write `sense [-10 deg, 0 deg, 10 deg] gain >= -4 dBW`"),
                            );
                        }
                        None
                    }
                };
                (angles, gain)
            }
        };
        let rician = self.qty(f, "rician", Dim::NONE, Bound::NonNegative, Some(10.0), None);
        let receiver = self.sym(f, "receiver", &["uniform"], "uniform").map(|_| Receiver::Uniform);
        let beta = self.qty(f, "reference_gain", Dim::NONE, Bound::Positive, Some(1e-6), None);
        let iseed = self.count(f, "seed", Some(derive_seed(seed, 3)), 0, u64::MAX);
        self.finish(std::mem::replace(f, Fields::new("", f.span, vec![])));
        let links = links?;
        let n = uavs.unwrap_or(1);
        let edges = match &links {
            Links::Chain => (1..n).map(|m| [m - 1, m]).collect(),
            Links::Explicit { edges } => edges.clone(),
        };
        Some(Isac {
            links,
            edges,
            sinr_threshold: sinr?,
            noise_w: noise?,
            max_power_w: power?,
            sense_angles_rad: angles?,
            beampattern_threshold_w: gain?,
            rician_k: rician?,
            receiver: receiver?,
            reference_gain: beta?,
            seed: iseed?,
        })
    }

    fn objective(&mut self, top: &mut Fields) -> Option<Objective> {
        let budget = match top.get("objective") {
            None => {
                self.missing(top, "objective", "minimize energy within 300 s");
                None
            }
            Some(s) => {
                self.check_mods(&s, &["minimize", "within"]);
                if let Some(a) = &s.arg {
                    self.err(Diagnostic::new(
                        Code::WrongKind,
                        a.span,
                        "write `objective minimize energy within 300 s`",
                        "unexpected value",
                    ));
                }
                if let Some(v) = self.modifier(&s, "minimize", "") {
                    self.read_symbol(&v, &["energy"], "objective");
                } else if s.modifier("minimize").is_none() {
                    self.err(Diagnostic::new(
                        Code::MissingField,
                        s.span,
                        "the objective needs `minimize energy`",
                        "what to minimize?",
                    ));
                }
                match self.modifier(&s, "within", "") {
                    Some(v) => {
                        self.budget_span = Some(v.span);
                        self.read_q(&v, Dim::TIME, Bound::Positive, "the mission budget")
                    }
                    None => {
                        if s.modifier("within").is_none() {
                            self.err(Diagnostic::new(
                                Code::MissingField,
                                s.span,
                                "the objective needs a mission-time budget: `within 300 s`",
                                "budget missing",
                            ));
                        }
                        None
                    }
                }
            }
        };
        let (horizon, slot) = match top.get("horizon") {
            None => {
                self.missing(top, "horizon", "500 s slot 1 s");
                (None, None)
            }
            Some(s) => {
                let h = self
                    .value(&s, "", &["slot"], None)
                    .and_then(|v| self.read_q(&v, Dim::TIME, Bound::Positive, "the horizon"));
                let slot = match self.modifier(&s, "slot", "") {
                    Some(v) => self.read_q(&v, Dim::TIME, Bound::Positive, "the slot length"),
                    None => Some(1.0),
                };
                if let (Some(hh), Some(ss)) = (h, slot) {
                    let n = hh / ss;
                    if (n - n.round()).abs() > 1e-9 * n.max(1.0) || n.round() < 1.0 || n > 1e6 {
                        self.err(Diagnostic::new(
                            Code::OutOfRange,
                            s.span,
                            format!("the horizon ({hh} s) must be a whole number (1 to 1000000) of slots ({ss} s)"),
                            format!("{n} slots"),
                        ));
                        return None;
                    }
                }
                (h, slot)
            }
        };
        let (horizon, slot) = (horizon?, slot?);
        Some(Objective {
            minimize: "energy".into(),
            horizon_s: horizon,
            slot_s: slot,
            slots: (horizon / slot).round() as u32,
            mission_budget_s: budget?,
        })
    }

    fn solver(&mut self, top: &mut Fields) -> Option<Solver> {
        let mut f = match top.get("solver") {
            None => Fields::new("solver", top.span, vec![]),
            Some(s) => self.section_of(&s, "solver".into())?,
        };
        let names: Vec<&str> = methods::method_names().collect();
        let method = match f.get("method") {
            None => Some("greedy-offline".to_string()),
            Some(s) => self.value(&s, "solver", &[], None).and_then(|v| self.method_name(&v)),
        };
        let compare = match f.get("compare") {
            None => method.clone().map(|m| vec![m]),
            Some(s) => self.value(&s, "solver", &[], None).and_then(|v| {
                let mut out: Vec<String> = Vec::new();
                let mut ok = true;
                for it in self.read_list(&v) {
                    match self.method_name(&it) {
                        Some(m) if out.contains(&m) => {
                            self.err(Diagnostic::new(
                                Code::DuplicateField,
                                it.span,
                                format!("`{m}` is listed twice"),
                                "again here",
                            ));
                            ok = false;
                        }
                        Some(m) => out.push(m),
                        None => ok = false,
                    }
                }
                ok.then_some(out)
            }),
        };
        let lower = match f.get("lower") {
            None => Some(LowerLayer {
                form: LowerForm::Reduced,
                tolerance: crate::isac::reduced::DEFAULT_TOLERANCE,
                max_iterations: crate::isac::reduced::DEFAULT_MAX_ITERATIONS,
            }),
            Some(s) => self.section_of(&s, "solver.lower".into()).and_then(|mut lf| {
                let form = self.sym(&mut lf, "form", methods::LOWER_FORMS, "reduced");
                if !cfg!(feature = "sdp") && form.as_deref().is_some_and(|f| f != "reduced") {
                    self.err(
                        Diagnostic::new(
                            Code::UnknownMethod,
                            lf.span,
                            "the `span` and `full` forms need the `sdp` feature, which this build lacks",
                            "not in this build",
                        )
                        .with_help("rebuild with default features (Clarabel and OpenBLAS), or use `form reduced`"),
                    );
                }
                let tol = self.qty(
                    &mut lf,
                    "tolerance",
                    Dim::NONE,
                    Bound::Positive,
                    Some(crate::isac::reduced::DEFAULT_TOLERANCE),
                    None,
                );
                let it = self.count(
                    &mut lf,
                    "max_iterations",
                    Some(crate::isac::reduced::DEFAULT_MAX_ITERATIONS as u64),
                    1,
                    100_000,
                );
                self.finish(lf);
                let form = form.and_then(|f| LowerForm::from_name(&f));
                Some(LowerLayer { form: form?, tolerance: tol?, max_iterations: it? as u32 })
            }),
        };
        // Option blocks, one per method.
        let mut wanted: Vec<String> = compare.clone().unwrap_or_default();
        if let Some(m) = &method {
            if !wanted.contains(m) {
                wanted.insert(0, m.clone());
            }
        }
        let mut options = BTreeMap::new();
        let mut ok = true;
        let heads: Vec<String> = f.stmts.iter().map(|s| s.head.name.clone()).collect();
        for h in heads {
            let Some(spec) = methods::method(&h) else {
                continue;
            };
            let s = f.get(names.iter().copied().find(|n| *n == h).unwrap_or(spec.name))?;
            if !wanted.contains(&spec.name.to_string()) {
                wanted.push(spec.name.to_string());
            }
            match self.method_options(spec, Some(&s)) {
                Some(o) => {
                    if options.insert(spec.name.to_string(), o).is_some() {
                        self.err(Diagnostic::new(
                            Code::DuplicateField,
                            s.head.span,
                            format!("options for `{}` are given twice", spec.name),
                            "again here",
                        ));
                        ok = false;
                    }
                }
                None => ok = false,
            }
        }
        for m in &wanted {
            if !options.contains_key(m) {
                if let Some(spec) = methods::method(m) {
                    if let Some(o) = self.method_options(spec, None) {
                        options.insert(m.clone(), o);
                    }
                }
            }
        }
        // Unknown heads get method names as suggestions too.
        for (s, used) in f.stmts.iter().zip(f.used.iter_mut()) {
            if !*used {
                *used = true;
                let d = Diagnostic::new(
                    Code::UnknownField,
                    s.head.span,
                    format!("unknown field `{}` in `solver`", s.head.name),
                    "unknown field",
                );
                let cands = ["method", "compare", "lower"].into_iter().chain(names.iter().copied());
                let d = match did_you_mean(&s.head.name, cands) {
                    Some(k) => d.with_help(format!("did you mean `{k}`?")),
                    None => d.with_help(format!(
                        "`solver` has: method, compare, lower, and an options block per method ({})",
                        names.join(", ")
                    )),
                };
                self.err(d);
            }
        }
        if !ok {
            return None;
        }
        Some(Solver { method: method?, compare: compare?, options, lower: lower? })
    }

    fn method_name(&mut self, v: &V) -> Option<String> {
        let word = match &v.val {
            Val::Path(p) if p.len() == 1 => p[0].name.clone(),
            Val::Str(s) => s.clone(),
            _ => {
                self.err(Diagnostic::new(
                    Code::WrongKind,
                    v.span,
                    format!("expected a method name, found {}", v.describe()),
                    "expected a name",
                ));
                return None;
            }
        };
        match methods::method(&word) {
            Some(m) => {
                if let Some(why) = m.unavailable_reason() {
                    self.err(Diagnostic::new(
                        Code::MethodNotBuilt,
                        v.span,
                        format!("`{}` cannot run in this build: {why}", m.name),
                        "not in this build",
                    ));
                }
                Some(m.name.to_string())
            }
            None => {
                let d =
                    Diagnostic::new(Code::UnknownMethod, v.span, format!("unknown method `{word}`"), "not a method");
                let d = match did_you_mean(&word, methods::method_names()) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None => d.with_help(format!("methods: {}", methods::method_names().collect::<Vec<_>>().join(", "))),
                };
                self.err(d);
                None
            }
        }
    }

    fn method_options(
        &mut self,
        spec: &methods::MethodSpec,
        s: Option<&Stmt>,
    ) -> Option<BTreeMap<String, OptionValue>> {
        let mut f = match s {
            None => Fields::new(format!("solver.{}", spec.name), Span::new(crate::source::FileId(0), 0, 0), vec![]),
            Some(s) => self.section_of(s, format!("solver.{}", spec.name))?,
        };
        let mut out = BTreeMap::new();
        let mut ok = true;
        for o in spec.options {
            let v = match f.get(o.name) {
                None => Some(match o.default {
                    OptDefault::Int(i) => OptionValue::Int(i),
                    OptDefault::Float(x) => OptionValue::Float(x),
                    OptDefault::Symbol(t) => OptionValue::Text(t.to_string()),
                }),
                Some(st) => self.value(&st, &f.path.clone(), &[], None).and_then(|v| self.option_value(o, &v)),
            };
            match v {
                Some(v) => {
                    out.insert(o.name.to_string(), v);
                }
                None => ok = false,
            }
        }
        for (st, used) in f.stmts.iter().zip(&f.used) {
            if !*used {
                let names: Vec<&str> = spec.options.iter().map(|o| o.name).collect();
                let d = Diagnostic::new(
                    Code::UnknownOption,
                    st.head.span,
                    format!("`{}` has no option `{}`", spec.name, st.head.name),
                    "unknown option",
                );
                let d = match did_you_mean(&st.head.name, names.iter().copied()) {
                    Some(k) => d.with_help(format!("did you mean `{k}`?")),
                    None if names.is_empty() => d.with_help(format!("`{}` has no options", spec.name)),
                    None => d.with_help(format!("`{}` options: {}", spec.name, names.join(", "))),
                };
                self.err(d);
                ok = false;
            }
        }
        ok.then_some(out)
    }

    fn option_value(&mut self, o: &methods::OptSpec, v: &V) -> Option<OptionValue> {
        let what = format!("the option `{}`", o.name);
        match o.kind {
            OptKind::Int { min, max } => {
                let x = self.read_q(v, Dim::NONE, Bound::Any, &what)?;
                if x.fract() != 0.0 || x < min as f64 || x > max as f64 {
                    self.err(Diagnostic::new(
                        Code::OutOfRange,
                        v.span,
                        format!("{what} must be a whole number from {min} to {max}, but it is {x}"),
                        "out of range",
                    ));
                    return None;
                }
                Some(OptionValue::Int(x as i64))
            }
            OptKind::Float { min, max } => self.bounded(v, Dim::NONE, min, max, &what).map(OptionValue::Float),
            OptKind::Quantity { dim, min, max } => self.bounded(v, dim, min, max, &what).map(OptionValue::Float),
            OptKind::Symbol(allowed) => self.read_symbol(v, allowed, &what).map(OptionValue::Text),
        }
    }

    fn bounded(&mut self, v: &V, dim: Dim, min: f64, max: f64, what: &str) -> Option<f64> {
        let x = self.read_q(v, dim, Bound::Any, what)?;
        if x < min || x > max {
            self.err(Diagnostic::new(
                Code::OutOfRange,
                v.span,
                format!("{what} must lie in [{}, {}], but it is {}", show(min, dim), show(max, dim), show(x, dim)),
                "out of range",
            ));
            return None;
        }
        Some(x)
    }
}
