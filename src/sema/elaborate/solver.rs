//! The `objective`, `horizon` and `solver` sections: methods, their
//! options from the registry, and the lower layer.

use super::*;
use crate::sema::fields;

impl Cx<'_> {
    pub(super) fn objective(&mut self, top: &mut Fields) -> Option<Objective> {
        let (budget, target) = match top.get("objective") {
            None => {
                self.missing(top, "objective", "minimize energy");
                (None, None)
            }
            Some(s) => {
                self.check_mods(&s, &["minimize", "within", "target"]);
                if let Some(a) = &s.arg {
                    self.err(Diagnostic::wrong_kind(
                        a.span,
                        "write `objective minimize energy` (optionally `within T`, a hard budget, and `target T`, a reported target)",
                        "unexpected value",
                    ));
                }
                if let Some(v) = self.modifier(&s, "minimize", "") {
                    self.read_symbol(&v, &["energy"], "objective");
                } else if s.modifier("minimize").is_none() {
                    self.err(Diagnostic::missing_field(
                        s.span,
                        "the objective needs `minimize energy`",
                        "what to minimize?",
                    ));
                }
                // `within T`: a hard mission budget (P1 has none: without it
                // the horizon is the only time constraint).
                let budget = match self.modifier(&s, "within", "") {
                    Some(v) => {
                        self.budget_span = Some(v.span);
                        self.read_q(&v, Dim::TIME, Bound::Positive, "the mission budget").map(Some)
                    }
                    None => Some(None),
                };
                // `target T`: a mission time to report as met or missed
                // (the paper's 5-minute DLR timescale), never enforced.
                let target = match self.modifier(&s, "target", "") {
                    Some(v) => self.read_q(&v, Dim::TIME, Bound::Positive, "the mission-time target").map(Some),
                    None => Some(None),
                };
                (budget, target)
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
                        self.err(Diagnostic::out_of_range(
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
        let (horizon, slot, budget, target) = (horizon?, slot?, budget?, target?);
        Some(Objective {
            minimize: "energy".into(),
            horizon_s: horizon,
            slot_s: slot,
            slots: (horizon / slot).round() as u32,
            mission_budget_s: budget.unwrap_or(horizon),
            target_s: target,
        })
    }

    pub(super) fn solver(&mut self, top: &mut Fields) -> Option<Solver> {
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
                            self.err(Diagnostic::duplicate_field(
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
                let tol = self.field(&mut lf, &fields::LOWER_TOLERANCE);
                let it = self.count_field(&mut lf, &fields::LOWER_MAX_ITERATIONS);
                self.finish(lf);
                let form = form.and_then(|f| LowerForm::from_name(&f));
                Some(LowerLayer { form: form?, tolerance: tol?, max_iterations: it? as u32 })
            }),
        };
        // Option blocks, one per method.
        let mut wanted: Vec<String> = compare.clone().unwrap_or_default();
        if let Some(m) = &method
            && !wanted.contains(m)
        {
            wanted.insert(0, m.clone());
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
                        self.err(Diagnostic::duplicate_field(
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
            if !options.contains_key(m)
                && let Some(spec) = methods::method(m)
                && let Some(o) = self.method_options(spec, None)
            {
                options.insert(m.clone(), o);
            }
        }
        // Unknown heads get method names as suggestions too.
        for (s, used) in f.stmts.iter().zip(f.used.iter_mut()) {
            if !*used {
                *used = true;
                let d = Diagnostic::unknown_field(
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

    pub(super) fn method_name(&mut self, v: &V) -> Option<String> {
        let word = self.read_word(v, "a method name")?;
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

    pub(super) fn method_options(
        &mut self,
        spec: &'static methods::MethodSpec,
        s: Option<&Stmt>,
    ) -> Option<BTreeMap<String, OptionValue>> {
        let mut f = match s {
            None => Fields::new(format!("solver.{}", spec.name), Span::new(crate::source::FileId(0), 0, 0), vec![]),
            Some(s) => self.section_of(s, format!("solver.{}", spec.name))?,
        };
        let mut out = BTreeMap::new();
        let mut ok = true;
        let mut given = Vec::new();
        for o in spec.options {
            let v = match f.get(o.name) {
                None => Some(match o.default {
                    OptDefault::Int(i) => OptionValue::Int(i),
                    OptDefault::Float(x) => OptionValue::Float(x),
                    OptDefault::Symbol(t) => OptionValue::Text(t.to_string()),
                }),
                Some(st) => {
                    given.push((o.name, st.head.span));
                    self.value(&st, &f.path.clone(), &[], None).and_then(|v| self.option_value(o, &v))
                }
            };
            match v {
                Some(v) => {
                    out.insert(o.name.to_string(), v);
                }
                None => ok = false,
            }
        }
        // An option set where the method's other options leave it unread
        // (`discount` under `advantage rank`): an error, naming what
        // would make it read.
        for (name, span) in given {
            if let Some(v) = out.get(name)
                && let Some(why) = spec.inactive(name, v, Some(&out))
            {
                let needs: Vec<String> = why.needs.iter().map(|(n, _)| n.clone()).collect();
                let now: Vec<String> = why.needs.iter().map(|(_, h)| h.clone()).collect();
                self.err(
                    Diagnostic::new(
                        Code::InactiveOption,
                        span,
                        format!(
                            "`{}` does not read {} with {}: it is read only with {}",
                            spec.name,
                            why.what,
                            now.join(" and "),
                            needs.join(" and ")
                        ),
                        "not read",
                    )
                    .with_help(format!("remove it, or set {}", needs.join(" and "))),
                );
                ok = false;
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

    pub(super) fn option_value(&mut self, o: &methods::OptSpec, v: &V) -> Option<OptionValue> {
        let what = format!("the option `{}`", o.name);
        match o.kind {
            OptKind::Int { min, max } => {
                let x = self.read_q(v, Dim::NONE, Bound::Any, &what)?;
                if x.fract() != 0.0 || x < min as f64 || x > max as f64 {
                    self.err(Diagnostic::out_of_range(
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
            OptKind::Text => match &v.val {
                Val::Str(t) => Some(OptionValue::Text(t.clone())),
                _ => {
                    self.err(Diagnostic::wrong_kind(
                        v.span,
                        format!("{what} is a string in quotes, found {}", v.describe()),
                        "expected a string",
                    ));
                    None
                }
            },
        }
    }

    pub(super) fn bounded(&mut self, v: &V, dim: Dim, min: f64, max: f64, what: &str) -> Option<f64> {
        let x = self.read_q(v, dim, Bound::Any, what)?;
        if x < min || x > max {
            self.err(Diagnostic::out_of_range(
                v.span,
                format!("{what} must lie in [{}, {}], but it is {}", show(min, dim), show(max, dim), show(x, dim)),
                "out of range",
            ));
            return None;
        }
        Some(x)
    }
}
