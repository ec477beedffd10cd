//! Evaluating expressions to values: units to SI, arithmetic with
//! dimension checks, `let` constants, and sweeps.

use super::Cx;
use super::units::{self, Dim, Scale, Unit, UnitErrorKind};
use crate::diag::{Code, Diagnostic, Span};
use crate::syntax::ast::*;

/// A quantity in SI, with the number and unit as written when it came
/// straight from a literal (used to show values and to step dB ranges).
#[derive(Clone, Debug)]
pub struct Q {
    pub si: f64,
    pub dim: Dim,
    pub written: Option<(f64, Unit)>,
}

impl Q {
    pub fn display(&self) -> String {
        match &self.written {
            Some((x, u)) if u.text.is_empty() => fmt_num(*x),
            Some((x, u)) => format!("{} {}", fmt_num(*x), u.text),
            None if self.dim == Dim::NONE => fmt_num(self.si),
            None => format!("{} {}", fmt_num(self.si), self.dim.si_unit()),
        }
    }
    fn is_log(&self) -> bool {
        self.written.as_ref().is_some_and(|(_, u)| u.is_log())
    }
}

/// Shortest round-trip form of a number (`3`, `0.1`, `2.5e-13`).
pub fn fmt_num(x: f64) -> String {
    format!("{x}")
}

#[derive(Clone, Debug)]
pub enum Val {
    Num(Q),
    Str(String),
    /// A name that is not a constant: a symbol (`chain`) or a reference to
    /// a definition (`zeng.rotary_wing`).
    Path(Vec<Ident>),
    Tuple(Vec<V>),
    List(Vec<V>),
}

#[derive(Clone, Debug)]
pub struct V {
    pub val: Val,
    pub span: Span,
}

impl V {
    /// `a length (m)`, `a list`, ... for messages.
    pub fn describe(&self) -> String {
        match &self.val {
            Val::Num(q) => match &q.written {
                Some((_, u)) if !u.text.is_empty() => format!("{} ({})", q.dim.name(), u.text),
                _ => q.dim.name(),
            },
            Val::Str(_) => "a string".into(),
            Val::Path(p) => format!("the name `{}`", path_str(p)),
            Val::Tuple(t) => format!("a tuple of {}", t.len()),
            Val::List(_) => "a list".into(),
        }
    }
}

pub fn path_str(p: &[Ident]) -> String {
    p.iter().map(|i| i.name.as_str()).collect::<Vec<_>>().join(".")
}

/// A sweep found while elaborating.
#[derive(Clone, Debug)]
pub struct SweepInfo {
    pub key: Span,
    pub field: String,
    pub values: Vec<V>,
}

/// Deepest chain of constants defined through constants.
pub const MAX_LET_DEPTH: usize = 128;

/// Most values one sweep (or one scenario) may expand to.
pub const MAX_INSTANCES: usize = 10_000;

impl Cx<'_> {
    pub fn eval_value(&mut self, v: &Value) -> Option<V> {
        match v {
            Value::Expr(e) => self.eval_expr(e),
            Value::Sweep(s) => self.eval_sweep(s),
        }
    }

    fn eval_sweep(&mut self, s: &Sweep) -> Option<V> {
        if let Some(pick) = &self.pick {
            let idx = pick.get(&s.span).copied();
            let known = self.sweeps.iter().find(|k| k.key == s.span).cloned();
            return match (idx, known) {
                (Some(i), Some(k)) => k.values.get(i).cloned(),
                (_, Some(k)) => k.values.first().cloned(),
                _ => {
                    self.err(Diagnostic::bad_sweep(
                        s.span,
                        "this sweep is reached only for some values of another sweep",
                        "sweep here",
                    ));
                    None
                }
            };
        }
        if let Some(k) = self.sweeps.iter().find(|k| k.key == s.span) {
            return k.values.first().cloned();
        }
        let values = self.expand_sweep(s)?;
        let first = values.first().cloned();
        self.sweeps.push(SweepInfo { key: s.span, field: self.field.clone(), values });
        first
    }

    fn expand_sweep(&mut self, s: &Sweep) -> Option<Vec<V>> {
        let values = match &s.kind {
            SweepKind::List(items) => {
                let mut out = Vec::new();
                for e in items.iter() {
                    out.push(self.eval_expr(e)?);
                }
                out
            }
            SweepKind::Range { from, to, step } => {
                let a = self.eval_expr(from)?;
                let b = self.eval_expr(to)?;
                let st = match step {
                    Some(e) => Some(self.eval_expr(e)?),
                    None => None,
                };
                self.expand_range(s.span, a, b, st)?
            }
        };
        if values.is_empty() {
            self.err(Diagnostic::bad_sweep(s.span, "this sweep has no values", "empty sweep"));
            return None;
        }
        if values.len() > MAX_INSTANCES {
            self.err(Diagnostic::bad_sweep(
                s.span,
                format!("this sweep has {} values; at most {MAX_INSTANCES} are allowed", values.len()),
                "too many values",
            ));
            return None;
        }
        Some(values)
    }

    fn expand_range(&mut self, span: Span, a: V, b: V, step: Option<V>) -> Option<Vec<V>> {
        let num = |cx: &mut Self, v: &V| -> Option<Q> {
            match &v.val {
                Val::Num(q) => Some(q.clone()),
                _ => {
                    cx.err(Diagnostic::wrong_kind(
                        v.span,
                        format!("a range needs numbers, found {}", v.describe()),
                        "not a number",
                    ));
                    None
                }
            }
        };
        let (qa, qb) = (num(self, &a)?, num(self, &b)?);
        let qs = match &step {
            Some(s) => Some(num(self, s)?),
            None => None,
        };
        if qa.dim != qb.dim {
            self.err(
                Diagnostic::wrong_dimension(
                    b.span,
                    format!("the range goes from {} to {}", qa.dim.name(), qb.dim.name()),
                    format!("this is {}", qb.dim.name()),
                )
                .with_label(a.span, format!("this is {}", qa.dim.name())),
            );
            return None;
        }
        // Logarithmic ranges step in the written unit (0 dB..14 dB step 2 dB).
        let log_unit = match (&qa.written, &qb.written) {
            (Some((_, ua)), Some((_, ub))) if ua.is_log() && ua.text == ub.text => Some(ua.clone()),
            _ => None,
        };
        let (start, end, step_v, unit) = if let Some(u) = log_unit {
            let sw = match &qs {
                None => 1.0,
                Some(q) => match &q.written {
                    Some((x, su)) if su.text == u.text => *x,
                    _ => {
                        let sp = step.as_ref().map_or(span, |s| s.span);
                        self.err(Diagnostic::wrong_dimension(
                            sp,
                            format!("the range is in {}, so its step must be too", u.text),
                            format!("write the step in {}", u.text),
                        ));
                        return None;
                    }
                },
            };
            (qa.written.as_ref()?.0, qb.written.as_ref()?.0, sw, Some(u))
        } else {
            if qa.is_log() || qb.is_log() {
                self.err(Diagnostic::wrong_dimension(
                    span,
                    "both ends of a range in decibels must use the same unit",
                    "mixed units",
                ));
                return None;
            }
            let unit = qa.written.as_ref().map(|(_, u)| u.clone()).filter(|u| !u.text.is_empty());
            let step_si = match &qs {
                None => unit.as_ref().map_or(1.0, |u| u.to_si(1.0)),
                Some(q) => {
                    if q.dim != qa.dim {
                        self.err(Diagnostic::wrong_dimension(
                            step.as_ref().map_or(span, |s| s.span),
                            format!("the step must be {}, like the range", qa.dim.name()),
                            format!("this is {}", q.dim.name()),
                        ));
                        return None;
                    }
                    q.si
                }
            };
            match unit {
                Some(u) => (u.from_si(qa.si), u.from_si(qb.si), u.from_si(step_si), Some(u)),
                None => (qa.si, qb.si, step_si, None),
            }
        };
        if !(step_v.is_finite() && step_v > 0.0) {
            let sp = step.as_ref().map_or(span, |s| s.span);
            self.err(Diagnostic::bad_sweep(sp, "the step of a range must be positive", "bad step"));
            return None;
        }
        let n = ((end - start) / step_v + 1e-9).floor();
        if n.is_nan() || n < 0.0 {
            self.err(Diagnostic::bad_sweep(span, "this range is empty: its end is below its start", "empty range"));
            return None;
        }
        if n >= MAX_INSTANCES as f64 {
            self.err(Diagnostic::bad_sweep(
                span,
                format!("this range has more than {MAX_INSTANCES} values"),
                "too many values",
            ));
            return None;
        }
        let mut out = Vec::new();
        for k in 0..=(n as usize) {
            // Round away the drift of repeated float steps.
            let x = round_sig(start + k as f64 * step_v);
            let (si, written) = match &unit {
                Some(u) => (u.to_si(x), Some((x, u.clone()))),
                None => (x, None),
            };
            out.push(V { val: Val::Num(Q { si, dim: qa.dim, written }), span });
        }
        Some(out)
    }

    pub fn eval_expr(&mut self, e: &Expr) -> Option<V> {
        let span = e.span;
        match &e.kind {
            ExprKind::Quantity { number, text, unit } => {
                if !number.is_finite() {
                    self.err(Diagnostic::bad_number(
                        span,
                        format!("the number `{}` is too large", short(text)),
                        "not a finite number",
                    ));
                    return None;
                }
                let Some(u) = unit else {
                    let unit = Unit { text: String::new(), scale: Scale::Linear(1.0), dim: Dim::NONE };
                    return Some(V {
                        val: Val::Num(Q { si: *number, dim: Dim::NONE, written: Some((*number, unit)) }),
                        span,
                    });
                };
                let unit = match units::parse_unit(&u.name) {
                    Ok(unit) => unit,
                    Err(err) => {
                        let s =
                            Span::new(u.span.file, u.span.start + err.start, u.span.start + err.end.max(err.start + 1));
                        let d = match err.reason {
                            UnitErrorKind::Unknown => {
                                let d = Diagnostic::new(
                                    Code::UnknownUnit,
                                    s,
                                    format!("unknown unit `{}`", err.atom),
                                    "not a unit dlrc knows",
                                );
                                match units::suggest(&err.atom) {
                                    Some(sug) => d.with_help(format!("did you mean `{sug}`?")),
                                    None => d.with_help("units: m km s ms min kg g N J kJ Wh W mW dBm dBW dB deg rad, and compounds like m/s, kg/m^3, rad/s"),
                                }
                            }
                            UnitErrorKind::LogInCompound => Diagnostic::new(
                                Code::UnknownUnit,
                                u.span,
                                "decibel units cannot be combined with other units",
                                "write the value in a linear unit",
                            ),
                            UnitErrorKind::BadPower => Diagnostic::new(
                                Code::UnknownUnit,
                                s,
                                format!("bad unit power in `{}`", err.atom),
                                "powers are small integers (`m^2`, `s^-1`)",
                            ),
                        };
                        self.err(d);
                        return None;
                    }
                };
                let si = unit.to_si(*number);
                if !si.is_finite() {
                    self.err(Diagnostic::bad_number(
                        span,
                        format!("`{} {}` is too large", short(text), unit.text),
                        "overflows in SI units",
                    ));
                    return None;
                }
                Some(V { val: Val::Num(Q { si, dim: unit.dim, written: Some((*number, unit)) }), span })
            }
            ExprKind::Str(s) => Some(V { val: Val::Str(s.clone()), span }),
            ExprKind::Path(p) => self.eval_path(p, span),
            ExprKind::Tuple(items) => {
                let mut out = Vec::new();
                for i in items.iter() {
                    out.push(self.eval_expr(i)?);
                }
                Some(V { val: Val::Tuple(out), span })
            }
            ExprKind::List(items) => {
                let mut out = Vec::new();
                let mut ok = true;
                for i in items.iter() {
                    match self.eval_expr(i) {
                        Some(v) => out.push(v),
                        None => ok = false,
                    }
                }
                ok.then_some(V { val: Val::List(out), span })
            }
            ExprKind::Paren(inner) => {
                let v = self.eval_expr(inner)?;
                Some(V { val: v.val, span })
            }
            ExprKind::Neg { count, expr } => {
                let v = self.eval_expr(expr)?;
                let Val::Num(mut q) = v.val else {
                    self.err(Diagnostic::bad_arithmetic(
                        span,
                        format!("cannot negate {}", v.describe()),
                        "not a number",
                    ));
                    return None;
                };
                if q.is_log() {
                    self.err(
                        Diagnostic::bad_arithmetic(
                            span,
                            "cannot negate a value in decibels",
                            "minus applied to a dB value",
                        )
                        .with_help("write the sign on the number, without a space: `-94 dBm`"),
                    );
                    return None;
                }
                if count % 2 == 1 {
                    q.si = -q.si;
                    q.written = q.written.map(|(x, u)| (-x, u));
                }
                Some(V { val: Val::Num(q), span })
            }
            ExprKind::Chain { first, rest } => {
                let mut acc = self.arith_operand(first)?;
                for (op, rhs) in rest.iter() {
                    let r = self.arith_operand(rhs)?;
                    acc = match op {
                        Op::Add | Op::Sub => {
                            if acc.dim != r.dim {
                                self.err(Diagnostic::bad_arithmetic(
                                    span,
                                    format!(
                                        "cannot {} {} and {}",
                                        if *op == Op::Add { "add" } else { "subtract" },
                                        acc.dim.name(),
                                        r.dim.name()
                                    ),
                                    "the dimensions differ",
                                ));
                                return None;
                            }
                            let si = if *op == Op::Add { acc.si + r.si } else { acc.si - r.si };
                            Q { si, dim: acc.dim, written: None }
                        }
                        Op::Mul => Q { si: acc.si * r.si, dim: acc.dim.times(r.dim), written: None },
                        Op::Div => {
                            if r.si == 0.0 {
                                self.err(Diagnostic::bad_number(rhs.span, "division by zero", "this is zero"));
                                return None;
                            }
                            Q { si: acc.si / r.si, dim: acc.dim.per(r.dim), written: None }
                        }
                    };
                    if !acc.si.is_finite() {
                        self.err(Diagnostic::bad_number(span, "this arithmetic overflows", "not finite"));
                        return None;
                    }
                }
                Some(V { val: Val::Num(acc), span })
            }
        }
    }

    fn arith_operand(&mut self, e: &Expr) -> Option<Q> {
        let v = self.eval_expr(e)?;
        match v.val {
            Val::Num(q) if q.is_log() => {
                self.err(
                    Diagnostic::bad_arithmetic(v.span, "arithmetic on decibel values is ambiguous", "a value in dB")
                        .with_help("write the result directly (`5 dB`), or use a linear unit (`W`, `mW`)"),
                );
                None
            }
            Val::Num(q) => Some(q),
            _ => {
                self.err(Diagnostic::bad_arithmetic(
                    v.span,
                    format!("arithmetic needs numbers, found {}", v.describe()),
                    "not a number",
                ));
                None
            }
        }
    }

    fn eval_path(&mut self, p: &[Ident], span: Span) -> Option<V> {
        let module = self.module_of(span.file);
        match p {
            [name] if self.modules[module].lets.contains_key(&name.name) => {
                return self.eval_let(module, &name.name, span);
            }
            [alias, name] => {
                if let Some(target) = self.import_target(module, &alias.name)
                    && self.modules[target].lets.contains_key(&name.name)
                {
                    return self.eval_let(target, &name.name, span);
                }
            }
            _ => {}
        }
        Some(V { val: Val::Path(p.to_vec()), span })
    }

    fn eval_let(&mut self, module: usize, name: &str, use_span: Span) -> Option<V> {
        let key = (module, name.to_string());
        if self.let_stack.contains(&key) {
            let chain: Vec<String> = self.let_stack.iter().map(|(_, n)| n.clone()).chain([name.to_string()]).collect();
            self.err(Diagnostic::unknown_name(
                use_span,
                format!("the constant `{name}` is defined in terms of itself"),
                format!("cycle: {}", chain.join(" -> ")),
            ));
            return None;
        }
        if self.let_stack.len() >= MAX_LET_DEPTH {
            self.err(Diagnostic::new(
                Code::TooDeep,
                use_span,
                format!("constants refer to constants more than {MAX_LET_DEPTH} deep"),
                "too deep",
            ));
            return None;
        }
        let value = self.modules[module].lets[name].value.clone();
        self.let_stack.push(key);
        let v = self.eval_value(&value);
        self.let_stack.pop();
        v
    }
}

fn short(text: &str) -> String {
    if text.chars().count() > 24 {
        format!("{}...", text.chars().take(24).collect::<String>())
    } else {
        text.to_string()
    }
}

/// Rounds to 12 significant digits (for range steps).
fn round_sig(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let mag = libm::log10(x.abs()).floor() as i32;
    let scale = libm::pow(10.0, (11 - mag) as f64);
    if !scale.is_finite() || scale == 0.0 {
        return x;
    }
    (x * scale).round() / scale
}
