//! dlrc's Python binding (`import dlrc`; the Python half is `dlrc/`).
//!
//! A thin edge over the library, as the CLI is: it compiles scenarios,
//! steps the paper's MDP (`dlrc::env::Env`, the environment `dlrc train`
//! trains in, built by `dlrc::methods::mdp`), solves lower-layer link
//! problems (`dlrc::isac::batch`, the code of `dlrc isac`), solves and
//! verifies schedules. Arrays cross as numpy arrays; schedules, reports
//! and IRs cross as JSON text that the Python half turns into dicts.
//! Every input is checked here: a wrong shape or a masked action is a
//! `ValueError`, never a panic.

use dlrc::env::{AgentAction, Env, Layout};
use dlrc::ir::ScenarioIr;
use dlrc::isac::LinkOutcome;
use dlrc::methods::{self, Mdp};
use dlrc::model::Instance;
use dlrc::outcome::{MethodReport, RunStatus};
use dlrc::schedule::{InstanceData, Schedule};
use dlrc::sim::{Action, Sim};
use num_complex::Complex64 as C;
use numpy::{
    PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(dlrc, CompileError, PyException, "A scenario that does not compile: the rendered diagnostics.");

/// The names of the three heads of a UAV's action.
const HEADS: [&str; 3] = ["device", "heading", "speed"];

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn json<T: serde::Serialize>(x: &T) -> PyResult<String> {
    serde_json::to_string(x).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// One compiled instance: its IR (and the IR as JSON for the Python half).
#[pyclass(module = "dlrc._dlrc", name = "Instance", frozen)]
struct Compiled {
    ir: ScenarioIr,
}

#[pymethods]
impl Compiled {
    /// An instance from the IR's JSON text ([`Compiled::ir_json`]): how a
    /// pickled instance comes back. Pickles are trusted input, as Python's
    /// always are; text that is not an IR raises `ValueError`.
    #[staticmethod]
    fn from_ir_json(text: &str) -> PyResult<Self> {
        let ir: ScenarioIr =
            serde_json::from_str(text).map_err(|e| value_error(format!("not a dlrc instance's IR: {e}")))?;
        Ok(Compiled { ir })
    }
    /// The IR as JSON text.
    fn ir_json(&self) -> PyResult<String> {
        json(&self.ir)
    }
    /// The sweep values that made this instance, as JSON text.
    fn sweep_json(&self) -> PyResult<String> {
        json(&self.ir.sweep)
    }
    #[getter]
    fn name(&self) -> String {
        self.ir.instance.clone()
    }
    #[getter]
    fn scenario(&self) -> String {
        self.ir.scenario.clone()
    }
}

/// Compiles `path` with `set` overrides (`PATH=VALUE` strings, as
/// `--set`): the instances and the rendered warnings, or `CompileError`
/// with the rendered diagnostics (file, line, column, label).
/// A missing file raises `FileNotFoundError` (with `errno`, `strerror`
/// and `filename`, as `open` raises it); a `CompileError` carries the
/// first error's `file`, `line`, `column` (1-based), `code` and `label`.
#[pyfunction]
#[pyo3(signature = (path, overrides=Vec::new()))]
fn compile(py: Python<'_>, path: &str, overrides: Vec<String>) -> PyResult<(Vec<Compiled>, String)> {
    let mut ov = Vec::with_capacity(overrides.len());
    for s in &overrides {
        ov.push(dlrc::Override::parse(s).map_err(|e| value_error(format!("set: {e}")))?);
    }
    match dlrc::fs::read_bounded(std::path::Path::new(path), dlrc::source::MAX_SOURCE_BYTES) {
        Ok(_) => {}
        Err(dlrc::fs::ReadError::NotFound) => {
            return Err(pyo3::exceptions::PyFileNotFoundError::new_err((
                2,
                "No such file or directory",
                path.to_string(),
            )));
        }
        Err(e) => return Err(pyo3::exceptions::PyOSError::new_err(format!("cannot read {path}: {e}"))),
    }
    let out = dlrc::compile(&dlrc::fs::path_key(std::path::Path::new(path)), &dlrc::fs::FsLoader, &ov);
    let rendered = dlrc::diag::render(&out.db, &out.diagnostics, false);
    if let Some(d) = out.diagnostics.iter().find(|d| d.is_error()) {
        let err = CompileError::new_err(rendered);
        let file = out.db.file(d.primary.span.file);
        let (line, column) = dlrc::diag::line_col(&file.text, d.primary.span.start);
        let v = err.value(py);
        v.setattr("file", &file.name)?;
        v.setattr("line", line)?;
        v.setattr("column", column)?;
        v.setattr("code", d.code.as_str())?;
        v.setattr("label", &d.primary.message)?;
        return Err(err);
    }
    Ok((out.instances.into_iter().map(|ir| Compiled { ir }).collect(), rendered))
}

self_cell::self_cell!(
    /// An environment and the instance it borrows.
    struct EnvCell {
        owner: Instance,
        #[not_covariant]
        dependent: EnvOf,
    }
);

type EnvOf<'a> = Env<'a>;

/// One environment of an MDP and the record of its episode.
struct Episode {
    cell: EnvCell,
    /// The simulator actions of every slot so far (the schedule replays them).
    plan: Vec<Vec<Action>>,
    over: bool,
    /// The episode's return so far.
    ret: f64,
    /// Every UAV's masks (`agents x masks`), valid while `fresh`: computed
    /// once per slot, for the observation and for the step's check.
    masks: Vec<bool>,
    fresh: bool,
    /// One UAV's observation, before it is cast to f32.
    obs: Vec<f64>,
}

/// The sizes of an environment: agents, heads, observation, state.
#[derive(Clone, Copy)]
struct Dims {
    agents: usize,
    heads: [usize; 3],
    obs: usize,
    state: usize,
}

impl Dims {
    fn masks(&self) -> usize {
        self.heads.iter().sum()
    }
    fn tuple(&self) -> (usize, [usize; 3], usize, usize) {
        (self.agents, self.heads, self.obs, self.state)
    }
}

impl Episode {
    fn new(mdp: &Mdp, layout: Option<&Layout>, record: bool) -> (Episode, Layout) {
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

    fn dims(&self) -> Dims {
        self.cell.with_dependent(|_, e| Dims {
            agents: e.agents(),
            heads: e.heads(),
            obs: e.obs_dim(),
            state: e.state_dim(),
        })
    }

    fn reset(&mut self) {
        self.cell.with_dependent_mut(|_, e| e.reset());
        self.plan.clear();
        self.over = false;
        self.ret = 0.0;
        self.fresh = false;
    }

    /// Every UAV's masks for this slot, against the other UAVs where they
    /// are (a parallel environment fixes no move before another's;
    /// `Env::step` then makes the moves safe in turn).
    fn refresh(&mut self, d: &Dims) {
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
    fn observe(&mut self, d: &Dims, obs: &mut [f32], masks: &mut [u8]) {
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
    fn check(&mut self, d: &Dims, actions: &[i64], joint: &mut Vec<AgentAction>) -> Result<(), String> {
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
    fn step(&mut self, joint: &[AgentAction]) -> dlrc::env::StepOutcome {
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
    fn tally(&self) -> (usize, usize, f64) {
        self.cell.with_dependent(|_, e| {
            let s = e.sim();
            (
                s.collected.iter().filter(|c| **c).count(),
                s.arrival.iter().filter(|a| a.is_some()).count(),
                s.energy_j.iter().sum(),
            )
        })
    }

    fn landed(&self, u: usize) -> bool {
        self.cell.with_dependent(|_, e| e.sim().arrival[u].is_some())
    }
}

fn mdp_of(inst: &Compiled, method: &str) -> PyResult<Mdp> {
    methods::mdp(&inst.ir, method).map_err(value_error)
}

/// The actions array as a flat slice, checked against `shape`.
fn actions_of<'a>(a: &'a PyReadonlyArray2<'_, i64>, agents: usize) -> PyResult<&'a [i64]> {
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
type Owned<T> = std::sync::Mutex<T>;

fn inner<T>(m: &mut Owned<T>) -> &mut T {
    m.get_mut().unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn locked<T>(m: &Owned<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The paper's MDP for one policy from Python: `dlrc.parallel_env` wraps
/// it. Usable from any thread, one at a time.
#[pyclass(module = "dlrc._dlrc")]
struct RawEnv {
    mdp: Mdp,
    ep: Owned<Episode>,
    dims: Dims,
    joint: Vec<AgentAction>,
    sensing: LinkOutcome,
}

#[pymethods]
impl RawEnv {
    #[new]
    fn new(instance: &Compiled, method: &str) -> PyResult<Self> {
        let mdp = mdp_of(instance, method)?;
        let (ep, _) = Episode::new(&mdp, None, true);
        let dims = ep.dims();
        let sensing = ep.cell.with_dependent(|inst, _| {
            let mut lower = methods::lower_layer(&mdp.ir);
            lower.solve(&Sim::new(inst).sensing_problem())
        });
        Ok(RawEnv { mdp, ep: Owned::new(ep), dims, joint: Vec::new(), sensing })
    }

    /// `(agents, heads, obs_dim, state_dim)`.
    #[getter]
    fn dims(&self) -> (usize, [usize; 3], usize, usize) {
        self.dims.tuple()
    }
    #[getter]
    fn method(&self) -> &'static str {
        self.mdp.spec.name
    }
    #[getter]
    fn over(&self) -> bool {
        locked(&self.ep).over
    }
    #[getter]
    fn slot(&self) -> usize {
        locked(&self.ep).plan.len()
    }

    fn reset(&mut self) {
        inner(&mut self.ep).reset();
    }

    /// `(obs, masks)`: `agents x obs_dim` float32 and `agents x masks` uint8.
    fn observe<'py>(&mut self, py: Python<'py>) -> (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray2<u8>>) {
        let d = self.dims;
        let mut obs = vec![0f32; d.agents * d.obs];
        let mut masks = vec![0u8; d.agents * d.masks()];
        inner(&mut self.ep).observe(&d, &mut obs, &mut masks);
        (to_2d(py, obs, d.agents, d.obs), to_2d(py, masks, d.agents, d.masks()))
    }

    /// The centralised critic's input.
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        let mut s = vec![0.0; self.dims.state];
        locked(&self.ep).cell.with_dependent(|_, e| e.state(&mut s));
        PyArray1::from_vec(py, s.into_iter().map(|x| x as f32).collect())
    }

    /// Which UAVs have landed.
    fn landed(&self) -> Vec<bool> {
        let ep = locked(&self.ep);
        (0..self.dims.agents).map(|u| ep.landed(u)).collect()
    }

    /// One step: `actions` is `agents x 3` (device, heading, speed). Returns
    /// the team reward, its terms, done (every UAV landed) and truncated
    /// (the budget ran out first).
    fn step(&mut self, actions: PyReadonlyArray2<'_, i64>) -> PyResult<(f64, [f64; 5], bool, bool)> {
        let a = actions_of(&actions, self.dims.agents)?;
        let mut joint = std::mem::take(&mut self.joint);
        let ep = inner(&mut self.ep);
        let checked = ep.check(&self.dims, a, &mut joint);
        if let Err(e) = checked {
            let over = ep.over;
            self.joint = joint;
            return Err(if over { PyRuntimeError::new_err(e) } else { value_error(e) });
        }
        let out = ep.step(&joint);
        self.joint = joint;
        let r = out.reward;
        Ok((r.total(), [r.collect, r.qos, r.energy, r.distance, r.terminal], out.done, out.truncated))
    }

    /// Devices collected, UAVs landed, energy (J) so far, the return so far.
    fn tally(&self) -> (usize, usize, f64, f64) {
        let ep = locked(&self.ep);
        let (d, l, e) = ep.tally();
        (d, l, e, ep.ret)
    }

    /// The UAVs' positions (m), `agents x 3`.
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p: Vec<f64> = locked(&self.ep).cell.with_dependent(|_, e| e.sim().pos.iter().flatten().copied().collect());
        to_2d(py, p, self.dims.agents, 3)
    }

    /// The episode's verified schedule (JSON) and the verifier's report
    /// (JSON): its simulator actions replayed on a fresh simulator under
    /// the method's name, as the built-in learners' schedules are.
    fn schedule(&self) -> PyResult<(String, String)> {
        let ep = locked(&self.ep);
        if !ep.over {
            return Err(PyRuntimeError::new_err(
                "the episode is not over: step until every UAV has landed or the budget runs out",
            ));
        }
        let (devices, landed, _) = ep.tally();
        let mut report = MethodReport::finished();
        report.notes.push(format!(
            "an episode of a policy from Python in the `{}` MDP (dlrc.parallel_env): {} slots, {devices} devices, {landed} of {} UAVs landed",
            self.mdp.spec.name,
            ep.plan.len(),
            self.dims.agents
        ));
        if landed < self.dims.agents {
            report.status =
                RunStatus::GaveUp(format!("{landed} of {} UAVs landed within the budget", self.dims.agents));
        }
        let out = methods::fly_plan(&self.mdp, &ep.plan, report);
        Ok((out.schedule.to_json(), json(&out.report)?))
    }

    /// The trajectory figure of the episode so far, as PNG bytes.
    fn render_png(&self) -> Vec<u8> {
        locked(&self.ep).cell.with_dependent(|_, e| {
            let s = Schedule::from_sim(e.sim(), self.mdp.spec.name, self.mdp.spec.connected, self.sensing);
            dlrc::report::trajectory(&s).png
        })
    }
}

fn to_2d<T: numpy::Element>(py: Python<'_>, v: Vec<T>, rows: usize, cols: usize) -> Bound<'_, PyArray2<T>> {
    let a = PyArray1::from_vec(py, v);
    a.reshape([rows, cols]).expect("the length is rows x cols")
}

fn to_3d<T: numpy::Element>(py: Python<'_>, v: Vec<T>, n: usize, rows: usize, cols: usize) -> Bound<'_, PyArray3<T>> {
    let a = PyArray1::from_vec(py, v);
    a.reshape([n, rows, cols]).expect("the length is n x rows x cols")
}

/// Decodes a PNG (as the figures write it) to `height x width x 3` RGB.
#[pyfunction]
fn png_to_rgb<'py>(py: Python<'py>, bytes: Vec<u8>) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().map_err(value_error)?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(value_error)?;
    let (w, h) = (info.width as usize, info.height as usize);
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => return Err(value_error(format!("unexpected PNG colour type {other:?}"))),
    };
    if info.bit_depth != png::BitDepth::Eight {
        return Err(value_error("unexpected PNG bit depth"));
    }
    let rgb: Vec<u8> = buf[..w * h * channels].chunks_exact(channels).flat_map(|p| [p[0], p[1], p[2]]).collect();
    Ok(to_3d(py, rgb, h, w, 3))
}

/// `N` environments of one MDP stepped in Rust on rayon, arrays in and
/// out, resetting each environment when its episode ends. Usable from any
/// thread, one at a time.
#[pyclass(module = "dlrc._dlrc")]
struct RawVecEnv {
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

/// The lower layer on one link (`dlrc isac`'s code): `h` is `L x L`
/// complex (receive x transmit), `f` the receive beamformer. Returns the
/// result as JSON (what `dlrc isac` writes), the beam `w` (`L`) and the
/// sensing covariance `Rs` (`L x L`), or `None` for both when unsolved.
#[pyfunction]
#[pyo3(signature = (h, f, angles_deg, sigma2, gamma_th, gamma_bp, p_max, method="reduced"))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn isac_solve<'py>(
    py: Python<'py>,
    h: PyReadonlyArray2<'_, C>,
    f: PyReadonlyArray1<'_, C>,
    angles_deg: PyReadonlyArray1<'_, f64>,
    sigma2: f64,
    gamma_th: f64,
    gamma_bp: f64,
    p_max: f64,
    method: &str,
) -> PyResult<(String, Option<Bound<'py, PyArray1<C>>>, Option<Bound<'py, PyArray2<C>>>)> {
    use dlrc::isac::batch;
    let l = f.shape()[0];
    if h.shape() != [l, l] {
        return Err(value_error(format!("H must be L x L with L = {l} (the length of f), got {:?}", h.shape())));
    }
    let hv: Vec<C> = h.as_array().iter().copied().collect();
    let fv: Vec<C> = f.as_array().iter().copied().collect();
    let angles: Vec<f64> = angles_deg.as_array().iter().copied().collect();
    let fields = batch::Fields {
        angles_deg: &angles,
        p_max_w: p_max,
        sigma2_w: sigma2,
        gamma_th_lin: gamma_th,
        gamma_w: gamma_bp,
        h: &hv,
        f: &fv,
    };
    let inst = batch::LinkInstance::new(serde_json::Value::from(0), 0, fields).map_err(value_error)?;
    batch::fits(&inst, method).map_err(value_error)?;
    let mut lower = batch::solver(method).map_err(value_error)?;
    let (r, beam) = batch::solve_with_beam(&inst, lower.as_mut());
    let text = json(&r)?;
    Ok(match beam {
        Some(b) => (text, Some(PyArray1::from_vec(py, b.w)), Some(to_2d(py, b.rs, l, l))),
        None => (text, None, None),
    })
}

/// Solves an instance with `method` (`dlrc solve`'s code): the verified
/// schedule and the verifier's report, as JSON.
#[pyfunction]
fn solve(py: Python<'_>, instance: &Compiled, method: &str) -> PyResult<(String, String)> {
    let ir = instance.ir.clone();
    let m = method.to_string();
    let out = py.detach(move || methods::solve(&ir, &m)).map_err(value_error)?;
    Ok((out.schedule.to_json(), json(&out.report)?))
}

/// Verifies a schedule (JSON text), against `instance` when given (the
/// instance on the schedule's method's hardware): the report as JSON.
#[pyfunction]
#[pyo3(signature = (schedule, instance=None))]
fn verify(schedule: &str, instance: Option<&Compiled>) -> PyResult<String> {
    let s: Schedule = serde_json::from_str(schedule).map_err(|e| value_error(format!("not a dlrc schedule: {e}")))?;
    let expected = instance.map(|i| {
        let flown = dlrc::catalogue::method(&s.method).map_or(std::borrow::Cow::Borrowed(&i.ir), |m| m.flown(&i.ir));
        InstanceData::from_instance(&Instance::from_ir(&flown))
    });
    json(&dlrc::verify::verify(&s, expected.as_ref()))
}

#[pymodule]
fn _dlrc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("CompileError", m.py().get_type::<CompileError>())?;
    m.add_class::<Compiled>()?;
    m.add_class::<RawEnv>()?;
    m.add_class::<RawVecEnv>()?;
    m.add_function(wrap_pyfunction!(compile, m)?)?;
    m.add_function(wrap_pyfunction!(isac_solve, m)?)?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(verify, m)?)?;
    m.add_function(wrap_pyfunction!(png_to_rgb, m)?)?;
    Ok(())
}
