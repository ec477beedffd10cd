//! N environments of one instance, stepped on rayon.

use super::{AgentAction, Env, EnvConfig, Layout, StepOutcome};
use crate::isac::LowerLayer;
use crate::model::Instance;

/// `N` environments over one instance, stepped together on rayon's pool:
/// each owns its simulator and lower layer, and they share what an
/// environment computes once (built with [`Env::sibling`]). Each step is a
/// function of its own environment's state and actions, so the results do
/// not depend on the thread count. It derefs to the slice of environments
/// that `Trainer::iterate` (`methods::mappo::train`) rolls out.
pub struct VecEnv<'a> {
    envs: Vec<Env<'a>>,
}

impl<'a> VecEnv<'a> {
    /// `n` (at least 1) environments, each on a lower layer from `lower`.
    pub fn new(inst: &'a Instance, n: usize, lower: impl Fn() -> Box<dyn LowerLayer + Send>, cfg: EnvConfig) -> Self {
        let first = Env::new(inst, lower(), cfg);
        let siblings: Vec<Env<'a>> = (1..n.max(1)).map(|_| first.sibling(lower())).collect();
        VecEnv { envs: std::iter::once(first).chain(siblings).collect() }
    }

    /// `n` (at least 1) environments with a layout computed before.
    pub fn with_layout(
        inst: &'a Instance,
        n: usize,
        lower: impl Fn() -> Box<dyn LowerLayer + Send>,
        cfg: EnvConfig,
        layout: &Layout,
    ) -> Self {
        VecEnv { envs: (0..n.max(1)).map(|_| Env::with_layout(inst, lower(), cfg, layout.clone())).collect() }
    }

    /// Starts an episode in every environment.
    pub fn reset(&mut self) {
        use rayon::prelude::*;
        self.envs.par_iter_mut().for_each(Env::reset);
    }

    /// One step of every environment: `joint` holds `len() x agents()`
    /// actions, environment-major; `out[k]` gets environment `k`'s outcome.
    pub fn step(&mut self, joint: &[AgentAction], out: &mut [StepOutcome]) {
        use rayon::prelude::*;
        let m = self.envs.first().map_or(0, Env::agents).max(1);
        self.envs.par_iter_mut().zip(joint.par_chunks(m)).zip(out.par_iter_mut()).for_each(|((e, a), o)| {
            *o = e.step(a);
        });
    }
}

impl<'a> std::ops::Deref for VecEnv<'a> {
    type Target = [Env<'a>];
    fn deref(&self) -> &[Env<'a>] {
        &self.envs
    }
}

impl<'a> std::ops::DerefMut for VecEnv<'a> {
    fn deref_mut(&mut self) -> &mut [Env<'a>] {
        &mut self.envs
    }
}
