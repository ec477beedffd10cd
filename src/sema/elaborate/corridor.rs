//! The `corridor`, `devices` and `channel` sections.

use super::*;
use crate::sema::fields;

impl Cx<'_> {
    pub(super) fn corridor(&mut self, f: &mut Fields, seed: u64) -> Option<Corridor> {
        let path = f.path.clone();
        let area = match f.get("area") {
            None => {
                self.missing(f, "area", "2.5 km x 2.5 km");
                None
            }
            Some(s) => {
                let w = self
                    .value(&s, &path, &["x"], None)
                    .and_then(|v| self.read_q(&v, Dim::LENGTH, Bound::Positive, "the area width"));
                let h = match self.modifier(&s, "x", &path) {
                    Some(v) => self.read_q(&v, Dim::LENGTH, Bound::Positive, "the area height"),
                    None => {
                        if s.modifier("x").is_none() {
                            self.err(
                                Diagnostic::missing_field(s.span, "the area is `WIDTH x HEIGHT`", "height missing")
                                    .with_help("write `area 2.5 km x 2.5 km`"),
                            );
                        }
                        None
                    }
                };
                Some([w?, h?])
            }
        };
        let towers = match f.get("towers") {
            None => {
                self.missing(f, "towers", "20 along [(0 m, 2400 m), (2500 m, 100 m)]");
                None
            }
            Some(s) => self.towers(&s, &path, seed),
        };
        let n_towers = towers.as_ref().map(|t| match t {
            Towers::Explicit { positions_m } => positions_m.len(),
            Towers::Along { count, .. } => *count as usize,
        });
        let lines = match f.get("lines") {
            None => Some(Lines::Chain),
            Some(s) => {
                let v = self.value(&s, &path, &[], None)?;
                match &v.val {
                    Val::Path(_) | Val::Str(_) => self
                        .read_symbol(&v, &["chain", "ring"], "line layout")
                        .map(|w| if w == "ring" { Lines::Ring } else { Lines::Chain }),
                    _ => self.pairs(&v, n_towers, "tower").map(|pairs| Lines::Explicit { pairs }),
                }
            }
        };
        let origin = match f.get("origin") {
            None => Some(None),
            Some(s) => self.origin(&s, &path).map(Some),
        };
        self.finish(std::mem::replace(f, Fields::new("", f.span, vec![])));
        Some(Corridor { area_m: area?, towers: towers?, lines: lines?, origin: origin? })
    }

    /// `origin (lat, lon)` or `origin (lat, lon, alt)`: angles with their
    /// unit (`47.4 deg`), the altitude a length.
    fn origin(&mut self, s: &Stmt, path: &str) -> Option<crate::ir::GeoOrigin> {
        let v = self.value(s, path, &[], None)?;
        let items = match &v.val {
            Val::Tuple(items) if items.len() == 2 || items.len() == 3 => items.clone(),
            _ => {
                self.err(
                    Diagnostic::wrong_kind(
                        v.span,
                        format!("the origin is `(latitude, longitude[, altitude])`, found {}", v.describe()),
                        "expected (lat, lon) or (lat, lon, alt)",
                    )
                    .with_help("write `origin (47.37 deg, 8.54 deg)` or `origin (47.37 deg, 8.54 deg, 410 m)`"),
                );
                return None;
            }
        };
        let lat = self.read_q(&items[0], Dim::ANGLE, Bound::Any, "the latitude");
        let lon = self.read_q(&items[1], Dim::ANGLE, Bound::Any, "the longitude");
        let alt = match items.get(2) {
            Some(a) => self.read_q(a, Dim::LENGTH, Bound::Any, "the altitude"),
            None => Some(0.0),
        };
        if let (Some(a), Some(x)) = (items.get(2), alt)
            && !crate::limits::ORIGIN_ALTITUDE_M.contains(&x)
        {
            let r = crate::limits::ORIGIN_ALTITUDE_M;
            self.err(Diagnostic::out_of_range(
                a.span,
                format!(
                    "the ground's height lies in [{} m, {} m] (above mean sea level), not {x} m",
                    r.start(),
                    r.end()
                ),
                "out of range",
            ));
            return None;
        }
        let half = std::f64::consts::FRAC_PI_2;
        if let Some(x) = lat
            && !(-half..=half).contains(&x)
        {
            self.err(Diagnostic::out_of_range(items[0].span, "a latitude lies in [-90 deg, 90 deg]", "out of range"));
            return None;
        }
        if let Some(x) = lon
            && !(-2.0 * half..=2.0 * half).contains(&x)
        {
            self.err(Diagnostic::out_of_range(
                items[1].span,
                "a longitude lies in [-180 deg, 180 deg]",
                "out of range",
            ));
            return None;
        }
        Some(crate::ir::GeoOrigin { lat_rad: lat?, lon_rad: lon?, alt_m: alt? })
    }

    pub(super) fn towers(&mut self, s: &Stmt, path: &str, seed: u64) -> Option<Towers> {
        let v = self.value(s, path, &["along", "jitter", "seed"], None)?;
        if let Val::List(items) = &v.val {
            for m in &s.modifiers {
                self.err(Diagnostic::unknown_field(
                    m.keyword.span,
                    format!("`{}` applies only to generated towers (`towers N along [...]`)", m.keyword.name),
                    "not with an explicit list",
                ));
            }
            let mut pts = Vec::new();
            for it in items {
                pts.push(self.read_point::<2>(it, "a tower")?);
            }
            if pts.is_empty() {
                self.err(Diagnostic::out_of_range(v.span, "there must be at least one tower", "empty list"));
                return None;
            }
            return Some(Towers::Explicit { positions_m: pts });
        }
        let count = self.read_count(&v, 1, crate::limits::MAX_TOWERS as u64, "the tower count");
        let Some(along) = self.modifier(s, "along", path) else {
            if s.modifier("along").is_none() {
                self.err(
                    Diagnostic::missing_field(
                        s.span,
                        "generated towers need a polyline: `along [(x, y), ...]`",
                        "`along` missing",
                    )
                    .with_help("or list the towers: `towers [(0 m, 0 m), (100 m, 0 m)]`"),
                );
            }
            return None;
        };
        let items = self.read_list(&along);
        let mut poly = Vec::new();
        for it in &items {
            poly.push(self.read_point::<2>(it, "a polyline vertex")?);
        }
        if poly.len() < 2 {
            self.err(Diagnostic::out_of_range(along.span, "a polyline needs at least two points", "too few points"));
            return None;
        }
        let jitter = match self.modifier(s, "jitter", path) {
            Some(j) => self.read_q(&j, Dim::LENGTH, Bound::NonNegative, "the jitter")?,
            None => 0.0,
        };
        let tseed = match self.modifier(s, "seed", path) {
            Some(j) => self.read_count(&j, 0, u64::MAX, "the seed")?,
            None => derive_seed(seed, 1),
        };
        Some(Towers::Along { count: count? as u32, polyline_m: poly, jitter_m: jitter, seed: tseed })
    }

    /// A list of 1-based pairs `(a, b)`, checked against `n`, made 0-based.
    pub(super) fn pairs(&mut self, v: &V, n: Option<usize>, what: &str) -> Option<Vec<[u32; 2]>> {
        let items = self.read_list(v);
        let mut out = Vec::new();
        let max = n.unwrap_or(100_000) as u64;
        for it in &items {
            let Val::Tuple(t) = &it.val else {
                self.err(Diagnostic::wrong_kind(
                    it.span,
                    format!("expected a pair `(a, b)` of {what} numbers, found {}", it.describe()),
                    "expected (a, b)",
                ));
                return None;
            };
            if t.len() != 2 {
                self.err(Diagnostic::wrong_kind(it.span, format!("a pair has two {what} numbers"), "expected (a, b)"));
                return None;
            }
            let a = self.read_count(&t[0], 1, max, &format!("a {what} number"))?;
            let b = self.read_count(&t[1], 1, max, &format!("a {what} number"))?;
            if a == b {
                self.err(Diagnostic::out_of_range(
                    it.span,
                    format!("a pair joins two different {what}s"),
                    "same number twice",
                ));
                return None;
            }
            out.push([(a - 1) as u32, (b - 1) as u32]);
        }
        Some(out)
    }

    pub(super) fn devices(&mut self, f: &mut Fields, seed: u64) -> Option<Devices> {
        let path = f.path.clone();
        let placement = match (f.has("count"), f.has("positions")) {
            (true, true) => {
                let s = f.get("positions")?;
                // `height` belongs to `count`: read, so that the one error
                // is this one (in the block that gives both).
                let _ = (f.get("count"), f.get("height"));
                self.err(Diagnostic::duplicate_field(
                    s.head.span,
                    "give either `count` (generated devices) or `positions`, not both",
                    "both given",
                ));
                None
            }
            (false, false) => {
                self.missing(f, "count", "30 near lines within 100 m");
                None
            }
            (true, false) => {
                let s = f.get("count")?;
                let v = self.value(&s, &path, &["near", "within", "seed"], None);
                let count =
                    v.and_then(|v| self.read_count(&v, 0, crate::limits::MAX_DEVICES as u64, "the device count"));
                if let Some(nv) = self.modifier(&s, "near", &path) {
                    self.read_symbol(&nv, &["lines"], "placement rule");
                }
                let within = match self.modifier(&s, "within", &path) {
                    Some(w) => self.read_q(&w, Dim::LENGTH, Bound::NonNegative, "the lateral spread"),
                    None => Some(100.0),
                };
                let dseed = match self.modifier(&s, "seed", &path) {
                    Some(j) => self.read_count(&j, 0, u64::MAX, "the seed"),
                    None => Some(derive_seed(seed, 2)),
                };
                let height = match f.get("height") {
                    None => Some([0.0, 0.0]),
                    Some(h) => {
                        let lo = self
                            .value(&h, &path, &["to"], None)
                            .and_then(|v| self.read_q(&v, Dim::LENGTH, Bound::NonNegative, "the lowest device height"));
                        let hi = match self.modifier(&h, "to", &path) {
                            Some(v) => self.read_q(&v, Dim::LENGTH, Bound::NonNegative, "the highest device height"),
                            None => lo,
                        };
                        match (lo, hi) {
                            (Some(a), Some(b)) if b < a => {
                                self.err(Diagnostic::out_of_range(
                                    h.span,
                                    format!("the height range {a} m to {b} m is reversed"),
                                    "reversed range",
                                ));
                                None
                            }
                            (Some(a), Some(b)) => Some([a, b]),
                            _ => None,
                        }
                    }
                };
                Some(Placement::NearLines { count: count? as u32, within_m: within?, height_m: height?, seed: dseed? })
            }
            (false, true) => {
                let s = f.get("positions")?;
                let v = self.value(&s, &path, &[], None)?;
                let mut pts = Vec::new();
                for it in self.read_list(&v) {
                    pts.push(self.read_point::<3>(&it, "a device")?);
                }
                Some(Placement::Explicit { positions_m: pts })
            }
        };
        let power = self.field(f, &fields::DEVICES_POWER);
        let sinr = self.field(f, &fields::DEVICES_SINR);
        let noise = self.field(f, &fields::DEVICES_NOISE);
        if !f.has("count") {
            let _ = f.get("height");
        }
        self.finish(std::mem::replace(f, Fields::new("", f.span, vec![])));
        Some(Devices { placement: placement?, tx_power_w: power?, noise_w: noise?, sinr_threshold: sinr? })
    }

    pub(super) fn channel(&mut self, f: &mut Fields) -> Option<Channel> {
        let path = f.path.clone();
        let mut env_name = None;
        let (mut a, mut b) = (None, None);
        let mut env_failed = false;
        if let Some(s) = f.get("environment") {
            if let Some((name, mut ef)) = self.definition(&s, &path, DefKind::Environment) {
                env_name = Some(name);
                a = self.qty(&mut ef, "los_a", Dim::NONE, Bound::Positive, None, None);
                b = self.qty(&mut ef, "los_b", Dim::NONE, Bound::Positive, None, None);
                self.finish(ef);
            } else {
                env_failed = true;
            }
        }
        if env_failed {
            // Already reported; do not add "missing los_a" on top.
            let _ = (
                f.get("los_a"),
                f.get("los_b"),
                f.get("los_probability"),
                f.get("nlos_attenuation"),
                f.get("reference_gain"),
            );
            return None;
        }
        let has_env = env_name.is_some();
        let oa = self.qty(f, "los_a", Dim::NONE, Bound::Positive, if has_env { a } else { None }, None);
        let ob = self.qty(f, "los_b", Dim::NONE, Bound::Positive, if has_env { b } else { None }, None);
        let los_probability = match f.get("los_probability") {
            None => None,
            Some(s) => {
                let v = self.value(&s, &path, &[], None);
                Some(v.and_then(|v| self.read_q(&v, Dim::NONE, Bound::Probability, "the LoS probability"))?)
            }
        };
        let kappa = self.field(f, &fields::CHANNEL_NLOS);
        let beta = self.field(f, &fields::CHANNEL_BETA);
        self.finish(std::mem::replace(f, Fields::new("", f.span, vec![])));
        Some(Channel {
            environment: env_name,
            los_a: oa?,
            los_b: ob?,
            los_probability,
            nlos_attenuation: kappa?,
            reference_gain: beta?,
        })
    }
}
