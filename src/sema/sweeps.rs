//! Sweep expansion: one `ScenarioIr` per combination of the sweeps found
//! in a first pass (product or zip), and the warning for sweeps nobody
//! uses.

use super::*;

impl Compiler<'_> {
    /// Elaborates once to find the sweeps, then once per instance.
    pub(super) fn expand(&mut self, def: &Def, items: &[Stmt]) -> Vec<(ScenarioIr, FieldSpans)> {
        let sweep_mode = items.iter().find(|s| s.head.name == "sweeps").cloned();
        let (first, sweeps) = {
            let mut cx = self.cx(None, Vec::new());
            let ir = cx.elaborate(def, items).map(|ir| (ir, cx.take_spans(def)));
            let sweeps = std::mem::take(&mut cx.sweeps);
            let d = std::mem::take(&mut cx.diags);
            self.used.extend(std::mem::take(&mut cx.used));
            self.diags.extend(d);
            (ir, sweeps)
        };
        self.unused_sweeps(&sweeps);
        let Some(first) = first else { return vec![] };
        if self.diags.has_errors() {
            return vec![];
        }
        if sweeps.is_empty() {
            return vec![first];
        }
        let zip = match &sweep_mode {
            None => false,
            Some(s) => match s.arg.as_ref().map(|a| &a.value) {
                Some(Value::Expr(Expr { kind: ExprKind::Path(p), .. })) if p.len() == 1 && p[0].name == "product" => {
                    false
                }
                Some(Value::Expr(Expr { kind: ExprKind::Path(p), .. })) if p.len() == 1 && p[0].name == "zip" => true,
                _ => {
                    self.diags.push(Diagnostic::wrong_kind(
                        s.span,
                        "`sweeps` is `product` or `zip`",
                        "expected product or zip",
                    ));
                    return vec![];
                }
            },
        };
        let picks = match combinations(&sweeps, zip) {
            Ok(p) => p,
            Err(msg) => {
                self.diags.push(Diagnostic::bad_sweep(sweeps[0].key, msg, "sweep here"));
                return vec![];
            }
        };
        let mut out = Vec::new();
        for pick in picks {
            let map: HashMap<Span, usize> = sweeps.iter().zip(&pick).map(|(s, &i)| (s.key, i)).collect();
            let mut cx = self.cx(Some(map), sweeps.clone());
            let ir = cx.elaborate(def, items);
            let spans = cx.take_spans(def);
            let d = std::mem::take(&mut cx.diags);
            self.diags.extend(d);
            let Some(mut ir) = ir else { continue };
            let fields = sweep_labels(&sweeps);
            ir.sweep = sweeps
                .iter()
                .zip(&pick)
                .zip(&fields)
                .map(|((s, &i), f)| {
                    let v = &s.values[i];
                    let (value, display) = match &v.val {
                        Val::Num(q) => (q.si, q.display()),
                        _ => (f64::NAN, format!("{:?}", v.val)),
                    };
                    SweepPoint { parameter: f.clone(), value, display }
                })
                .collect();
            ir.instance = ir
                .sweep
                .iter()
                .map(|p| format!("{}={}", p.parameter, p.display.replace(' ', "")))
                .collect::<Vec<_>>()
                .join(",");
            out.push((ir, spans));
        }
        out
    }

    pub(super) fn unused_sweeps(&mut self, found: &[SweepInfo]) {
        for m in &self.modules {
            if m.stdlib {
                continue;
            }
            for l in m.lets.values() {
                if let Value::Sweep(s) = &l.value
                    && !found.iter().any(|f| f.key == s.span)
                {
                    self.diags.push(Diagnostic::new(
                        Code::UnusedSweep,
                        l.name.span,
                        format!("`{}` is a sweep, but nothing uses it", l.name.name),
                        "never used",
                    ));
                }
            }
        }
        for (i, m) in self.modules.iter().enumerate() {
            if m.stdlib {
                continue;
            }
            for (alias, e) in &m.imports {
                if !self.used.contains(&(i, alias.clone())) {
                    self.diags.push(Diagnostic::new(
                        Code::UnusedImport,
                        e.span,
                        format!("the import `{alias}` is never used"),
                        "unused import",
                    ));
                }
            }
        }
    }
}

/// Labels for the sweeps: the field where each stands (`fleet.uavs`).
pub(super) fn sweep_labels(sweeps: &[SweepInfo]) -> Vec<String> {
    sweeps.iter().map(|s| s.field.clone()).collect()
}

/// Every combination of sweep indices (product), or the i-th of each (zip).
pub(super) fn combinations(sweeps: &[SweepInfo], zip: bool) -> Result<Vec<Vec<usize>>, String> {
    if zip {
        let n = sweeps[0].values.len();
        if let Some(s) = sweeps.iter().find(|s| s.values.len() != n) {
            return Err(format!(
                "zipped sweeps must have the same length: {} has {}, {} has {}",
                sweeps[0].field,
                n,
                s.field,
                s.values.len()
            ));
        }
        return Ok((0..n).map(|i| vec![i; sweeps.len()]).collect());
    }
    let total =
        sweeps.iter().try_fold(1usize, |acc, s| acc.checked_mul(s.values.len()).filter(|&t| t <= eval::MAX_INSTANCES));
    let Some(total) = total else {
        return Err(format!("the sweeps expand to more than {} instances", eval::MAX_INSTANCES));
    };
    let mut out = Vec::with_capacity(total);
    for mut k in 0..total {
        let mut pick = vec![0; sweeps.len()];
        for (j, s) in sweeps.iter().enumerate().rev() {
            pick[j] = k % s.values.len();
            k /= s.values.len();
        }
        out.push(pick);
    }
    Ok(out)
}
