//! Parsing: source text to [`ast::File`] plus diagnostics. Never fails and
//! never panics: a line that does not parse becomes a diagnostic and the
//! parse goes on (see the `bad_line` rules in `grammar/dlr.pest`).

pub mod ast;

use crate::diag::{Code, Diagnostic, Diagnostics, Span};
use crate::source::FileId;
use ast::*;
use pest::Parser as _;
use pest::iterators::Pair;
use std::sync::Arc;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/dlr.pest"]
struct DlrParser;

/// Deepest bracket nesting accepted; deeper input is refused before parsing
/// (the parser and evaluator are recursive in nesting depth only).
pub const MAX_NESTING: usize = 64;
/// At most this many syntax errors are reported per file.
pub const MAX_SYNTAX_ERRORS: usize = 50;

/// Parses one file.
pub fn parse(file: FileId, text: &str) -> (File, Diagnostics) {
    let mut diags = Diagnostics::default();
    if let Some(d) = check_nesting(file, text) {
        diags.push(d);
        return (File { items: vec![] }, diags);
    }
    let pairs = match DlrParser::parse(Rule::file, text) {
        Ok(p) => p,
        Err(e) => {
            diags.push(pest_error(file, text, 0, &e));
            return (File { items: vec![] }, diags);
        }
    };
    let mut lower = Lower { file, text, diags: &mut diags, bad: 0, unclosed_at: None };
    let mut items = Vec::new();
    for pair in pairs.flatten().take(1) {
        for p in pair.into_inner() {
            if let Some(item) = lower.item(p) {
                items.push(item);
            }
        }
    }
    let (bad, unclosed_at) = (lower.bad, lower.unclosed_at);
    // After an unclosed `{`, the statements that follow were read at the
    // wrong depth: keep their syntax errors, drop the statements.
    if let Some(at) = unclosed_at {
        items.retain(|i| match i {
            Item::Stmt(s) => s.span.start < at,
            Item::Let(l) => l.span.start < at,
        });
    }
    if bad > MAX_SYNTAX_ERRORS {
        let extra = bad - MAX_SYNTAX_ERRORS;
        let end = text.len();
        diags.push(Diagnostic::new(
            Code::Syntax,
            Span::new(file, end, end),
            format!("{extra} more lines do not parse"),
            "only the first errors are shown",
        ));
    }
    (File { items }, diags)
}

/// Parses the value of a `--set path=VALUE` override: an argument, its
/// modifiers, or both.
pub fn parse_override(file: FileId, text: &str) -> Result<(Option<Arg>, Vec<Modifier>), Diagnostic> {
    if let Some(d) = check_nesting(file, text) {
        return Err(d);
    }
    let mut pairs = DlrParser::parse(Rule::set_value, text).map_err(|e| pest_error(file, text, 0, &e))?;
    let mut diags = Diagnostics::default();
    let mut lower = Lower { file, text, diags: &mut diags, bad: 0, unclosed_at: None };
    let top = pairs.next().expect("set_value");
    let mut arg = None;
    let mut modifiers = Vec::new();
    for p in top.into_inner() {
        match p.as_rule() {
            Rule::arg => arg = Some(lower.arg(p)),
            Rule::modifier => {
                let mut it = p.into_inner();
                let keyword = lower.ident(it.next().expect("keyword"));
                let a = it.next().map(|a| lower.arg(a));
                modifiers.push(Modifier { keyword, arg: a });
            }
            _ => {}
        }
    }
    if arg.is_none() && modifiers.is_empty() {
        return Err(Diagnostic::new(
            Code::Syntax,
            Span::new(file, 0, text.len()),
            "the override gives no value",
            "empty",
        ));
    }
    Ok((arg, modifiers))
}

/// Whether `word` is a modifier keyword (`within`, `seed`, `gain`, ...).
pub fn is_keyword(word: &str) -> bool {
    DlrParser::parse(Rule::keyword, word).is_ok_and(|mut p| p.next().is_some_and(|k| k.as_str() == word))
}

fn check_nesting(file: FileId, text: &str) -> Option<Diagnostic> {
    let mut depth = 0usize;
    let bytes = text.as_bytes();
    let mut i = 0;
    let mut in_str = false;
    while i < bytes.len() {
        let c = bytes[i];
        if in_str {
            match c {
                b'\\' => i += 1,
                b'"' | b'\n' => in_str = false,
                _ => {}
            }
        } else {
            match c {
                b'"' => in_str = true,
                b'/' if bytes.get(i + 1) == Some(&b'/') => {
                    while i < bytes.len() && bytes[i] != b'\n' {
                        i += 1;
                    }
                    continue;
                }
                b'/' if bytes.get(i + 1) == Some(&b'*') => {
                    i += 2;
                    while i + 1 < bytes.len() && !(bytes[i] == b'*' && bytes[i + 1] == b'/') {
                        i += 1;
                    }
                    i += 2;
                    continue;
                }
                b'(' | b'[' | b'{' => {
                    depth += 1;
                    if depth > MAX_NESTING {
                        return Some(
                            Diagnostic::new(
                                Code::TooDeep,
                                Span::new(file, i, i + 1),
                                format!("brackets nested more than {MAX_NESTING} deep"),
                                "nesting limit reached here",
                            )
                            .with_help("split the expression with `let` constants"),
                        );
                    }
                }
                b')' | b']' | b'}' => depth = depth.saturating_sub(1),
                _ => {}
            }
        }
        i += 1;
    }
    None
}

fn describe(rule: &Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::quantity | Rule::number => "a number",
        Rule::unit => "a unit",
        Rule::string => "a string",
        Rule::path | Rule::ident | Rule::head => "a name",
        Rule::expr | Rule::paren => "a value",
        Rule::list => "a list `[a, b]`",
        Rule::sweep => "`sweep`",
        Rule::range => "a range `a..b`",
        Rule::cmp => "a comparison (`>=`, `<=`)",
        Rule::arg => "a value",
        Rule::modifier | Rule::keyword => "a keyword (`to`, `along`, `seed`, ...)",
        Rule::block => "a block `{ ... }`",
        Rule::add_op | Rule::mul_op => "an operator",
        Rule::let_stmt | Rule::stmt => "a statement",
        Rule::EOI => "the end of the line",
        _ => return None,
    })
}

/// Converts a pest error (positions relative to `offset`) into a diagnostic.
fn pest_error(file: FileId, text: &str, offset: usize, e: &pest::error::Error<Rule>) -> Diagnostic {
    use pest::error::{ErrorVariant, InputLocation};
    let pos = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    } + offset;
    let pos = pos.min(text.len());
    let mut expected: Vec<&str> = match &e.variant {
        ErrorVariant::ParsingError { positives, .. } => positives.iter().filter_map(describe).collect(),
        ErrorVariant::CustomError { .. } => vec![],
    };
    // The atoms a value may start with are one expectation, "a value".
    if expected.contains(&"a value") {
        expected.retain(|e| !matches!(*e, "a number" | "a string" | "a name" | "a list `[a, b]`"));
    }
    expected.sort();
    expected.dedup();
    let found = found_at(text, pos);
    let message = if expected.is_empty() {
        format!("unexpected {found}")
    } else {
        format!("expected {}, found {found}", join_or(&expected))
    };
    let end = next_char_end(text, pos);
    Diagnostic::new(Code::Syntax, Span::new(file, pos, end), message, "not expected here")
}

fn join_or(items: &[&str]) -> String {
    match items {
        [] => String::new(),
        [a] => (*a).to_string(),
        _ => format!("{} or {}", items[..items.len() - 1].join(", "), items[items.len() - 1]),
    }
}

fn next_char_end(text: &str, pos: usize) -> usize {
    text[pos..].chars().next().map_or(pos, |c| pos + c.len_utf8())
}

fn found_at(text: &str, pos: usize) -> String {
    match text[pos..].chars().next() {
        None => "the end of the file".into(),
        Some('\n') => "the end of the line".into(),
        Some(c) if c.is_control() => format!("the control character U+{:04X}", c as u32),
        Some(_) => {
            let word: String = text[pos..].chars().take_while(|c| !c.is_whitespace()).take(20).collect();
            format!("`{word}`")
        }
    }
}

/// Matches the braces after the unclosed `{` at `outer` (skipping comments
/// and strings) and returns the first inner block whose closing `}` starts
/// a line at another indentation than the line of its `{`: `(open, close)`
/// byte offsets. None when every block's indentation agrees.
fn misclosed_block(text: &str, outer: usize) -> Option<(usize, usize)> {
    // The indentation of the line holding `pos`, and whether only
    // blanks precede `pos` on it.
    let indent_at = |pos: usize| -> (usize, bool) {
        let line_start = text[..pos].rfind('\n').map_or(0, |i| i + 1);
        let before = &text[line_start..pos];
        let lead = before.len() - before.trim_start_matches([' ', '\t']).len();
        (lead, lead == before.len())
    };
    let b = text.as_bytes();
    let mut stack: Vec<usize> = Vec::new();
    let mut i = outer + 1;
    while i < b.len() {
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                i = text[i..].find('\n').map_or(b.len(), |n| i + n);
                continue;
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                i = text[i + 2..].find("*/").map_or(b.len(), |n| i + 2 + n + 2);
                continue;
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' && b[i] != b'\n' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
            }
            b'{' => stack.push(i),
            b'}' => {
                let open = stack.pop()?;
                let (close_indent, starts_line) = indent_at(i);
                let (open_line_indent, _) = indent_at(open);
                if starts_line && close_indent != open_line_indent {
                    return Some((open, i));
                }
            }
            _ => {}
        }
        i += 1;
    }
    None
}

struct Lower<'a> {
    file: FileId,
    text: &'a str,
    diags: &'a mut Diagnostics,
    bad: usize,
    /// The first `{` open at the end of the file, by count.
    unclosed_at: Option<usize>,
}

impl Lower<'_> {
    fn span(&self, p: &Pair<Rule>) -> Span {
        let s = p.as_span();
        Span::new(self.file, s.start(), s.end())
    }

    fn ident(&self, p: Pair<Rule>) -> Ident {
        Ident { name: p.as_str().to_string(), span: self.span(&p) }
    }

    fn item(&mut self, p: Pair<Rule>) -> Option<Item> {
        match p.as_rule() {
            Rule::stmt => Some(Item::Stmt(self.stmt(p))),
            Rule::let_stmt => Some(Item::Let(self.let_stmt(p))),
            Rule::bad_line | Rule::bad_top => {
                self.bad_line(p);
                None
            }
            _ => None,
        }
    }

    fn bad_line(&mut self, p: Pair<Rule>) {
        self.bad += 1;
        if self.bad > MAX_SYNTAX_ERRORS {
            return;
        }
        let start = p.as_span().start();
        let line = p.as_str();
        let rest = &self.text[start..];
        let d = match DlrParser::parse(Rule::strict_line_prefix, rest) {
            Ok(_) => Diagnostic::new(Code::Syntax, self.span(&p), "this line does not parse", "here"),
            Err(e) => {
                let d = pest_error(self.file, self.text, start, &e);
                if d.primary.span.start >= self.text.len() && line.contains('{') {
                    let outer = start + line.rfind('{').unwrap_or(0);
                    self.unclosed_at = Some(self.unclosed_at.map_or(outer, |a| a.min(outer)));
                    self.unclosed(outer)
                } else {
                    d
                }
            }
        };
        self.diags.push(d);
    }

    /// The diagnostic for a `{` that is never closed. By count, the open
    /// block is the one at `outer`; the `{` actually missing its `}` is
    /// usually an inner one whose `}` was taken by an enclosing block. The
    /// indentation says which: the first inner block closed by a `}` that
    /// is not indented like the line that opened it.
    fn unclosed(&self, outer: usize) -> Diagnostic {
        let end = Span::new(self.file, self.text.len(), self.text.len());
        match misclosed_block(self.text, outer) {
            Some((open, close)) => Diagnostic::new(
                Code::Unclosed,
                Span::new(self.file, open, open + 1),
                "this `{` is probably never closed",
                "block opened here",
            )
            .with_label(
                Span::new(self.file, close, close + 1),
                "this `}`, indented like an enclosing block, closes it by count",
            )
            .with_label(end, "the file ends here, one `}` short")
            .with_help("add the missing `}` before the one marked"),
            None => Diagnostic::new(
                Code::Unclosed,
                Span::new(self.file, outer, outer + 1),
                "this `{` is never closed",
                "block opened here",
            )
            .with_label(end, "the file ends here")
            .with_help("add the missing `}`"),
        }
    }

    fn let_stmt(&mut self, p: Pair<Rule>) -> Let {
        let span = self.span(&p);
        let mut it = p.into_inner().filter(|c| c.as_rule() != Rule::kw_let);
        let name = self.ident(it.next().expect("let name"));
        let v = it.next().expect("let value");
        Let { name, value: self.value(v), span }
    }

    fn stmt(&mut self, p: Pair<Rule>) -> Stmt {
        let span = self.span(&p);
        let mut head = None;
        let mut arg = None;
        let mut modifiers = Vec::new();
        let mut block = None;
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::head => head = Some(self.ident(c)),
                Rule::arg => arg = Some(self.arg(c)),
                Rule::modifier => {
                    let mut it = c.into_inner();
                    let keyword = self.ident(it.next().expect("keyword"));
                    let arg = it.next().map(|a| self.arg(a));
                    modifiers.push(Modifier { keyword, arg });
                }
                Rule::block => block = Some(self.block(c)),
                _ => {}
            }
        }
        Stmt { head: head.expect("head"), arg, modifiers, block, span }
    }

    fn block(&mut self, p: Pair<Rule>) -> Block {
        let span = self.span(&p);
        let mut items = Vec::new();
        for c in p.into_inner() {
            if let Some(i) = self.item(c) {
                items.push(i);
            }
        }
        Block { items, span }
    }

    fn arg(&mut self, p: Pair<Rule>) -> Arg {
        let span = self.span(&p);
        let mut cmp = None;
        let mut value = None;
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::cmp => {
                    let s = self.span(&c);
                    let op = match c.as_str() {
                        ">=" => Cmp::Ge,
                        "<=" => Cmp::Le,
                        ">" => Cmp::Gt,
                        "<" => Cmp::Lt,
                        _ => Cmp::Eq,
                    };
                    cmp = Some((op, s));
                }
                _ => value = Some(self.value(c)),
            }
        }
        Arg { cmp, value: value.expect("arg value"), span }
    }

    fn value(&mut self, p: Pair<Rule>) -> Value {
        match p.as_rule() {
            Rule::sweep => {
                let span = self.span(&p);
                let inner = p.into_inner().find(|c| c.as_rule() != Rule::kw_sweep).expect("sweep body");
                let kind = match inner.as_rule() {
                    Rule::range => {
                        let mut it = inner.into_inner().filter(|c| c.as_rule() != Rule::kw_step);
                        let from = Box::new(self.expr(it.next().expect("from")));
                        let to = Box::new(self.expr(it.next().expect("to")));
                        let step = it.next().map(|s| Box::new(self.expr(s)));
                        SweepKind::Range { from, to, step }
                    }
                    _ => SweepKind::List(Arc::new(inner.into_inner().map(|e| self.expr(e)).collect())),
                };
                Value::Sweep(Box::new(Sweep { kind, span }))
            }
            _ => Value::Expr(self.expr(p)),
        }
    }

    fn expr(&mut self, p: Pair<Rule>) -> Expr {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::expr => {
                // Operands (each with its signs) and operators in a row,
                // folded as they come: `*` and `/` bind first, and each
                // level stays one flat chain.
                let mut sum: Option<(Expr, Vec<(Op, Expr)>)> = None;
                let mut product: Option<(Expr, Vec<(Op, Expr)>)> = None;
                let mut op_before_product = Op::Add;
                let mut op = Op::Add;
                let mut negs: Option<(usize, usize)> = None; // (count, start)
                let close = |sum: &mut Option<(Expr, Vec<(Op, Expr)>)>, (first, rest), op| {
                    let term = chain(first, rest);
                    match sum {
                        None => *sum = Some((term, Vec::new())),
                        Some((_, terms)) => terms.push((op, term)),
                    }
                };
                for c in p.into_inner() {
                    match c.as_rule() {
                        Rule::neg => {
                            let start = c.as_span().start();
                            negs = Some(negs.map_or((1, start), |(n, s)| (n + 1, s)));
                        }
                        Rule::add_op | Rule::mul_op => {
                            op = match c.as_str() {
                                "+" => Op::Add,
                                "-" => Op::Sub,
                                "*" => Op::Mul,
                                _ => Op::Div,
                            }
                        }
                        _ => {
                            let atom = self.expr(c);
                            let operand = match negs.take() {
                                None => atom,
                                Some((count, start)) => Expr {
                                    span: Span::new(self.file, start, atom.span.end),
                                    kind: ExprKind::Neg { count, expr: Box::new(atom) },
                                },
                            };
                            match (&mut product, op) {
                                (Some((_, factors)), Op::Mul | Op::Div) => factors.push((op, operand)),
                                _ => {
                                    if let Some(done) = product.take() {
                                        close(&mut sum, done, op_before_product);
                                    }
                                    op_before_product = op;
                                    product = Some((operand, Vec::new()));
                                }
                            }
                        }
                    }
                }
                close(&mut sum, product.expect("operand"), op_before_product);
                let (first, rest) = sum.expect("term");
                chain(first, rest)
            }
            Rule::quantity => {
                // One atomic pair (no inner pairs for the parser to hold):
                // the number, then the unit after optional blanks.
                let all = p.as_str();
                let (num, rest) = all.split_at(number_len(all));
                let number = num.parse::<f64>().unwrap_or(f64::NAN);
                // The text is kept only for the message about a number that
                // is not finite: a long list of numbers allocates nothing here.
                let text = if number.is_finite() { Box::default() } else { num.into() };
                let name = rest.trim_start_matches([' ', '\t', '\r', '\u{FEFF}']);
                let unit = (!name.is_empty()).then(|| {
                    let start = span.end - name.len();
                    Box::new(Ident { name: name.to_string(), span: Span::new(self.file, start, span.end) })
                });
                Expr { kind: ExprKind::Quantity { number, text, unit }, span }
            }
            Rule::string => {
                let raw = p.into_inner().next().map(|s| s.as_str()).unwrap_or("");
                Expr { kind: ExprKind::Str(unescape(raw)), span }
            }
            Rule::path => Expr { kind: ExprKind::Path(p.into_inner().map(|i| self.ident(i)).collect()), span },
            Rule::list => Expr { kind: ExprKind::List(Arc::new(p.into_inner().map(|e| self.expr(e)).collect())), span },
            Rule::paren => {
                let mut it = p.into_inner();
                let first = self.expr(it.next().expect("paren expr"));
                match it.next() {
                    // `(a, b, ...)`: a tuple.
                    Some(tail) => {
                        let mut items = vec![first];
                        items.extend(tail.into_inner().map(|e| self.expr(e)));
                        Expr { kind: ExprKind::Tuple(Arc::new(items)), span }
                    }
                    None => Expr { kind: ExprKind::Paren(Box::new(first)), span },
                }
            }
            r => unreachable!("unexpected rule {r:?}"),
        }
    }
}

/// The length of the number at the start of a `quantity`, as the grammar's
/// `number` reads it: an optional `-`, digits with an optional fraction, and
/// an exponent only where `e` or `E` is followed by digits (`1em` is 1 em).
fn number_len(s: &str) -> usize {
    let b = s.as_bytes();
    let digits = |mut i: usize| {
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        i
    };
    let mut i = usize::from(b.first() == Some(&b'-'));
    i = digits(i);
    if b.get(i) == Some(&b'.') && b.get(i + 1).is_some_and(u8::is_ascii_digit) {
        i = digits(i + 1);
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        let j = i + 1 + usize::from(matches!(b.get(i + 1), Some(b'+' | b'-')));
        if b.get(j).is_some_and(u8::is_ascii_digit) {
            i = digits(j);
        }
    }
    i
}

/// `first op e op e ...` as one flat chain, or `first` alone.
fn chain(first: Expr, rest: Vec<(Op, Expr)>) -> Expr {
    match rest.last() {
        None => first,
        Some((_, last)) => {
            let span = Span::new(first.span.file, first.span.start, last.span.end);
            Expr { kind: ExprKind::Chain { first: Box::new(first), rest: Arc::new(rest) }, span }
        }
    }
}

fn unescape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            match chars.next() {
                Some('n') => out.push('\n'),
                Some('t') => out.push('\t'),
                Some(o) => out.push(o),
                None => {}
            }
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(src: &str) -> File {
        let (f, d) = parse(FileId(0), src);
        assert!(d.items.is_empty(), "{:?}", d.items);
        f
    }

    #[test]
    fn parses_statement_shapes() {
        let f = ok("fleet {\n  speed 20 m/s\n  from (0 m, 2500 m) to (2500 m, 0 m)\n}\n");
        let Item::Stmt(s) = &f.items[0] else { panic!() };
        assert_eq!(s.head.name, "fleet");
        let b = s.block.as_ref().unwrap();
        assert_eq!(b.items.len(), 2);
        let Item::Stmt(from) = &b.items[1] else { panic!() };
        assert_eq!(from.modifiers[0].keyword.name, "to");
    }

    #[test]
    fn keywords_are_not_units() {
        let f = ok("count 30 near lines within 100 m seed 7");
        let Item::Stmt(s) = &f.items[0] else { panic!() };
        let Value::Expr(Expr { kind: ExprKind::Quantity { unit, .. }, .. }) = &s.arg.as_ref().unwrap().value else {
            panic!()
        };
        assert!(unit.is_none());
        assert_eq!(s.modifiers.len(), 3);
    }

    #[test]
    fn negative_log_quantities_keep_their_sign() {
        let f = ok("noise -94 dBm");
        let Item::Stmt(s) = &f.items[0] else { panic!() };
        let Value::Expr(Expr { kind: ExprKind::Quantity { number, .. }, .. }) = &s.arg.as_ref().unwrap().value else {
            panic!()
        };
        assert_eq!(*number, -94.0);
    }

    #[test]
    fn sweeps_and_comparisons() {
        let f = ok("sinr >= sweep 0 dB..14 dB step 2 dB, uavs sweep [1, 2, 3]");
        assert_eq!(f.items.len(), 2);
    }

    #[test]
    fn bad_lines_are_all_reported() {
        let (f, d) = parse(FileId(0), "a {\n  speed 20 m/s oops\n  ok 1\n  what ) now\n}\n");
        assert_eq!(d.items.len(), 2, "{:?}", d.items);
        let Item::Stmt(s) = &f.items[0] else { panic!() };
        assert_eq!(s.block.as_ref().unwrap().items.len(), 1);
    }

    #[test]
    fn unclosed_block() {
        let (_, d) = parse(FileId(0), "a {\n  b 1\n");
        assert_eq!(d.items[0].code, Code::Unclosed);
    }

    #[test]
    fn deep_nesting_is_refused() {
        let src = format!("x {}1{}", "(".repeat(200), ")".repeat(200));
        let (_, d) = parse(FileId(0), &src);
        assert_eq!(d.items[0].code, Code::TooDeep);
    }

    #[test]
    fn long_chains_stay_flat() {
        let src = format!("x 1{}", " + 1".repeat(50_000));
        let f = ok(&src);
        let Item::Stmt(s) = &f.items[0] else { panic!() };
        let Value::Expr(Expr { kind: ExprKind::Chain { rest, .. }, .. }) = &s.arg.as_ref().unwrap().value else {
            panic!()
        };
        assert_eq!(rest.len(), 50_000);
    }
}
