//! Rollouts: the policy (actor and critic), one episode of it in an
//! environment (sampled, greedy, or replaying given actions) with its
//! samples and stats, and the greedy run `dlrc solve` flies.

use super::config::TrainConfig;
use super::nn::{Mlp, Tape};
use super::ppo::{Ppo, PpoConfig, ValueNorm, masked_log_softmax};
use crate::env::{AgentAction, Env, RewardTerms};
use crate::sim::Action;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};

pub use super::config::AdvantageKind;

/// One episode's record.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpisodeStats {
    pub episode: u64,
    pub reward: RewardTerms,
    pub energy_j: f64,
    pub devices: usize,
    pub landed: usize,
    pub infeasible_link_slots: usize,
    pub slots: usize,
    /// With `refly scored`: the episode's tour re-flown
    /// ([`Env::reflown_score`]).
    pub reflown: Option<crate::plan::pass::Score>,
}

impl EpisodeStats {
    /// The episode's flight in the MDP as the planners score a flight:
    /// devices and UAVs missed of `devices` and `uavs`, infeasible link
    /// slots, energy.
    pub fn mdp_score(&self, devices: usize, uavs: usize) -> crate::plan::pass::Score {
        crate::plan::pass::Score {
            missed: devices.saturating_sub(self.devices) + uavs.saturating_sub(self.landed),
            broken: self.infeasible_link_slots,
            energy_j: self.energy_j,
        }
    }
}

/// One agent-step of a rollout.
pub(super) struct Sample {
    pub(super) obs: Vec<f32>,
    pub(super) state: Vec<f32>,
    pub(super) action: [u32; 3],
    pub(super) mask: Vec<bool>,
    pub(super) logp: f32,
    pub(super) value: f32,
    /// The UAV was flying and had a choice (some head with two allowed
    /// entries): the sample enters the losses. Landed UAVs and UAVs forced
    /// home stay in the GAE (the team reward flows through them) but not
    /// in the batch (MAPPO's active masks).
    pub(super) active: bool,
}

/// The policy: actor and critic on f32, with the value normaliser.
#[derive(Clone, Debug)]
pub struct Policy {
    pub ppo: Ppo<f32>,
    pub vnorm: ValueNorm,
}

impl Policy {
    pub fn new(obs_dim: usize, state_dim: usize, heads: [usize; 3], cfg: &TrainConfig) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let h = cfg.hidden;
        let total = heads.iter().sum();
        // The agent id is part of the observation (the actor is shared).
        let mut actor = Mlp::new(&[obs_dim, h, h, total], 0.01, &mut rng);
        let prior = cfg.prior as f32;
        if prior != 0.0
            && let Some(out) = actor.layers.last_mut()
        {
            // Heads: devices, headings (the lane heading first of the
            // target-relative ones, or of the tour's candidates, after the
            // compass), speeds (fly last).
            let after_compass = crate::env::target_headings(&cfg.env);
            if cfg.env.target_relative && heads[1] >= after_compass {
                out.b[heads[0] + heads[1] - after_compass] += prior;
            }
            out.b[heads[0] + heads[1] + 1] += prior;
        }
        let critic = Mlp::new(&[state_dim, h, h, 1], 1.0, &mut rng);
        // Rank advantages read no value: the critic is kept (a checkpoint
        // has one either way) but neither evaluated nor trained.
        let ppo = PpoConfig { critic: cfg.advantage == AdvantageKind::Gae, ..cfg.ppo };
        Policy { ppo: Ppo::new(actor, critic, heads.to_vec(), ppo, cfg.minibatch), vnorm: ValueNorm::default() }
    }
}

/// Samples one head from masked logits: greedy (`None`) or from the
/// stream. A masked entry is never returned.
pub fn sample_head(logits: &[f32], mask: &[bool], rng: Option<&mut ChaCha8Rng>, logp: &mut [f32]) -> (u32, f32) {
    masked_log_softmax(logits, mask, logp);
    let allowed = || logp.iter().enumerate().filter(|(k, _)| mask[*k]);
    let pick = match rng {
        None => allowed().max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0))).map(|(k, _)| k),
        Some(r) => {
            let u = ((r.next_u64() >> 11) as f64 / (1u64 << 53) as f64) as f32;
            let mut acc = 0.0f32;
            let mut last = None;
            let mut chosen = None;
            for (k, lp) in allowed() {
                acc += libm::expf(*lp);
                last = Some(k);
                if chosen.is_none() && u < acc {
                    chosen = Some(k);
                }
            }
            chosen.or(last)
        }
    };
    let k = pick.unwrap_or(0);
    (k as u32, if mask.get(k).copied().unwrap_or(false) { logp[k] } else { 0.0 })
}

/// Runs one episode in `env` with `policy`, sampling from `rng` (or
/// greedily); its simulator actions are kept with `keep`.
pub(super) fn episode(
    env: &mut Env<'_>,
    policy: &Policy,
    rng: Option<&mut ChaCha8Rng>,
    collect: bool,
    keep: bool,
) -> Rollout {
    let mut plan = Vec::new();
    let mut run = episode_with(env, policy, rng, None, collect, &mut |e| {
        if keep {
            plan.extend_from_slice(e.last_actions());
        }
    });
    run.actions = plan;
    run
}

/// One episode of a rollout: its samples per agent, its team rewards per
/// slot, its stats and (when kept) its simulator actions, slot-major
/// (`agents` per slot).
pub(super) struct Rollout {
    pub(super) samples: Vec<Vec<Sample>>,
    pub(super) rewards: Vec<f64>,
    pub(super) stats: EpisodeStats,
    pub(super) actions: Vec<Action>,
}

pub(super) fn episode_with(
    env: &mut Env<'_>,
    policy: &Policy,
    rng: Option<&mut ChaCha8Rng>,
    force: Option<&[[u32; 3]]>,
    collect: bool,
    after_step: &mut dyn FnMut(&Env<'_>),
) -> Rollout {
    let mut rng = rng;
    env.reset();
    let m = env.agents();
    let heads = env.heads();
    let total: usize = heads.iter().sum();
    let (od, sd) = (env.obs_dim(), env.state_dim());
    let actor = &policy.ppo.actor;
    let critic = &policy.ppo.critic;
    let mut atape = Tape::new(actor, m);
    let mut ctape = Tape::new(critic, 1);
    let mut state = vec![0.0f64; sd];
    let mut masks = vec![false; total];
    let mut logp = vec![0.0f32; total];
    let mut joint = vec![AgentAction::default(); m];
    let mut per_agent: Vec<Vec<Sample>> = (0..m).map(|_| Vec::new()).collect();
    let mut rewards = Vec::new();
    let mut stats = EpisodeStats::default();
    loop {
        // The state begins with every UAV's observation (`Env::state`):
        // the actor reads them there (observing costs, with the tour
        // head's lookahead aims, more than the rest of a slot).
        env.state(&mut state);
        let sf: Vec<f32> = state.iter().map(|x| *x as f32).collect();
        for u in 0..m {
            for (k, x) in sf[u * od..(u + 1) * od].iter().enumerate() {
                atape.input()[(k, u)] = *x;
            }
        }
        actor.forward(&mut atape);
        let value = if collect && policy.ppo.cfg.critic {
            for (k, x) in sf.iter().enumerate() {
                ctape.input()[(k, 0)] = *x;
            }
            critic.forward(&mut ctape);
            ctape.output()[(0, 0)]
        } else {
            0.0
        };
        // The moves fixed this slot, added in turn (the masks of UAV u
        // see those of the UAVs before it).
        let mut ends = env.slot_ends();
        for u in 0..m {
            let (dm, rest) = masks.split_at_mut(heads[0]);
            let (hm, sm) = rest.split_at_mut(heads[1]);
            env.masks_given(u, &joint[..u], &ends, dm, hm, sm);
            let col: Vec<f32> = (0..total).map(|k| atape.output()[(k, u)]).collect();
            let mut lp = [0.0f32; 3];
            let mut off = 0;
            let mut a = [0u32; 3];
            // A replayed episode's action (`force`), while the masks
            // allow it; else a draw (or the argmax).
            let forced = force.and_then(|f| f.get(stats.slots * m + u));
            for (h, &n) in heads.iter().enumerate() {
                let (k, l) = match forced.map(|f| f[h] as usize) {
                    Some(k) if k < n && masks[off + k] => {
                        masked_log_softmax(&col[off..off + n], &masks[off..off + n], &mut logp[off..off + n]);
                        (k as u32, logp[off + k])
                    }
                    _ => sample_head(
                        &col[off..off + n],
                        &masks[off..off + n],
                        rng.as_deref_mut(),
                        &mut logp[off..off + n],
                    ),
                };
                a[h] = k;
                lp[h] = l;
                off += n;
            }
            joint[u] = AgentAction { device: a[0], heading: a[1], speed: a[2] };
            env.fix_move(u, &joint[u], &mut ends);
            if collect {
                // Hovering, the heading has no effect: the head is stored
                // as one allowed entry (no log-probability, no entropy,
                // no gradient).
                if a[2] == 0 {
                    let hm = &mut masks[heads[0]..heads[0] + heads[1]];
                    hm.fill(false);
                    hm[a[1] as usize] = true;
                    lp[1] = 0.0;
                }
                let mut free = false;
                let mut off = 0;
                for &n in &heads {
                    free |= masks[off..off + n].iter().filter(|x| **x).count() > 1;
                    off += n;
                }
                per_agent[u].push(Sample {
                    obs: sf[u * od..(u + 1) * od].to_vec(),
                    state: sf.clone(),
                    action: a,
                    mask: masks.clone(),
                    logp: lp.iter().sum(),
                    value,
                    active: free && env.sim().active(u),
                });
            }
        }
        let out = env.step(&joint);
        after_step(env);
        stats.slots += 1;
        let r = out.reward;
        stats.reward.collect += r.collect;
        stats.reward.qos += r.qos;
        stats.reward.energy += r.energy;
        stats.reward.distance += r.distance;
        stats.reward.terminal += r.terminal;
        stats.infeasible_link_slots += env.sim().links.iter().flatten().filter(|l| !l.outcome.feasible).count();
        rewards.push(r.total());
        if out.done || out.truncated {
            break;
        }
    }
    let sim = env.sim();
    stats.energy_j = sim.energy_j.iter().sum();
    stats.devices = sim.collected.iter().filter(|c| **c).count();
    stats.landed = sim.arrival.iter().filter(|a| a.is_some()).count();
    Rollout { samples: per_agent, rewards, stats, actions: Vec::new() }
}

/// An episode's joint actions, slot-major, from its samples per agent.
pub(super) fn joint_actions(agents: &[Vec<Sample>]) -> Vec<[u32; 3]> {
    let slots = agents.first().map_or(0, Vec::len);
    (0..slots).flat_map(|t| agents.iter().map(move |s| s[t].action)).collect()
}

/// Runs the policy greedily under the masks (for `dlrc solve`) and
/// returns the simulator actions of every slot, to be replayed on the
/// simulator the schedule comes from, and the episode's stats.
pub fn greedy_actions(env: &mut Env<'_>, policy: &Policy) -> (Vec<Vec<crate::sim::Action>>, EpisodeStats) {
    let mut plan = Vec::new();
    let run = episode_with(env, policy, None, None, false, &mut |e| plan.push(e.last_actions().to_vec()));
    (plan, run.stats)
}
