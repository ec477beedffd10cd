//! `dlrc export`: a verified schedule to QGroundControl plans, GeoJSON or
//! KML, georeferenced by the scenario's origin (or `--origin`).

use super::io::{ScheduleFileError, read_schedule, write_atomic};
use super::{EXIT_CANNOT_RUN, EXIT_INVALID, EXIT_OK};
use dlrc::export::{self, Format, Georef, Pads};
use dlrc::ir::GeoOrigin;
use std::path::{Path, PathBuf};

/// The arguments of `dlrc export`.
pub struct ExportArgs {
    pub schedule: PathBuf,
    pub to: String,
    pub origin: Option<String>,
    pub out: Option<PathBuf>,
    pub start: String,
    pub pad_spacing: Option<f64>,
    pub climb_rate: Option<f64>,
    pub descent_rate: Option<f64>,
}

/// `LAT,LON[,ALT]` in degrees (and metres).
fn parse_origin(s: &str) -> Result<GeoOrigin, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let nums: Result<Vec<f64>, _> = parts.iter().map(|p| p.parse::<f64>()).collect();
    let bad = || format!("`--origin {s}` must be `LAT,LON` or `LAT,LON,ALT` (degrees, metres), e.g. `47.37,8.54,410`");
    let nums = nums.map_err(|_| bad())?;
    if !(2..=3).contains(&nums.len()) || nums.iter().any(|x| !x.is_finite()) {
        return Err(bad());
    }
    if nums[0].abs() > 90.0 || nums[1].abs() > 180.0 {
        return Err(format!("`--origin {s}`: the latitude lies in [-90, 90] and the longitude in [-180, 180]"));
    }
    let heights = dlrc::limits::ORIGIN_ALTITUDE_M;
    if nums.get(2).is_some_and(|h| !heights.contains(h)) {
        return Err(format!(
            "`--origin {s}`: the ground's height lies in [{}, {}] m (above mean sea level)",
            heights.start(),
            heights.end()
        ));
    }
    Ok(GeoOrigin {
        lat_rad: nums[0].to_radians(),
        lon_rad: nums[1].to_radians(),
        alt_m: nums.get(2).copied().unwrap_or(0.0),
    })
}

pub fn run(args: ExportArgs) -> i32 {
    let Some(format) = Format::parse(&args.to) else {
        errln!("error: unknown export format `{}`; formats: {}", args.to, Format::NAMES.join(", "));
        return EXIT_CANNOT_RUN;
    };
    let start = match export::parse_start(&args.start) {
        Ok(t) => t,
        Err(e) => {
            errln!("error: {e}");
            return EXIT_CANNOT_RUN;
        }
    };
    let sched = match read_schedule(&args.schedule) {
        Ok(s) => s,
        Err(ScheduleFileError::Unreadable(e)) => {
            errln!("error: {e}");
            return EXIT_CANNOT_RUN;
        }
        Err(ScheduleFileError::Malformed(e)) => {
            errln!("error: {e}");
            return EXIT_INVALID;
        }
    };
    // A plan leaves the machine only if it passes the verifier.
    let r = dlrc::verify::verify(&sched, None);
    if !r.ok() {
        for v in r.violations.iter().take(5) {
            errln!("violation: {v}");
        }
        errln!(
            "error: {} fails verification ({} violation(s)); it is not exported (see `dlrc verify {}`)",
            args.schedule.display(),
            r.violations.len(),
            args.schedule.display()
        );
        return EXIT_INVALID;
    }
    let origin = match (&args.origin, sched.instance.origin) {
        (Some(s), _) => match parse_origin(s) {
            Ok(o) => o,
            Err(e) => {
                errln!("error: {e}");
                return EXIT_CANNOT_RUN;
            }
        },
        (None, Some(o)) => o,
        (None, None) => {
            errln!("error: {}", export::ExportError::NoOrigin);
            return EXIT_CANNOT_RUN;
        }
    };
    let g = Georef::new(origin);
    let pads = match export::Pads::for_schedule(&sched).with(args.pad_spacing, args.climb_rate, args.descent_rate) {
        Ok(p) => p,
        Err(e) => {
            errln!("error: {e}");
            return EXIT_CANNOT_RUN;
        }
    };
    let outside = pads.outside(&sched.instance);
    if let Some(far) = outside.iter().map(|o| o.2).reduce(f64::max) {
        let (u, what, d) = outside[0];
        // The widest spacing that keeps every pad inside (pads move out
        // along a line as the spacing grows, so inside is an interval).
        let inside = |m: f64| Pads { spacing_m: m, ..pads }.outside(&sched.instance).is_empty();
        let (mut lo, mut hi) = (0.0, pads.spacing_m);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if inside(mid) { lo = mid } else { hi = mid }
        }
        let advice = if lo >= 0.1 {
            format!("`--pad-spacing {:.1}` or less keeps them inside", (lo * 10.0).floor() / 10.0)
        } else {
            "the start or the goal lies on the area's edge, so only `--pad-spacing 0` keeps them inside".to_string()
        };
        errln!(
            "warning: {} of the {} pads lie outside the scenario's {} m x {} m area (UAV {}'s {what} pad by {d:.1} m, the farthest by {far:.1} m) at a pad spacing of {} m: the plans fly there; {advice}",
            outside.len(),
            2 * sched.instance.uavs,
            sched.instance.area_m[0],
            sched.instance.area_m[1],
            u + 1,
            pads.spacing_m
        );
    }
    // `--out` is a directory for every format: the plans, mission.geojson
    // or mission.kml go into it (the schedule's own directory without it).
    if let Some(out) = &args.out
        && let Some(ext) = out.extension().and_then(|e| e.to_str())
        && ["plan", "geojson", "json", "kml"].contains(&ext.to_ascii_lowercase().as_str())
    {
        errln!(
            "error: `--out {}` names a file; `--out` is the directory export writes into ({} there)",
            out.display(),
            match format {
                Format::Qgc => "uav-N.plan",
                Format::GeoJson => "mission.geojson",
                Format::Kml => "mission.kml",
            }
        );
        return EXIT_CANNOT_RUN;
    }
    let dir = args.schedule.parent().map(Path::to_path_buf).unwrap_or_default();
    let made: Result<Vec<(PathBuf, String)>, export::ExportError> = match format {
        Format::Qgc => {
            let out = args.out.clone().unwrap_or(dir);
            export::qgc_plans(&sched, &g, &pads)
                .map(|plans| plans.into_iter().map(|(id, t)| (out.join(format!("uav-{}.plan", id + 1)), t)).collect())
        }
        Format::GeoJson => export::geojson(&sched, &g, &pads)
            .map(|t| vec![(args.out.clone().unwrap_or(dir).join("mission.geojson"), t)]),
        Format::Kml => export::kml(&sched, &g, &pads, start)
            .map(|t| vec![(args.out.clone().unwrap_or(dir).join("mission.kml"), t)]),
    };
    let files = match made {
        Ok(f) => f,
        Err(e) => {
            errln!("error: {e}");
            return EXIT_INVALID;
        }
    };
    for (path, text) in &files {
        if let Err(e) = write_atomic(path, text.as_bytes()) {
            errln!("error: cannot write {}: {e}", path.display());
            return EXIT_CANNOT_RUN;
        }
        outln!("wrote {}", path.display());
    }
    if format == Format::Qgc
        && let Some(out) = files.first().and_then(|(p, _)| p.parent())
    {
        remove_stale_plans(out, &files);
    }
    EXIT_OK
}

/// Removes the `uav-N.plan` files an earlier, larger mission left in the
/// directory (a plan for a UAV this schedule does not have would be flown
/// too); other files are never touched.
fn remove_stale_plans(dir: &Path, written: &[(PathBuf, String)]) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let plan = name
            .strip_prefix("uav-")
            .and_then(|r| r.strip_suffix(".plan"))
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()));
        if plan && !written.iter().any(|(p, _)| p.file_name() == Some(e.file_name().as_os_str())) {
            match std::fs::remove_file(e.path()) {
                Ok(()) => outln!("removed {} (a UAV this schedule does not have)", e.path().display()),
                Err(err) => errln!("warning: cannot remove the stale {}: {err}", e.path().display()),
            }
        }
    }
}
