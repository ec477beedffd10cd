//! Physical dimensions and units. Every quantity is converted to SI when it
//! is read; the dimension is checked where the value is used.

pub use crate::units::Dim;

/// How a unit maps a written number to SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    /// `si = x * factor`
    Linear(f64),
    /// `si = 10^((x + offset_db) / 10)`: dB (ratio), dBW, dBm (power).
    Decibel { offset_db: f64 },
}

/// A simple (non-compound) unit.
#[derive(Clone, Copy, Debug)]
pub struct UnitDef {
    pub name: &'static str,
    pub scale: Scale,
    pub dim: Dim,
}

const fn lin(name: &'static str, f: f64, dim: Dim) -> UnitDef {
    UnitDef { name, scale: Scale::Linear(f), dim }
}

/// Every unit the language knows.
pub const UNITS: &[UnitDef] = &[
    lin("m", 1.0, Dim::LENGTH),
    lin("km", 1e3, Dim::LENGTH),
    lin("cm", 1e-2, Dim::LENGTH),
    lin("mm", 1e-3, Dim::LENGTH),
    lin("s", 1.0, Dim::TIME),
    lin("ms", 1e-3, Dim::TIME),
    lin("us", 1e-6, Dim::TIME),
    lin("min", 60.0, Dim::TIME),
    lin("h", 3600.0, Dim::TIME),
    lin("g", 1e-3, Dim::MASS),
    lin("kg", 1.0, Dim::MASS),
    lin("N", 1.0, Dim::FORCE),
    lin("J", 1.0, Dim::ENERGY),
    lin("kJ", 1e3, Dim::ENERGY),
    lin("MJ", 1e6, Dim::ENERGY),
    lin("Wh", 3600.0, Dim::ENERGY),
    lin("kWh", 3.6e6, Dim::ENERGY),
    lin("W", 1.0, Dim::POWER),
    lin("mW", 1e-3, Dim::POWER),
    lin("uW", 1e-6, Dim::POWER),
    lin("kW", 1e3, Dim::POWER),
    UnitDef { name: "dBW", scale: Scale::Decibel { offset_db: 0.0 }, dim: Dim::POWER },
    UnitDef { name: "dBm", scale: Scale::Decibel { offset_db: -30.0 }, dim: Dim::POWER },
    UnitDef { name: "dB", scale: Scale::Decibel { offset_db: 0.0 }, dim: Dim::NONE },
    lin("rad", 1.0, Dim::ANGLE),
    lin("deg", std::f64::consts::PI / 180.0, Dim::ANGLE),
    lin("rpm", 2.0 * std::f64::consts::PI / 60.0, Dim::ANGULAR_VELOCITY),
    lin("Hz", 1.0, Dim([0, 0, -1, 0])),
];

pub fn lookup(name: &str) -> Option<&'static UnitDef> {
    UNITS.iter().find(|u| u.name == name)
}

/// A unit as written: either one (possibly logarithmic) unit, or a linear
/// compound (`kg/m^3`, `km/h`, `rad/s`).
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    pub text: String,
    pub scale: Scale,
    pub dim: Dim,
}

/// Why a unit string could not be read: the offending atom and its byte
/// range inside the string.
#[derive(Clone, Debug, PartialEq)]
pub struct UnitError {
    pub atom: String,
    pub start: usize,
    pub end: usize,
    pub reason: UnitErrorKind,
}

#[derive(Clone, Debug, PartialEq)]
pub enum UnitErrorKind {
    Unknown,
    LogInCompound,
    BadPower,
}

/// Parses `m`, `m/s`, `kg/m^3`, `dBm`, `kg*m^2/s^3`.
pub fn parse_unit(text: &str) -> Result<Unit, UnitError> {
    let mut factor = 1.0;
    let mut dim = Dim::NONE;
    let mut pieces = 0;
    let mut single_log = None;
    let mut pos = 0;
    let mut op = '*';
    let bytes: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        let start = pos;
        let mut atom = String::new();
        while i < bytes.len() && bytes[i].is_ascii_alphabetic() {
            atom.push(bytes[i]);
            i += 1;
        }
        let mut power: i8 = 1;
        if i < bytes.len() && bytes[i] == '^' {
            i += 1;
            let mut num = String::new();
            while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == '-') {
                num.push(bytes[i]);
                i += 1;
            }
            power = match num.parse::<i8>() {
                Ok(p) if (-9..=9).contains(&p) => p,
                _ => {
                    return Err(UnitError {
                        atom: format!("{atom}^{num}"),
                        start,
                        end: start + atom.len() + 1 + num.len(),
                        reason: UnitErrorKind::BadPower,
                    });
                }
            };
        }
        let end = start + atom.len() + if power != 1 { 1 + power.to_string().len() } else { 0 };
        let def = lookup(&atom).ok_or(UnitError {
            atom: atom.clone(),
            start,
            end: start + atom.len(),
            reason: UnitErrorKind::Unknown,
        })?;
        pieces += 1;
        match def.scale {
            Scale::Linear(f) => {
                let f = libm::pow(f, power as f64);
                let d = def.dim.pow(power);
                if op == '*' {
                    factor *= f;
                    dim = dim.times(d);
                } else {
                    factor /= f;
                    dim = dim.per(d);
                }
            }
            Scale::Decibel { .. } => {
                single_log = Some(def);
                if pieces > 1 || power != 1 {
                    return Err(UnitError { atom, start, end, reason: UnitErrorKind::LogInCompound });
                }
            }
        }
        pos = end;
        if i < bytes.len() {
            op = if bytes[i] == '/' { '/' } else { '*' };
            i += 1;
            pos += 1;
        }
    }
    if let Some(def) = single_log {
        if pieces > 1 {
            return Err(UnitError {
                atom: def.name.to_string(),
                start: 0,
                end: text.len(),
                reason: UnitErrorKind::LogInCompound,
            });
        }
        return Ok(Unit { text: text.to_string(), scale: def.scale, dim: def.dim });
    }
    Ok(Unit { text: text.to_string(), scale: Scale::Linear(factor), dim })
}

impl Unit {
    pub fn to_si(&self, x: f64) -> f64 {
        match self.scale {
            Scale::Linear(f) => x * f,
            Scale::Decibel { offset_db } => libm::pow(10.0, (x + offset_db) / 10.0),
        }
    }
    pub fn from_si(&self, si: f64) -> f64 {
        match self.scale {
            Scale::Linear(f) => si / f,
            Scale::Decibel { offset_db } => 10.0 * libm::log10(si) - offset_db,
        }
    }
    pub fn is_log(&self) -> bool {
        matches!(self.scale, Scale::Decibel { .. })
    }
}

/// A unit close to `name`, for "did you mean".
pub fn suggest(name: &str) -> Option<&'static str> {
    let lower = name.to_lowercase();
    let aliases: &[(&str, &str)] = &[
        ("meter", "m"),
        ("meters", "m"),
        ("metre", "m"),
        ("metres", "m"),
        ("sec", "s"),
        ("secs", "s"),
        ("second", "s"),
        ("seconds", "s"),
        ("mps", "m/s"),
        ("kmh", "km/h"),
        ("kph", "km/h"),
        ("degree", "deg"),
        ("degrees", "deg"),
        ("watt", "W"),
        ("watts", "W"),
        ("dbm", "dBm"),
        ("dbw", "dBW"),
        ("db", "dB"),
        ("mw", "mW"),
        ("w", "W"),
        ("kj", "kJ"),
        ("j", "J"),
        ("wh", "Wh"),
        ("n", "N"),
        ("minute", "min"),
        ("minutes", "min"),
        ("kilometer", "km"),
        ("kilometers", "km"),
        ("radian", "rad"),
        ("radians", "rad"),
    ];
    if let Some((_, u)) = aliases.iter().find(|(a, _)| *a == lower) {
        return Some(u);
    }
    crate::diag::did_you_mean(name, UNITS.iter().map(|u| u.name))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn si(x: f64, u: &str) -> (f64, Dim) {
        let u = parse_unit(u).unwrap();
        (u.to_si(x), u.dim)
    }

    #[test]
    fn converts_to_si() {
        assert_eq!(si(2.5, "km"), (2500.0, Dim::LENGTH));
        let (v, d) = si(72.0, "km/h");
        assert!((v - 20.0).abs() < 1e-12 && d == Dim::SPEED);
        let (v, d) = si(-94.0, "dBm");
        assert!((v - libm::pow(10.0, -12.4)).abs() < 1e-20 && d == Dim::POWER);
        let (v, _) = si(-4.0, "dBW");
        assert!((v - 0.398_107_170_553_497_3).abs() < 1e-12);
        let (v, d) = si(3.0, "dB");
        assert!((v - 1.995_262_314_968_879_5).abs() < 1e-12 && d == Dim::NONE);
        assert_eq!(si(1.225, "kg/m^3").1, Dim::DENSITY);
        assert_eq!(si(0.503, "m^2").1, Dim::AREA);
        assert_eq!(si(300.0, "rad/s").1, Dim::ANGULAR_VELOCITY);
        assert_eq!(si(1.0, "kg*m^2/s^3").1, Dim::POWER);
        let (v, _) = si(1.0, "Wh");
        assert_eq!(v, 3600.0);
        let (v, _) = si(5.0, "min");
        assert_eq!(v, 300.0);
    }

    #[test]
    fn rejects_bad_units() {
        assert_eq!(parse_unit("furlong").unwrap_err().reason, UnitErrorKind::Unknown);
        assert_eq!(parse_unit("dBm/s").unwrap_err().reason, UnitErrorKind::LogInCompound);
        assert_eq!(suggest("meters"), Some("m"));
        assert_eq!(suggest("dbm"), Some("dBm"));
    }

    #[test]
    fn names_dimensions() {
        assert_eq!(Dim::SPEED.name(), "a speed");
        assert_eq!(Dim::LENGTH.times(Dim::LENGTH), Dim::AREA);
        assert_eq!(Dim::POWER.times(Dim::TIME), Dim::ENERGY);
    }
}
