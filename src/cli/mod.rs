//! Command-line interface: the only place that reads files, writes files
//! and prints. Everything else is the pure library.
#![allow(clippy::disallowed_methods, clippy::disallowed_macros)]

mod io;
mod solve;

use clap::{Parser, Subcommand, ValueEnum};
use dlrc::diag::{self, Diagnostic};
use dlrc::{CompileOutput, Override};
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "dlrc",
    version,
    about = "Scenario compiler and optimizer for UAV data collection along power-line corridors under ISAC QoS"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Emit {
    Ron,
    Json,
}

#[derive(Clone, Copy, ValueEnum)]
enum IsacMethod {
    /// The exact reduced dual (default).
    Reduced,
    /// The SDR on Clarabel restricted to span{a_k, g}.
    Span,
    /// The full L x L SDR on Clarabel.
    Full,
}

#[derive(Subcommand)]
enum Command {
    /// Solve a scenario: every instance of its sweeps, with one method or
    /// several; writes schedule.json, schedule.csv, report.md and
    /// trajectory.svg per instance, verified constraint by constraint.
    Solve {
        file: PathBuf,
        /// The method (default: the scenario's `solver.method`).
        #[arg(long)]
        method: Option<String>,
        /// Several methods, comma-separated (default: the scenario's `compare`).
        #[arg(long, value_delimiter = ',')]
        methods: Vec<String>,
        /// Run the methods of the scenario's `solver { compare [...] }`.
        #[arg(long, conflicts_with_all = ["method", "methods"])]
        compare: bool,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Master seed (overrides the scenario's `seed`).
        #[arg(long)]
        seed: Option<u64>,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Worker threads for independent instances (results do not depend on it).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Re-check a schedule against every constraint of P1; exit 1 on any violation.
    Verify {
        schedule: PathBuf,
        /// Also check that the schedule's instance is the scenario's.
        #[arg(long)]
        scenario: Option<PathBuf>,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
    /// Solve a JSON array of lower-layer link instances (docs/isac.md).
    Isac {
        file: PathBuf,
        #[arg(long, value_enum, default_value = "reduced")]
        method: IsacMethod,
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Check a scenario: exit 0 when valid, 1 with diagnostics otherwise.
    Check {
        file: PathBuf,
        /// Override a value: `--set fleet.uavs=4` (units checked as in source).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
    /// Compile a scenario to its elaborated IR (every instance of its sweeps).
    Compile {
        file: PathBuf,
        #[arg(long, value_enum, default_value = "ron")]
        emit: Emit,
        /// Write here instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
}

/// Runs the CLI; returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    match cli.command {
        Command::Solve { file, method, methods, compare, out, seed, set, threads } => {
            solve::run(solve::SolveArgs { file, method, methods, compare, out, seed, set, threads })
        }
        Command::Verify { schedule, scenario, set } => solve::verify(&schedule, scenario.as_deref(), &set),
        Command::Isac { file, method, out } => solve::isac(
            &file,
            match method {
                IsacMethod::Reduced => "reduced",
                IsacMethod::Span => "span",
                IsacMethod::Full => "full",
            },
            out.as_deref(),
        ),
        Command::Check { file, set } => {
            let Some(out) = compile_file(&file, &set) else {
                return 2;
            };
            report(&out);
            if out.has_errors() {
                1
            } else {
                eprintln!(
                    "ok: {} ({} instance{})",
                    file.display(),
                    out.instances.len(),
                    if out.instances.len() == 1 { "" } else { "s" }
                );
                0
            }
        }
        Command::Compile { file, emit, out, set } => {
            let Some(res) = compile_file(&file, &set) else {
                return 2;
            };
            report(&res);
            if res.has_errors() {
                return 1;
            }
            let text = match emit {
                Emit::Ron => {
                    ron::ser::to_string_pretty(&res.instances, ron::ser::PrettyConfig::new().indentor("  ".to_string()))
                        .map_err(|e| e.to_string())
                }
                Emit::Json => serde_json::to_string_pretty(&res.instances).map_err(|e| e.to_string()),
            };
            let text = match text {
                Ok(t) => t + "\n",
                Err(e) => {
                    eprintln!("error: cannot serialise the IR: {e}");
                    return 1;
                }
            };
            match out {
                None => {
                    print!("{text}");
                    0
                }
                Some(p) => match io::write_atomic(&p, text.as_bytes()) {
                    Ok(()) => 0,
                    Err(e) => {
                        eprintln!("error: cannot write {}: {e}", p.display());
                        1
                    }
                },
            }
        }
    }
}

pub(crate) fn compile_file(file: &std::path::Path, set: &[String]) -> Option<CompileOutput> {
    let mut overrides = Vec::new();
    for s in set {
        match Override::parse(s) {
            Ok(o) => overrides.push(o),
            Err(e) => {
                eprintln!("error: --set {e}");
                return None;
            }
        }
    }
    let root = io::path_key(file);
    Some(dlrc::compile(&root, &io::FsLoader, &overrides))
}

pub(crate) fn report(out: &CompileOutput) {
    let color = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
    let diags: Vec<Diagnostic> = out.diagnostics.clone();
    if diags.is_empty() {
        return;
    }
    eprint!("{}", diag::render(&out.db, &diags, color));
    let errors = diags.iter().filter(|d| d.is_error()).count();
    let warnings = diags.len() - errors;
    if errors > 0 {
        eprintln!("{errors} error{}, {warnings} warning{}", plural(errors), plural(warnings));
    }
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}
