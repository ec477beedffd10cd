//! The JSON interface of `dlrc isac`: link instances in, results out.
//! Parsing validates every field and names the instance and field at fault.

#[cfg(feature = "sdp")]
use super::full::{Form, FullSdr};
use super::reduced::Reduced;
use super::{Beam, LinkProblem, LowerLayer, Status, check_beam, steering_matrix};
use num_complex::Complex64 as C;
use serde::Serialize;
use serde_json::Value;

/// One validated link instance.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkInstance {
    pub id: Value,
    pub antennas: usize,
    pub angles_rad: Vec<f64>,
    pub p_max_w: f64,
    pub sigma2_w: f64,
    pub gamma_th_lin: f64,
    pub gamma_w: f64,
    /// `g = H^H f`.
    pub g: Vec<C>,
    pub steering: Vec<C>,
}

/// One result, as `dlrc isac` writes it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LinkResult {
    pub id: Value,
    pub status: Status,
    pub feasible: bool,
    pub p_min_w: Option<f64>,
    pub p_lower_w: Option<f64>,
    pub margin: Option<f64>,
    pub rank1_ratio: Option<f64>,
    /// The link is feasible and its recovered beam meets every constraint
    /// of the unrelaxed P2 (within 1e-6): never true when `feasible` is not.
    pub beam_ok: bool,
    pub iterations: u32,
    /// Filled by the caller (the core reads no clock).
    pub solve_us: f64,
}

fn num(v: &Value, idx: usize, field: &str) -> Result<f64, String> {
    let x = v.as_f64().ok_or_else(|| format!("instance {idx}: `{field}` must be a number"))?;
    if !x.is_finite() {
        return Err(format!("instance {idx}: `{field}` is not finite"));
    }
    Ok(x)
}

fn field<'v>(o: &'v serde_json::Map<String, Value>, idx: usize, name: &str) -> Result<&'v Value, String> {
    o.get(name).ok_or_else(|| format!("instance {idx}: missing field `{name}`"))
}

fn real_array(v: &Value, idx: usize, name: &str) -> Result<Vec<f64>, String> {
    let a = v.as_array().ok_or_else(|| format!("instance {idx}: `{name}` must be an array of numbers"))?;
    a.iter().enumerate().map(|(k, x)| num(x, idx, &format!("{name}[{k}]"))).collect()
}

fn complex_vector(v: &Value, idx: usize, name: &str, n: usize) -> Result<Vec<C>, String> {
    let o =
        v.as_object().ok_or_else(|| format!("instance {idx}: `{name}` must be {{\"re\": [...], \"im\": [...]}}"))?;
    let part = |k: &str| {
        o.get(k)
            .ok_or_else(|| format!("instance {idx}: missing field `{name}.{k}`"))
            .and_then(|v| real_array(v, idx, &format!("{name}.{k}")))
    };
    let (re, im) = (part("re")?, part("im")?);
    if re.len() != n || im.len() != n {
        return Err(format!("instance {idx}: `{name}` must have {n} entries (L), found {} and {}", re.len(), im.len()));
    }
    Ok(re.into_iter().zip(im).map(|(a, b)| C::new(a, b)).collect())
}

fn complex_matrix(v: &Value, idx: usize, name: &str, n: usize) -> Result<Vec<C>, String> {
    let o = v
        .as_object()
        .ok_or_else(|| format!("instance {idx}: `{name}` must be {{\"re\": [[...]], \"im\": [[...]]}}"))?;
    let mut parts = Vec::new();
    for part in ["re", "im"] {
        let key = format!("{name}.{part}");
        let rows = o
            .get(part)
            .ok_or_else(|| format!("instance {idx}: missing field `{key}`"))?
            .as_array()
            .ok_or_else(|| format!("instance {idx}: `{key}` must be an array of rows"))?;
        if rows.len() != n {
            return Err(format!("instance {idx}: `{key}` must have {n} rows (L), found {}", rows.len()));
        }
        let mut m = Vec::with_capacity(n * n);
        for (r, row) in rows.iter().enumerate() {
            let vals = real_array(row, idx, &format!("{key}[{r}]"))?;
            if vals.len() != n {
                return Err(format!("instance {idx}: `{key}[{r}]` must have {n} entries (L), found {}", vals.len()));
            }
            m.extend(vals);
        }
        parts.push(m);
    }
    Ok(parts[0].iter().zip(&parts[1]).map(|(a, b)| C::new(*a, *b)).collect())
}

/// The largest magnitude of an entry of `H` or `f`.
const MAX_ENTRY: f64 = 1e15;
/// The gain-to-noise ratios `|g|^2 / sigma2` accepted (a link at 1 m with
/// beta = -60 dB over -94 dBm noise is about 1e7; at 10 km about 1e-1).
const MIN_GAIN_TO_NOISE: f64 = 1e-15;
const MAX_GAIN_TO_NOISE: f64 = 1e15;

/// Parses the input file: a JSON array of instances (extra fields ignored).
pub fn parse(text: &str) -> Result<Vec<Result<LinkInstance, String>>, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("not valid JSON: {e}"))?;
    let arr = v.as_array().ok_or("the input must be a JSON array of link instances")?;
    Ok(arr.iter().enumerate().map(|(i, x)| parse_one(x, i)).collect())
}

fn parse_one(v: &Value, idx: usize) -> Result<LinkInstance, String> {
    let o = v.as_object().ok_or_else(|| format!("instance {idx}: must be an object"))?;
    let id = o.get("id").cloned().unwrap_or(Value::from(idx));
    let l = field(o, idx, "L")?;
    let l =
        l.as_u64().filter(|&x| (1..=crate::limits::MAX_ANTENNAS as u64).contains(&x)).ok_or_else(|| {
            format!("instance {idx}: `L` must be an integer from 1 to {}", crate::limits::MAX_ANTENNAS)
        })? as usize;
    let angles = real_array(field(o, idx, "angles_deg")?, idx, "angles_deg")?;
    let mut scalars = [0.0; 4];
    for (x, name) in scalars.iter_mut().zip(["p_max_w", "sigma2_w", "gamma_th_lin", "Gamma_w"]) {
        *x = num(field(o, idx, name)?, idx, name)?;
    }
    let h = complex_matrix(field(o, idx, "H")?, idx, "H", l)?;
    let f = complex_vector(field(o, idx, "f")?, idx, "f", l)?;
    let [p_max_w, sigma2_w, gamma_th_lin, gamma_w] = scalars;
    LinkInstance::new(id, idx, Fields { angles_deg: &angles, p_max_w, sigma2_w, gamma_th_lin, gamma_w, h: &h, f: &f })
}

/// The numbers of one link instance, as `dlrc isac` reads them (and the
/// Python binding's `isac.solve` takes them).
#[derive(Clone, Copy, Debug)]
pub struct Fields<'a> {
    pub angles_deg: &'a [f64],
    pub p_max_w: f64,
    pub sigma2_w: f64,
    pub gamma_th_lin: f64,
    pub gamma_w: f64,
    /// `H`, `L x L`, row-major (receive x transmit).
    pub h: &'a [C],
    /// The receive beamformer, `L` entries.
    pub f: &'a [C],
}

impl LinkInstance {
    /// A validated instance from its numbers: every check `dlrc isac`
    /// makes, the errors naming instance `idx` and the field at fault.
    pub fn new(id: Value, idx: usize, x: Fields<'_>) -> Result<LinkInstance, String> {
        let l = x.f.len();
        if !(1..=crate::limits::MAX_ANTENNAS).contains(&l) {
            return Err(format!("instance {idx}: `L` must be an integer from 1 to {}", crate::limits::MAX_ANTENNAS));
        }
        if x.h.len() != l * l {
            return Err(format!(
                "instance {idx}: `H` must be L x L = {l} x {l} (L from `f`), found {} entries",
                x.h.len()
            ));
        }
        if x.angles_deg.len() > crate::limits::MAX_SENSE_DIRECTIONS {
            return Err(format!("instance {idx}: at most {} sensing directions", crate::limits::MAX_SENSE_DIRECTIONS));
        }
        if let Some(a) = x.angles_deg.iter().find(|a| !a.is_finite()) {
            return Err(format!("instance {idx}: `angles_deg` holds {a}, not a finite number"));
        }
        let pos = |name: &str, x: f64| -> Result<f64, String> {
            if !x.is_finite() {
                return Err(format!("instance {idx}: `{name}` is not finite"));
            }
            if x <= 0.0 {
                return Err(format!("instance {idx}: `{name}` must be positive"));
            }
            // The same magnitudes the compiler accepts for physical quantities.
            if !(1e-30..=1e30).contains(&x) {
                return Err(format!(
                    "instance {idx}: `{name}` is {x:e}, outside 1e-30 to 1e30, where the solvers compute"
                ));
            }
            Ok(x)
        };
        let (p_max, sigma2, gamma, big_gamma) = (
            pos("p_max_w", x.p_max_w)?,
            pos("sigma2_w", x.sigma2_w)?,
            pos("gamma_th_lin", x.gamma_th_lin)?,
            pos("Gamma_w", x.gamma_w)?,
        );
        for (name, xs) in [("H", x.h), ("f", x.f)] {
            if let Some(v) = xs.iter().find(|v| !v.re.is_finite() || !v.im.is_finite()) {
                return Err(format!("instance {idx}: an entry of `{name}` is {v}, not finite"));
            }
            if let Some(v) = xs.iter().find(|v| v.re.abs() > MAX_ENTRY || v.im.abs() > MAX_ENTRY) {
                return Err(format!("instance {idx}: an entry of `{name}` is {v}, beyond {MAX_ENTRY:e} in size"));
            }
        }
        let (h, f) = (x.h, x.f);
        // g_j = sum_i conj(H_ij) f_i
        let g: Vec<C> = (0..l).map(|j| (0..l).map(|i| h[i * l + j].conj() * f[i]).sum()).collect();
        // What the SINR row sees is |g|^2 against the noise: beyond 15 orders
        // either way the Clarabel forms report `optimal` at a wrong minimum
        // (+9.9 % at |f| = 1e20) or `feasible` at zero power (|f| = 1e300).
        let gain: f64 = g.iter().map(|x| x.norm_sqr()).sum();
        let ratio = gain / sigma2;
        if !(ratio.is_finite() && (MIN_GAIN_TO_NOISE..=MAX_GAIN_TO_NOISE).contains(&ratio)) {
            return Err(format!(
                "instance {idx}: the channel's gain to noise |g|^2 / sigma2 = {ratio:e} (g = H^H f) is outside {MIN_GAIN_TO_NOISE:e} to {MAX_GAIN_TO_NOISE:e}, where the solvers compute; scale H, f or sigma2_w"
            ));
        }
        let angles_rad: Vec<f64> = x.angles_deg.iter().map(|a| a.to_radians()).collect();
        Ok(LinkInstance {
            id,
            antennas: l,
            steering: steering_matrix(l, &angles_rad),
            angles_rad,
            p_max_w: p_max,
            sigma2_w: sigma2,
            gamma_th_lin: gamma,
            gamma_w: big_gamma,
            g,
        })
    }

    pub fn problem(&self) -> LinkProblem<'_> {
        LinkProblem {
            antennas: self.antennas,
            steering: &self.steering,
            directions: self.angles_rad.len(),
            channel: Some(&self.g),
            sinr_threshold: self.gamma_th_lin,
            noise_w: self.sigma2_w,
            beampattern_threshold_w: self.gamma_w,
            max_power_w: self.p_max_w,
        }
    }
}

/// Whether `method` can take `inst` before anything is allocated: the full
/// `L x L` SDR's KKT system grows as `L^4` (23 GB at L = 128), so it takes
/// at most [`crate::limits::MAX_FULL_SDR_ANTENNAS`] antennas; the reduced
/// and span forms give the same minimum for any `L`.
pub fn fits(inst: &LinkInstance, method: &str) -> Result<(), String> {
    let max = crate::limits::MAX_FULL_SDR_ANTENNAS;
    if method == "full" && inst.antennas > max {
        return Err(format!(
            "instance {}: L = {} is more than the full SDR takes (at most {max} antennas: its memory grows as L^4); \
             use --method span or --method reduced, which give the same minimum",
            inst.id, inst.antennas
        ));
    }
    Ok(())
}

/// The lower layers `dlrc isac` can use (`span` and `full` need the `sdp`
/// feature).
pub fn solver(method: &str) -> Result<Box<dyn LowerLayer>, String> {
    match method {
        "reduced" => Ok(Box::new(Reduced::default())),
        #[cfg(feature = "sdp")]
        "full" => Ok(Box::new(FullSdr::new(Form::MinPower, 1e-6, 200))),
        #[cfg(feature = "sdp")]
        "span" => {
            let mut f = FullSdr::new(Form::MinPower, 1e-6, 200);
            f.span = true;
            Ok(Box::new(f))
        }
        #[cfg(not(feature = "sdp"))]
        "full" | "span" => {
            Err(format!("the `{method}` form needs the `sdp` feature (Clarabel); this build has only `reduced`"))
        }
        other => Err(format!("unknown lower-layer form `{other}`")),
    }
}

/// Solves one instance (the caller times it) and re-checks the recovered beam.
pub fn solve(inst: &LinkInstance, lower: &mut dyn LowerLayer) -> LinkResult {
    solve_with_beam(inst, lower).0
}

/// [`solve`], with the recovered design of the unrelaxed P2 (`None` when
/// the solve did not end optimal or inaccurate).
pub fn solve_with_beam(inst: &LinkInstance, lower: &mut dyn LowerLayer) -> (LinkResult, Option<Beam>) {
    let p = inst.problem();
    let o = lower.solve(&p);
    let solved = matches!(o.status, Status::Optimal | Status::Inaccurate);
    let (beam_ok, rank1, beam) = if solved {
        let beam = lower.beam(&p);
        // Every constraint of the unrelaxed P2, the power cap included; a
        // beam within the check's tolerance of an infeasible link's cap is
        // still no beam for it.
        (o.feasible && check_beam(&p, &beam, 1e-6).ok, Some(lower.rank_one_ratio(&p)), Some(beam))
    } else {
        (false, None, None)
    };
    let fin = |x: f64| x.is_finite().then_some(x);
    let result = LinkResult {
        id: inst.id.clone(),
        status: o.status,
        feasible: o.feasible,
        p_min_w: fin(o.p_min_w),
        p_lower_w: fin(o.p_lower_w),
        margin: fin(o.margin),
        rank1_ratio: rank1,
        beam_ok,
        iterations: o.iterations,
        solve_us: 0.0,
    };
    (result, beam)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::isac::reduced::Reduced;

    /// A link whose minimum power lies just above its cap (by 1e-8, inside
    /// the beam check's 1e-6): infeasible, so no `beam_ok` either.
    #[test]
    fn beam_ok_never_contradicts_feasible() {
        let l = 12;
        let angles: Vec<f64> = [-10.0f64, 0.0, 10.0].iter().map(|a| a.to_radians()).collect();
        let steering = crate::isac::steering_matrix(l, &angles);
        let mut inst = LinkInstance {
            id: Value::Null,
            antennas: l,
            angles_rad: angles,
            p_max_w: 1.0,
            sigma2_w: libm::pow(10.0, -12.4),
            gamma_th_lin: libm::pow(10.0, 0.8),
            gamma_w: libm::pow(10.0, -0.4),
            g: vec![C::new(1e-4, 0.0); l],
            steering,
        };
        let p_min = solve(&inst, &mut Reduced::default()).p_min_w.unwrap();
        inst.p_max_w = p_min * (1.0 - 1e-8);
        let r = solve(&inst, &mut Reduced::default());
        assert!(!r.feasible && !r.beam_ok, "{r:?}");
        inst.p_max_w = p_min * (1.0 + 1e-3);
        let r = solve(&inst, &mut Reduced::default());
        assert!(r.feasible && r.beam_ok, "{r:?}");
    }
}
