//! The environment's options and their defaults (`solver mappo { ... }`).

/// The environment's options (`solver mappo { ... }`; docs/methods.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvConfig {
    /// Beyond the paper: three more heading choices (a compass alone costs
    /// path length, and the nearest device is what most moves want):
    /// towards the nearest uncollected device of the UAV's own lane that no
    /// other UAV is heading for, towards the nearest such device of any
    /// lane (each the nearest point of the device's collection disk), and
    /// towards the goal. The lanes are those of `lanes`.
    pub target_relative: bool,
    /// Beyond the paper: the "next MD to visit" head (`headings tour`),
    /// with this many candidates (0: off, the slot-level headings of
    /// `target_relative`). The target-relative headings become a choice
    /// among candidate devices, the first the nearest of the UAV's own
    /// lane, the others the nearest of any lane, then the goal. A UAV
    /// that picks one commits to it until it is collected: while
    /// committed, its one choice is to fly on (the flyer, `Env::resolve`,
    /// makes the move safe), so the policy decides at each device, a few
    /// dozen times per episode, and controls the tour order.
    pub tour: usize,
    /// How the devices are shared into the UAVs' lanes.
    pub lanes: LaneRule,
    /// Beyond the paper: mask the moves after which a chain link would be
    /// longer than its line-of-sight reach shrunk by this share (0.1: kept
    /// within 90 % of the reach, a reserve for the Rician draw); negative
    /// turns the mask off and leaves the links to the `Rq` penalty. The
    /// paper's constraint (links feasible every slot) is a constraint of
    /// P1, and masking what breaks it is what the safe-distance mask does
    /// for (g).
    pub link_reserve: f64,
    /// Mask the moves after which the goal can no longer be reached within
    /// the mission budget (a constraint of P1); a UAV with no slack left
    /// may only head for the goal.
    pub keep_budget: bool,
    /// Slots of the budget kept back until a UAV heads home, for the
    /// turns and waits of UAVs converging on the goal.
    pub budget_reserve_slots: usize,
    /// Beyond the paper: "none" is masked while a device is collectable
    /// (collecting costs no energy, and a schedule whose uplinks interfere
    /// is thinned by the simulator), so that the greedy policy never
    /// passes a device it could take.
    pub always_collect: bool,
    /// `Rc`: reward per device collected.
    pub collect_reward: f64,
    /// `Rq`: penalty per inter-UAV link the lower layer finds infeasible.
    pub qos_penalty: f64,
    /// `Pe`: penalty per kJ of propulsion energy.
    pub energy_penalty_per_kj: f64,
    /// `Pd`: potential-based shaping on the distance to the goal, per km
    /// (gamma * phi(s') - phi(s), phi = -sum of distances; beyond the paper
    /// in form, not in intent).
    pub distance_penalty_per_km: f64,
    /// Potential-based shaping on the energy of flying straight home:
    /// `phi = -energy_penalty * sum over the UAVs of P(V) * distance / V`
    /// (the least energy any schedule still spends). With `gamma` 1 it
    /// telescopes to a constant for every schedule that lands, and the
    /// shaped reward of a slot is minus the energy spent beyond what it
    /// brought the UAVs nearer home: heading home costs nothing, waiting
    /// costs a slot's energy. Without it, heading home early pays only
    /// once a UAV lands, and PPO did not find it (docs/drl-sdr.md).
    pub home_shaping: bool,
    /// Terminal: reward per UAV that lands, penalty per device missed.
    pub goal_reward: f64,
    pub missed_penalty: f64,
    /// Each device collected and each UAV landed also earns the energy
    /// term of the costliest episode the budget allows
    /// ([`Env::completion_bonus`]), paid when it happens, so that with
    /// `gamma` 1 every complete schedule returns more than every
    /// incomplete one, whatever their energies (docs/drl-sdr.md, "The
    /// return").
    pub complete_first: bool,
    /// The discount the shaping uses (the learner's gamma).
    pub gamma: f64,
}

/// How the devices are shared into lanes, one per UAV (beyond the paper:
/// the prior of the "nearest device of my lane" heading).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaneRule {
    /// By their side of the start-goal axis, in equal contiguous groups in
    /// chain order (Greedy-offline's lanes), so that neighbours in the
    /// chain work neighbouring lanes.
    Lateral,
    /// Greedy-offline's round-robin nearest-neighbour split: each UAV in
    /// turn takes the device nearest its last one, so the UAVs sweep the
    /// corridor together (for a link reach shorter than the lanes' spread).
    Nearest,
    /// The split chain-offline picks: each flown once in a scratch
    /// simulation with the links kept within the env's kept reach; the one
    /// that misses fewest devices and landings, then uses least energy.
    Best,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            target_relative: true,
            tour: 0,
            lanes: LaneRule::Best,
            link_reserve: 0.1,
            keep_budget: true,
            budget_reserve_slots: 10,
            always_collect: true,
            collect_reward: 10.0,
            qos_penalty: 1.0,
            energy_penalty_per_kj: 0.1,
            distance_penalty_per_km: 1.0,
            home_shaping: false,
            goal_reward: 10.0,
            missed_penalty: 10.0,
            complete_first: false,
            gamma: 0.99,
        }
    }
}
