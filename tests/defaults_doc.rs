//! docs/defaults.md states every default of the field table
//! (`sema::fields`) and of the method registry, as the code has it.
#![allow(clippy::disallowed_methods)]

mod common;

fn doc() -> String {
    std::fs::read_to_string(common::manifest_dir().join("docs/defaults.md")).unwrap()
}

#[test]
fn every_field_default_is_documented_as_the_code_has_it() {
    let doc = doc();
    for f in dlrc::sema::fields::FIELDS.iter().filter(|f| f.default.is_some()) {
        let parent = f.path.rsplit_once('.').map(|(p, _)| p).unwrap_or(f.path);
        let row = doc
            .lines()
            .filter(|l| l.starts_with('|'))
            .find(|l| l.contains(&format!("`{}`", f.path)) || l.contains(&format!("`{parent}`")))
            .unwrap_or_else(|| panic!("docs/defaults.md has no row for `{}`", f.path));
        assert!(row.contains(f.default_doc), "`{}`: the row says {row:?}, the code {:?}", f.path, f.default_doc);
    }
}

#[test]
fn every_method_option_default_is_documented() {
    use dlrc::catalogue::{METHODS, OptDefault};
    let doc = doc();
    for m in METHODS {
        for o in m.options {
            let rows: Vec<&str> = doc
                .lines()
                .filter(|l| l.starts_with(&format!("| {}", m.name)) || l.contains(&format!(", {} |", m.name)))
                .collect();
            let row = rows
                .iter()
                .find(|l| l.contains(&format!("`{}`", o.name)))
                .unwrap_or_else(|| panic!("docs/defaults.md documents no option `{}` of `{}`", o.name, m.name));
            let shown = match o.default {
                OptDefault::Int(i) => i.to_string(),
                OptDefault::Float(x) => format!("{x}"),
                OptDefault::Symbol("") => "empty".to_string(),
                OptDefault::Symbol(s) => format!("`{s}`"),
            };
            let alt = match o.default {
                OptDefault::Float(x) if x >= 1e4 => format!("{x:e}"),
                _ => shown.clone(),
            };
            assert!(row.contains(&shown) || row.contains(&alt), "`{}.{}`: {row:?} lacks {shown}", m.name, o.name);
            // An option read only under others says under which.
            for c in o.active_when {
                assert!(
                    row.contains(&c.describe()),
                    "`{}.{}`: {row:?} does not say it is read with {} only",
                    m.name,
                    o.name,
                    c.describe()
                );
            }
        }
    }
}

#[test]
fn every_count_default_is_documented() {
    let doc = doc();
    for c in dlrc::sema::fields::COUNTS {
        let Some(d) = c.default else { continue };
        let parent = c.path.rsplit_once('.').map(|(p, _)| p).unwrap_or(c.path);
        let row = doc
            .lines()
            .filter(|l| l.starts_with('|'))
            .find(|l| l.contains(&format!("`{}`", c.path)) || l.contains(&format!("`{parent}`")))
            .unwrap_or_else(|| panic!("docs/defaults.md has no row for `{}`", c.path));
        assert!(row.contains(&d.to_string()), "`{}`: {row:?} lacks {d}", c.path);
    }
}
