//! `RawVecEnv`: `N` environments of one MDP stepped together on rayon
//! (`dlrc.VecEnv` wraps it).

use crate::episode::{Dims, Episode, Owned, inner, locked, mdp_of};
use crate::{Compiled, to_2d, to_3d, value_error};
use dlrc::env::AgentAction;
use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// `N` environments of one MDP stepped in Rust on rayon, arrays in and
/// out, resetting each environment when its episode ends. Usable from any
/// thread, one at a time.
#[pyclass(module = "dlrc._dlrc")]
pub(crate) struct RawVecEnv {
    eps: Owned<Vec<Episode>>,
    joints: Vec<Vec<AgentAction>>,
    dims: Dims,
}

/// What a vector step returns: observations, masks, rewards, terminated,
/// truncated, each finished episode's return, energy, devices and
/// landings (NaN or 0 where none finished), and its last observation
/// (zeros where none finished).
type VecStep<'py> = (
    Bound<'py, PyArray3<f32>>,
    Bound<'py, PyArray3<u8>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray3<f32>>,
);

/// Every environment's observations and masks, into `obs` and `masks`.
fn observe_all(eps: &mut [Episode], d: Dims, obs: &mut [f32], masks: &mut [u8]) {
    use rayon::prelude::*;
    let (no, nm) = (d.agents * d.obs, d.agents * d.masks());
    eps.par_iter_mut()
        .zip(obs.par_chunks_mut(no.max(1)))
        .zip(masks.par_chunks_mut(nm.max(1)))
        .for_each(|((e, o), m)| e.observe(&d, o, m));
}

#[pymethods]
impl RawVecEnv {
    #[new]
    fn new(instance: &Compiled, method: &str, n: usize) -> PyResult<Self> {
        if n == 0 || n > 4096 {
            return Err(value_error(format!("n must be 1 to 4096 environments, got {n}")));
        }
        let mdp = mdp_of(instance, method)?;
        let (first, layout) = Episode::new(&mdp, None, false);
        let dims = first.dims();
        let mut eps = vec![first];
        for _ in 1..n {
            eps.push(Episode::new(&mdp, Some(&layout), false).0);
        }
        Ok(RawVecEnv { eps: Owned::new(eps), joints: vec![Vec::new(); n], dims })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        locked(&self.eps).len()
    }
    /// `(agents, heads, obs_dim, state_dim)`.
    #[getter]
    fn dims(&self) -> (usize, [usize; 3], usize, usize) {
        self.dims.tuple()
    }

    /// Starts an episode everywhere: `(obs, masks)`, `n x agents x obs_dim`
    /// and `n x agents x masks`.
    fn reset<'py>(&mut self, py: Python<'py>) -> (Bound<'py, PyArray3<f32>>, Bound<'py, PyArray3<u8>>) {
        let d = self.dims;
        let eps = inner(&mut self.eps);
        let n = eps.len();
        let mut obs = vec![0f32; n * d.agents * d.obs];
        let mut masks = vec![0u8; n * d.agents * d.masks()];
        py.detach(|| {
            use rayon::prelude::*;
            eps.par_iter_mut().for_each(Episode::reset);
            observe_all(eps, d, &mut obs, &mut masks);
        });
        (to_3d(py, obs, n, d.agents, d.obs), to_3d(py, masks, n, d.agents, d.masks()))
    }

    /// The centralised states, `n x state_dim`.
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        let d = self.dims.state;
        let eps = locked(&self.eps);
        let mut out = vec![0f32; eps.len() * d];
        let mut s = vec![0.0; d];
        for (e, o) in eps.iter().zip(out.chunks_mut(d.max(1))) {
            e.cell.with_dependent(|_, env| env.state(&mut s));
            for (a, b) in o.iter_mut().zip(&s) {
                *a = *b as f32;
            }
        }
        to_2d(py, out, eps.len(), d)
    }

    /// One step of every environment: `actions` is `n x agents x 3`. An
    /// environment whose episode ends is reset, and its observation is the
    /// next episode's first. The last array holds, per environment, the
    /// finished episode's return, energy (J), devices and UAVs landed
    /// (NaN where none finished).
    fn step<'py>(&mut self, py: Python<'py>, actions: PyReadonlyArray3<'_, i64>) -> PyResult<VecStep<'py>> {
        let d = self.dims;
        let eps = inner(&mut self.eps);
        let joints = &mut self.joints;
        let n = eps.len();
        if actions.shape() != [n, d.agents, 3] {
            return Err(value_error(format!(
                "actions must have shape ({n}, {}, 3) (environment, UAV, head), got {:?}",
                d.agents,
                actions.shape()
            )));
        }
        let a = actions.as_slice().map_err(|_| value_error("actions must be a contiguous array"))?;
        let mut obs = vec![0f32; n * d.agents * d.obs];
        let mut masks = vec![0u8; n * d.agents * d.masks()];
        let mut rewards = vec![0f64; n];
        let mut term = vec![false; n];
        let mut trunc = vec![false; n];
        let mut finished = vec![f64::NAN; n * 4];
        // The last observation of each episode that ends (zeros elsewhere):
        // Gymnasium's `final_obs`, for bootstrapping at truncation.
        let mut last = vec![0f32; n * d.agents * d.obs];
        let res: Result<(), String> = py.detach(|| {
            use rayon::prelude::*;
            let errs: Vec<Option<String>> = eps
                .par_iter_mut()
                .zip(joints.par_iter_mut())
                .zip(a.par_chunks(d.agents * 3))
                .enumerate()
                .map(|(k, ((e, j), a))| e.check(&d, a, j).err().map(|m| format!("environment {k}: {m}")))
                .collect();
            if let Some(e) = errs.into_iter().flatten().next() {
                return Err(e);
            }
            eps.par_iter_mut()
                .zip(joints.par_iter())
                .zip(rewards.par_iter_mut())
                .zip(term.par_iter_mut().zip(trunc.par_iter_mut()))
                .zip(finished.par_chunks_mut(4).zip(last.par_chunks_mut((d.agents * d.obs).max(1))))
                .for_each(|((((e, j), r), (te, tr)), (f, o))| {
                    let out = e.step(j);
                    *r = out.reward.total();
                    *te = out.done;
                    *tr = out.truncated;
                    if e.over {
                        let (dv, l, en) = e.tally();
                        f.copy_from_slice(&[e.ret, en, dv as f64, l as f64]);
                        let mut m = vec![0u8; d.agents * d.masks()];
                        e.observe(&d, o, &mut m);
                        e.reset();
                    }
                });
            observe_all(eps, d, &mut obs, &mut masks);
            Ok(())
        });
        res.map_err(value_error)?;
        Ok((
            to_3d(py, obs, n, d.agents, d.obs),
            to_3d(py, masks, n, d.agents, d.masks()),
            PyArray1::from_vec(py, rewards),
            PyArray1::from_vec(py, term),
            PyArray1::from_vec(py, trunc),
            to_2d(py, finished, n, 4),
            to_3d(py, last, n, d.agents, d.obs),
        ))
    }
}
