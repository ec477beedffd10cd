//! The learner's options as a configuration: `solver mappo { ... }` read
//! through the catalogue (each option with its one default), the
//! advantage kind, the re-flight's polish and where the updates run.

pub use super::ppo::TchDevice;
use super::ppo::{Ppo, PpoBackend, PpoConfig};
use crate::env::EnvConfig;

/// The learner's options (`solver mappo { ... }`; Table I where it gives them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrainConfig {
    pub hidden: usize,
    pub minibatch: usize,
    pub epochs: usize,
    /// Environments stepped together; one episode each per iteration.
    pub envs: usize,
    pub gamma: f64,
    pub lambda: f64,
    /// The KL early stop: an iteration's epochs end after the minibatch
    /// whose approximate KL to the sampling policy exceeds 1.5 times this
    /// (0: never).
    pub target_kl: f64,
    pub seed: u64,
    pub ppo: PpoConfig,
    pub env: EnvConfig,
    /// Beyond the paper: a logit added at initialisation to the actor's
    /// output bias for "nearest device of my lane" (with target-relative
    /// headings) and for flying at `V`, so that the initial policy leans
    /// towards the lane prior instead of a uniform draw; 0 is the plain
    /// orthogonal initialisation. Training moves the biases as any weight.
    pub prior: f64,
    /// Where the PPO updates run (the rollouts always run on faer).
    pub backend: Backend,
    /// Keep the sampled episodes' simulator actions, so that the best one
    /// can be flown (`flown best`).
    pub keep_sampled: bool,
    /// Where the actor's advantages come from.
    pub advantage: AdvantageKind,
    /// Score every episode by its tour re-flown (`refly scored`):
    /// [`EpisodeStats::reflown`] picks the run flown and, with `advantage
    /// rank`, ranks the iteration's episodes.
    pub score_reflown: bool,
    /// With `advantage rank`: the best episode seen so far (the elite) is
    /// replayed under the current policy every iteration and ranked, and
    /// trained on, beside the iteration's own episodes (`elite on`), so the
    /// policy climbs from the best schedule found instead of drifting from
    /// it (self-imitation; the (1 + lambda) selection of evolution
    /// strategies).
    pub elite: bool,
    /// Improve each UAV's order of a re-flown tour by 2-opt
    /// (`polish`; [`crate::plan::split::polish`]).
    pub polish: Polish,
}

/// Where a re-flown tour's orders are improved by 2-opt, each UAV keeping
/// its devices (`polish`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Polish {
    /// Never: the tour is flown as learned.
    Off,
    /// In the flight flown only (the learned tour and its 2-opt, the
    /// better); training is unchanged.
    Flown,
    /// Also in every episode's score (`refly scored`), so the episodes
    /// are ranked by the polished tour: the policy learns who serves which
    /// devices, and the order is 2-opt's.
    Scored,
}

impl Polish {
    pub fn from_name(s: &str) -> Polish {
        match s {
            "flown" => Polish::Flown,
            "scored" => Polish::Scored,
            _ => Polish::Off,
        }
    }
    /// Whether the episodes' scores are polished.
    pub fn scored(self) -> bool {
        self == Polish::Scored
    }
}

/// Where the actor's advantages come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AdvantageKind {
    /// GAE on the critic's values (MAPPO).
    #[default]
    Gae,
    /// Each episode's rank among the iteration's episodes by P1's order:
    /// fewer violations (devices missed, UAVs not landed, infeasible link
    /// slots) first, then less energy; every sample of an episode gets its
    /// episode's centred, standardised rank (fitness shaping, as in
    /// evolution strategies, with the iteration's episodes as the baseline,
    /// as in REINFORCE with a leave-one-out or a shared baseline). The
    /// environment is deterministic and every episode starts from the same
    /// state, so the episodes of an iteration are draws of one policy on
    /// one problem and their ranking is P1's own, whatever the reward's
    /// weights and discount.
    Rank,
}

impl AdvantageKind {
    pub fn from_name(s: &str) -> Self {
        if s == "rank" { AdvantageKind::Rank } else { AdvantageKind::Gae }
    }
}

/// Where the PPO updates run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backend {
    /// Pure Rust on faer: deterministic, bit-identical on resume.
    #[default]
    Faer,
    /// libtorch (feature `tch`), on the device chosen.
    Tch(TchDevice),
}

impl Backend {
    /// From the options `backend` (`faer`, `tch`) and `device` (`auto`,
    /// `cpu`, `cuda`).
    pub fn from_names(backend: &str, device: &str) -> Self {
        match backend {
            "tch" => Backend::Tch(match device {
                "cpu" => TchDevice::Cpu,
                "cuda" => TchDevice::Cuda,
                _ => TchDevice::Auto,
            }),
            _ => Backend::Faer,
        }
    }

    /// The learner that runs the updates off faer, or `None` for faer
    /// itself (the policy's own learner).
    pub(super) fn learner(self, ppo: &Ppo<f32>) -> Result<Option<Box<dyn PpoBackend + Send>>, String> {
        match self {
            Backend::Faer => Ok(None),
            #[cfg(feature = "tch")]
            Backend::Tch(d) => {
                let device = super::torch::device(d)?;
                Ok(Some(Box::new(super::torch::TchPpo::from_ppo(ppo, device))))
            }
            #[cfg(not(feature = "tch"))]
            Backend::Tch(_) => {
                let _ = ppo;
                Err("`backend tch` needs dlrc built with the `tch` feature (rebuild with `--features tch`)".into())
            }
        }
    }
}

/// The catalogue's defaults for `mappo` (the one place they are kept),
/// with the scenario seed 0.
impl Default for TrainConfig {
    fn default() -> Self {
        let spec = crate::catalogue::method("mappo").expect("mappo is in the catalogue");
        TrainConfig::from_options(&crate::catalogue::Options { spec, values: None }, 0)
    }
}

impl TrainConfig {
    /// The options of `solver mappo { ... }` (each with its one default in
    /// the registry); the seed is the scenario's, mixed.
    pub fn from_options(o: &crate::catalogue::Options, scenario_seed: u64) -> Self {
        TrainConfig {
            hidden: o.int("hidden").max(1),
            minibatch: o.int("minibatch").max(1),
            epochs: o.int("epochs").max(1),
            envs: o.int("envs").max(1),
            gamma: o.num("discount"),
            lambda: o.num("gae_lambda"),
            target_kl: o.num("target_kl"),
            seed: 1u64.wrapping_add(scenario_seed.wrapping_mul(0x9e37_79b9_7f4a_7c15)),
            ppo: PpoConfig {
                clip: o.num("clip"),
                entropy_coef: o.num("entropy"),
                actor_lr: o.num("actor_lr"),
                critic_lr: o.num("critic_lr"),
                ..PpoConfig::default()
            },
            env: crate::methods::method::masks_config(
                o,
                EnvConfig {
                    target_relative: o.sym("headings") != "compass",
                    tour: if o.sym("headings") == "tour" { o.int("tour_candidates") } else { 0 },
                    collect_reward: o.num("collect_reward"),
                    qos_penalty: o.num("qos_penalty"),
                    energy_penalty_per_kj: o.num("energy_penalty"),
                    distance_penalty_per_km: o.num("distance_penalty"),
                    home_shaping: o.sym("home_shaping") != "off",
                    goal_reward: o.num("goal_reward"),
                    missed_penalty: o.num("missed_penalty"),
                    complete_first: o.sym("complete_first") != "off",
                    gamma: o.num("discount"),
                    ..EnvConfig::default()
                },
            ),
            prior: o.num("prior"),
            backend: Backend::from_names(o.sym("backend"), o.sym("device")),
            keep_sampled: o.sym("flown") != "greedy",
            advantage: AdvantageKind::from_name(o.sym("advantage")),
            score_reflown: o.sym("refly") == "scored",
            elite: crate::ir::elite_on(o.sym("elite"), o.num("prior")),
            polish: Polish::from_name(o.sym("polish")),
        }
    }
}
