//! dlrc: a declarative scenario compiler and optimizer for UAV data
//! collection along power-line corridors under ISAC QoS guarantees.
//!
//! The library is the pure core: it never touches files or terminals
//! (see ARCHITECTURE.md). Start with [`compile`] (source to [`ir::ScenarioIr`]).

// Diagnostics are large on purpose (labels, notes, help) and travel on the
// cold error path only.
#![allow(clippy::result_large_err)]
// The numeric kernels index several arrays in step; iterator chains would
// hide the algebra.
#![allow(clippy::needless_range_loop)]

pub mod catalogue;
pub mod diag;
pub mod env;
pub mod export;
pub mod fs;
pub mod ir;
pub mod isac;
pub mod keys;
pub mod limits;
pub mod methods;
pub mod model;
pub mod outcome;
pub mod paper;
pub mod plan;
pub mod precheck;
pub mod report;
pub mod reproduce;
pub mod runs;
pub mod schedule;
pub mod sema;
pub mod sim;
pub mod source;
pub mod syntax;
pub mod units;
pub mod verify;

pub use sema::{CompileOutput, FieldSpans, Override};

/// The optional features this build has (`sdp`: the lower layer's Clarabel
/// SDP forms; `milp`: HiGHS; `tch`: libtorch), for the bindings and reports
/// to say what runs here.
pub const FEATURES: &[&str] = &[
    #[cfg(feature = "sdp")]
    "sdp",
    #[cfg(feature = "milp")]
    "milp",
    #[cfg(feature = "tch")]
    "tch",
];

/// Compiles the file at `root`: the front-end ([`sema::compile`]), then the
/// feasibility pre-checks ([`precheck`]).
pub fn compile(root: &str, loader: &dyn source::Loader, overrides: &[Override]) -> CompileOutput {
    let mut out = sema::compile(root, loader, overrides);
    precheck::attach(&mut out);
    out
}

/// [`compile`] on source text given directly (the root file need not exist).
pub fn compile_source(name: &str, text: &str, loader: &dyn source::Loader, overrides: &[Override]) -> CompileOutput {
    let mut out = sema::compile_source(name, text, loader, overrides);
    precheck::attach(&mut out);
    out
}
