//! `train.csv`, the training's history: one [`TrainRow`] per episode, one
//! serde type that writes the file and that every reader reads by column
//! name (`dlrc train --resume`, Fig. 2, the convergence plots). Encoding
//! is to and from text; the CLI does the IO.

use super::train::{AdvantageKind, EpisodeStats, Iteration, TrainConfig};
use serde::{Deserialize, Serialize};

/// One training episode: its own terms, then its iteration's (the
/// update's statistics, the sampled episodes' mean and least energy) and
/// the last greedy evaluation at or before the iteration's end. Without
/// `advantage gae` no reward is returned and no critic trained, and the
/// file has no reward or value-loss columns ([`GAE_COLUMNS`]); the
/// re-flown energies are empty without `refly scored`, the greedy columns
/// before the first evaluation.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainRow {
    pub episode: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reward: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub collect: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub qos: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy_term: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terminal: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value_loss: Option<f64>,
    pub policy_loss: f64,
    pub entropy: f64,
    pub energy_j: f64,
    pub devices: usize,
    pub landed: usize,
    pub infeasible_link_slots: usize,
    /// Seconds since this run of `dlrc train` began (ms resolution): the
    /// one column that differs between two runs of the same training.
    pub wall_s: f64,
    pub approx_kl: f64,
    pub clip_fraction: f64,
    pub entropy_device: f64,
    pub entropy_heading: f64,
    pub entropy_speed: f64,
    pub minibatches: usize,
    pub sampled_mean_energy_j: f64,
    pub sampled_min_energy_j: f64,
    pub greedy_episode: Option<u64>,
    pub greedy_energy_j: Option<f64>,
    pub greedy_devices: Option<usize>,
    pub greedy_landed: Option<usize>,
    pub reflown_energy_j: Option<f64>,
    pub greedy_reflown_energy_j: Option<f64>,
}

impl TrainRow {
    /// Episode `e` of iteration `it`, the last greedy evaluation
    /// `greedy`, `wall_s` into the run, under the learner's `cfg`.
    pub fn of(
        e: &EpisodeStats,
        it: &Iteration,
        greedy: Option<&(u64, EpisodeStats)>,
        wall_s: f64,
        cfg: &TrainConfig,
    ) -> Self {
        let gae = cfg.advantage == AdvantageKind::Gae;
        let r = &e.reward;
        let u = &it.update;
        let n = it.episodes.len().max(1) as f64;
        let reward = |x: f64| gae.then_some(x);
        TrainRow {
            episode: e.episode,
            reward: reward(r.total()),
            collect: reward(r.collect),
            qos: reward(r.qos),
            energy_term: reward(r.energy),
            distance: reward(r.distance),
            terminal: reward(r.terminal),
            value_loss: if gae { Some(u.value_loss) } else { None },
            policy_loss: u.policy_loss,
            entropy: u.entropy,
            energy_j: e.energy_j,
            devices: e.devices,
            landed: e.landed,
            infeasible_link_slots: e.infeasible_link_slots,
            wall_s: (wall_s * 1000.0).round() / 1000.0,
            approx_kl: u.approx_kl,
            clip_fraction: u.clip_fraction,
            entropy_device: u.head_entropy[0],
            entropy_heading: u.head_entropy[1],
            entropy_speed: u.head_entropy[2],
            minibatches: u.minibatches,
            sampled_mean_energy_j: it.episodes.iter().map(|x| x.energy_j).sum::<f64>() / n,
            sampled_min_energy_j: it.episodes.iter().map(|x| x.energy_j).fold(f64::INFINITY, f64::min),
            greedy_episode: greedy.map(|g| g.0),
            greedy_energy_j: greedy.map(|g| g.1.energy_j),
            greedy_devices: greedy.map(|g| g.1.devices),
            greedy_landed: greedy.map(|g| g.1.landed),
            reflown_energy_j: e.reflown.map(|s| s.energy_j),
            greedy_reflown_energy_j: greedy.and_then(|g| g.1.reflown).map(|s| s.energy_j),
        }
    }

    /// The episode's energy as it would be flown: its tour re-flown where
    /// it was scored so (`refly scored`), else its MDP flight.
    pub fn episode_energy(&self) -> f64 {
        self.reflown_energy_j.unwrap_or(self.energy_j)
    }

    /// The last greedy run's energy as it would be flown, where there has
    /// been a greedy run.
    pub fn greedy_energy(&self) -> Option<f64> {
        self.greedy_episode?;
        self.greedy_reflown_energy_j.or(self.greedy_energy_j)
    }
}

/// The columns of the reward's terms and the value loss: written with
/// `advantage gae` only (every row of a training has them, or none).
pub const GAE_COLUMNS: &[&str] = &["reward", "collect", "qos", "energy_term", "distance", "terminal", "value_loss"];

/// `train.csv`'s text: the header, then a line per row.
pub fn encode(rows: &[TrainRow]) -> Result<String, String> {
    let gae = rows.first().map(|r| r.value_loss.is_some());
    if rows.iter().any(|r| Some(r.value_loss.is_some()) != gae || r.reward.is_some() != r.value_loss.is_some()) {
        return Err("train.csv rows with and without the reward's columns".into());
    }
    let mut w = csv::WriterBuilder::new().has_headers(true).from_writer(Vec::new());
    if rows.is_empty() {
        let required = columns().into_iter().filter(|c| !GAE_COLUMNS.contains(c));
        w.write_record(required).map_err(|e| e.to_string())?;
    }
    for r in rows {
        w.serialize(r).map_err(|e| format!("cannot write a train.csv row: {e}"))?;
    }
    let bytes = w.into_inner().map_err(|e| e.to_string())?;
    String::from_utf8(bytes).map_err(|e| e.to_string())
}

/// The rows of a `train.csv` text, each read by its column's name (a file
/// without one of [`columns`], or with a value that does not parse, is an
/// error naming the line).
pub fn decode(text: &str) -> Result<Vec<TrainRow>, String> {
    let mut r = csv::ReaderBuilder::new().has_headers(true).from_reader(text.as_bytes());
    let header = r.headers().map_err(|e| format!("train.csv: {e}"))?.clone();
    let required = columns().into_iter().filter(|c| !GAE_COLUMNS.contains(c));
    if let Some(missing) = required.into_iter().find(|c| !header.iter().any(|h| h == *c)) {
        return Err(format!("train.csv has no `{missing}` column (not a train.csv of this dlrc)"));
    }
    r.deserialize().enumerate().map(|(k, row)| row.map_err(|e| format!("train.csv line {}: {e}", k + 2))).collect()
}

/// The column names, in order (the fields of [`TrainRow`]; those of
/// [`GAE_COLUMNS`] with `advantage gae` only).
pub fn columns() -> Vec<&'static str> {
    vec![
        "episode",
        "reward",
        "collect",
        "qos",
        "energy_term",
        "distance",
        "terminal",
        "value_loss",
        "policy_loss",
        "entropy",
        "energy_j",
        "devices",
        "landed",
        "infeasible_link_slots",
        "wall_s",
        "approx_kl",
        "clip_fraction",
        "entropy_device",
        "entropy_heading",
        "entropy_speed",
        "minibatches",
        "sampled_mean_energy_j",
        "sampled_min_energy_j",
        "greedy_episode",
        "greedy_energy_j",
        "greedy_devices",
        "greedy_landed",
        "reflown_energy_j",
        "greedy_reflown_energy_j",
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The header the serde type writes is [`columns`], and a row comes
    /// back as it went out (the floats bit for bit).
    #[test]
    fn header_and_round_trip() {
        let gae = TrainRow {
            episode: 8,
            reward: Some(-3.5),
            collect: Some(10.0),
            qos: Some(0.0),
            energy_term: Some(-7.25),
            distance: Some(0.5),
            terminal: Some(10.0),
            value_loss: Some(0.125),
            energy_j: 75_437.123_456_789,
            wall_s: 1.234,
            greedy_episode: Some(0),
            greedy_energy_j: Some(0.1 + 0.2),
            ..TrainRow::default()
        };
        let text = encode(std::slice::from_ref(&gae)).unwrap();
        assert_eq!(text.lines().next().unwrap(), columns().join(","));
        assert_eq!(decode(&text).unwrap(), vec![gae.clone()]);
        // Without a critic: no reward or value-loss column at all.
        let rank = TrainRow {
            reward: None,
            collect: None,
            qos: None,
            energy_term: None,
            distance: None,
            terminal: None,
            value_loss: None,
            ..gae.clone()
        };
        let text = encode(std::slice::from_ref(&rank)).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let required: Vec<&str> = columns().into_iter().filter(|c| !GAE_COLUMNS.contains(c)).collect();
        assert_eq!(header, required);
        assert_eq!(decode(&text).unwrap(), vec![rank.clone()]);
        assert_eq!(encode(&[]).unwrap().trim_end(), required.join(","));
        assert!(encode(&[gae, rank]).is_err(), "rows of two kinds in one file");
    }

    /// Columns are read by name: reordered columns read the same rows; a
    /// renamed one is an error that names it.
    #[test]
    fn read_by_name() {
        let row = TrainRow {
            episode: 3,
            energy_j: 5.0,
            devices: 2,
            value_loss: Some(1.0),
            reward: Some(2.0),
            ..TrainRow::default()
        };
        let text = encode(std::slice::from_ref(&row)).unwrap();
        let lines: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
        let swapped: String = lines
            .iter()
            .map(|f| {
                let mut f = f.clone();
                f.swap(0, 10);
                f.swap(1, 7);
                f.join(",") + "\n"
            })
            .collect();
        assert_eq!(decode(&swapped).unwrap(), vec![row]);
        let renamed = text.replacen("energy_j", "energy", 1);
        let e = decode(&renamed).unwrap_err();
        assert!(e.contains("`energy_j`"), "{e}");
    }
}
