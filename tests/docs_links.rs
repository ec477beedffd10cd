//! The documentation points only at what a reader of a checkout can open:
//! every relative link of README.md, ARCHITECTURE.md and docs/ (with its
//! `#anchor`, against the target's headings), every repository path cited
//! in backticks, and no file outside the repository (the design notes
//! the project was started from).

#![allow(clippy::disallowed_methods)]

mod common;

use common::manifest_dir;
use std::path::{Path, PathBuf};

/// The pages checked: the README, the architecture, and every page in
/// docs/ (the generated results pages included).
fn pages() -> Vec<PathBuf> {
    let root = manifest_dir();
    let mut v = vec![root.join("README.md"), root.join("ARCHITECTURE.md")];
    let mut stack = vec![root.join("docs")];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "md") {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

/// GitHub's anchor of a heading: lower case, punctuation dropped, spaces
/// as hyphens.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == ' ' || *c == '-' || *c == '_')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn anchors(text: &str) -> Vec<String> {
    let mut fenced = false;
    let mut v = Vec::new();
    for l in text.lines() {
        if l.starts_with("```") {
            fenced = !fenced;
        }
        if !fenced && l.starts_with('#') {
            v.push(slug(l.trim_start_matches('#')));
        }
    }
    v
}

/// The `(target)` of every `[text](target)` outside code.
fn links(text: &str) -> Vec<String> {
    let mut v = Vec::new();
    let mut fenced = false;
    for l in text.lines() {
        if l.starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        let mut rest = l;
        while let Some(i) = rest.find("](") {
            let tail = &rest[i + 2..];
            let Some(end) = tail.find(')') else { break };
            v.push(tail[..end].to_string());
            rest = &tail[end..];
        }
    }
    v
}

#[test]
fn every_relative_link_and_anchor_resolves() {
    let mut broken = Vec::new();
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        let dir = page.parent().unwrap();
        for l in links(&text) {
            if l.contains("://") || l.starts_with("mailto:") || l.is_empty() {
                continue;
            }
            let (file, anchor) = match l.split_once('#') {
                Some((f, a)) => (f, Some(a)),
                None => (l.as_str(), None),
            };
            let target = if file.is_empty() { page.clone() } else { dir.join(file) };
            if !target.exists() {
                broken.push(format!("{}: `{l}`: no such file", page.display()));
                continue;
            }
            if let Some(a) = anchor
                && target.extension().is_some_and(|x| x == "md")
                && !anchors(&std::fs::read_to_string(&target).unwrap()).iter().any(|h| h == a)
            {
                broken.push(format!("{}: `{l}`: no heading with that anchor", page.display()));
            }
        }
    }
    assert!(broken.is_empty(), "{} broken link(s):\n{}", broken.len(), broken.join("\n"));
}

/// Repository paths cited in backticks (`src/plan/links.rs`,
/// `scenarios/paper/table3.dlr`) exist; patterns and outputs are skipped.
#[test]
fn every_cited_repository_path_exists() {
    let root = manifest_dir();
    let dirs = ["src/", "docs/", "scenarios/", "stdlib/", "tests/", "examples/", "benches/", "grammar/", ".ci/"];
    let mut missing = Vec::new();
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        for (k, chunk) in text.split('`').enumerate() {
            if k % 2 == 0 || !dirs.iter().any(|d| chunk.starts_with(d)) {
                continue;
            }
            let path = chunk.split([' ', ':', '#']).next().unwrap_or(chunk).trim_end_matches(['.', ',']);
            let pattern = path.contains(['*', '<', '{', '[']) || path.contains("...") || path.ends_with('/');
            if !pattern && !Path::new(&root.join(path)).exists() {
                missing.push(format!("{}: `{path}`", page.display()));
            }
        }
    }
    assert!(missing.is_empty(), "{} cited path(s) missing:\n{}", missing.len(), missing.join("\n"));
}

#[test]
fn nothing_points_outside_the_repository() {
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        for word in ["MODEL-NOTES", "shared/design", "tracker issue"] {
            assert!(
                !text.contains(word),
                "{} cites `{word}`, which a reader of the repository cannot open",
                page.display()
            );
        }
    }
}

#[test]
fn the_slug_follows_github() {
    assert_eq!(slug(" PSO-offline and GA-offline"), "pso-offline-and-ga-offline");
    assert_eq!(
        slug("Readings (where the paper is silent or inconsistent)"),
        "readings-where-the-paper-is-silent-or-inconsistent"
    );
}
