//! dlrc: a declarative scenario compiler and optimizer for UAV data
//! collection along power-line corridors under ISAC QoS guarantees.
//!
//! The library is the pure core: it never touches files or terminals
//! (see ARCHITECTURE.md). Start with [`compile`] (source to [`ir::ScenarioIr`]).

// Diagnostics are large on purpose (labels, notes, help) and travel on the
// cold error path only.
#![allow(clippy::result_large_err)]

pub mod diag;
pub mod ir;
pub mod isac;
pub mod model;
pub mod sema;
pub mod source;
pub mod syntax;

pub use sema::{CompileOutput, Override, compile, compile_source};
