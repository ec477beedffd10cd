//! Property test: mutated scenarios (byte edits, truncations, token swaps)
//! give either an IR or diagnostics, never a panic.

#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, dlr_files, manifest_dir};
use proptest::prelude::*;

fn sources() -> Vec<(String, String)> {
    let dir = manifest_dir();
    let mut out: Vec<(String, String)> = dlr_files(&dir.join("scenarios"))
        .into_iter()
        .map(|f| {
            let p = format!("scenarios/{f}");
            let t = std::fs::read_to_string(dir.join(&p)).unwrap();
            (p, t)
        })
        .collect();
    for (p, t) in dlrc::source::STDLIB {
        out.push((format!("mutated/{}.dlr", p.replace('/', "_")), t.to_string()));
    }
    out
}

#[derive(Debug, Clone)]
enum Mutation {
    Truncate(usize),
    SetByte(usize, u8),
    Delete(usize, usize),
    Insert(usize, String),
    SwapTokens(usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let tokens = prop::sample::select(vec![
        "{",
        "}",
        "(",
        ")",
        "[",
        "]",
        ",",
        "..",
        "sweep",
        "-",
        "dB",
        "m/s",
        "1e308",
        "99999999999999999999",
        "\"",
        "//",
        "/*",
        "import",
        "let x = ",
        "extends",
        ">=",
        "\n",
        "\u{0}",
        "é",
        "∞",
    ]);
    prop_oneof![
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::SetByte(i, b)),
        (any::<usize>(), 1usize..40).prop_map(|(i, n)| Mutation::Delete(i, n)),
        (any::<usize>(), tokens).prop_map(|(i, t)| Mutation::Insert(i, t.to_string())),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapTokens(a, b)),
    ]
}

fn apply(text: &str, muts: &[Mutation]) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    for m in muts {
        let n = b.len().max(1);
        match m {
            Mutation::Truncate(i) => b.truncate(i % n),
            Mutation::SetByte(i, v) => {
                if !b.is_empty() {
                    let i = i % b.len();
                    b[i] = *v;
                }
            }
            Mutation::Delete(i, k) => {
                let i = i % n;
                let j = (i + k).min(b.len());
                if i < j {
                    b.drain(i..j);
                }
            }
            Mutation::Insert(i, t) => {
                let i = i % (b.len() + 1);
                b.splice(i..i, t.bytes());
            }
            Mutation::SwapTokens(x, y) => {
                let s = String::from_utf8_lossy(&b).into_owned();
                let mut toks: Vec<&str> = s.split(' ').collect();
                if toks.len() > 1 {
                    let (i, j) = (x % toks.len(), y % toks.len());
                    toks.swap(i, j);
                }
                b = toks.join(" ").into_bytes();
            }
        }
    }
    b
}

struct Mutated {
    name: String,
    bytes: Vec<u8>,
    inner: DirLoader,
}

impl dlrc::source::Loader for Mutated {
    fn load(&self, path: &str) -> Result<String, dlrc::source::LoadError> {
        if path == self.name { dlrc::source::decode_source(self.bytes.clone()) } else { self.inner.load(path) }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, .. ProptestConfig::default() })]
    #[test]
    fn mutated_scenarios_never_panic(which in any::<usize>(), muts in prop::collection::vec(mutation(), 1..6)) {
        let srcs = sources();
        let (name, text) = &srcs[which % srcs.len()];
        let bytes = apply(text, &muts);
        let loader = Mutated { name: name.clone(), bytes, inner: DirLoader { root: manifest_dir().to_path_buf() } };
        let out = dlrc::compile(name, &loader, &[]);
        // Either instances or at least one error; and rendering never panics.
        prop_assert!(!out.instances.is_empty() || out.has_errors() || out.diagnostics.iter().any(|d| !d.is_error()));
        let _ = dlrc::diag::render(&out.db, &out.diagnostics, false);
    }
}
