//! The paper's published numbers, by dlrc method name: what the results
//! pages (`dlrc reproduce`) and the comparisons of `dlrc solve` put beside
//! ours. Data only.

/// The paper's Table III (energy in 1e5 J, time in s), by dlrc method name.
pub const TABLE3: &[(&str, &str, [f64; 5], [f64; 5])] = &[
    ("mappo", "DRL-SDR", [0.56, 0.69, 0.97, 1.31, 1.67], [352.0, 199.0, 186.0, 198.0, 210.0]),
    ("greedy-offline", "Greedy-offline", [0.64, 0.85, 1.06, 1.37, 1.62], [374.0, 268.0, 229.0, 216.0, 202.0]),
    ("greedy-online", "Greedy-online", [0.64, 0.71, 1.02, 1.38, 1.71], [374.0, 219.0, 218.0, 208.0, 204.0]),
    ("pso", "PSO-offline", [0.61, 0.95, 1.17, 1.46, 1.68], [353.0, 286.0, 280.0, 237.0, 221.0]),
    ("ga", "GA-offline", [0.69, 1.03, 1.19, 1.41, 1.70], [400.0, 374.0, 249.0, 263.0, 220.0]),
    ("drl-sc", "DRL-S&C", [0.57, 0.71, 0.99, 1.34, 1.71], [352.0, 199.0, 186.0, 198.0, 210.0]),
];

/// The paper's Table III value of `method` at `uavs` UAVs: (energy in
/// 1e5 J, mission time in s).
pub fn table3(method: &str, uavs: f64) -> Option<(f64, f64)> {
    let row = TABLE3.iter().find(|r| r.0 == method)?;
    let i = uavs as usize;
    ((1..=5).contains(&i) && uavs.fract() == 0.0).then(|| (row.2[i - 1], row.3[i - 1]))
}

/// The paper's name for a dlrc method (`mappo` is DRL-SDR).
pub fn name(method: &str) -> Option<&'static str> {
    TABLE3.iter().find(|r| r.0 == method).map(|r| r.1)
}
