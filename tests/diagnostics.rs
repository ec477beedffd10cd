//! Bad-input cases: every `tests/diagnostics/NAME.dlr` is compiled and its
//! rendered diagnostics compared with `tests/diagnostics/NAME.snap` beside
//! it. Update the expectations with `INSTA_UPDATE=always cargo test`.

#![allow(clippy::disallowed_methods)]

mod common;

use common::{DirLoader, dlr_files, manifest_dir};

fn render_case(dir: &std::path::Path, name: &str) -> (String, usize) {
    let loader = DirLoader { root: dir.to_path_buf() };
    let out = dlrc::compile(name, &loader, &[]);
    (dlrc::diag::render(&out.db, &out.diagnostics, false), out.diagnostics.len())
}

#[test]
fn every_bad_input_has_its_expected_diagnostic() {
    let dir = manifest_dir().join("tests/diagnostics");
    let mut cases = dlr_files(&dir);
    cases.push("huge-file.dlr".into()); // generated: 10 MB
    assert!(cases.len() >= 25, "only {} cases", cases.len());
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path(&dir);
    settings.set_prepend_module_to_snapshot(false);
    settings.set_omit_expression(true);
    let mut failed: Vec<String> = Vec::new();
    for case in cases {
        // Cases about the Clarabel forms hold only with the `sdp` feature.
        let text = std::fs::read_to_string(dir.join(&case)).unwrap_or_default();
        if text.starts_with("// needs: sdp") && !cfg!(feature = "sdp") {
            continue;
        }
        let (rendered, n) = render_case(&dir, &case);
        assert!(n > 0, "{case}: no diagnostic at all");
        let name = case.trim_end_matches(".dlr").to_string();
        settings.set_input_file(dir.join(&case));
        // Each case is checked even when an earlier one fails: every
        // mismatch is written (`.snap.new`) and listed at the end.
        let ok = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            settings.bind(|| insta::assert_snapshot!(name.clone(), rendered.clone()))
        }));
        if ok.is_err() {
            failed.push(case);
        }
    }
    assert!(failed.is_empty(), "{} diagnostic case(s) differ from their snapshot: {failed:?}", failed.len());
}

#[test]
fn every_error_has_a_location_in_a_real_file() {
    let dir = manifest_dir().join("tests/diagnostics");
    for case in dlr_files(&dir) {
        let loader = DirLoader { root: dir.clone() };
        let out = dlrc::compile(&case, &loader, &[]);
        for d in &out.diagnostics {
            let f = out.db.file(d.primary.span.file);
            assert!(d.primary.span.start <= f.text.len(), "{case}: span outside its file");
            let short = dlrc::diag::render_short(&out.db, d);
            assert!(short.contains(':'), "{short}");
        }
    }
}
