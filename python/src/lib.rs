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

use dlrc::env::AgentAction;
use dlrc::ir::ScenarioIr;
use dlrc::isac::LinkOutcome;
use dlrc::methods::{self, Mdp};
use dlrc::model::Instance;
use dlrc::outcome::{MethodReport, RunStatus};
use dlrc::schedule::{InstanceData, Schedule};
use dlrc::sim::Sim;
use num_complex::Complex64 as C;
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

mod episode;
mod vec_env;

use episode::{Dims, Episode, Owned, actions_of, inner, locked, mdp_of};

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
    m.add("FEATURES", dlrc::FEATURES.to_vec())?;
    m.add_class::<Compiled>()?;
    m.add_class::<RawEnv>()?;
    m.add_class::<vec_env::RawVecEnv>()?;
    m.add_function(wrap_pyfunction!(compile, m)?)?;
    m.add_function(wrap_pyfunction!(isac_solve, m)?)?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(verify, m)?)?;
    m.add_function(wrap_pyfunction!(png_to_rgb, m)?)?;
    Ok(())
}
