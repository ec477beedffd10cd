//! Statement merging: `extends` chains (a statement replaces the one with
//! the same head, bare blocks merge field by field), `--set` overrides
//! (which change exactly what they name), and the duplicate-field check.

use crate::diag::{Code, Diagnostic, Diagnostics, Span};
use crate::source::FileId;
use crate::syntax::ast::*;
use std::collections::BTreeMap;

/// Builds `a { b { c VALUE MODIFIERS } }` for the override path `a.b.c`.
pub(super) fn nest(file: FileId, segs: &[&str], arg: Option<Arg>, modifiers: Vec<Modifier>) -> Stmt {
    let sp = Span::new(file, 0, 0);
    let head = Ident { name: segs[0].to_string(), span: sp };
    if segs.len() == 1 {
        let span = arg.as_ref().map_or(sp, |a| a.span);
        return Stmt { head, arg, modifiers, block: None, span };
    }
    let inner = nest(file, &segs[1..], arg, modifiers);
    Stmt {
        head,
        arg: None,
        modifiers: vec![],
        block: Some(Block { items: vec![Item::Stmt(inner)], span: sp }),
        span: sp,
    }
}

/// Merges a `--set` override into `base`. It changes exactly what it
/// names: the argument when it gives one, and each modifier it gives; the
/// statement's other modifiers (`within`, `seed`, ...) are kept. Blocks
/// merge field by field, as in [`merge`].
pub(super) fn merge_override(mut base: Vec<Stmt>, over: Stmt) -> Vec<Stmt> {
    match base.iter().position(|b| b.head.name == over.head.name) {
        None => base.push(over),
        Some(i) => {
            let b = &mut base[i];
            match (&b.block, over.block) {
                (Some(bb), Some(ob)) if over.arg.is_none() && over.modifiers.is_empty() => {
                    let given = block_stmts(&ob);
                    let mut items = drop_replaced_forms(&over.head.name, block_stmts(bb), &given);
                    for s in given {
                        items = merge_override(items, s);
                    }
                    b.block = Some(Block { items: items.into_iter().map(Item::Stmt).collect(), span: ob.span });
                }
                (None, Some(ob)) if over.arg.is_none() && over.modifiers.is_empty() && b.arg.is_some() => {
                    b.block = Some(ob);
                }
                (_, Some(ob)) => {
                    *b = Stmt {
                        head: over.head,
                        arg: over.arg,
                        modifiers: over.modifiers,
                        block: Some(ob),
                        span: over.span,
                    };
                }
                (_, None) => {
                    if let Some(a) = over.arg {
                        b.arg = Some(a);
                        b.span = over.span;
                    }
                    for m in over.modifiers {
                        match b.modifiers.iter().position(|x| x.keyword.name == m.keyword.name) {
                            Some(k) => b.modifiers[k] = m,
                            None => b.modifiers.push(m),
                        }
                    }
                }
            }
        }
    }
    base
}

/// Reports duplicate fields and misplaced `let`s in a block, recursively.
pub(super) fn check_block(diags: &mut Diagnostics, b: &Block, scenario_level: bool) {
    let mut seen: BTreeMap<&str, Span> = BTreeMap::new();
    for item in &b.items {
        match item {
            Item::Let(l) => diags.push(Diagnostic::new(
                Code::Misplaced,
                l.span,
                "`let` is only allowed at the top level of a file",
                "move this `let` out of the block",
            )),
            Item::Stmt(s) => {
                if let Some(first) = seen.get(s.head.name.as_str()) {
                    diags.push(
                        Diagnostic::duplicate_field(
                            s.head.span,
                            format!("`{}` is given twice", s.head.name),
                            "given again here",
                        )
                        .with_label(*first, "first given here"),
                    );
                } else {
                    seen.insert(&s.head.name, s.head.span);
                }
                if let Some(inner) = &s.block {
                    check_block(diags, inner, false);
                }
            }
        }
    }
    let _ = scenario_level;
}

pub(super) fn block_stmts(b: &Block) -> Vec<Stmt> {
    b.items
        .iter()
        .filter_map(|i| match i {
            Item::Stmt(s) => Some(s.clone()),
            Item::Let(_) => None,
        })
        .collect()
}

/// One form of a section: its leading field and the fields it owns.
type Form = (&'static str, &'static [&'static str]);

/// The sections whose fields come in alternative forms: per section, each
/// form's leading field and the fields that belong to it. A child (or a
/// `--set`) that gives one form's leading field replaces the parent's
/// other forms: `devices { positions [...] }` over a parent's `count ...`
/// and `height ...` drops those two, and `count` over `positions` drops
/// the positions.
const FORMS: &[(&str, &[Form])] = &[("devices", &[("count", &["count", "height"]), ("positions", &["positions"])])];

/// `base`'s fields of `head`'s section less those of the forms `over`
/// replaces (nothing when `over` gives no form's leading field, or several:
/// that is the block's own error).
fn drop_replaced_forms(head: &str, base: Vec<Stmt>, over: &[Stmt]) -> Vec<Stmt> {
    let Some((_, forms)) = FORMS.iter().find(|(h, _)| *h == head) else { return base };
    let given: Vec<usize> = (0..forms.len()).filter(|&k| over.iter().any(|s| s.head.name == forms[k].0)).collect();
    let [keep] = given[..] else { return base };
    base.into_iter()
        .filter(|b| !forms.iter().enumerate().any(|(k, f)| k != keep && f.1.contains(&b.head.name.as_str())))
        .collect()
}

/// Merges `over` into `base`: a statement replaces the one with the same
/// head, except that a bare block (`fleet { ... }`) merges field by field,
/// and a bare block over a reference (`model { weight 25 N }` over
/// `model zeng.rotary_wing`) overrides the definition's fields.
pub(super) fn merge(mut base: Vec<Stmt>, over: Vec<Stmt>) -> Vec<Stmt> {
    // The first statement of each head, by name: one lookup per statement
    // (a linear search made 100 000 statements take 29 s).
    let mut first: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for (i, b) in base.iter().enumerate() {
        first.entry(b.head.name.clone()).or_insert(i);
    }
    for s in over {
        match first.get(&s.head.name).copied() {
            Some(i) => {
                let b = &mut base[i];
                let bare = s.arg.is_none() && s.modifiers.is_empty();
                match (&b.block, &s.block) {
                    (Some(bb), Some(sb)) if bare => {
                        let over = block_stmts(sb);
                        let merged = merge(drop_replaced_forms(&s.head.name, block_stmts(bb), &over), over);
                        let span = sb.span;
                        b.block = Some(Block { items: merged.into_iter().map(Item::Stmt).collect(), span });
                    }
                    // `model { weight 25 N }` over `model zeng.rotary_wing`:
                    // the block overrides fields of the referenced definition.
                    (None, Some(_)) if bare && b.arg.is_some() => b.block = s.block,
                    _ => *b = s,
                }
            }
            None => {
                first.insert(s.head.name.clone(), base.len());
                base.push(s);
            }
        }
    }
    base
}
