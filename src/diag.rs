//! Diagnostics: errors and warnings as plain data, rendered at the edge.
//!
//! Every problem the compiler finds is a [`Diagnostic`] with a code from the
//! catalogue in [`Code`], a primary [`Span`] and a label. The core never
//! prints; the CLI renders diagnostics with [`render`] (ariadne).

use crate::source::{FileId, SourceDb};
use serde::Serialize;
use std::fmt::Write as _;

/// A byte range in one source file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct Span {
    pub file: FileId,
    pub start: usize,
    pub end: usize,
}

impl Span {
    pub fn new(file: FileId, start: usize, end: usize) -> Self {
        Span { file, start, end }
    }
    /// The smallest span covering both (same file assumed; `self`'s file wins).
    pub fn to(self, other: Span) -> Span {
        if self.file != other.file {
            return self;
        }
        Span::new(self.file, self.start.min(other.start), self.end.max(other.end))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum Severity {
    Error,
    Warning,
}

/// The catalogue of diagnostics. Codes are stable; docs/language.md lists them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum Code {
    // E01xx: reading and parsing
    /// The file is not UTF-8.
    NotUtf8,
    /// The file is larger than the limit.
    FileTooLarge,
    /// A line is not a statement.
    Syntax,
    /// Brackets nested too deeply.
    TooDeep,
    /// A `{` never closed.
    Unclosed,
    // E02xx: values, units, dimensions
    /// A unit nobody knows.
    UnknownUnit,
    /// A quantity of the wrong dimension.
    WrongDimension,
    /// A value of the wrong kind (a list where a number is expected, ...).
    WrongKind,
    /// A number that is not finite or does not fit.
    BadNumber,
    /// Arithmetic that does not make sense (adding a length to a time, ...).
    BadArithmetic,
    // E03xx: names, imports, structure
    /// An import that cannot be found.
    UnknownImport,
    /// An import cycle.
    ImportCycle,
    /// A name that is not defined.
    UnknownName,
    /// A field a section does not have.
    UnknownField,
    /// A required field that is missing.
    MissingField,
    /// A field given twice in one block.
    DuplicateField,
    /// A statement in the wrong place.
    Misplaced,
    /// An `extends` cycle.
    ExtendsCycle,
    /// No scenario in the file.
    NoScenario,
    // E04xx: values out of their domain
    /// A value outside its allowed range.
    OutOfRange,
    /// An unknown solver (method) name.
    UnknownMethod,
    /// An unknown option of a solver.
    UnknownOption,
    /// A sweep that cannot be expanded.
    BadSweep,
    /// A `--set` override that does not apply.
    BadOverride,
    // W: warnings
    /// An import whose names are never used.
    UnusedImport,
    /// A start or goal outside the corridor area (every schedule would leave it).
    OutsideArea,
    /// A sweep over a value nobody uses.
    UnusedSweep,
    /// A method this build cannot run (a Cargo feature, or reserved).
    MethodNotBuilt,
    /// A setting that has no effect.
    NoEffect,
    /// No schedule can meet the scenario (the flight is longer than the time allowed).
    Infeasible,
    /// A device that no UAV position or time allows to collect.
    Uncollectable,
    /// An inter-UAV link that no chain can keep (reach below separation).
    Unlinkable,
    /// Options whose run needs more memory than dlrc allows (a learner's).
    TooLarge,
    /// An option the method's other options leave unread (`discount`
    /// under `advantage rank`).
    InactiveOption,
}

impl Code {
    /// The stable code string (`E0203`, `W0001`, ...).
    pub fn as_str(self) -> &'static str {
        use Code::*;
        match self {
            NotUtf8 => "E0101",
            FileTooLarge => "E0102",
            Syntax => "E0103",
            TooDeep => "E0104",
            Unclosed => "E0105",
            UnknownUnit => "E0201",
            WrongDimension => "E0203",
            WrongKind => "E0204",
            BadNumber => "E0205",
            BadArithmetic => "E0206",
            UnknownImport => "E0301",
            ImportCycle => "E0302",
            UnknownName => "E0303",
            UnknownField => "E0304",
            MissingField => "E0305",
            DuplicateField => "E0306",
            Misplaced => "E0307",
            ExtendsCycle => "E0308",
            NoScenario => "E0309",
            OutOfRange => "E0401",
            UnknownMethod => "E0402",
            UnknownOption => "E0403",
            BadSweep => "E0404",
            BadOverride => "E0405",
            UnusedImport => "W0001",
            OutsideArea => "E0406",
            UnusedSweep => "W0003",
            NoEffect => "W0004",
            MethodNotBuilt => "W0005",
            Infeasible => "E0407",
            Uncollectable => "W0006",
            Unlinkable => "W0007",
            TooLarge => "E0408",
            InactiveOption => "E0409",
        }
    }
    pub fn severity(self) -> Severity {
        if self.as_str().starts_with('W') { Severity::Warning } else { Severity::Error }
    }
}

/// A labelled span.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Label {
    pub span: Span,
    pub message: String,
}

/// One error or warning.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Diagnostic {
    pub code: Code,
    pub message: String,
    pub primary: Label,
    pub secondary: Vec<Label>,
    pub notes: Vec<String>,
    pub help: Option<String>,
}

impl Diagnostic {
    pub fn new(code: Code, span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic {
            code,
            message: message.into(),
            primary: Label { span, message: label.into() },
            secondary: Vec::new(),
            notes: Vec::new(),
            help: None,
        }
    }

    // Named constructors for the codes the compiler raises most; each is
    // `new` with its code.
    pub fn wrong_kind(span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic::new(Code::WrongKind, span, message, label)
    }
    pub fn out_of_range(span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic::new(Code::OutOfRange, span, message, label)
    }
    pub fn missing_field(span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic::new(Code::MissingField, span, message, label)
    }
    pub fn duplicate_field(span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic::new(Code::DuplicateField, span, message, label)
    }
    pub fn bad_sweep(span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic::new(Code::BadSweep, span, message, label)
    }
    pub fn unknown_field(span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic::new(Code::UnknownField, span, message, label)
    }
    pub fn wrong_dimension(span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic::new(Code::WrongDimension, span, message, label)
    }
    pub fn bad_arithmetic(span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic::new(Code::BadArithmetic, span, message, label)
    }
    pub fn unknown_name(span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic::new(Code::UnknownName, span, message, label)
    }
    pub fn bad_number(span: Span, message: impl Into<String>, label: impl Into<String>) -> Self {
        Diagnostic::new(Code::BadNumber, span, message, label)
    }
    pub fn severity(&self) -> Severity {
        self.code.severity()
    }
    pub fn is_error(&self) -> bool {
        self.severity() == Severity::Error
    }
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }
    pub fn with_label(mut self, span: Span, message: impl Into<String>) -> Self {
        self.secondary.push(Label { span, message: message.into() });
        self
    }
}

/// A list of diagnostics collected by a stage.
#[derive(Clone, Debug, Default)]
pub struct Diagnostics {
    pub items: Vec<Diagnostic>,
    /// For each (code, place, message) pushed, the indices of its items:
    /// the duplicate check compares with those alone, so pushing n
    /// diagnostics costs O(n), not O(n^2) (32 000 bad lines once took 18 s).
    seen: std::collections::HashMap<(Code, Span, String), Vec<usize>>,
}

impl Diagnostics {
    /// A list holding `items` (deduplicated as [`Diagnostics::push`] does).
    pub fn from_items(items: Vec<Diagnostic>) -> Self {
        let mut d = Diagnostics::default();
        for x in items {
            d.push(x);
        }
        d
    }
    pub fn push(&mut self, d: Diagnostic) {
        // The same message at the same place (e.g. reached through two sweep
        // instances) is reported once.
        let key = (d.code, d.primary.span, d.message.clone());
        let same = self.seen.entry(key).or_default();
        if same.iter().all(|&i| self.items[i] != d) {
            same.push(self.items.len());
            self.items.push(d);
        }
    }
    pub fn has_errors(&self) -> bool {
        self.items.iter().any(Diagnostic::is_error)
    }
    pub fn error_count(&self) -> usize {
        self.items.iter().filter(|d| d.is_error()).count()
    }
    pub fn extend(&mut self, other: Diagnostics) {
        for d in other.items {
            self.push(d);
        }
    }
    /// Sorted by file, position, then code, so output is deterministic.
    pub fn sorted(mut self) -> Vec<Diagnostic> {
        self.items.sort_by(|a, b| {
            (a.primary.span.file, a.primary.span.start, a.code).cmp(&(
                b.primary.span.file,
                b.primary.span.start,
                b.code,
            ))
        });
        self.items
    }
}

/// Byte offset to 1-based (line, column in characters).
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let mut line = 1;
    let mut col = 1;
    for (i, ch) in text.char_indices() {
        if i >= offset {
            break;
        }
        if ch == '\n' {
            line += 1;
            col = 1;
        } else {
            col += 1;
        }
    }
    (line, col)
}

/// Renders diagnostics in the ariadne style (`error[E0203]: ...` with the
/// source line and a label), `file:line:col` in the header.
pub fn render(db: &SourceDb, diags: &[Diagnostic], color: bool) -> String {
    use ariadne::{Config, Label as ALabel, Report, ReportKind};
    let mut out = String::new();
    let shown = &diags[..diags.len().min(MAX_SHOWN_DIAGNOSTICS)];
    // One source cache for all reports: building it costs a pass over
    // each file, so it is built once, not once per diagnostic.
    let mut names: Vec<(String, String)> = Vec::new();
    for d in shown {
        for sp in std::iter::once(d.primary.span).chain(d.secondary.iter().map(|l| l.span)) {
            let f = db.file(sp.file);
            if !names.iter().any(|(n, _)| n == &f.name) {
                names.push((f.name.clone(), f.text.clone()));
            }
        }
    }
    let mut cache = ariadne::sources(names);
    for d in shown {
        let file = db.file(d.primary.span.file);
        let name = file.name.clone();
        let kind = match d.severity() {
            Severity::Error => ReportKind::Error,
            Severity::Warning => ReportKind::Warning,
        };
        // ariadne works in characters; convert byte spans.
        let to_chars = |text: &str, b: usize| text[..b.min(text.len())].chars().count();
        let text = &file.text;
        let clamp = |s: Span| {
            let start = floor_char(text, s.start.min(text.len()));
            let end = floor_char(text, s.end.min(text.len())).max(start);
            (to_chars(text, start), to_chars(text, end))
        };
        let (ps, pe) = clamp(d.primary.span);
        let (line, col) = line_col(text, d.primary.span.start);
        // A very long source line would be printed whole: say it briefly.
        let at = floor_char(text, d.primary.span.start.min(text.len()));
        let line_len = text[at..].find('\n').unwrap_or(text.len() - at) + text[..at].rfind('\n').map_or(at, |b| at - b);
        if line_len > MAX_RENDERED_LINE {
            out.push_str(&render_short(db, d));
            out.push('\n');
            continue;
        }
        let mut report = Report::build(kind, (name.clone(), ps..pe))
            .with_config(Config::default().with_color(color).with_index_type(ariadne::IndexType::Char))
            .with_code(d.code.as_str())
            .with_message(format!("{} ({}:{}:{})", d.message, name, line, col))
            .with_label(ALabel::new((name.clone(), ps..pe)).with_message(&d.primary.message));
        for l in &d.secondary {
            let f = db.file(l.span.file);
            let t = &f.text;
            let s = floor_char(t, l.span.start.min(t.len()));
            let e = floor_char(t, l.span.end.min(t.len())).max(s);
            let (s, e) = (to_chars(t, s), to_chars(t, e));
            report = report.with_label(ALabel::new((f.name.clone(), s..e)).with_message(&l.message));
        }
        for n in &d.notes {
            report = report.with_note(n);
        }
        if let Some(h) = &d.help {
            report = report.with_help(h);
        }
        let mut buf = Vec::new();
        if report.finish().write(&mut cache, &mut buf).is_err() {
            let _ = writeln!(out, "{}[{}]: {} ({}:{}:{})", sev_word(d), d.code.as_str(), d.message, name, line, col);
            continue;
        }
        out.push_str(&String::from_utf8_lossy(&buf));
    }
    let rest = &diags[shown.len()..];
    if !rest.is_empty() {
        let errors = rest.iter().filter(|d| d.is_error()).count();
        let _ = writeln!(
            out,
            "... and {} more not shown ({errors} error{}, {} warning{})",
            rest.len(),
            if errors == 1 { "" } else { "s" },
            rest.len() - errors,
            if rest.len() - errors == 1 { "" } else { "s" }
        );
    }
    out
}

/// Diagnostics rendered in full by [`render`]; the rest are counted.
pub const MAX_SHOWN_DIAGNOSTICS: usize = crate::limits::MAX_SHOWN_DIAGNOSTICS;
/// Source lines longer than this are not printed: the diagnostic is given
/// in its one-line form.
pub const MAX_RENDERED_LINE: usize = 2000;

fn sev_word(d: &Diagnostic) -> &'static str {
    match d.severity() {
        Severity::Error => "error",
        Severity::Warning => "warning",
    }
}

fn floor_char(text: &str, mut i: usize) -> usize {
    while i > 0 && !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// A one-line form: `file:line:col: error[E0203]: message: label`.
pub fn render_short(db: &SourceDb, d: &Diagnostic) -> String {
    let file = db.file(d.primary.span.file);
    let (line, col) = line_col(&file.text, d.primary.span.start);
    format!(
        "{}:{}:{}: {}[{}]: {}: {}",
        file.name,
        line,
        col,
        sev_word(d),
        d.code.as_str(),
        d.message,
        d.primary.message
    )
}

/// Edit distance, for "did you mean" hints.
pub fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cost = usize::from(ca != *cb);
            cur[j + 1] = (prev[j] + cost).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The closest candidate within a small edit distance.
pub fn did_you_mean<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = levenshtein(&word.to_lowercase(), &c.to_lowercase());
        let limit = (word.chars().count().max(c.chars().count()) / 3).max(1);
        if d <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}
