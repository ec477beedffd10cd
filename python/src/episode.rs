//! One environment of an MDP and its episode, as the binding's classes
//! hold it (`RawEnv` one, `RawVecEnv` many): the masks, observations,
//! checked actions and steps, and the lock that lets a Python object move
//! between threads.

use crate::{Compiled, HEADS, value_error};
use dlrc::env::{AgentAction, Env, Layout};
use dlrc::methods::{self, Mdp};
use dlrc::model::Instance;
use dlrc::sim::Action;
use numpy::{PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

self_cell::self_cell!(
    /// An environment and the instance it borrows.
    pub(crate) struct EnvCell {
        owner: Instance,
        #[not_covariant]
        dependent: EnvOf,
    }
);

pub(crate) type EnvOf<'a> = Env<'a>;

/// One environment of an MDP and the record of its episode.
pub(crate) struct Episode {
    pub(crate) cell: EnvCell,
    /// The simulator actions of every slot so far (the schedule replays them).
    pub(crate) plan: Vec<Vec<Action>>,
    pub(crate) over: bool,
    /// The episode's return so far.
    pub(crate) ret: f64,
    /// Every UAV's masks (`agents x masks`), valid while `fresh`: computed
    /// once per slot, for the observation and for the step's check.
    pub(crate) masks: Vec<bool>,
    pub(crate) fresh: bool,
    /// One UAV's observation, before it is cast to f32.
    pub(crate) obs: Vec<f64>,
}

/// The sizes of an environment: agents, heads, observation, state.
#[derive(Clone, Copy)]
pub(crate) struct Dims {
    pub(crate) agents: usize,
    pub(crate) heads: [usize; 3],
    pub(crate) obs: usize,
    pub(crate) state: usize,
}

impl Dims {
    pub(crate) fn masks(&self) -> usize {
        self.heads.iter().sum()
    }
    pub(crate) fn tuple(&self) -> (usize, [usize; 3], usize, usize) {
        (self.agents, self.heads, self.obs, self.state)
    }
}

impl Episode {
    pub(crate) fn new(mdp: &Mdp, layout: Option<&Layout>, record: bool) -> (Episode, Layout) {
        let inst = Instance::from_ir(&mdp.ir);
        let lower = methods::lower_layer(&mdp.ir);
        let cell = EnvCell::new(inst, |inst| {
            let mut env = match layout {
                Some(l) => Env::with_layout(inst, lower, mdp.env, l.clone()),
                None => Env::new(inst, lower, mdp.env),
            };
            env.set_recording(record);
            env
        });
        let (layout, n, od) =
            cell.with_dependent(|_, e| (e.layout(), e.agents() * e.heads().iter().sum::<usize>(), e.obs_dim()));
        let ep = Episode {
            cell,
            plan: Vec::new(),
            over: false,
            ret: 0.0,
            masks: vec![false; n],
            fresh: false,
            obs: vec![0.0; od],
        };
        (ep, layout)
    }

    pub(crate) fn dims(&self) -> Dims {
        self.cell.with_dependent(|_, e| Dims {
            agents: e.agents(),
            heads: e.heads(),
            obs: e.obs_dim(),
            state: e.state_dim(),
        })
    }

    pub(crate) fn reset(&mut self) {
        self.cell.with_dependent_mut(|_, e| e.reset());
        self.plan.clear();
        self.over = false;
        self.ret = 0.0;
        self.fresh = false;
    }

    /// Every UAV's masks for this slot, against the other UAVs where they
    /// are (a parallel environment fixes no move before another's;
    /// `Env::step` then makes the moves safe in turn).
    pub(crate) fn refresh(&mut self, d: &Dims) {
        if self.fresh {
            return;
        }
        let masks = &mut self.masks;
        self.cell.with_dependent(|_, e| {
            let [nd, nh, _] = d.heads;
            for (u, m) in masks.chunks_mut(d.masks()).enumerate() {
                let (dev, rest) = m.split_at_mut(nd);
                let (head, speed) = rest.split_at_mut(nh);
                e.masks(u, &[], dev, head, speed);
            }
        });
        self.fresh = true;
    }

    /// Every UAV's observation (`agents x obs`) and masks (`agents x
    /// (devices + 1 + headings + 2)`).
    pub(crate) fn observe(&mut self, d: &Dims, obs: &mut [f32], masks: &mut [u8]) {
        self.refresh(d);
        let buf = &mut self.obs;
        self.cell.with_dependent(|_, e| {
            for u in 0..d.agents {
                e.observe(u, buf);
                for (o, x) in obs[u * d.obs..(u + 1) * d.obs].iter_mut().zip(buf.iter()) {
                    *o = *x as f32;
                }
            }
        });
        for (m, x) in masks.iter_mut().zip(&self.masks) {
            *m = u8::from(*x);
        }
    }

    /// Checks `actions` (`agents x 3`) against the heads' sizes and the
    /// masks of [`Episode::observe`].
    pub(crate) fn check(&mut self, d: &Dims, actions: &[i64], joint: &mut Vec<AgentAction>) -> Result<(), String> {
        if self.over {
            return Err("the episode is over: call reset() first".into());
        }
        self.refresh(d);
        joint.clear();
        for (u, mask) in self.masks.chunks(d.masks()).enumerate() {
            let mut off = 0;
            let mut a = [0u32; 3];
            for (k, name) in HEADS.iter().enumerate() {
                let x = actions[u * 3 + k];
                let size = d.heads[k];
                if x < 0 || x as u64 >= size as u64 {
                    return Err(format!("uav_{}: head `{name}` takes 0..{}, got {x}", u + 1, size));
                }
                if !mask[off + x as usize] {
                    let allowed: Vec<usize> = (0..size).filter(|&i| mask[off + i]).collect();
                    return Err(format!("uav_{}: action {x} of head `{name}` is masked (allowed: {allowed:?})", u + 1));
                }
                a[k] = x as u32;
                off += size;
            }
            joint.push(AgentAction { device: a[0], heading: a[1], speed: a[2] });
        }
        Ok(())
    }

    /// One step of checked actions: the team reward by term, and whether
    /// the episode ended (every UAV landed) or was cut (the budget).
    pub(crate) fn step(&mut self, joint: &[AgentAction]) -> dlrc::env::StepOutcome {
        let (out, acts) = self.cell.with_dependent_mut(|_, e| {
            let out = e.step(joint);
            (out, e.last_actions().to_vec())
        });
        self.plan.push(acts);
        self.fresh = false;
        self.ret += out.reward.total();
        self.over = out.done || out.truncated;
        out
    }

    /// Devices collected, UAVs landed, energy so far.
    pub(crate) fn tally(&self) -> (usize, usize, f64) {
        self.cell.with_dependent(|_, e| {
            let s = e.sim();
            (
                s.collected.iter().filter(|c| **c).count(),
                s.arrival.iter().filter(|a| a.is_some()).count(),
                s.energy_j.iter().sum(),
            )
        })
    }

    pub(crate) fn landed(&self, u: usize) -> bool {
        self.cell.with_dependent(|_, e| e.sim().arrival[u].is_some())
    }
}

pub(crate) fn mdp_of(inst: &Compiled, method: &str) -> PyResult<Mdp> {
    methods::mdp(&inst.ir, method).map_err(value_error)
}

/// The actions array as a flat slice, checked against `shape`.
pub(crate) fn actions_of<'a>(a: &'a PyReadonlyArray2<'_, i64>, agents: usize) -> PyResult<&'a [i64]> {
    let shape = a.shape();
    if shape != [agents, 3] {
        return Err(value_error(format!(
            "actions must have shape ({agents}, 3) (one row per UAV: device, heading, speed), got {shape:?}"
        )));
    }
    a.as_slice().map_err(|_| value_error("actions must be a contiguous array"))
}

/// A value a Python object owns, usable from any thread: `&mut self`
/// methods reach it without a lock (`inner`), `&self` ones through one
/// (`locked`). PyO3's borrow flag already refuses two callers at once with
/// a `RuntimeError`; the lock only makes the type `Sync`.
pub(crate) type Owned<T> = std::sync::Mutex<T>;

pub(crate) fn inner<T>(m: &mut Owned<T>) -> &mut T {
    m.get_mut().unwrap_or_else(std::sync::PoisonError::into_inner)
}

pub(crate) fn locked<T>(m: &Owned<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}
