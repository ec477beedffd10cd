//! `dlrc sweep FILE --emit slurm`: a scenario's grid as a Slurm job array
//! (each task runs `dlrc solve --shard i/k` into a shared results
//! directory) and a dependent job that merges the shards into the
//! comparison (`dlrc solve --merge`). Resubmitting skips finished runs.

use super::io::write_atomic;
use super::solve::{SolveArgs, grid};
use super::{EXIT_CANNOT_RUN, EXIT_OK};
use std::path::{Path, PathBuf};

/// The arguments of `dlrc sweep`.
pub struct SweepArgs {
    pub solve: SolveArgs,
    pub emit: String,
    pub array_size: Option<usize>,
}

/// The most tasks a default array has (clusters cap `MaxArraySize`, often at 1001).
const DEFAULT_MAX_TASKS: usize = 1000;

/// A word for a POSIX shell, single-quoted.
fn sh(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn absolute(p: &Path) -> std::io::Result<PathBuf> {
    std::fs::canonicalize(p)
}

pub fn run(args: SweepArgs) -> i32 {
    if args.emit != "slurm" {
        errln!("error: unknown scheduler `{}`; `--emit slurm` is the one dlrc writes", args.emit);
        return EXIT_CANNOT_RUN;
    }
    let jobs = match grid(&args.solve) {
        Ok(j) => j,
        Err(code) => return code,
    };
    if jobs.is_empty() {
        errln!("error: the scenario has no runs");
        return EXIT_CANNOT_RUN;
    }
    let a = &args.solve;
    let tasks = args.array_size.unwrap_or(DEFAULT_MAX_TASKS).clamp(1, jobs.len());
    let slurm_dir = a.out.join("slurm");
    if let Err(e) = std::fs::create_dir_all(slurm_dir.join("logs")) {
        errln!("error: cannot create {}: {e}", slurm_dir.join("logs").display());
        return EXIT_CANNOT_RUN;
    }
    let paths = (|| -> std::io::Result<(PathBuf, PathBuf, PathBuf)> {
        Ok((std::env::current_exe()?, absolute(&a.file)?, absolute(&a.out)?))
    })();
    let (exe, file, out) = match paths {
        Ok(p) => p,
        Err(e) => {
            errln!("error: cannot resolve the paths of the job: {e}");
            return EXIT_CANNOT_RUN;
        }
    };
    // The solve command every script runs, with this invocation's choices.
    let mut cmd = vec![sh(&exe.to_string_lossy()), "solve".into(), sh(&file.to_string_lossy())];
    if let Some(m) = &a.method {
        cmd.extend(["--method".into(), sh(m)]);
    }
    if !a.methods.is_empty() {
        cmd.extend(["--methods".into(), sh(&a.methods.join(","))]);
    }
    if a.compare {
        cmd.push("--compare".into());
    }
    if let Some(s) = a.seed {
        cmd.extend(["--seed".into(), s.to_string()]);
    }
    for s in &a.set {
        cmd.extend(["--set".into(), sh(s)]);
    }
    cmd.extend(["--out".into(), sh(&out.to_string_lossy())]);
    let cmd = cmd.join(" ");
    let scenario = &jobs[0].ir.scenario;
    let logs = out.join("slurm").join("logs");
    let array = format!(
        "#!/bin/bash\n\
         # Written by `dlrc sweep` for scenario `{scenario}`: {n} runs in {tasks} tasks.\n\
         # Task i runs the runs j of the grid with j % {tasks} == i, skipping those\n\
         # already finished in the results directory.\n\
         #SBATCH --job-name=dlrc-{scenario}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --output={logs}/%A_%a.out\n\
         set -eu\n\
         exec {cmd} --shard \"${{SLURM_ARRAY_TASK_ID}}/{tasks}\" --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
        n = jobs.len(),
        last = tasks - 1,
        logs = logs.display(),
    );
    let merge = format!(
        "#!/bin/bash\n\
         # Written by `dlrc sweep`: merges the shards of `{scenario}` into the comparison.\n\
         #SBATCH --job-name=dlrc-{scenario}-merge\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --output={logs}/merge-%j.out\n\
         set -eu\n\
         exec {cmd} --merge\n",
        logs = logs.display(),
    );
    let submit = format!(
        "#!/bin/sh\n\
         # Submits the job array, then the merge once every task has succeeded.\n\
         # Arguments go to both sbatch calls: ./submit.sh --partition=short --time=02:00:00\n\
         # Run it again after a preemption: finished runs are skipped.\n\
         set -eu\n\
         cd \"$(dirname \"$0\")\"\n\
         mkdir -p logs\n\
         array=$(sbatch --parsable \"$@\" array.sbatch)\n\
         array=${{array%%;*}}\n\
         merge=$(sbatch --parsable \"$@\" --dependency=afterok:\"$array\" merge.sbatch)\n\
         echo \"submitted array job $array ({tasks} tasks) and merge job ${{merge%%;*}}\"\n"
    );
    for (name, text) in [("array.sbatch", &array), ("merge.sbatch", &merge), ("submit.sh", &submit)] {
        let path = slurm_dir.join(name);
        if let Err(e) = write_atomic(&path, text.as_bytes()) {
            errln!("error: cannot write {}: {e}", path.display());
            return EXIT_CANNOT_RUN;
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755));
        }
    }
    outln!("{} runs in {tasks} array tasks; submit with: sh {}", jobs.len(), slurm_dir.join("submit.sh").display());
    EXIT_OK
}
