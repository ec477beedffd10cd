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
    /// Slurm's `--time` per task (and for the merge).
    pub time: Option<String>,
    /// Slurm's `--mem` per task (and for the merge).
    pub mem: Option<String>,
}

/// Whether `s` is a Slurm time limit: `M`, `M:S`, `H:M:S`, `D-H`, `D-H:M`
/// or `D-H:M:S`, digits only.
pub fn slurm_time(s: &str) -> Result<String, String> {
    let (days, rest) = match s.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, s),
    };
    let parts: Vec<&str> = rest.split(':').collect();
    let digits = |x: &str| !x.is_empty() && x.len() <= 6 && x.bytes().all(|b| b.is_ascii_digit());
    let ok = days.is_none_or(digits) && parts.iter().all(|p| digits(p)) && parts.len() <= 3;
    // The fields after the first in each form are clock fields: minutes
    // and seconds below 60, and hours below 24 after a day count (the
    // first field alone may be any count: `90` minutes, `30:00:00`).
    let value = |x: &str| x.parse::<u64>().unwrap_or(u64::MAX);
    let clock = ok
        && match (days.is_some(), parts.len()) {
            (true, n) => value(parts[0]) < 24 && parts[1..n].iter().all(|p| value(p) < 60),
            (false, n) => parts[1..n].iter().all(|p| value(p) < 60),
        };
    if clock {
        Ok(s.to_string())
    } else {
        Err(format!(
            "`{s}` is not a Slurm time: write minutes, H:M:S or D-H:M:S (minutes and seconds below 60, hours below 24 after days), e.g. 02:00:00"
        ))
    }
}

/// Whether `s` is a Slurm memory size: digits with an optional K, M, G or T.
pub fn slurm_mem(s: &str) -> Result<String, String> {
    let num = s.trim_end_matches(['K', 'M', 'G', 'T']);
    let ok = !num.is_empty() && num.len() <= 12 && num.bytes().all(|b| b.is_ascii_digit()) && s.len() <= num.len() + 1;
    if ok { Ok(s.to_string()) } else { Err(format!("`{s}` is not a Slurm memory size: write e.g. 4G or 500M")) }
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
        Ok((j, _)) => j,
        Err(code) => return code,
    };
    if jobs.is_empty() {
        errln!("error: the scenario has no runs");
        return EXIT_CANNOT_RUN;
    }
    let a = &args.solve;
    let tasks = args.array_size.unwrap_or(DEFAULT_MAX_TASKS).clamp(1, jobs.len());
    let slurm_dir = a.out.join("slurm");
    // Nothing is created before every check has passed: `--out` need not
    // exist yet (made absolute without touching the disk).
    let paths = (|| -> std::io::Result<(PathBuf, PathBuf, PathBuf)> {
        Ok((std::env::current_exe()?, absolute(&a.file)?, std::path::absolute(&a.out)?))
    })();
    let (exe, file, out) = match paths {
        Ok(p) => p,
        Err(e) => {
            errln!("error: cannot resolve the paths of the job: {e}");
            return EXIT_CANNOT_RUN;
        }
    };
    // Every word is single-quoted for the shell; a control character (a
    // newline would end a line of the script) is refused outright.
    let words = [exe.to_string_lossy(), file.to_string_lossy(), out.to_string_lossy()]
        .into_iter()
        .map(|w| w.into_owned())
        .chain(a.set.iter().cloned())
        .chain(a.method.iter().cloned())
        .chain(a.methods.iter().cloned());
    for w in words {
        if w.chars().any(char::is_control) {
            errln!("error: {w:?} contains a control character, which a job script cannot carry; rename it");
            return EXIT_CANNOT_RUN;
        }
    }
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
    // The job name is the scenario's name: an identifier of the language,
    // safe in a directive.
    let scenario = &jobs[0].ir.scenario;
    let logs = out.join("slurm").join("logs");
    // Validated above (digits, `:`, `-` and a unit letter): safe in a directive.
    let mut limits = String::new();
    if let Some(t) = &args.time {
        limits.push_str(&format!("#SBATCH --time={t}\n"));
    }
    if let Some(m) = &args.mem {
        limits.push_str(&format!("#SBATCH --mem={m}\n"));
    }
    // The log paths are not directives (sbatch does not parse quotes in
    // them): submit.sh passes them to sbatch as quoted arguments.
    let array = format!(
        "#!/bin/bash\n\
         # Written by `dlrc sweep` for scenario `{scenario}`: {n} runs in {tasks} tasks.\n\
         # Task i runs the runs j of the grid with j % {tasks} == i, skipping those\n\
         # already finished in the results directory. Submit it with submit.sh\n\
         # (which also sets the log files).\n\
         #SBATCH --job-name=dlrc-{scenario}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --cpus-per-task=1\n\
         {limits}\
         set -eu\n\
         exec {cmd} --shard \"${{SLURM_ARRAY_TASK_ID}}/{tasks}\" --threads \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
        n = jobs.len(),
        last = tasks - 1,
    );
    let merge = format!(
        "#!/bin/bash\n\
         # Written by `dlrc sweep`: merges the shards of `{scenario}` into the comparison.\n\
         #SBATCH --job-name=dlrc-{scenario}-merge\n\
         #SBATCH --cpus-per-task=1\n\
         {limits}\
         set -eu\n\
         exec {cmd} --merge\n",
    );
    let submit = format!(
        "#!/bin/bash\n\
         # Submits the job array, then the merge once every task has succeeded.\n\
         # Arguments go to both sbatch calls (./submit.sh --partition=short),\n\
         # except --array (-a), which only the array job takes.\n\
         # Run it again after a preemption: finished runs are skipped.\n\
         set -eu\n\
         cd \"$(dirname \"$0\")\"\n\
         logs={logs}\n\
         mkdir -p \"$logs\"\n\
         merge_args=()\n\
         skip=0\n\
         for a in \"$@\"; do\n\
         \x20 if [ \"$skip\" = 1 ]; then skip=0; continue; fi\n\
         \x20 case \"$a\" in\n\
         \x20   --array|-a) skip=1 ;;\n\
         \x20   --array=*|-a?*) ;;\n\
         \x20   *) merge_args+=(\"$a\") ;;\n\
         \x20 esac\n\
         done\n\
         array=$(sbatch --parsable --output=\"$logs/%A_%a.out\" \"$@\" array.sbatch)\n\
         array=${{array%%;*}}\n\
         merge=$(sbatch --parsable --output=\"$logs/merge-%j.out\" ${{merge_args[@]+\"${{merge_args[@]}}\"}} --dependency=afterok:\"$array\" merge.sbatch)\n\
         echo \"submitted array job $array ({tasks} tasks) and merge job ${{merge%%;*}}\"\n",
        logs = sh(&logs.to_string_lossy()),
    );
    if let Err(e) = std::fs::create_dir_all(slurm_dir.join("logs")) {
        errln!("error: cannot create {}: {e}", slurm_dir.join("logs").display());
        return EXIT_CANNOT_RUN;
    }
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
    outln!(
        "{} runs in {tasks} array tasks; submit with: bash {}",
        jobs.len(),
        sh(&slurm_dir.join("submit.sh").to_string_lossy())
    );
    EXIT_OK
}

#[cfg(test)]
mod tests {
    use super::slurm_time;

    #[test]
    fn slurm_times_are_clock_times() {
        for ok in ["90", "2:30", "02:00:00", "30:00:00", "1-12", "1-12:30", "1-23:59:59"] {
            assert_eq!(slurm_time(ok).as_deref(), Ok(ok), "{ok}");
        }
        for bad in ["99:99:99", "1:60", "0:61:00", "2-24", "2-24:00:00", "1-2-3", "", "1:2:3:4", "2 hours"] {
            assert!(slurm_time(bad).is_err(), "{bad} accepted");
        }
    }
}
