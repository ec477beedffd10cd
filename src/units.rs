//! Physical dimensions: the ground floor both the compiler (units in
//! source) and the method catalogue (option kinds) share.

use std::fmt;

/// Exponents of (length, mass, time, angle).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Dim(pub [i8; 4]);

impl Dim {
    pub const NONE: Dim = Dim([0, 0, 0, 0]);
    pub const LENGTH: Dim = Dim([1, 0, 0, 0]);
    pub const MASS: Dim = Dim([0, 1, 0, 0]);
    pub const TIME: Dim = Dim([0, 0, 1, 0]);
    pub const ANGLE: Dim = Dim([0, 0, 0, 1]);
    pub const SPEED: Dim = Dim([1, 0, -1, 0]);
    pub const AREA: Dim = Dim([2, 0, 0, 0]);
    pub const DENSITY: Dim = Dim([-3, 1, 0, 0]);
    pub const FORCE: Dim = Dim([1, 1, -2, 0]);
    pub const ENERGY: Dim = Dim([2, 1, -2, 0]);
    pub const POWER: Dim = Dim([2, 1, -3, 0]);
    pub const ANGULAR_VELOCITY: Dim = Dim([0, 0, -1, 1]);

    pub fn times(self, o: Dim) -> Dim {
        let mut r = [0i8; 4];
        for (i, x) in r.iter_mut().enumerate() {
            *x = self.0[i].saturating_add(o.0[i]);
        }
        Dim(r)
    }
    pub fn per(self, o: Dim) -> Dim {
        let mut r = [0i8; 4];
        for (i, x) in r.iter_mut().enumerate() {
            *x = self.0[i].saturating_sub(o.0[i]);
        }
        Dim(r)
    }
    pub fn pow(self, n: i8) -> Dim {
        let mut r = [0i8; 4];
        for (i, x) in r.iter_mut().enumerate() {
            *x = self.0[i].saturating_mul(n);
        }
        Dim(r)
    }

    /// `a length`, `a speed`, ... for messages.
    pub fn name(self) -> String {
        for (d, n, _) in NAMED {
            if *d == self {
                return (*n).to_string();
            }
        }
        format!("a quantity in {}", self.si_unit())
    }

    /// The SI unit written out (`m/s`, `kg*m^2/s^3`).
    pub fn si_unit(self) -> String {
        for (d, _, u) in NAMED {
            if *d == self {
                return (*u).to_string();
            }
        }
        let names = ["m", "kg", "s", "rad"];
        let mut num = Vec::new();
        let mut den = Vec::new();
        for (i, &e) in self.0.iter().enumerate() {
            match e {
                0 => {}
                1 => num.push(names[i].to_string()),
                e if e > 0 => num.push(format!("{}^{}", names[i], e)),
                -1 => den.push(names[i].to_string()),
                e => den.push(format!("{}^{}", names[i], -e)),
            }
        }
        let n = if num.is_empty() { "1".to_string() } else { num.join("*") };
        if den.is_empty() { n } else { format!("{}/{}", n, den.join("/")) }
    }
}

const NAMED: &[(Dim, &str, &str)] = &[
    (Dim::NONE, "a plain number (or a ratio)", "1"),
    (Dim::LENGTH, "a length", "m"),
    (Dim::MASS, "a mass", "kg"),
    (Dim::TIME, "a time", "s"),
    (Dim::ANGLE, "an angle", "deg"),
    (Dim::SPEED, "a speed", "m/s"),
    (Dim::AREA, "an area", "m^2"),
    (Dim::DENSITY, "a density", "kg/m^3"),
    (Dim::FORCE, "a force", "N"),
    (Dim::ENERGY, "an energy", "J"),
    (Dim::POWER, "a power", "W"),
    (Dim::ANGULAR_VELOCITY, "an angular velocity", "rad/s"),
];

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}
