//! Command-line interface: the only place that reads files, writes files
//! and prints. Everything else is the pure library.
#![allow(clippy::disallowed_methods, clippy::disallowed_macros)]

#[macro_use]
mod term;
mod bound;
mod ckpt;
mod export;
mod fig2;
mod io;
mod isac;
mod reproduce;
mod runner;
mod solve;
mod sweep;
mod train;
mod verify;

use clap::{Parser, Subcommand, ValueEnum};
use dlrc::diag::{self, Diagnostic};
use dlrc::{CompileOutput, Override};
use std::io::IsTerminal;
use std::path::PathBuf;

/// The exit codes, the same for every command (also in the README).
pub const EXIT_OK: i32 = 0;
/// The input is invalid: a scenario with errors, a JSON or schedule file
/// that is malformed, or a schedule that violates a constraint (`verify`).
pub const EXIT_INVALID: i32 = 1;
/// The command could not run as asked: a bad command line, a file that
/// cannot be read, an unknown or unavailable method, an output that cannot
/// be written (files, standard output or error).
pub const EXIT_CANNOT_RUN: i32 = 2;
/// `solve` finished, but a schedule violates a constraint.
pub const EXIT_VIOLATIONS: i32 = 3;
/// Interrupted (SIGINT); what was completed is said on standard error.
pub const EXIT_INTERRUPTED: i32 = 130;

const EXIT_CODES: &str = "Exit codes (every command):
  0    success
  1    invalid input: scenario errors, a malformed JSON or schedule file,
       or (verify) a schedule that violates a constraint
  2    cannot run: bad command line, unreadable input file, unknown or
       unavailable method, output that cannot be written
  3    solve finished, but a schedule violates a constraint
  130  interrupted (Ctrl-C); completed runs are kept and listed";

/// Set by Ctrl-C: no new run starts (`solve`, `reproduce`).
pub(crate) static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Ctrl-C stops starting runs and lets those in progress finish; a second
/// Ctrl-C stops at once.
fn install_interrupt() {
    use std::sync::atomic::Ordering;
    let _ = ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::SeqCst) {
            // A second Ctrl-C: stop at once (temporaries are removed by the
            // next run).
            term::err("interrupted again: stopping now\n");
            std::process::exit(EXIT_INTERRUPTED);
        }
        term::err("interrupted: finishing and writing the runs in progress (Ctrl-C again stops at once)\n");
    });
}

/// The worker threads of `solve` and `reproduce` (0: one per core), with
/// Ctrl-C installed; the exit code when they cannot start.
pub(crate) fn worker_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, i32> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build().map_err(|e| {
        errln!("error: cannot start worker threads: {e}");
        EXIT_CANNOT_RUN
    })?;
    install_interrupt();
    Ok(pool)
}

const SET_HELP: &str = "Override a scenario value with source syntax and units: `fleet.uavs=4`, `isac.sinr=>= 10 dB`, `fleet.uavs=sweep 1..3`";

#[derive(Parser)]
#[command(
    name = "dlrc",
    version,
    about = "Scenario compiler and optimizer for UAV data collection along power-line corridors under ISAC QoS",
    after_help = EXIT_CODES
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

/// What `solve` and `sweep` run: the methods, the seed, the overrides.
#[derive(clap::Args)]
struct Grid {
    /// The method (default: the scenario's `solver.method`).
    #[arg(long)]
    method: Option<String>,
    /// Several methods, comma-separated, each once.
    #[arg(long, value_delimiter = ',', conflicts_with = "method")]
    methods: Vec<String>,
    /// Run the methods of the scenario's `solver { compare [...] }`.
    #[arg(long, conflicts_with_all = ["method", "methods"])]
    compare: bool,
    /// Master seed (overrides the scenario's `seed`).
    #[arg(long)]
    seed: Option<u64>,
    #[arg(long = "set", value_name = "PATH=VALUE", help = SET_HELP)]
    set: Vec<String>,
}

impl Grid {
    fn solve_args(self, file: PathBuf, out: PathBuf) -> solve::SolveArgs {
        let Grid { method, methods, compare, seed, set } = self;
        solve::SolveArgs {
            file,
            method,
            methods,
            compare,
            out,
            seed,
            set,
            threads: None,
            shard: None,
            merge: false,
            no_bound: false,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Solve a scenario: every instance of its sweeps, with one method or
    /// several; writes schedule.json, schedule.csv, report.md and
    /// trajectory.svg per instance, verified constraint by constraint.
    #[command(after_help = EXIT_CODES)]
    Solve {
        /// The scenario (`.dlr`).
        #[arg(value_name = "FILE")]
        file: PathBuf,
        #[command(flatten)]
        grid: Grid,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Worker threads for independent instances, 1 to 256 (results do not depend on it).
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=dlrc::limits::MAX_THREADS as i64))]
        threads: Option<u16>,
        /// Run only shard I of K (0-based) of the instance x method grid,
        /// skipping runs already finished in OUT; writes no comparison
        /// (`--merge` does). For cluster sweeps (`dlrc sweep`).
        #[arg(long, value_name = "I/K", value_parser = solve::Shard::parse, conflicts_with = "merge")]
        shard: Option<solve::Shard>,
        /// Solve nothing: merge the finished runs in OUT (of every shard) into
        /// the comparison, re-verifying each; byte-identical to a local run.
        #[arg(long)]
        merge: bool,
        /// Write the comparison without the proven lower bounds (a branch
        /// and bound over visiting orders per instance: under a second on
        /// the paper's scenarios, a MIP where it stops at its limit).
        #[arg(long)]
        no_bound: bool,
    },
    /// Train MAPPO (the paper's DRL-SDR) on each instance of a scenario:
    /// checkpoints (safetensors and JSON), train.csv and convergence.svg in
    /// OUT/<scenario>/[instance], every --every episodes and at the end;
    /// --resume goes on from the checkpoint, bit for bit; a directory that
    /// holds a training needs --resume or --force.
    #[command(after_help = EXIT_CODES)]
    Train {
        /// The scenario (`.dlr`).
        #[arg(value_name = "FILE")]
        file: PathBuf,
        #[arg(long, default_value = "out/train")]
        out: PathBuf,
        /// Episodes in all (default: the scenario's `solver mappo { episodes }`).
        #[arg(long)]
        episodes: Option<u64>,
        /// Master seed (overrides the scenario's `seed`; keys the learner).
        #[arg(long)]
        seed: Option<u64>,
        /// Go on from OUT's checkpoint (refused, with the reason, where its
        /// policy, state and train.csv do not belong together).
        #[arg(long, conflicts_with = "force")]
        resume: bool,
        /// Train afresh where OUT already holds a training, replacing it.
        #[arg(long)]
        force: bool,
        /// Write the checkpoint every N episodes (and at the end).
        #[arg(long, default_value_t = 100)]
        every: u64,
        /// Train this many learner seeds (OUT/.../seed-k each) and plot the
        /// mean and range over them.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1000))]
        seeds: u64,
        /// The learning method: `mappo` (DRL-SDR) or `drl-sc` (its
        /// separate-radar hardware and options).
        #[arg(long, default_value = "mappo", value_parser = ["mappo", "drl-sdr", "drl-sc"])]
        method: String,
        /// Where the PPO updates run (default: the scenario's `backend`):
        /// pure Rust on faer, or libtorch (a build with `--features tch`).
        #[arg(long, value_parser = ["faer", "tch"])]
        backend: Option<String>,
        /// libtorch's device for `--backend tch` (default: the scenario's
        /// `device`, auto: CUDA when libtorch sees it, else the CPU).
        #[arg(long, value_parser = ["auto", "cpu", "cuda"])]
        device: Option<String>,
        #[arg(long = "set", value_name = "PATH=VALUE", help = SET_HELP)]
        set: Vec<String>,
    },
    /// Write a cluster job for a scenario's whole grid (instances x methods):
    /// a Slurm job array whose tasks each run one shard (`solve --shard`),
    /// and a dependent job that merges them (`solve --merge`).
    #[command(after_help = EXIT_CODES)]
    Sweep {
        /// The scenario (`.dlr`).
        #[arg(value_name = "FILE")]
        file: PathBuf,
        /// The scheduler to write for (only `slurm`).
        #[arg(long, value_name = "SCHEDULER", default_value = "slurm")]
        emit: String,
        /// Tasks in the job array (default: one per run, at most 1000).
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=100_000))]
        array_size: Option<u32>,
        /// The results directory (shared by every task; the scripts go to OUT/slurm).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Slurm's time limit per task and for the merge (`02:00:00`, `1-12:00:00`, minutes).
        #[arg(long, value_name = "TIME", value_parser = sweep::slurm_time)]
        time: Option<String>,
        /// Slurm's memory per task and for the merge (`4G`, `500M`).
        #[arg(long, value_name = "SIZE", value_parser = sweep::slurm_mem)]
        mem: Option<String>,
        #[command(flatten)]
        grid: Grid,
    },
    /// Reproduce the paper's evaluation: Table III, Fig. 3, Fig. 4 (Fig. 2
    /// needs DRL-SDR) and a sensitivity study over the readings, on the
    /// shipped scenarios with several layout seeds and every method this
    /// build runs. Each finished run is appended to OUT/<target>/runs.jsonl,
    /// so an interrupted reproduction (even `kill -9`) goes on where it
    /// stopped when started again; then writes per target a Markdown page
    /// (ours beside the paper's), SVG plots and runs.csv, and with `all` a
    /// results page.
    #[command(after_help = EXIT_CODES)]
    Reproduce {
        /// What to reproduce.
        #[arg(value_name = "TARGET", default_value = "all", value_parser = ["table3", "fig2", "fig3", "fig4", "sensitivity", "all"])]
        target: String,
        /// A small grid (one layout seed, fewer sweep points, short searches), for CI and a first look.
        #[arg(long)]
        quick: bool,
        /// Output directory (results files, pages, plots).
        #[arg(long, default_value = "out/reproduce")]
        out: PathBuf,
        /// Where `all` writes its results page (default OUT/results.md); image links are made relative to it.
        #[arg(long, value_name = "PATH")]
        page: Option<PathBuf>,
        /// Worker threads, 1 to 256 (results do not depend on it).
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..=dlrc::limits::MAX_THREADS as i64))]
        threads: Option<u16>,
        /// Also run the learning methods (mappo, drl-sc): each trains on every instance (Table III's 30 runs: about an hour on 2 cores); and Fig. 2, 5 learner seeds at M = 3, each kept in OUT/fig2/seed-k. Without it, learner runs already in OUT are shown and none is trained.
        #[arg(long)]
        learners: bool,
        /// Train Fig. 2's seeds afresh instead of going on from their checkpoints (which a regenerated page otherwise reuses).
        #[arg(long)]
        retrain: bool,
    },
    /// Print the proven lower bound on the propulsion energy of every
    /// feasible schedule, per instance (the order bound, or the MILP bound
    /// model where it stops at its limit; docs/milp.md), beside the
    /// straight-line bound.
    #[command(after_help = EXIT_CODES)]
    Bound {
        /// The scenario (`.dlr`).
        #[arg(value_name = "FILE")]
        file: PathBuf,
        /// The bound of the instance as this method flies it (drl-sc: with
        /// its separate radar's mass and power); default the scenario's own
        /// hardware.
        #[arg(long, value_name = "NAME")]
        method: Option<String>,
        #[arg(long = "set", value_name = "PATH=VALUE", help = SET_HELP)]
        set: Vec<String>,
    },
    /// Re-check a schedule against every constraint of P1; exit 1 on any violation.
    #[command(after_help = EXIT_CODES)]
    Verify {
        /// The schedule (`schedule.json` written by `dlrc solve`).
        #[arg(value_name = "SCHEDULE")]
        schedule: PathBuf,
        /// Also check that the schedule's instance is the scenario's.
        #[arg(long, value_name = "FILE")]
        scenario: Option<PathBuf>,
        #[arg(long = "set", value_name = "PATH=VALUE", help = SET_HELP)]
        set: Vec<String>,
    },
    /// Export a verified schedule for the tools missions are flown and
    /// viewed with: QGroundControl `.plan` files (one per UAV), GeoJSON, or
    /// KML with a `gx:Track` per UAV (docs/export.md).
    #[command(after_help = EXIT_CODES)]
    Export {
        /// The schedule (`schedule.json` written by `dlrc solve`).
        #[arg(value_name = "SCHEDULE")]
        schedule: PathBuf,
        /// The format: qgc, geojson or kml.
        #[arg(long, value_name = "FORMAT")]
        to: String,
        /// The geodetic origin of the local frame, `LAT,LON[,ALT]` in degrees
        /// and metres (default: the scenario's `corridor { origin ... }`).
        #[arg(long, value_name = "LAT,LON[,ALT]", allow_hyphen_values = true)]
        origin: Option<String>,
        /// The directory to write into, for every format: uav-1.plan, ...
        /// (qgc), mission.geojson or mission.kml (default: the schedule's
        /// own directory); a file name is refused.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The mission's start time (RFC 3339), for the KML timestamps.
        #[arg(long, value_name = "TIME", default_value = dlrc::export::DEFAULT_START)]
        start: String,
        /// Metres between the UAVs' take-off (and landing) pads, side by
        /// side square to the start-goal line (default: the scenario's
        /// separation, at least 5 m).
        #[arg(long, value_name = "METRES", allow_hyphen_values = true)]
        pad_spacing: Option<f64>,
        /// The take-off climb's vertical speed in m/s (default 3, PX4's).
        #[arg(long, value_name = "M/S", allow_hyphen_values = true)]
        climb_rate: Option<f64>,
        /// The landing descent's vertical speed in m/s (default 1.5, PX4's).
        #[arg(long, value_name = "M/S", allow_hyphen_values = true)]
        descent_rate: Option<f64>,
    },
    /// Solve a JSON array of lower-layer link instances (docs/isac.md).
    #[command(after_help = EXIT_CODES)]
    Isac {
        /// The link instances (a JSON array).
        #[arg(value_name = "FILE")]
        file: PathBuf,
        #[arg(long, value_enum, default_value = "reduced")]
        method: IsacMethod,
        /// Write the results here instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Check a scenario: exit 0 when valid, 1 with diagnostics otherwise.
    #[command(after_help = EXIT_CODES)]
    Check {
        /// The scenario (`.dlr`).
        #[arg(value_name = "FILE")]
        file: PathBuf,
        #[arg(long = "set", value_name = "PATH=VALUE", help = SET_HELP)]
        set: Vec<String>,
    },
    /// Compile a scenario to its elaborated IR (every instance of its sweeps).
    #[command(after_help = EXIT_CODES)]
    Compile {
        /// The scenario (`.dlr`).
        #[arg(value_name = "FILE")]
        file: PathBuf,
        #[arg(long, value_enum, default_value = "ron")]
        emit: Emit,
        /// Write here instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long = "set", value_name = "PATH=VALUE", help = SET_HELP)]
        set: Vec<String>,
    },
}

/// Runs the CLI; returns the process exit code.
pub fn main() -> i32 {
    let code = run();
    // Output that could not be written is a failure, whatever the command did.
    if term::failed() { EXIT_CANNOT_RUN } else { code }
}

/// Where a newcomer starts, above the list of commands.
const START_HERE: &str = "Start here:
  dlrc check scenarios/quickstart.dlr     compile a scenario, report every mistake
  dlrc solve scenarios/quickstart.dlr     plan, verify, write out/quickstart/
  dlrc solve scenarios/paper/table3.dlr --compare    the paper's Table III
The language: docs/language.md; the methods: docs/methods.md (or `dlrc solve --help`).";

/// The command line, with what only the catalogue knows filled in: the
/// method names in `--method`'s help.
fn command() -> clap::Command {
    use clap::CommandFactory;
    let names: Vec<String> = dlrc::catalogue::METHODS
        .iter()
        .map(|m| match m.unavailable_reason() {
            None => m.name.to_string(),
            Some(_) => format!("{} (not in this build)", m.name),
        })
        .collect();
    let method_help =
        format!("The method (default: the scenario's `solver.method`): {}; docs/methods.md", names.join(", "));
    let with_methods = |c: clap::Command| c.mut_arg("method", |a| a.help(method_help.clone()));
    Cli::command().before_help(START_HERE).mut_subcommand("solve", with_methods).mut_subcommand("sweep", with_methods)
}

fn run() -> i32 {
    use clap::FromArgMatches;
    let cli = match command().try_get_matches().and_then(|m| Cli::from_arg_matches(&m)) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_CANNOT_RUN } else { EXIT_OK };
            let text =
                if std::io::stderr().is_terminal() { e.render().ansi().to_string() } else { e.render().to_string() };
            if e.use_stderr() {
                term::err(&text)
            } else {
                term::out(&text)
            }
            return code;
        }
    };
    match cli.command {
        Command::Solve { file, grid, out, threads, shard, merge, no_bound } => solve::run(solve::SolveArgs {
            threads: threads.map(usize::from),
            shard,
            merge,
            no_bound,
            ..grid.solve_args(file, out)
        }),
        Command::Train { file, out, episodes, seed, resume, force, every, seeds, method, backend, device, set } => {
            train::run(train::TrainArgs {
                file,
                out,
                episodes,
                seed,
                start: match (resume, force) {
                    (true, _) => ckpt::Start::Resume,
                    (false, true) => ckpt::Start::Force,
                    (false, false) => ckpt::Start::Fresh,
                },
                every,
                seeds,
                method,
                backend,
                device,
                set,
            })
        }
        Command::Sweep { file, emit, array_size, out, time, mem, grid } => sweep::run(sweep::SweepArgs {
            solve: grid.solve_args(file, out),
            emit,
            array_size: array_size.map(|n| n as usize),
            time,
            mem,
        }),
        Command::Reproduce { target, quick, out, page, threads, learners, retrain } => {
            reproduce::run(reproduce::ReproduceArgs {
                target,
                quick,
                out,
                page,
                threads: threads.map(usize::from),
                learners,
                retrain,
            })
        }
        Command::Export { schedule, to, origin, out, start, pad_spacing, climb_rate, descent_rate } => {
            export::run(export::ExportArgs { schedule, to, origin, out, start, pad_spacing, climb_rate, descent_rate })
        }
        Command::Bound { file, method, set } => bound::bound(&file, method.as_deref(), &set),
        Command::Verify { schedule, scenario, set } => verify::verify(&schedule, scenario.as_deref(), &set),
        Command::Isac { file, method, out } => isac::isac(
            &file,
            match method {
                IsacMethod::Reduced => "reduced",
                IsacMethod::Span => "span",
                IsacMethod::Full => "full",
            },
            out.as_deref(),
        ),
        Command::Check { file, set } => match compile_checked(&file, &set) {
            Err(code) => code,
            Ok(out) => {
                errln!(
                    "ok: {} ({} instance{})",
                    file.display(),
                    out.instances.len(),
                    if out.instances.len() == 1 { "" } else { "s" }
                );
                EXIT_OK
            }
        },
        Command::Compile { file, emit, out, set } => {
            let res = match compile_checked(&file, &set) {
                Ok(o) => o,
                Err(code) => return code,
            };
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
                    errln!("error: cannot serialise the IR: {e}");
                    return EXIT_CANNOT_RUN;
                }
            };
            match out {
                None => {
                    term::out(&text);
                    EXIT_OK
                }
                Some(p) => match io::write_atomic(&p, text.as_bytes()) {
                    Ok(()) => EXIT_OK,
                    Err(e) => {
                        errln!("error: cannot write {}: {e}", p.display());
                        EXIT_CANNOT_RUN
                    }
                },
            }
        }
    }
}

/// Compiles `file` with the overrides; `Err` is the exit code after the
/// message (an unreadable file or a malformed `--set`).
pub(crate) fn compile_file(file: &std::path::Path, set: &[String]) -> Result<CompileOutput, i32> {
    let mut overrides = Vec::new();
    for s in set {
        match Override::parse(s) {
            Ok(o) => overrides.push(o),
            Err(e) => {
                errln!("error: --set {e}");
                return Err(EXIT_CANNOT_RUN);
            }
        }
    }
    // The scenario itself must be readable: say so plainly (imports that
    // cannot be read are diagnostics at the `import` line).
    if let Err(e) = io::read_bounded(file, dlrc::source::MAX_SOURCE_BYTES) {
        errln!("error: cannot read {}: {e}", file.display());
        return Err(EXIT_CANNOT_RUN);
    }
    let root = io::path_key(file);
    Ok(dlrc::compile(&root, &io::FsLoader, &overrides))
}

/// Compiles `file` with `--set` overrides and prints the diagnostics;
/// `Err` is the exit code when it cannot be used (unreadable, or errors).
pub(crate) fn compile_checked(file: &std::path::Path, set: &[String]) -> Result<CompileOutput, i32> {
    let res = compile_file(file, set)?;
    report(&res);
    if res.has_errors() {
        return Err(EXIT_INVALID);
    }
    Ok(res)
}

pub(crate) fn report(out: &CompileOutput) {
    let color = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
    let diags: Vec<Diagnostic> = out.diagnostics.clone();
    if diags.is_empty() {
        return;
    }
    // A method this build lacks is one line each, not a box: the same
    // warning comes with every command on a scenario that compares it.
    let (short, boxed): (Vec<Diagnostic>, Vec<Diagnostic>) =
        diags.iter().cloned().partition(|d| d.code == diag::Code::MethodNotBuilt);
    if !boxed.is_empty() {
        term::err(&diag::render(&out.db, &boxed, color));
    }
    for d in &short {
        errln!("{}", diag::render_short(&out.db, d));
    }
    let errors = diags.iter().filter(|d| d.is_error()).count();
    let warnings = diags.len() - errors;
    if errors > 0 {
        errln!("{errors} error{}, {warnings} warning{}", plural(errors), plural(warnings));
    }
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}
