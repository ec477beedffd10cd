//! Exports of a schedule to the tools missions are flown and viewed with:
//! QGroundControl `.plan` files (one mission per UAV), GeoJSON and KML
//! (`gx:Track`, so Google Earth plays the mission back). Pure: a schedule
//! and an origin in, text out; the CLI writes the files.
//!
//! The local frame of a scenario is east-north-up metres around its
//! `corridor { origin (lat, lon[, alt]) }`; [`Georef`] converts with
//! `map_3d` on WGS84.

mod pads;
use crate::ir::GeoOrigin;
use crate::schedule::{Schedule, UavTrack};
pub use pads::Pads;
use serde_json::{Value, json};

/// The export formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Qgc,
    GeoJson,
    Kml,
}

impl Format {
    pub const NAMES: [&'static str; 3] = ["qgc", "geojson", "kml"];

    pub fn parse(s: &str) -> Option<Format> {
        match s {
            "qgc" | "plan" => Some(Format::Qgc),
            "geojson" | "json" => Some(Format::GeoJson),
            "kml" => Some(Format::Kml),
            _ => None,
        }
    }
}

/// Local east-north-up metres to WGS84 and back.
///
/// The origin's height is the ground's height above mean sea level (as maps
/// and QGroundControl give it); the EGM96 geoid height `N` at the origin
/// turns it into the ellipsoidal height that WGS84 conversions (and
/// GeoJSON) use: `h = H + N`. Over a corridor of 10 km, `N` changes by
/// well under a metre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Georef {
    pub origin: GeoOrigin,
    /// EGM96's geoid height at the origin (metres above the ellipsoid).
    pub geoid_m: f64,
}

impl Georef {
    pub fn new(origin: GeoOrigin) -> Georef {
        let n = egm96::egm96_compute_altitude_offset(origin.lat_rad.to_degrees(), origin.lon_rad.to_degrees());
        Georef { origin, geoid_m: if n.is_finite() { n } else { 0.0 } }
    }

    /// The origin's ellipsoidal height.
    fn ellipsoidal_origin_m(&self) -> f64 {
        self.origin.alt_m + self.geoid_m
    }

    /// `(latitude deg, longitude deg, ellipsoidal height m)` of a local
    /// point `(east, north, up)`.
    pub fn to_geodetic(&self, p: [f64; 3]) -> (f64, f64, f64) {
        let o = self.origin;
        let (lat, lon, h) = map_3d::enu2geodetic(
            p[0],
            p[1],
            p[2],
            o.lat_rad,
            o.lon_rad,
            self.ellipsoidal_origin_m(),
            map_3d::Ellipsoid::WGS84,
        );
        (lat.to_degrees(), lon.to_degrees(), h)
    }

    /// [`Georef::to_geodetic`], refusing what no file may carry: a
    /// coordinate that is not finite, or not a latitude and longitude.
    pub fn checked(&self, p: [f64; 3]) -> Result<(f64, f64, f64), ExportError> {
        let (lat, lon, h) = self.to_geodetic(p);
        if lat.is_finite() && lon.is_finite() && h.is_finite() && lat.abs() <= 90.0 && lon.abs() <= 180.0 {
            Ok((lat, lon, h))
        } else {
            Err(ExportError::BadCoordinates(format!(
                "the local point ({}, {}, {}) m maps to ({lat}, {lon}, {h}) (latitude, longitude, height)",
                p[0], p[1], p[2]
            )))
        }
    }

    /// The local point `(east, north, up)` of a geodetic position (degrees,
    /// ellipsoidal height).
    pub fn to_local(&self, lat_deg: f64, lon_deg: f64, h: f64) -> [f64; 3] {
        let o = self.origin;
        let (e, n, u) = map_3d::geodetic2enu(
            lat_deg.to_radians(),
            lon_deg.to_radians(),
            h,
            o.lat_rad,
            o.lon_rad,
            self.ellipsoidal_origin_m(),
            map_3d::Ellipsoid::WGS84,
        );
        [e, n, u]
    }
}

/// Why a schedule cannot be exported.
#[derive(Clone, Debug, PartialEq)]
pub enum ExportError {
    NoOrigin,
    BadStart(String),
    /// A point whose geodetic coordinates are not finite (or not a
    /// latitude and longitude): an origin or a position out of range.
    BadCoordinates(String),
    /// A time that the calendar of `--start` cannot hold.
    TimeOutOfRange(String),
}

impl std::fmt::Display for ExportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExportError::NoOrigin => write!(
                f,
                "the schedule has no geographic origin; add `origin (47.37 deg, 8.54 deg)` (latitude, longitude[, altitude]) to the scenario's `corridor` block and solve again, or pass `--origin 47.37,8.54`"
            ),
            ExportError::BadStart(s) => {
                write!(f, "`--start {s}` is not an RFC 3339 time (write it like `2026-06-01T09:00:00Z`)")
            }
            ExportError::BadCoordinates(s) => write!(f, "{s}; nothing is exported"),
            ExportError::TimeOutOfRange(s) => write!(f, "{s}; nothing is exported"),
        }
    }
}

/// UAV `u`'s flight as the exports show it, with its times from the
/// schedule's start: on the ground at its take-off pad (`-climb` s), over
/// the pad at the flight altitude (0 s), the schedule's positions, over its
/// landing pad at the arrival, on the ground there after the descent.
pub fn flight_points(s: &Schedule, u: &UavTrack, pads: &Pads) -> Vec<([f64; 3], f64)> {
    let inst = &s.instance;
    let mut pts = track_points(u, s.slot_s);
    if pts.len() == 1 {
        pts.push(pts[0]);
    }
    let h = inst.altitude_m;
    let (a, b) = (pads.takeoff(inst, u.id), pads.landing(inst, u.id));
    let n = pts.len();
    pts[0].0 = [a[0], a[1], pts[0].0[2]];
    pts[n - 1].0 = [b[0], b[1], pts[n - 1].0[2]];
    let t_end = pts[n - 1].1;
    let mut out = Vec::with_capacity(n + 2);
    out.push(([a[0], a[1], 0.0], -h / pads.climb_m_s));
    out.extend(pts);
    out.push(([b[0], b[1], 0.0], t_end + h / pads.descent_m_s));
    out
}

/// One point of a flight plan: where the UAV turns (or hovers), and how
/// long it holds there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Waypoint {
    /// Local `[east, north, up]` metres.
    pub position_m: [f64; 3],
    /// Time the UAV reaches the point, from the mission start.
    pub time_s: f64,
    /// Hover time at the point (hover slots), in seconds.
    pub hold_s: f64,
}

/// The waypoints of one UAV: the start, every point where the heading or
/// the speed changes (a hover slot is a hold at the point it starts at),
/// and the final position. Between two waypoints the UAV flies straight at
/// constant speed, so flying the list reproduces the track.
pub fn waypoints(u: &UavTrack, slot_s: f64) -> Vec<Waypoint> {
    let rows = u.flown();
    let mut out: Vec<Waypoint> = Vec::new();
    // The motion of the previous slot: `None` = hover, `Some(heading)`.
    let mut prev: Option<Option<f64>> = None;
    for r in rows {
        let motion = (r.speed_m_s > 0.0).then_some(r.heading_rad);
        let t = r.t as f64 * slot_s;
        let changed = match (prev, motion) {
            (None, _) => true,
            (Some(Some(a)), Some(b)) => (a - b).abs() > 1e-9,
            (Some(a), b) => a.is_some() != b.is_some(),
        };
        let same_place = out.last().is_some_and(|w| dist(w.position_m, r.position_m) < 1e-6);
        if changed && !same_place {
            out.push(Waypoint { position_m: r.position_m, time_s: t, hold_s: 0.0 });
        }
        if motion.is_none()
            && let Some(w) = out.last_mut()
        {
            w.hold_s += slot_s;
        }
        prev = Some(motion);
    }
    let end = u.final_position_m;
    let t_end = rows.len() as f64 * slot_s;
    if out.last().is_none_or(|w| dist(w.position_m, end) >= 1e-6) {
        out.push(Waypoint { position_m: end, time_s: t_end, hold_s: 0.0 });
    }
    simplify(out, WAYPOINT_TOLERANCE_M)
}

/// The waypoints a plan flies: [`waypoints`] with the first moved over the
/// UAV's take-off pad and the last over its landing pad (holds kept).
pub fn plan_waypoints(s: &Schedule, u: &UavTrack, pads: &Pads) -> Vec<Waypoint> {
    let mut wps = waypoints(u, s.slot_s);
    if wps.len() == 1 {
        let mut end = wps[0];
        end.hold_s = 0.0;
        wps.push(end);
    }
    let (a, b) = (pads.takeoff(&s.instance, u.id), pads.landing(&s.instance, u.id));
    if let Some(w) = wps.first_mut() {
        w.position_m = [a[0], a[1], w.position_m[2]];
    }
    if let Some(w) = wps.last_mut() {
        w.position_m = [b[0], b[1], w.position_m[2]];
    }
    wps
}

/// How far from the schedule's track a simplified plan may pass: 5 cm.
pub const WAYPOINT_TOLERANCE_M: f64 = 0.05;

/// Douglas-Peucker on the waypoints, holds kept: a waypoint goes when the
/// segment that replaces it passes within `tol` of it and of every waypoint
/// it skips. Every slot position lies on the segments between the
/// waypoints, and a point's distance to a segment is largest at a vertex,
/// so the whole track stays within `tol` of the plan. A heading step of
/// 1e-9 rad no longer makes a waypoint (77 became 24 on a 3-UAV plan).
fn simplify(wps: Vec<Waypoint>, tol: f64) -> Vec<Waypoint> {
    if wps.len() <= 2 {
        return wps;
    }
    let mut keep = vec![false; wps.len()];
    keep[0] = true;
    keep[wps.len() - 1] = true;
    for (k, w) in wps.iter().enumerate() {
        if w.hold_s > 0.0 {
            keep[k] = true;
        }
    }
    // Between consecutive fixed waypoints, split recursively.
    let fixed: Vec<usize> = (0..wps.len()).filter(|&k| keep[k]).collect();
    let mut stack: Vec<(usize, usize)> = fixed.windows(2).map(|w| (w[0], w[1])).collect();
    while let Some((a, b)) = stack.pop() {
        let (pa, pb) = (wps[a].position_m, wps[b].position_m);
        let far =
            (a + 1..b).map(|k| (k, segment_distance3(pa, pb, wps[k].position_m))).max_by(|x, y| x.1.total_cmp(&y.1));
        if let Some((k, d)) = far
            && d > tol
        {
            keep[k] = true;
            stack.push((a, k));
            stack.push((k, b));
        }
    }
    wps.into_iter().zip(keep).filter(|(_, k)| *k).map(|(w, _)| w).collect()
}

/// The distance from `p` to the segment `a`-`b`.
fn segment_distance3(a: [f64; 3], b: [f64; 3], p: [f64; 3]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let ap = [p[0] - a[0], p[1] - a[1], p[2] - a[2]];
    let l2 = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
    let t = if l2 > 0.0 { ((ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / l2).clamp(0.0, 1.0) } else { 0.0 };
    dist(p, [a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]])
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// MAVLink commands and frames used by the plans.
mod mav {
    pub const NAV_WAYPOINT: u32 = 16;
    pub const NAV_LAND: u32 = 21;
    pub const NAV_TAKEOFF: u32 = 22;
    pub const DO_CHANGE_SPEED: u32 = 178;
    /// `MAV_FRAME_GLOBAL_RELATIVE_ALT`: altitude above the home position.
    pub const FRAME_RELATIVE_ALT: u32 = 3;
    /// `MAV_FRAME_MISSION`, for commands without a position.
    pub const FRAME_MISSION: u32 = 2;
    /// `MAV_TYPE_QUADROTOR`.
    pub const VEHICLE_QUADROTOR: u32 = 2;
    /// `MAV_AUTOPILOT_PX4`.
    pub const FIRMWARE_PX4: u32 = 12;
}

fn simple_item(id: usize, command: u32, frame: u32, params: [Value; 7]) -> Value {
    let alt = params[6].clone();
    let mut item = json!({
        "type": "SimpleItem",
        "autoContinue": true,
        "command": command,
        "doJumpId": id,
        "frame": frame,
        "params": params.to_vec(),
    });
    if frame == mav::FRAME_RELATIVE_ALT {
        item["Altitude"] = alt;
        item["AltitudeMode"] = json!(1);
        item["AMSLAltAboveTerrain"] = Value::Null;
    }
    item
}

/// One QGroundControl `.plan` per UAV (QGC holds one mission per plan):
/// takeoff at the UAV's pad to the flight altitude, the cruise speed, a
/// `NAV_WAYPOINT` at each waypoint (param 1 = hold time in seconds; the
/// first over the take-off pad, the last over the landing pad), and a land
/// item at the landing pad. Each plan's home is its own take-off pad, at
/// the ground's height above mean sea level (`plannedHomePosition`, as QGC
/// reads it); the items' altitudes are relative to that home.
pub fn qgc_plans(s: &Schedule, g: &Georef, pads: &Pads) -> Result<Vec<(usize, String)>, ExportError> {
    let inst = &s.instance;
    s.uavs
        .iter()
        .map(|u| -> Result<(usize, String), ExportError> {
            let wps = plan_waypoints(s, u, pads);
            let pad = pads.takeoff(inst, u.id);
            let land = pads.landing(inst, u.id);
            let (home_lat, home_lon, home_h) = g.checked([pad[0], pad[1], 0.0])?;
            let home = (home_lat, home_lon, home_h - g.geoid_m);
            let mut items = Vec::new();
            let mut id = 1;
            let null = || Value::Null;
            items.push(simple_item(
                id,
                mav::NAV_TAKEOFF,
                mav::FRAME_RELATIVE_ALT,
                [json!(0), json!(0), json!(0), null(), json!(home_lat), json!(home_lon), json!(inst.altitude_m)],
            ));
            id += 1;
            items.push(simple_item(
                id,
                mav::DO_CHANGE_SPEED,
                mav::FRAME_MISSION,
                [json!(1), json!(inst.speed_m_s), json!(-1), json!(0), json!(0), json!(0), json!(0)],
            ));
            id += 1;
            for w in &wps {
                let (lat, lon, _) = g.checked([w.position_m[0], w.position_m[1], 0.0])?;
                items.push(simple_item(
                    id,
                    mav::NAV_WAYPOINT,
                    mav::FRAME_RELATIVE_ALT,
                    [json!(w.hold_s), json!(0), json!(0), null(), json!(lat), json!(lon), json!(w.position_m[2])],
                ));
                id += 1;
            }
            let (lat, lon, _) = g.checked([land[0], land[1], 0.0])?;
            items.push(simple_item(
                id,
                mav::NAV_LAND,
                mav::FRAME_RELATIVE_ALT,
                [json!(0), json!(0), json!(0), null(), json!(lat), json!(lon), json!(0)],
            ));
            let plan = json!({
                "fileType": "Plan",
                "version": 1,
                "groundStation": "QGroundControl",
                "geoFence": { "circles": [], "polygons": [], "version": 2 },
                "rallyPoints": { "points": [], "version": 2 },
                "mission": {
                    "version": 2,
                    "firmwareType": mav::FIRMWARE_PX4,
                    "vehicleType": mav::VEHICLE_QUADROTOR,
                    "cruiseSpeed": inst.speed_m_s,
                    "hoverSpeed": inst.speed_m_s,
                    "plannedHomePosition": [home.0, home.1, home.2],
                    "items": items,
                },
            });
            let text = serde_json::to_string_pretty(&plan).unwrap_or_default() + "\n";
            Ok((u.id, text))
        })
        .collect()
}

/// The positions of a track, slot by slot, with their times: the slot
/// starts up to the arrival, then the final position.
fn track_points(u: &UavTrack, slot_s: f64) -> Vec<([f64; 3], f64)> {
    let rows = u.flown();
    let mut pts: Vec<([f64; 3], f64)> = rows.iter().map(|r| (r.position_m, r.t as f64 * slot_s)).collect();
    pts.push((u.final_position_m, rows.len() as f64 * slot_s));
    pts
}

fn props(pairs: Vec<(&str, Value)>) -> geojson::JsonObject {
    pairs.into_iter().map(|(k, v)| (k.to_string(), v)).collect()
}

fn feature(geometry: geojson::Geometry, properties: geojson::JsonObject) -> geojson::Feature {
    geojson::Feature { geometry: Some(geometry), properties: Some(properties), ..Default::default() }
}

/// A GeoJSON FeatureCollection: one LineString per UAV ([`flight_points`],
/// from its take-off pad on the ground to its landing pad, per-point times
/// in `times_s`), a Point per device (who collected it and when), the
/// towers and the lines. Positions are `[lon, lat, height]`, the height
/// ellipsoidal (the origin's height above sea level, plus the geoid height
/// there, plus the point's height above the ground).
pub fn geojson(s: &Schedule, g: &Georef, pads: &Pads) -> Result<String, ExportError> {
    // 7 decimals of a degree are 1.1 cm at the equator; heights to the mm.
    let round = |x: f64, d: f64| (x * d).round() / d;
    let pos = |p: [f64; 3]| -> Result<Vec<f64>, ExportError> {
        let (lat, lon, h) = g.checked(p)?;
        Ok(vec![round(lon, 1e7), round(lat, 1e7), round(h, 1e3)])
    };
    let line = |pts: Vec<Vec<f64>>| {
        let mut parts = split_antimeridian(pts);
        if parts.len() == 1 {
            geojson::Geometry::new_line_string(parts.pop().unwrap_or_default())
        } else {
            geojson::Geometry::new(geojson::GeometryValue::new_multi_line_string(parts))
        }
    };
    let inst = &s.instance;
    let mut features = Vec::new();
    for u in &s.uavs {
        let pts = flight_points(s, u, pads);
        let coords = pts.iter().map(|(p, _)| pos(*p)).collect::<Result<Vec<_>, _>>()?;
        features.push(feature(
            line(coords),
            props(vec![
                ("kind", json!("uav-track")),
                ("uav", json!(u.id + 1)),
                ("energy_j", json!(u.energy_j)),
                ("arrival_s", json!(u.arrival_slot.map(|a| a as f64 * s.slot_s))),
                // Times to the millisecond (the climb's is a fraction).
                ("times_s", json!(pts.iter().map(|(_, t)| round(*t, 1e3)).collect::<Vec<_>>())),
            ]),
        ));
    }
    for (d, c) in inst.devices.iter().zip(s.collections()) {
        features.push(feature(
            geojson::Geometry::new_point(pos(d.position_m)?),
            props(vec![
                ("kind", json!("device")),
                ("device", json!(d.id + 1)),
                ("collected_by_uav", json!(c.map(|(u, _)| u + 1))),
                ("collected_at_s", json!(c.map(|(_, t)| t as f64 * s.slot_s))),
            ]),
        ));
    }
    for (k, t) in inst.towers_m.iter().enumerate() {
        features.push(feature(
            geojson::Geometry::new_point(pos([t[0], t[1], 0.0])?),
            props(vec![("kind", json!("tower")), ("tower", json!(k + 1))]),
        ));
    }
    for l in &inst.lines {
        let (Some(a), Some(b)) = (inst.towers_m.get(l[0]), inst.towers_m.get(l[1])) else { continue };
        features.push(feature(
            line(vec![pos([a[0], a[1], 0.0])?, pos([b[0], b[1], 0.0])?]),
            props(vec![("kind", json!("line")), ("towers", json!([l[0] + 1, l[1] + 1]))]),
        ));
    }
    let fc = geojson::FeatureCollection {
        bbox: None,
        features,
        foreign_members: Some(props(vec![
            ("scenario", json!(s.scenario)),
            ("instance", json!(s.instance_name)),
            ("method", json!(s.method)),
            ("slot_s", json!(s.slot_s)),
        ])),
    };
    Ok(serde_json::to_string_pretty(&fc).unwrap_or_default() + "\n")
}

/// A line of `[lon, lat, ...]` positions split where it crosses the
/// antimeridian (RFC 7946, 3.1.9): each crossing ends one part at
/// longitude +-180 and starts the next at -+180, at the latitude
/// interpolated there.
pub fn split_antimeridian(pts: Vec<Vec<f64>>) -> Vec<Vec<Vec<f64>>> {
    let mut parts: Vec<Vec<Vec<f64>>> = vec![Vec::new()];
    for p in pts {
        if let Some(q) = parts.last().and_then(|l| l.last()).cloned()
            && (p[0] - q[0]).abs() > 180.0
        {
            // Unwrap p's longitude next to q's, then cut at q's side.
            let side = q[0].signum();
            let lon_p = p[0] + 360.0 * side;
            let f = (180.0 * side - q[0]) / (lon_p - q[0]);
            let at = |k: usize| q[k] + f * (p[k] - q[k]);
            let mut end = vec![180.0 * side, at(1)];
            let mut start = vec![-180.0 * side, at(1)];
            for k in 2..p.len().min(q.len()) {
                end.push(at(k));
                start.push(at(k));
            }
            if let Some(l) = parts.last_mut() {
                l.push(end);
            }
            parts.push(vec![start]);
        }
        if let Some(l) = parts.last_mut() {
            l.push(p);
        }
    }
    parts
}

/// Parses `--start` (RFC 3339) into the mission's start time.
pub fn parse_start(s: &str) -> Result<chrono::DateTime<chrono::Utc>, ExportError> {
    chrono::DateTime::parse_from_rfc3339(s)
        .map(|t| t.with_timezone(&chrono::Utc))
        .map_err(|_| ExportError::BadStart(s.to_string()))
}

/// The default mission start of KML tracks (any fixed instant would do;
/// `--start` sets the real one).
pub const DEFAULT_START: &str = "2026-01-01T00:00:00Z";

fn element(name: &str, content: Option<String>, children: Vec<kml::types::Element>) -> kml::types::Element {
    kml::types::Element { name: name.to_string(), attrs: Default::default(), content, children }
}

fn placemark(name: String, description: String, geometry: Option<kml::types::Geometry>) -> kml::Kml {
    kml::Kml::Placemark(kml::types::Placemark {
        name: Some(name),
        description: Some(description),
        geometry,
        ..Default::default()
    })
}

/// KML: a `gx:Track` per UAV ([`flight_points`]: a `when` per point, the
/// climb before `start`; coordinates relative to the ground), so Google
/// Earth can play the mission back; the devices,
/// towers and lines as placemarks.
pub fn kml(s: &Schedule, g: &Georef, pads: &Pads, start: chrono::DateTime<chrono::Utc>) -> Result<String, ExportError> {
    use kml::types::{AltitudeMode, Coord, Geometry, LineString, Point};
    let inst = &s.instance;
    let when = |t: f64| -> Result<String, ExportError> {
        let late = || {
            ExportError::TimeOutOfRange(format!("the mission time {t} s after --start {start} is beyond the calendar"))
        };
        let ms = (t * 1000.0).round();
        if !ms.is_finite() || ms.abs() > 9.0e15 {
            return Err(late());
        }
        let d = chrono::Duration::try_milliseconds(ms as i64).ok_or_else(late)?;
        let at = start.checked_add_signed(d).ok_or_else(late)?;
        Ok(at.to_rfc3339_opts(chrono::SecondsFormat::Millis, true))
    };
    let mut elements = vec![kml::Kml::Element(element(
        "name",
        Some(if s.instance_name.is_empty() {
            format!("{} - {}", s.scenario, s.method)
        } else {
            format!("{} [{}] - {}", s.scenario, s.instance_name, s.method)
        }),
        vec![],
    ))];
    // Styles: a colour-blind-safe colour per UAV track (the figures'
    // palette), the devices by whether they were collected, the towers and
    // the lines (KML colours are aabbggrr).
    let abgr = |c: (u8, u8, u8)| format!("ff{:02x}{:02x}{:02x}", c.2, c.1, c.0);
    let style = |id: String, children: Vec<kml::types::Element>| {
        let mut e = element("Style", None, children);
        e.attrs.insert("id".into(), id);
        kml::Kml::Element(e)
    };
    let line_style = |color: String, width: &str| {
        element(
            "LineStyle",
            None,
            vec![element("color", Some(color), vec![]), element("width", Some(width.into()), vec![])],
        )
    };
    let icon_style = |color: String, scale: &str| {
        element(
            "IconStyle",
            None,
            vec![element("color", Some(color), vec![]), element("scale", Some(scale.into()), vec![])],
        )
    };
    for u in &s.uavs {
        elements.push(style(format!("uav-{}", u.id + 1), vec![line_style(abgr(crate::report::palette(u.id)), "3")]));
    }
    elements.push(style("md-collected".into(), vec![icon_style(abgr((0, 158, 115)), "0.8")]));
    elements.push(style("md-missed".into(), vec![icon_style(abgr((213, 94, 0)), "1.0")]));
    elements.push(style("tower".into(), vec![icon_style(abgr((90, 90, 90)), "0.6")]));
    elements.push(style("line".into(), vec![line_style(abgr((150, 150, 150)), "2")]));
    for u in &s.uavs {
        let pts = flight_points(s, u, pads);
        let mut children = vec![element("altitudeMode", Some("relativeToGround".into()), vec![])];
        for (_, t) in &pts {
            children.push(element("when", Some(when(*t)?), vec![]));
        }
        for (p, _) in &pts {
            let (lat, lon, _) = g.checked([p[0], p[1], 0.0])?;
            children.push(element("gx:coord", Some(format!("{lon} {lat} {}", p[2])), vec![]));
        }
        let mut track = element("gx:Track", None, children);
        track.attrs.insert("xmlns:gx".into(), "http://www.google.com/kml/ext/2.2".into());
        let kml::Kml::Placemark(mut pm) = placemark(format!("UAV {}", u.id + 1), format!("{:.1} J", u.energy_j), None)
        else {
            continue;
        };
        pm.style_url = Some(format!("#uav-{}", u.id + 1));
        pm.children.push(track);
        elements.push(kml::Kml::Placemark(pm));
    }
    let ground = |x: f64, y: f64| -> Result<Coord, ExportError> {
        let (lat, lon, _) = g.checked([x, y, 0.0])?;
        Ok(Coord { x: lon, y: lat, z: Some(0.0) })
    };
    let styled = |k: kml::Kml, url: &str| match k {
        kml::Kml::Placemark(mut pm) => {
            pm.style_url = Some(url.to_string());
            kml::Kml::Placemark(pm)
        }
        other => other,
    };
    for (d, c) in inst.devices.iter().zip(s.collections()) {
        let desc = match c {
            Some((u, t)) => format!("collected by UAV {} at {} s", u + 1, t as f64 * s.slot_s),
            None => "not collected".to_string(),
        };
        let pt = Point { coord: ground(d.position_m[0], d.position_m[1])?, ..Default::default() };
        let pm = placemark(format!("MD {}", d.id + 1), desc, Some(Geometry::Point(pt)));
        elements.push(styled(pm, if c.is_some() { "#md-collected" } else { "#md-missed" }));
    }
    for (k, t) in inst.towers_m.iter().enumerate() {
        let pt = Point { coord: ground(t[0], t[1])?, ..Default::default() };
        elements
            .push(styled(placemark(format!("tower {}", k + 1), String::new(), Some(Geometry::Point(pt))), "#tower"));
    }
    for l in &inst.lines {
        let (Some(a), Some(b)) = (inst.towers_m.get(l[0]), inst.towers_m.get(l[1])) else { continue };
        let ls = LineString {
            coords: vec![ground(a[0], a[1])?, ground(b[0], b[1])?],
            altitude_mode: AltitudeMode::ClampToGround,
            ..Default::default()
        };
        elements.push(styled(
            placemark(format!("line {}-{}", l[0] + 1, l[1] + 1), String::new(), Some(Geometry::LineString(ls))),
            "#line",
        ));
    }
    let doc = kml::Kml::KmlDocument(kml::KmlDocument {
        version: kml::KmlVersion::V22,
        attrs: [("xmlns".to_string(), "http://www.opengis.net/kml/2.2".to_string())].into_iter().collect(),
        elements: vec![kml::Kml::Document { attrs: Default::default(), elements }],
    });
    let mut buf = Vec::new();
    {
        let mut w = kml::KmlWriter::<_, f64>::from_writer(&mut buf);
        let _ = w.write(&doc);
    }
    let mut text = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    text.push_str(&String::from_utf8_lossy(&buf));
    text.push('\n');
    Ok(text)
}
