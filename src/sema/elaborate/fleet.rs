//! The `fleet` section (with its `rotary_wing` model definitions) and the
//! `isac` section.

use super::*;
use crate::sema::fields;

impl Cx<'_> {
    /// Resolves `field module.name { overrides }` to the definition's fields.
    pub(super) fn definition(&mut self, s: &Stmt, path: &str, kind: DefKind) -> Option<(String, Fields)> {
        self.check_mods(s, &[]);
        let Some(arg) = &s.arg else {
            self.err(Diagnostic::wrong_kind(
                s.head.span,
                format!("`{}` needs the name of a {}", s.head.name, kind.word()),
                "name missing",
            ));
            return None;
        };
        self.check_cmp(arg, &s.head.name, None);
        let v = self.eval_value(&arg.value)?;
        let Val::Path(p) = &v.val else {
            self.err(Diagnostic::wrong_kind(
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
        let uavs = self.count_field(f, &fields::FLEET_UAVS);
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
        let payload = self.field(f, &fields::FLEET_PAYLOAD);
        let circuit = self.field(f, &fields::FLEET_CIRCUIT);
        let altitude = self.field(f, &fields::FLEET_ALTITUDE);
        let speed = self.field(f, &fields::FLEET_SPEED);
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
                            self.err(Diagnostic::missing_field(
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
        let sep = self.field(f, &fields::FLEET_SEPARATION);
        let antennas = self.count_field(f, &fields::FLEET_ANTENNAS);
        let battery = self.field(f, &fields::FLEET_BATTERY);
        let headings = self.count_field(f, &fields::FLEET_HEADINGS);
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
        let rho = self.field(f, &fields::MODEL_AIR_DENSITY);
        let r = self.field(f, &fields::MODEL_ROTOR_RADIUS);
        let a = self.field(f, &fields::MODEL_DISC_AREA);
        let omega = self.field(f, &fields::MODEL_OMEGA);
        let s = self.field(f, &fields::MODEL_SOLIDITY);
        let sfp = self.field(f, &fields::MODEL_FUSELAGE);
        let k = self.field(f, &fields::MODEL_INDUCED);
        let delta = self.field(f, &fields::MODEL_DRAG);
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
        let sinr = self.field(f, &fields::ISAC_SINR);
        let noise = self.field(f, &fields::ISAC_NOISE);
        let power = self.field(f, &fields::ISAC_POWER);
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
                            Diagnostic::out_of_range(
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
                                self.err(Diagnostic::out_of_range(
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
                                Diagnostic::missing_field(s.span, "`sense` needs a gain threshold", "`gain` missing")
                                    .with_help("write `sense [-10 deg, 0 deg, 10 deg] gain >= -4 dBW`"),
                            );
                        }
                        None
                    }
                };
                (angles, gain)
            }
        };
        let rician = self.field(f, &fields::ISAC_RICIAN);
        let receiver = self.sym(f, "receiver", &["uniform"], "uniform").map(|_| Receiver::Uniform);
        let beta = self.field(f, &fields::ISAC_BETA);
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
