//! Sizes every stage can take, in one place. The compiler rejects a
//! scenario beyond them (with a diagnostic), the simulator and the lower
//! layer size their fixed buffers from them, and the verifier refuses a
//! schedule file beyond them before allocating anything, so a number that
//! `dlrc check` accepts is a number every later stage can compute with.

/// UAVs per fleet (`Sim::separate` keeps per-UAV state on the stack).
pub const MAX_UAVS: usize = 64;
/// Antennas of the ULA (`L`).
pub const MAX_ANTENNAS: usize = 256;
/// Antennas the full `L x L` SDR on Clarabel can take, set from measurement
/// (`dlrc isac --method full`, 2 cores): L = 32 used 0.53 GB for 43 s,
/// L = 40 1.26 GB for 145 s, and L = 64 passed 8 GB and was killed at 203 s.
/// Its KKT system holds dense blocks of `(2L)(2L+1)/2` squared entries.
/// The `reduced` and `span` forms take any `L`.
pub const MAX_FULL_SDR_ANTENNAS: usize = 32;
/// Sensing directions (`K`); the reduced solver's workspace holds `K + 1`
/// constraints.
pub const MAX_SENSE_DIRECTIONS: usize = 16;
/// Monitoring devices.
pub const MAX_DEVICES: usize = 100_000;
/// Towers of a corridor.
pub const MAX_TOWERS: usize = 100_000;
/// Slots of the horizon (`T / tau`).
pub const MAX_SLOTS: usize = 1_000_000;
/// Worker threads of `dlrc solve`.
pub const MAX_THREADS: usize = 256;
/// Diagnostics rendered for one command; the rest are counted.
pub const MAX_SHOWN_DIAGNOSTICS: usize = 100;

/// The most memory a learner's training may need by its estimate (the
/// networks with their gradients and Adam moments, and one iteration's
/// rollouts of every environment): `dlrc check` refuses options beyond it
/// (`precheck`), rather than let training abort on an allocation.
pub const MAX_TRAINING_BYTES: f64 = 8.0 * (1u64 << 30) as f64;

/// The largest magnitude of a length (m) and of a time (s), as the compiler
/// bounds them (`sema`'s physical limits); the verifier's validation holds
/// a schedule file to the same.
pub const MAX_LENGTH_M: f64 = 1e7;
pub const MAX_TIME_S: f64 = 1e9;

/// The heights the ground of an origin may have (above mean sea level, m): below the
/// Dead Sea's shore with the geoid's lowest undulation, above Everest.
pub const ORIGIN_ALTITUDE_M: std::ops::RangeInclusive<f64> = -1_000.0..=10_000.0;
