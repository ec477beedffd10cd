//! The learners' options (`mappo`, `drl-sc`) and the MDP's lanes and masks
//! they share with `lane-greedy`, each with the conditions it is read
//! under (`OptSpec::active_when`).

use super::{OptSpec, When, float, int, qty, sym, text};
use crate::units::Dim;

// The conditions the learners' options are read under.
const GAE: &[When] = &[When { option: "advantage", values: &["gae"] }];
const RANK: &[When] = &[When { option: "advantage", values: &["rank"] }];
const REFLOWN: &[When] = &[When { option: "refly", values: &["flown", "scored"] }];
const SCORED: When = When { option: "refly", values: &["scored"] };
const TOUR: &[When] = &[When { option: "headings", values: &["tour"] }];
const TARGETS: &[When] = &[When { option: "headings", values: &["tour", "targets"] }];
const TCH: &[When] = &[When { option: "backend", values: &["tch"] }];
const BUDGET_ON: &[When] = &[When { option: "budget_mask", values: &["on"] }];

/// The MDP's lanes and masks, shared by the learners and `lane-greedy`.
pub(super) const LANES: OptSpec = sym(
    "lanes",
    "best",
    &["best", "lateral", "nearest"],
    "the devices' lanes for \"nearest of my lane\": chain-offline's pick under the link reach, lateral lanes, or the round-robin nearest split",
);
pub(super) const ENV_LINK_RESERVE: OptSpec = float(
    "link_reserve",
    0.1,
    -1.0,
    10.0,
    "moves that take a chain link beyond its line-of-sight reach / (1 + this) are masked; negative: no link mask",
);
pub(super) const BUDGET_MASK: OptSpec =
    sym("budget_mask", "on", &["on", "off"], "mask the moves after which the goal cannot be reached within the budget");
pub(super) const BUDGET_RESERVE: OptSpec = int(
    "budget_reserve",
    10,
    0,
    1_000_000,
    "with `budget_mask on`: slots of the budget kept back until a UAV heads home",
)
.when(BUDGET_ON);
pub(super) const ALWAYS_COLLECT: OptSpec =
    sym("always_collect", "on", &["on", "off"], "mask \"none\" while a device is collectable");

/// The options `mappo` and `drl-sc` share (the learner, the MDP's reward
/// weights and its masks), followed by `extra`.
macro_rules! learner_options {
    ($($extra:expr),* $(,)?) => {
        &[
            int("episodes", 2000, 1, 10_000_000, "training episodes"),
            int("envs", 8, 1, 1024, "environments stepped together"),
            int("hidden", 256, 1, 8192, "hidden layer width (paper Table I)"),
            float("actor_lr", 1e-4, 0.0, 1.0, "actor learning rate (paper Table I)"),
            float("critic_lr", 3e-4, 0.0, 1.0, "with `advantage gae`: critic learning rate (paper Table I)").when(GAE),
            float("entropy", 0.01, 0.0, 10.0, "entropy coefficient (paper Table I)"),
            int("minibatch", 256, 1, 1 << 20, "minibatch size (paper Table I)"),
            int("epochs", 5, 1, 100, "PPO epochs per update"),
            float(
                "target_kl",
                0.02,
                0.0,
                10.0,
                "KL early stop: an update's epochs end once a minibatch's approximate KL exceeds 1.5 times this (0: never)",
            ),
            float("clip", 0.2, 0.0, 1.0, "PPO clip ratio (paper Table I)"),
            float("gae_lambda", 0.95, 0.0, 1.0, "with `advantage gae`: GAE lambda (paper Table I)").when(GAE),
            float(
                "discount",
                0.99,
                0.0,
                1.0,
                "with `advantage gae`: discount factor eta (paper Table I; 1, with complete_first and home_shaping on, makes the return rank schedules as P1 does, docs/drl-sdr.md)",
            )
            .when(GAE),
            sym(
                "advantage",
                "rank",
                &["gae", "rank"],
                "the actor's advantages: GAE on the critic and the reward (MAPPO), or each episode's rank among the iteration's episodes by P1's order (violations, then energy; no critic, no reward)",
            ),
            sym(
                "refly",
                "scored",
                &["off", "flown", "scored"],
                "re-fly a tour (each UAV's devices in the order it collected them) as the planners fly a plan (SOCP pass points, leash): `off` never (episodes are scored and flown by their MDP flight); `flown` the flown run's tour, flown when it scores better; `scored` every episode's, which scores it, picks the run flown and ranks the episodes for `advantage rank` (docs/drl-sdr.md)",
            ),
            sym(
                "polish",
                "flown",
                &["off", "flown", "scored"],
                "with `refly flown` or `scored`: improve each UAV's order of the re-flown tour by 2-opt, its devices kept: in the flight flown only (the better of the learned order and 2-opt's), or also in every episode's score (`scored`, with `refly scored`), so the policy learns who serves which devices (docs/drl-sdr.md)",
            )
            .when(REFLOWN)
            .values_when(&[("scored", SCORED)]),
            sym(
                "elite",
                "auto",
                &["off", "on", "auto"],
                "with `advantage rank`: replay the best episode seen under the current policy each iteration, and rank and train on it with the iteration's episodes (self-imitation); `auto`: on with a prior (`prior` not 0), off from scratch, where it would hold the policy to its first, random tours",
            )
            .when(RANK),
            sym(
                "flown",
                "best",
                &["best", "greedy"],
                "what is flown: the best of the greedy runs and the sampled training episodes, or of the greedy runs alone",
            ),
            float(
                "prior",
                2.0,
                -20.0,
                20.0,
                "logit added at initialisation to the lane heading and to flying (0: the plain initialisation)",
            ),
            float("collect_reward", 10.0, 0.0, 1e6, "with `advantage gae`: Rc, reward per device collected").when(GAE),
            float(
                "qos_penalty",
                1.0,
                0.0,
                1e6,
                "with `advantage gae`: Rq, penalty per inter-UAV link-slot the lower layer finds infeasible",
            )
            .when(GAE),
            float("energy_penalty", 0.1, 0.0, 1e6, "with `advantage gae`: Pe, penalty per kJ of propulsion energy")
                .when(GAE),
            float(
                "distance_penalty",
                1.0,
                0.0,
                1e6,
                "with `advantage gae`: Pd, potential-based shaping per km of distance to the goal",
            )
            .when(GAE),
            sym(
                "home_shaping",
                "off",
                &["on", "off"],
                "with `advantage gae`: potential-based shaping on the energy of flying straight home (energy_penalty x P(V) / V per km)",
            )
            .when(GAE),
            float("goal_reward", 10.0, 0.0, 1e6, "with `advantage gae`: terminal reward per UAV that lands").when(GAE),
            float("missed_penalty", 10.0, 0.0, 1e6, "with `advantage gae`: terminal penalty per device missed")
                .when(GAE),
            sym(
                "complete_first",
                "off",
                &["on", "off"],
                "with `advantage gae`: each device collected and UAV landed also earns the energy term of the costliest episode, so complete schedules return more than incomplete ones",
            )
            .when(GAE),
            sym(
                "headings",
                "tour",
                &["tour", "targets", "compass"],
                "the heading head: the compass alone (the paper); with the nearest device of the lane, of any lane, and the goal; or the next device to visit among `tour_candidates`, committed to until collected",
            ),
            int("tour_candidates", 4, 1, 16, "with `headings tour`: the devices offered as the next to visit (the nearest of the lane, then of any lane)")
                .when(TOUR),
            LANES.when(TARGETS),
            ENV_LINK_RESERVE,
            BUDGET_MASK,
            BUDGET_RESERVE,
            ALWAYS_COLLECT,
            sym(
                "backend",
                "faer",
                &["faer", "tch"],
                "where the PPO updates run: pure Rust on faer, or libtorch (feature `tch`); the rollouts run on faer",
            ),
            sym(
                "device",
                "auto",
                &["auto", "cpu", "cuda"],
                "libtorch's device for `backend tch`: a CUDA device when there is one (auto), the CPU, or CUDA only",
            )
            .when(TCH),
            sym(
                "control",
                "off",
                &["off", "on"],
                "also train and fly the frozen-policy control (this run with `actor_lr 0`, from the initial policy: the same sampling, selection, re-flight and polish, a policy that never moves) and record it beside the learned run in report.md and run.json, with learning's share of the gain (docs/drl-sdr.md, The control); about doubles the run's time",
            ),
            text(
                "checkpoint",
                "a `dlrc train --out` directory whose policy `dlrc solve` flies (training on if `episodes` is more); empty: train afresh",
            ),
            $($extra),*
        ]
    };
}

pub(super) const MAPPO_OPTIONS: &[OptSpec] = learner_options![];

pub(super) const DRL_SC_OPTIONS: &[OptSpec] = learner_options![
    qty("radar_power", Dim::POWER, 2.0, 0.0, 1e4, "circuit power of the separate radar (paper: 2 W)"),
    qty(
        "radar_mass",
        Dim::MASS,
        0.1,
        0.0,
        100.0,
        "payload mass of the separate radar (0.1 kg reproduces the paper's +2.2 %)",
    ),
];
