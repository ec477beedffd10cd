//! The `fleet` section (with its `rotary_wing` model definitions) and the
//! `isac` section.

use super::*;

impl Cx<'_> {
    /// Resolves `field module.name { overrides }` to the definition's fields.
    pub(super) fn definition(&mut self, s: &Stmt, path: &str, kind: DefKind) -> Option<(String, Fields)> {
        self.check_mods(s, &[]);
        let Some(arg) = &s.arg else {
            self.err(Diagnostic::new(
                Code::WrongKind,
                s.head.span,
                format!("`{}` needs the name of a {}", s.head.name, kind.word()),
                "name missing",
            ));
            return None;
        };
        self.check_cmp(arg, &s.head.name, None);
        let v = self.eval_value(&arg.value)?;
        let Val::Path(p) = &v.val else {
            self.err(Diagnostic::new(
                Code::WrongKind,
                v.span,
                format!("expected the name of a {}, found {}", kind.word(), v.describe()),
                "expected a name",
            ));
            return None;
        };
        let def = self.find_def(p, kind, v.span)?;
        let mut items = def.stmt.block.as_ref().map(block_stmts).unwrap_or_default();
        if let Some(b) = &s.block {
            items = merge(items, block_stmts(b));
        }
        let fpath = format!("{path}.{}", s.head.name).trim_start_matches('.').to_string();
        Some((path_str(p), Fields::new(fpath, def.name.span, items)))
    }

    pub(super) fn fleet(&mut self, f: &mut Fields) -> Option<Fleet> {
        let path = f.path.clone();
        let uavs = self.count(f, "uavs", None, 1, crate::limits::MAX_UAVS as u64);
        let model = match f.get("model") {
            None => {
                self.missing(f, "model", "zeng.rotary_wing");
                None
            }
            Some(s) => self.definition(&s, &path, DefKind::Uav).and_then(|(name, mut mf)| {
                let r = self.rotary_wing(&mut mf, name);
                self.finish(mf);
                r
            }),
        };
        let payload = self.qty(f, "payload", Dim::MASS, Bound::NonNegative, Some(0.0), None);
        let circuit = self.qty(f, "circuit_power", Dim::POWER, Bound::NonNegative, Some(0.0), None);
        let altitude = self.qty(f, "altitude", Dim::LENGTH, Bound::Positive, None, None);
        let speed = self.qty(f, "speed", Dim::SPEED, Bound::Positive, None, None);
        let (start, goal) = match f.get("from") {
            None => {
                self.missing(f, "from", "(0 m, 2500 m) to (2500 m, 0 m)");
                (None, None)
            }
            Some(s) => {
                self.from_span = Some(s.span);
                let a = self.value(&s, &path, &["to"], None).and_then(|v| self.read_point::<2>(&v, "the start"));
                let b = match self.modifier(&s, "to", &path) {
                    Some(v) => self.read_point::<2>(&v, "the goal"),
                    None => {
                        if s.modifier("to").is_none() {
                            self.err(Diagnostic::new(
                                Code::MissingField,
                                s.span,
                                "`from` needs a goal: `from (x, y) to (x, y)`",
                                "goal missing",
                            ));
                        }
                        None
                    }
                };
                (a, b)
            }
        };
        let sep = self.qty(f, "separation", Dim::LENGTH, Bound::NonNegative, None, Some(Cmp::Ge));
        let antennas = self.count(f, "antennas", None, 1, crate::limits::MAX_ANTENNAS as u64);
        let battery = self.qty(f, "battery", Dim::ENERGY, Bound::Positive, Some(300e3), None);
        let headings = self.count(f, "headings", Some(16), 2, 360);
        self.finish(std::mem::replace(f, Fields::new("", f.span, vec![])));
        Some(Fleet {
            uavs: uavs? as u32,
            model: model?,
            payload_kg: payload?,
            circuit_power_w: circuit?,
            altitude_m: altitude?,
            speed_m_s: speed?,
            start_m: start?,
            goal_m: goal?,
            safe_distance_m: sep?,
            antennas: antennas? as u32,
            battery_j: battery?,
            headings: headings? as u32,
        })
    }

    pub(super) fn rotary_wing(&mut self, f: &mut Fields, name: String) -> Option<RotaryWing> {
        let weight = if f.has("mass") && !f.has("weight") {
            self.qty(f, "mass", Dim::MASS, Bound::Positive, None, None).map(|m| m * crate::ir::STANDARD_GRAVITY)
        } else {
            self.qty(f, "weight", Dim::FORCE, Bound::Positive, None, None)
        };
        let rho = self.qty(f, "air_density", Dim::DENSITY, Bound::Positive, None, None);
        let r = self.qty(f, "rotor_radius", Dim::LENGTH, Bound::Positive, None, None);
        let a = self.qty(f, "disc_area", Dim::AREA, Bound::Positive, None, None);
        let omega = self.qty(f, "blade_angular_velocity", Dim::ANGULAR_VELOCITY, Bound::Positive, None, None);
        let s = self.qty(f, "solidity", Dim::NONE, Bound::Probability, None, None);
        let sfp = self.qty(f, "fuselage_area", Dim::AREA, Bound::NonNegative, None, None);
        let k = self.qty(f, "induced_correction", Dim::NONE, Bound::NonNegative, None, None);
        let delta = self.qty(f, "profile_drag", Dim::NONE, Bound::NonNegative, None, None);
        Some(RotaryWing {
            name,
            weight_n: weight?,
            air_density_kg_m3: rho?,
            rotor_radius_m: r?,
            disc_area_m2: a?,
            blade_angular_velocity_rad_s: omega?,
            solidity: s?,
            fuselage_area_m2: sfp?,
            induced_correction: k?,
            profile_drag: delta?,
        })
    }

    pub(super) fn isac(&mut self, f: &mut Fields, uavs: Option<u32>, seed: u64) -> Option<Isac> {
        let path = f.path.clone();
        let links = match f.get("links") {
            None => Some(Links::Chain),
            Some(s) => {
                let v = self.value(&s, &path, &[], None)?;
                match &v.val {
                    Val::Path(_) | Val::Str(_) => {
                        self.read_symbol(&v, &["chain"], "link topology").map(|_| Links::Chain)
                    }
                    _ => self.pairs(&v, uavs.map(|u| u as usize), "UAV").map(|edges| Links::Explicit { edges }),
                }
            }
        };
        let sinr = self.qty(f, "sinr", Dim::NONE, Bound::Positive, None, Some(Cmp::Ge));
        let noise = self.qty(f, "noise", Dim::POWER, Bound::Positive, None, None);
        let power = self.qty(f, "power", Dim::POWER, Bound::Positive, None, Some(Cmp::Le));
        let (angles, gain) = match f.get("sense") {
            None => {
                self.missing(f, "sense", "[-10 deg, 0 deg, 10 deg] gain >= -4 dBW");
                (None, None)
            }
            Some(s) => {
                let v = self.value(&s, &path, &["gain"], None);
                let angles = v.and_then(|v| {
                    let mut out = Vec::new();
                    let mut ok = true;
                    let list = self.read_list(&v);
                    let max = crate::limits::MAX_SENSE_DIRECTIONS;
                    if list.len() > max {
                        self.err(
                            Diagnostic::new(
                                Code::OutOfRange,
                                v.span,
                                format!("{} sensing directions; the lower layer takes at most {max}", list.len()),
                                "too many directions",
                            )
                            .with_help("merge nearby directions, or sense fewer of them"),
                        );
                        ok = false;
                    }
                    for a in list {
                        match self.read_q(&a, Dim::ANGLE, Bound::Any, "a sensing direction") {
                            Some(x) if x.abs() <= std::f64::consts::FRAC_PI_2 + 1e-12 => out.push(x),
                            Some(_) => {
                                self.err(Diagnostic::new(
                                    Code::OutOfRange,
                                    a.span,
                                    "a sensing direction must lie in [-90 deg, 90 deg]",
                                    "out of range",
                                ));
                                ok = false;
                            }
                            None => ok = false,
                        }
                    }
                    ok.then_some(out)
                });
                let gain = match self.modifier(&s, "gain", &path) {
                    Some(g) => self.read_q(&g, Dim::POWER, Bound::Positive, "the beampattern gain threshold"),
                    None => {
                        if s.modifier("gain").is_none() {
                            self.err(
                                Diagnostic::new(
                                    Code::MissingField,
                                    s.span,
                                    "`sense` needs a gain threshold",
                                    "`gain` missing",
                                )
                                .with_help("write `sense [-10 deg, 0 deg, 10 deg] gain >= -4 dBW`"),
                            );
                        }
                        None
                    }
                };
                (angles, gain)
            }
        };
        let rician = self.qty(f, "rician", Dim::NONE, Bound::NonNegative, Some(10.0), None);
        let receiver = self.sym(f, "receiver", &["uniform"], "uniform").map(|_| Receiver::Uniform);
        let beta = self.qty(f, "reference_gain", Dim::NONE, Bound::Positive, Some(1e-6), None);
        let iseed = self.count(f, "seed", Some(derive_seed(seed, 3)), 0, u64::MAX);
        self.finish(std::mem::replace(f, Fields::new("", f.span, vec![])));
        let links = links?;
        let n = uavs.unwrap_or(1);
        let edges = match &links {
            Links::Chain => (1..n).map(|m| [m - 1, m]).collect(),
            Links::Explicit { edges } => edges.clone(),
        };
        Some(Isac {
            links,
            edges,
            sinr_threshold: sinr?,
            noise_w: noise?,
            max_power_w: power?,
            sense_angles_rad: angles?,
            beampattern_threshold_w: gain?,
            rician_k: rician?,
            receiver: receiver?,
            reference_gain: beta?,
            seed: iseed?,
        })
    }
}
