//! The system model of the paper (problem P1) as pure functions: the
//! problem instance built from the IR, the MD uplink (eqs. 3-5), the
//! inter-UAV link (eqs. 7-9) and the propulsion energy (eq. 10 with Zeng
//! 2019). docs/model.md gives every formula and reading.

pub mod channel;
pub mod energy;
pub mod geometry;
pub mod instance;
pub mod rng;

pub use channel::*;
pub use energy::*;
pub use instance::*;
