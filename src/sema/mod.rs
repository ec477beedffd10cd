//! Semantic analysis: imports and names, `extends`, units and values,
//! defaults, sweeps, down to one [`ScenarioIr`] per instance.
//!
//! Stages (each a function below): [`load_modules`] (parse every file,
//! follow imports, catch cycles) -> [`Compiler::scenario_items`] (resolve
//! `extends` and merge overrides) -> [`Compiler::elaborate`] (check units,
//! dimensions and ranges, fill defaults) -> sweep expansion.

pub mod eval;
pub mod fields;
mod merge;
mod sweeps;
pub mod units;

use merge::{block_stmts, check_block, merge, merge_override, nest};

use crate::diag::{Code, Diagnostic, Diagnostics, Span, did_you_mean};
use crate::ir::*;
use crate::source::{self, FileId, LoadError, Loader, SourceDb};
use crate::syntax::{self, ast::*};
use eval::{SweepInfo, Val, fmt_num};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use units::Dim;

/// A `--set path.to.field=VALUE` override.
#[derive(Clone, Debug)]
pub struct Override {
    pub path: String,
    pub value: String,
}

impl Override {
    /// Parses `path=value`.
    pub fn parse(s: &str) -> Result<Override, String> {
        let (p, v) = s.split_once('=').ok_or_else(|| format!("`{s}`: expected PATH=VALUE, e.g. fleet.uavs=3"))?;
        let p = p.trim();
        if p.is_empty() || p.split('.').any(|seg| seg.is_empty()) {
            return Err(format!("`{s}`: the path must be like `fleet.speed`"));
        }
        Ok(Override { path: p.to_string(), value: v.trim().to_string() })
    }
}

/// What a compilation produced: the sources (for rendering diagnostics),
/// every instance, and every diagnostic (warnings included).
#[derive(Debug)]
pub struct CompileOutput {
    pub db: SourceDb,
    pub instances: Vec<ScenarioIr>,
    /// Beside each instance: where its fields were written.
    pub spans: Vec<FieldSpans>,
    pub diagnostics: Vec<Diagnostic>,
}

/// Where the fields of one instance were written: the statement (or the
/// `--set` override, or the stdlib line) each value came from, by field
/// path (`isac.sinr`, `horizon`, `fleet.speed`, `devices.count.within`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FieldSpans {
    by_path: BTreeMap<String, Span>,
    /// The scenario's name, for what no field explains.
    pub scenario: Option<Span>,
}

impl FieldSpans {
    /// The statement of `path`, or else the scenario's name.
    pub fn of(&self, path: &str) -> Option<Span> {
        self.by_path.get(path).copied().or(self.scenario)
    }
    /// The first of `paths` that was written, or else the scenario's name.
    pub fn first_of(&self, paths: &[&str]) -> Option<Span> {
        paths.iter().find_map(|p| self.by_path.get(*p).copied()).or(self.scenario)
    }
    pub(crate) fn record(&mut self, path: &str, span: Span) {
        self.by_path.entry(path.to_string()).or_insert(span);
    }
}

impl CompileOutput {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Compiles the file at `root` (a path the loader understands).
pub fn compile(root: &str, loader: &dyn Loader, overrides: &[Override]) -> CompileOutput {
    let mut c = Compiler::new(loader);
    let root_mod = c.load(root, None, &mut Vec::new());
    c.finish(root_mod, overrides)
}

/// Compiles source text given directly (the root file need not exist).
pub fn compile_source(name: &str, text: &str, loader: &dyn Loader, overrides: &[Override]) -> CompileOutput {
    struct WithRoot<'a> {
        name: &'a str,
        text: &'a str,
        inner: &'a dyn Loader,
    }
    impl Loader for WithRoot<'_> {
        fn load(&self, path: &str) -> Result<String, LoadError> {
            if path == self.name { Ok(self.text.to_string()) } else { self.inner.load(path) }
        }
    }
    let wr = WithRoot { name, text, inner: loader };
    let mut c = Compiler::new(&wr);
    let root_mod = c.load(name, None, &mut Vec::new());
    c.finish(root_mod, overrides)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum DefKind {
    Scenario,
    Uav,
    Environment,
}

impl DefKind {
    fn word(self) -> &'static str {
        match self {
            DefKind::Scenario => "scenario",
            DefKind::Uav => "uav",
            DefKind::Environment => "environment",
        }
    }
}

#[derive(Clone, Debug)]
struct Def {
    kind: DefKind,
    name: Ident,
    stmt: Stmt,
}

#[derive(Clone, Debug)]
struct ImportEntry {
    module: usize,
    span: Span,
}

/// One loaded file and what it defines.
#[derive(Clone, Debug)]
pub struct Module {
    file: FileId,
    path: String,
    stdlib: bool,
    imports: BTreeMap<String, ImportEntry>,
    lets: BTreeMap<String, Let>,
    defs: Vec<Def>,
}

struct Compiler<'l> {
    loader: &'l dyn Loader,
    db: SourceDb,
    modules: Vec<Module>,
    by_path: HashMap<String, usize>,
    diags: Diagnostics,
    /// Imports referenced somewhere: (module, alias).
    used: BTreeSet<(usize, String)>,
    /// Synthetic `--set` files and the module they are read in.
    override_files: BTreeMap<FileId, usize>,
}

impl<'l> Compiler<'l> {
    fn new(loader: &'l dyn Loader) -> Self {
        Compiler {
            loader,
            db: SourceDb::default(),
            modules: Vec::new(),
            by_path: HashMap::new(),
            diags: Diagnostics::default(),
            used: BTreeSet::new(),
            override_files: BTreeMap::new(),
        }
    }

    /// Loads and parses a file and, recursively, its imports.
    fn load(&mut self, path: &str, importer: Option<Span>, stack: &mut Vec<String>) -> Option<usize> {
        if let Some(pos) = stack.iter().position(|p| p == path) {
            let mut chain: Vec<&str> = stack[pos..].iter().map(String::as_str).collect();
            chain.push(path);
            let span = importer.unwrap_or(Span::new(FileId(0), 0, 0));
            self.diags.push(
                Diagnostic::new(
                    Code::ImportCycle,
                    span,
                    "import cycle",
                    format!("this import closes the cycle {}", chain.join(" -> ")),
                )
                .with_note(format!("chain: {}", chain.join(" -> "))),
            );
            return None;
        }
        if let Some(&m) = self.by_path.get(path) {
            return Some(m);
        }
        if stack.len() >= 64 {
            let span = importer.unwrap_or(Span::new(FileId(0), 0, 0));
            self.diags.push(Diagnostic::new(Code::TooDeep, span, "imports nest more than 64 files deep", "too deep"));
            return None;
        }
        let is_std = path.starts_with("std/");
        let text = if is_std {
            match source::stdlib(path) {
                Some(t) => Ok(t.to_string()),
                None => Err(LoadError::NotFound),
            }
        } else {
            self.loader.load(path)
        };
        let text = match text {
            Ok(t) => t,
            Err(e) => {
                self.load_error(path, importer, e);
                return None;
            }
        };
        let display = path.strip_suffix(".dlr").filter(|_| is_std).unwrap_or(path).to_string();
        let file = self.db.add(display, text, is_std);
        let (ast, pd) = syntax::parse(file, &self.db.file(file).text.clone());
        self.diags.extend(pd);
        stack.push(path.to_string());
        let mut module = Module {
            file,
            path: path.to_string(),
            stdlib: is_std,
            imports: BTreeMap::new(),
            lets: BTreeMap::new(),
            defs: Vec::new(),
        };
        for item in ast.items {
            match item {
                Item::Let(l) => {
                    if let Some(prev) = module.lets.get(&l.name.name) {
                        self.diags.push(
                            Diagnostic::duplicate_field(
                                l.name.span,
                                format!("`{}` is defined twice", l.name.name),
                                "defined again here",
                            )
                            .with_label(prev.name.span, "first defined here"),
                        );
                    } else {
                        module.lets.insert(l.name.name.clone(), l);
                    }
                }
                Item::Stmt(s) => self.top_stmt(&mut module, s, stack),
            }
        }
        stack.pop();
        let idx = self.modules.len();
        self.modules.push(module);
        self.by_path.insert(path.to_string(), idx);
        Some(idx)
    }

    fn load_error(&mut self, path: &str, importer: Option<Span>, e: LoadError) {
        let (code, msg) = match &e {
            LoadError::NotFound if path.starts_with("std/") => {
                let names: Vec<&str> = source::STDLIB.iter().map(|(p, _)| *p).collect();
                let d = Diagnostic::new(
                    Code::UnknownImport,
                    importer.unwrap_or(Span::new(FileId(0), 0, 0)),
                    format!("there is no stdlib module `{path}`"),
                    "unknown stdlib module",
                );
                let d = match did_you_mean(path, names.iter().copied()) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None => d.with_help(format!("stdlib modules: {}", names.join(", "))),
                };
                self.diags.push(d);
                return;
            }
            LoadError::NotFound => (Code::UnknownImport, format!("cannot find `{path}`")),
            LoadError::Other(m) => (Code::UnknownImport, format!("cannot read `{path}`: {m}")),
            LoadError::NotUtf8 { .. } => (Code::NotUtf8, format!("`{path}` is not UTF-8 text")),
            LoadError::TooLarge { bytes } => (
                Code::FileTooLarge,
                format!(
                    "`{path}` is {:.1} MB; source files may be at most {} MB",
                    *bytes as f64 / 1e6,
                    source::MAX_SOURCE_BYTES / (1024 * 1024)
                ),
            ),
        };
        match importer {
            Some(span) => self.diags.push(Diagnostic::new(code, span, msg, "imported here")),
            None => {
                // The root file itself: give the diagnostic a (possibly
                // empty) file of its own so it still has a location.
                let (text, at, label) = match &e {
                    LoadError::NotUtf8 { valid_up_to, lossy } => {
                        (lossy.clone(), *valid_up_to, "the first byte that is not UTF-8")
                    }
                    _ => (String::new(), 0, "this file"),
                };
                let f = self.db.add(path.to_string(), text, false);
                let end = self.db.file(f).text[at..].chars().next().map_or(at, |c| at + c.len_utf8());
                self.diags.push(Diagnostic::new(code, Span::new(f, at, end), msg, label));
            }
        }
    }

    fn top_stmt(&mut self, module: &mut Module, s: Stmt, stack: &mut Vec<String>) {
        match s.head.name.as_str() {
            "import" => {
                let Some(arg) = &s.arg else {
                    self.diags.push(Diagnostic::wrong_kind(
                        s.head.span,
                        "`import` needs a path in quotes",
                        "import what?",
                    ));
                    return;
                };
                let Value::Expr(Expr { kind: ExprKind::Str(p), span }) = &arg.value else {
                    self.diags.push(
                        Diagnostic::wrong_kind(arg.span, "the import path must be a string", "expected a string")
                            .with_help("write `import \"std/uav/zeng2019\"`"),
                    );
                    return;
                };
                for m in &s.modifiers {
                    if m.keyword.name != "as" {
                        self.diags.push(Diagnostic::unknown_field(
                            m.keyword.span,
                            format!("`{}` has no meaning after an import", m.keyword.name),
                            "only `as NAME` may follow",
                        ));
                    }
                }
                let alias = match s.modifier("as").and_then(|m| m.arg.as_ref()) {
                    Some(Arg { value: Value::Expr(Expr { kind: ExprKind::Path(p), .. }), .. }) if p.len() == 1 => {
                        p[0].name.clone()
                    }
                    Some(a) => {
                        self.diags.push(Diagnostic::wrong_kind(a.span, "`as` needs a plain name", "expected a name"));
                        return;
                    }
                    None => {
                        let stem = p.rsplit('/').next().unwrap_or(p);
                        stem.strip_suffix(".dlr").unwrap_or(stem).replace(['-', '.'], "_")
                    }
                };
                let target = if p.starts_with("std/") {
                    p.strip_suffix(".dlr").unwrap_or(p).to_string()
                } else {
                    source::join_relative(&module.path, p)
                };
                let span = *span;
                if let Some(prev) = module.imports.get(&alias) {
                    self.diags.push(
                        Diagnostic::duplicate_field(
                            span,
                            format!("`{alias}` is imported twice"),
                            "imported again here",
                        )
                        .with_label(prev.span, "first imported here")
                        .with_help("give one of them another name with `as`"),
                    );
                    return;
                }
                if let Some(m) = self.load(&target, Some(span), stack) {
                    module.imports.insert(alias, ImportEntry { module: m, span });
                }
            }
            "scenario" | "uav" | "environment" => {
                let kind = match s.head.name.as_str() {
                    "scenario" => DefKind::Scenario,
                    "uav" => DefKind::Uav,
                    _ => DefKind::Environment,
                };
                let name = match &s.arg {
                    Some(Arg { value: Value::Expr(Expr { kind: ExprKind::Path(p), .. }), .. }) if p.len() == 1 => {
                        p[0].clone()
                    }
                    Some(Arg { value: Value::Expr(Expr { kind: ExprKind::Str(n), span }), .. }) => {
                        Ident { name: n.clone(), span: *span }
                    }
                    _ => {
                        self.diags.push(Diagnostic::wrong_kind(
                            s.head.span,
                            format!("`{}` needs a name", s.head.name),
                            format!("write `{} NAME {{ ... }}`", s.head.name),
                        ));
                        return;
                    }
                };
                if s.block.is_none() {
                    self.diags.push(Diagnostic::wrong_kind(
                        s.span,
                        format!("`{} {}` needs a block `{{ ... }}`", s.head.name, name.name),
                        "no block",
                    ));
                    return;
                }
                let allowed: &[&str] = if kind == DefKind::Scenario { &["extends"] } else { &[] };
                for m in &s.modifiers {
                    if !allowed.contains(&m.keyword.name.as_str()) {
                        self.diags.push(Diagnostic::unknown_field(
                            m.keyword.span,
                            format!("`{}` has no meaning after `{}`", m.keyword.name, s.head.name),
                            "unexpected keyword",
                        ));
                    }
                }
                if let Some(prev) = module.defs.iter().find(|d| d.name.name == name.name) {
                    self.diags.push(
                        Diagnostic::duplicate_field(
                            name.span,
                            format!("`{}` is defined twice", name.name),
                            "defined again here",
                        )
                        .with_label(prev.name.span, "first defined here"),
                    );
                    return;
                }
                if let Some(b) = &s.block {
                    check_block(&mut self.diags, b, kind == DefKind::Scenario);
                }
                module.defs.push(Def { kind, name, stmt: s });
            }
            other => {
                let sections = ["corridor", "devices", "channel", "fleet", "isac", "objective", "horizon", "solver"];
                let d = if sections.contains(&other) {
                    Diagnostic::new(
                        Code::Misplaced,
                        s.head.span,
                        format!("`{other}` must be inside a scenario"),
                        "outside any scenario",
                    )
                    .with_help("wrap it in `scenario NAME { ... }`")
                } else {
                    let d = Diagnostic::new(
                        Code::Misplaced,
                        s.head.span,
                        format!("unknown top-level statement `{other}`"),
                        "not allowed here",
                    );
                    match did_you_mean(other, ["import", "scenario", "uav", "environment", "let"]) {
                        Some(s) => d.with_help(format!("did you mean `{s}`?")),
                        None => {
                            d.with_help("a file holds `import`, `let`, `scenario`, `uav` and `environment` statements")
                        }
                    }
                };
                self.diags.push(d);
            }
        }
    }

    fn finish(mut self, root: Option<usize>, overrides: &[Override]) -> CompileOutput {
        let mut instances = Vec::new();
        if let Some(root) = root
            && !self.diags.has_errors()
        {
            instances = self.compile_root(root, overrides);
        }
        let diagnostics = self.diags.sorted();
        if diagnostics.iter().any(Diagnostic::is_error) {
            instances.clear();
        }
        let (instances, spans) = instances.into_iter().unzip();
        CompileOutput { db: self.db, instances, spans, diagnostics }
    }

    fn compile_root(&mut self, root: usize, overrides: &[Override]) -> Vec<(ScenarioIr, FieldSpans)> {
        let scen: Vec<Def> = self.modules[root].defs.iter().filter(|d| d.kind == DefKind::Scenario).cloned().collect();
        if scen.is_empty() {
            let file = self.modules[root].file;
            let len = self.db.file(file).text.len();
            self.diags.push(
                Diagnostic::new(
                    Code::NoScenario,
                    Span::new(file, 0, len.min(1)),
                    "this file defines no scenario",
                    "no `scenario` here",
                )
                .with_help("add `scenario NAME extends xie2026.baseline { ... }` after `import \"std/paper/xie2026\"`"),
            );
            return vec![];
        }
        // Overrides become statements of a synthetic file each.
        let mut extra: Vec<Stmt> = Vec::new();
        for o in overrides {
            let file = self.db.add(format!("--set {}", o.path), o.value.clone(), false);
            self.override_files.insert(file, root);
            match syntax::parse_override(file, &o.value) {
                Ok((arg, modifiers)) => {
                    let mut segs: Vec<&str> = o.path.split('.').collect();
                    let mut modifiers = modifiers;
                    let mut arg = arg;
                    // `devices.count.within=200 m` names one modifier.
                    if segs.len() >= 2 && syntax::is_keyword(segs[segs.len() - 1]) {
                        let kw = segs.pop().unwrap_or_default();
                        if arg.is_some() && modifiers.is_empty() {
                            let keyword = Ident { name: kw.to_string(), span: Span::new(file, 0, 0) };
                            modifiers.push(Modifier { keyword, arg: arg.take() });
                        } else {
                            self.diags.push(Diagnostic::new(
                                Code::BadOverride,
                                Span::new(file, 0, o.value.len()),
                                format!("`--set {}` names the modifier `{kw}`: give just its value", o.path),
                                "expected one value",
                            ));
                            continue;
                        }
                    }
                    extra.push(nest(file, &segs, arg, modifiers));
                }
                Err(d) => self.diags.push(d),
            }
        }
        let mut out = Vec::new();
        for def in &scen {
            let Some(mut items) = self.scenario_items(root, def, &mut Vec::new()) else {
                continue;
            };
            for s in &extra {
                items = merge_override(items, s.clone());
            }
            out.extend(self.expand(def, &items));
        }
        out
    }
}

// The fields `Compiler` needs beyond loading; kept apart for readability.
impl Compiler<'_> {
    fn find_def(&mut self, module: usize, path: &[Ident], kind: DefKind, span: Span) -> Option<(usize, Def)> {
        if path.len() == 2 && self.modules[module].imports.contains_key(&path[0].name) {
            self.used.insert((module, path[0].name.clone()));
        }
        match lookup_def(&self.modules, &self.db, module, path, kind, span) {
            Ok(found) => Some(found),
            Err(d) => {
                self.diags.push(d);
                None
            }
        }
    }

    /// The merged statements of a scenario, its `extends` chain applied.
    fn scenario_items(&mut self, module: usize, def: &Def, stack: &mut Vec<(usize, String)>) -> Option<Vec<Stmt>> {
        let key = (module, def.name.name.clone());
        if stack.contains(&key) {
            let chain: Vec<String> = stack.iter().map(|(_, n)| n.clone()).chain([def.name.name.clone()]).collect();
            self.diags.push(Diagnostic::new(
                Code::ExtendsCycle,
                def.name.span,
                "scenarios extend each other in a cycle",
                format!("cycle: {}", chain.join(" -> ")),
            ));
            return None;
        }
        if stack.len() >= 64 {
            self.diags.push(Diagnostic::new(
                Code::TooDeep,
                def.name.span,
                "scenarios extend scenarios more than 64 deep",
                "too deep",
            ));
            return None;
        }
        stack.push(key);
        let own = def.stmt.block.as_ref().map(block_stmts).unwrap_or_default();
        let base = match def.stmt.modifier("extends") {
            None => Some(Vec::new()),
            Some(m) => match &m.arg {
                Some(Arg { value: Value::Expr(Expr { kind: ExprKind::Path(p), span }), .. }) => {
                    match self.find_def(module, p, DefKind::Scenario, *span) {
                        Some((pm, pd)) => self.scenario_items(pm, &pd, stack),
                        None => None,
                    }
                }
                _ => {
                    self.diags.push(Diagnostic::wrong_kind(
                        m.keyword.span,
                        "`extends` needs the name of a scenario",
                        "extends what?",
                    ));
                    None
                }
            },
        };
        stack.pop();
        Some(merge(base?, own))
    }

    fn cx(&self, pick: Option<HashMap<Span, usize>>, sweeps: Vec<SweepInfo>) -> Cx<'_> {
        let mut file_module: HashMap<FileId, usize> =
            self.modules.iter().enumerate().map(|(i, m)| (m.file, i)).collect();
        for (f, m) in &self.override_files {
            file_module.insert(*f, *m);
        }
        Cx {
            modules: &self.modules,
            file_module,
            diags: Diagnostics::default(),
            pick,
            sweeps,
            let_stack: Vec::new(),
            field: String::new(),
            used: BTreeSet::new(),
            db: &self.db,
            from_span: None,
            budget_span: None,
            spans: FieldSpans::default(),
        }
    }
}

/// The elaboration context: read-only modules, and the diagnostics, sweep
/// choices and bookkeeping of one elaboration pass.
pub struct Cx<'a> {
    modules: &'a [Module],
    db: &'a SourceDb,
    file_module: HashMap<FileId, usize>,
    pub(crate) diags: Diagnostics,
    pick: Option<HashMap<Span, usize>>,
    pub(crate) sweeps: Vec<SweepInfo>,
    let_stack: Vec<(usize, String)>,
    field: String,
    used: BTreeSet<(usize, String)>,
    /// Where the fleet's `from` and the objective's budget stand (for warnings).
    from_span: Option<Span>,
    budget_span: Option<Span>,
    /// Where each field read stands (`isac.sinr` -> its statement), for
    /// the diagnostics of later stages.
    spans: FieldSpans,
}

mod elaborate;

impl Cx<'_> {
    /// The spans recorded by one elaboration, with the scenario's name.
    fn take_spans(&mut self, def: &Def) -> FieldSpans {
        let mut spans = std::mem::take(&mut self.spans);
        spans.scenario = Some(def.name.span);
        spans
    }
    fn err(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }
    fn module_of(&self, f: FileId) -> usize {
        self.file_module.get(&f).copied().unwrap_or(0)
    }
    fn import_target(&mut self, module: usize, alias: &str) -> Option<usize> {
        let t = self.modules[module].imports.get(alias).map(|e| e.module);
        if t.is_some() {
            self.used.insert((module, alias.to_string()));
        }
        t
    }
    fn find_def(&mut self, path: &[Ident], kind: DefKind, span: Span) -> Option<Def> {
        let module = self.module_of(span.file);
        if path.len() == 2 {
            let _ = self.import_target(module, &path[0].name);
        }
        match lookup_def(self.modules, self.db, module, path, kind, span) {
            Ok((_, d)) => Some(d),
            Err(d) => {
                self.err(d);
                None
            }
        }
    }
}

/// Finds the definition `NAME` or `MODULE.NAME` of the given kind.
fn lookup_def(
    modules: &[Module],
    db: &SourceDb,
    module: usize,
    path: &[Ident],
    kind: DefKind,
    span: Span,
) -> Result<(usize, Def), Diagnostic> {
    let (target, name) = match path {
        [name] => (module, name),
        [alias, name] => match modules[module].imports.get(&alias.name) {
            Some(e) => (e.module, name),
            None => {
                let d = Diagnostic::unknown_name(
                    alias.span,
                    format!("no import is named `{}`", alias.name),
                    "unknown module",
                );
                return Err(match did_you_mean(&alias.name, modules[module].imports.keys().map(String::as_str)) {
                    Some(s) => d.with_help(format!("did you mean `{s}`?")),
                    None => d.with_help("import it first, e.g. `import \"std/uav/zeng2019\" as zeng`"),
                });
            }
        },
        _ => {
            return Err(Diagnostic::unknown_name(span, "a reference is `NAME` or `MODULE.NAME`", "too many parts"));
        }
    };
    if let Some(d) = modules[target].defs.iter().find(|d| d.name.name == name.name && d.kind == kind) {
        return Ok((target, d.clone()));
    }
    let cands: Vec<&str> =
        modules[target].defs.iter().filter(|d| d.kind == kind).map(|d| d.name.name.as_str()).collect();
    let d = Diagnostic::unknown_name(
        span,
        format!("there is no {} named `{}` in `{}`", kind.word(), name.name, db.file(modules[target].file).name),
        format!("unknown {}", kind.word()),
    );
    Err(match did_you_mean(&name.name, cands.iter().copied()) {
        Some(s) => d.with_help(format!("did you mean `{s}`?")),
        None if cands.is_empty() => d,
        None => d.with_help(format!("available: {}", cands.join(", "))),
    })
}

/// Formats an SI value with its unit for messages.
pub(crate) fn show(si: f64, dim: Dim) -> String {
    if dim == Dim::NONE { fmt_num(si) } else { format!("{} {}", fmt_num(si), dim.si_unit()) }
}
