//! The native half of the Python package `tmpd` (`tmpd._tmpd`): thin wrappers over the same crates
//! the command line uses, no second implementation. Point arrays cross as little-endian f64 bytes
//! (the Python half turns them into `(n, 2)` numpy arrays), reports as JSON, and every error as
//! one `NativeError(kind, message, fields)` that the Python half raises as its typed exception.
//! Long calls (planning, the cable) release the GIL; a panic is caught and raised as an error.

use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use std::collections::HashMap;
use std::path::Path;
use std::str::FromStr;
use std::sync::{Arc, Mutex, OnceLock};
use tmpd_diffusion::{DiffusionModel, PlannerKind, Prior};
use tmpd_geom::{Scene, Vec2, base_map, random_scene};
use tmpd_plan::{PlanError, PlanRequest, StopCondition, judge};
use tmpd_topo::{DEFAULT_THRESHOLD, FreeSpace, HomotopyKey, TetherState, path_report, winding_vector};

pyo3::create_exception!(
    _tmpd,
    NativeError,
    PyException,
    "An error of the native module: (kind, message, fields JSON)."
);

/// The error kinds the Python half maps to its exception classes.
const INVALID: &str = "invalid_input";
const FAILED: &str = "planning_failed";
const OTHER: &str = "error";

fn error(kind: &str, message: impl std::fmt::Display, fields: Value) -> PyErr {
    NativeError::new_err((kind.to_string(), message.to_string(), fields.to_string()))
}

fn invalid(message: impl std::fmt::Display) -> PyErr {
    error(INVALID, message, json!({}))
}

/// The message of an error and its sources, as the command line prints them.
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(x) = src {
        s += &format!(": {x}");
        src = x.source();
    }
    s
}

/// A planner's error: bad input, or the typed reason no path came back (its fields as attributes).
fn plan_error(e: &PlanError) -> PyErr {
    let msg = chain(e);
    let (cause, fields) = match e {
        PlanError::InvalidStart { .. }
        | PlanError::InvalidGoal { .. }
        | PlanError::InvalidRadius { .. }
        | PlanError::InvalidSetting { .. }
        | PlanError::TetherNotAtStart { .. }
        | PlanError::EmptyCandidate { .. }
        | PlanError::Topo(_) => return invalid(msg),
        PlanError::Model(_) => return error(OTHER, msg, json!({})),
        PlanError::Timeout { best, iterations, time_s } => (
            "timeout",
            json!({"iterations": iterations, "time_s": time_s,
                   "best": best.as_ref().map(|b| b.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>())}),
        ),
        PlanError::SearchExhausted { expanded, states } => {
            ("search_exhausted", json!({"expanded": expanded, "states": states}))
        }
        PlanError::TreesExhausted { trees, iterations_per_tree } => {
            ("trees_exhausted", json!({"trees": trees, "iterations_per_tree": iterations_per_tree}))
        }
        PlanError::NoFreeSample { batches, samples } => {
            ("no_free_sample", json!({"batches": batches, "samples": samples}))
        }
        PlanError::TetherTooLong { length, limit } => ("tether_too_long", json!({"length": length, "limit": limit})),
    };
    let mut fields = fields;
    fields["cause"] = json!(cause);
    error(FAILED, msg, fields)
}

/// Runs `f` with the GIL released, turning a panic into an error.
fn released<T: Send>(py: Python<'_>, f: impl FnOnce() -> PyResult<T> + Send) -> PyResult<T> {
    py.detach(|| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|p| {
            let what = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
            Err(error(OTHER, format!("internal error: {}", what.unwrap_or_default()), json!({})))
        })
    })
}

/// Points from little-endian f64 pairs; `field` names them in errors.
fn points(field: &str, bytes: &[u8]) -> PyResult<Vec<Vec2>> {
    if !bytes.len().is_multiple_of(16) {
        return Err(invalid(format!("{field}: expected (n, 2) float64 points")));
    }
    let f = |c: &[u8]| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]));
    let pts: Vec<Vec2> = bytes.chunks_exact(16).map(|c| Vec2::new(f(&c[..8]), f(&c[8..]))).collect();
    if let Some(i) = pts.iter().position(|p| !p.is_finite()) {
        return Err(invalid(format!("{field}[{i}] is not a finite point")));
    }
    Ok(pts)
}

fn to_bytes<'py>(py: Python<'py>, pts: &[Vec2]) -> Bound<'py, PyBytes> {
    let mut out = Vec::with_capacity(pts.len() * 16);
    for p in pts {
        out.extend_from_slice(&p.x.to_le_bytes());
        out.extend_from_slice(&p.y.to_le_bytes());
    }
    PyBytes::new(py, &out)
}

fn point(field: &str, p: (f64, f64)) -> PyResult<Vec2> {
    let v = Vec2::new(p.0, p.1);
    if v.is_finite() { Ok(v) } else { Err(invalid(format!("{field} ({}, {}) is not a finite point", p.0, p.1))) }
}

/// A scene and its triangulated free space (built on first use, then shared).
#[pyclass(name = "Scene", module = "tmpd._tmpd", frozen)]
struct PyScene {
    scene: Scene,
    space: OnceLock<Arc<FreeSpace>>,
}

impl PyScene {
    fn new(scene: Scene) -> Self {
        Self { scene, space: OnceLock::new() }
    }
    fn space(&self) -> PyResult<Arc<FreeSpace>> {
        if let Some(s) = self.space.get() {
            return Ok(s.clone());
        }
        let s = Arc::new(FreeSpace::new(&self.scene).map_err(|e| invalid(chain(&e)))?);
        Ok(self.space.get_or_init(|| s).clone())
    }
}

#[pymethods]
impl PyScene {
    /// A scene from scene JSON text.
    #[staticmethod]
    fn from_json_text(text: &str) -> PyResult<Self> {
        Ok(Self::new(Scene::from_json_str(text).map_err(|e| invalid(format!("invalid scene JSON: {}", chain(&e))))?))
    }
    /// A scene from a scene file (errors name the file and the field, as the command line's).
    #[staticmethod]
    fn from_file(path: &str) -> PyResult<Self> {
        Ok(Self::new(tmpd_io::read_scene(Path::new(path)).map_err(|e| invalid(chain(&e)))?))
    }
    /// A random benchmark scene built from a base map (`tmpd scene --seed S --map M`).
    #[staticmethod]
    fn random(seed: u64, map: &str) -> PyResult<Self> {
        let base = base_map(map).map_err(|e| invalid(chain(&e)))?;
        Ok(Self::new(random_scene(&base, &tmpd_geom::SceneGenConfig::default(), seed)))
    }
    fn to_json(&self) -> String {
        self.scene.to_json_string()
    }
    fn num_obstacles(&self) -> usize {
        self.scene.obstacles.len()
    }
    fn point_is_free(&self, x: f64, y: f64, radius: f64) -> bool {
        self.scene.point_is_free(Vec2::new(x, y), radius)
    }
}

/// The exact homotopy class of a path (its reduced crossing word): hashable and comparable.
#[pyclass(name = "HomotopyKey", module = "tmpd._tmpd", frozen, eq, hash)]
#[derive(PartialEq, Eq, Hash)]
struct PyHomotopyKey {
    key: Vec<u32>,
}

#[pymethods]
impl PyHomotopyKey {
    fn __repr__(&self) -> String {
        format!("HomotopyKey({:?})", self.key)
    }
    fn __len__(&self) -> usize {
        self.key.len()
    }
}

fn key(k: HomotopyKey) -> PyHomotopyKey {
    PyHomotopyKey { key: k.0 }
}

#[pyfunction]
fn winding(scene: &PyScene, pts: &[u8]) -> PyResult<Vec<f64>> {
    let p = points("points", pts)?;
    Ok(winding_vector(&p, scene.space()?.centers()))
}

#[pyfunction]
fn taut_tether<'py>(py: Python<'py>, scene: &PyScene, pts: &[u8]) -> PyResult<Bound<'py, PyBytes>> {
    let p = points("points", pts)?;
    let t = TetherState::from_path(scene.space()?, &p).map_err(|e| invalid(chain(&e)))?;
    Ok(to_bytes(py, &t.taut()))
}

#[pyfunction]
fn homotopy_key(scene: &PyScene, pts: &[u8]) -> PyResult<PyHomotopyKey> {
    let p = points("points", pts)?;
    Ok(key(scene.space()?.homotopy_key(&p).map_err(|e| invalid(chain(&e)))?))
}

/// `tmpd topo`'s report of a path, as JSON.
#[pyfunction]
fn topo(scene: &PyScene, pts: &[u8], threshold: f64) -> PyResult<String> {
    let p = points("points", pts)?;
    let r = path_report(scene.space()?, &p, threshold, None).map_err(|e| invalid(chain(&e)))?;
    serde_json::to_string(&r).map_err(|e| error(OTHER, e, json!({})))
}

/// The tether: anchor, executed history, exact class and taut tether, updated incrementally.
#[pyclass(name = "TetherState", module = "tmpd._tmpd")]
#[derive(Clone)]
struct PyTetherState {
    state: TetherState,
}

#[pymethods]
impl PyTetherState {
    #[new]
    fn new(scene: &PyScene, x: f64, y: f64) -> PyResult<Self> {
        let a = point("anchor", (x, y))?;
        Ok(Self { state: TetherState::new(scene.space()?, a).map_err(|e| invalid(chain(&e)))? })
    }
    #[staticmethod]
    fn from_path(scene: &PyScene, pts: &[u8]) -> PyResult<Self> {
        let p = points("tether", pts)?;
        Ok(Self { state: TetherState::from_path(scene.space()?, &p).map_err(|e| invalid(chain(&e)))? })
    }
    fn append(&mut self, pts: &[u8]) -> PyResult<()> {
        let p = points("points", pts)?;
        self.state.extend(&p).map_err(|e| invalid(chain(&e)))
    }
    fn taut<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        to_bytes(py, &self.state.taut())
    }
    fn history<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        to_bytes(py, self.state.history())
    }
    fn winding(&self) -> Vec<f64> {
        self.state.winding().to_vec()
    }
    fn length(&self) -> f64 {
        self.state.taut_length()
    }
    fn max_taut_length_along(&self, pts: &[u8]) -> PyResult<f64> {
        let p = points("points", pts)?;
        self.state.max_taut_length_along(&p).map_err(|e| invalid(chain(&e)))
    }
    fn max_abs_winding(&self) -> f64 {
        self.state.max_abs_winding()
    }
    fn is_tangled(&self, threshold: f64) -> bool {
        self.state.is_tangled(threshold)
    }
    fn wrap_angles(&self) -> Vec<f64> {
        self.state.wrap_angles()
    }
    fn capstan_ratio(&self, mu: f64) -> PyResult<f64> {
        if !(mu.is_finite() && mu >= 0.0) {
            return Err(invalid(format!("mu {mu} is not a finite number ≥ 0")));
        }
        Ok(self.state.capstan_ratio(mu))
    }
    fn homotopy_key(&self) -> PyHomotopyKey {
        key(self.state.homotopy_key())
    }
    fn anchor(&self) -> (f64, f64) {
        let a = self.state.anchor();
        (a.x, a.y)
    }
    fn end(&self) -> (f64, f64) {
        let e = self.state.end();
        (e.x, e.y)
    }
    fn copy(&self) -> Self {
        self.clone()
    }
}

/// The shipped model, loaded once; models from files, once per path; each on the default
/// convolutions or, with `fast`, the fast ones (`DiffusionModel::with_fast_kernels`).
fn model(file: Option<&str>, fast: bool) -> PyResult<Arc<DiffusionModel>> {
    type Cache = Mutex<HashMap<(Option<String>, bool), Arc<DiffusionModel>>>;
    static MODELS: OnceLock<Cache> = OnceLock::new();
    let key = (file.map(str::to_string), fast);
    let models = MODELS.get_or_init(Default::default);
    if let Some(m) = models.lock().ok().and_then(|f| f.get(&key).cloned()) {
        return Ok(m);
    }
    let m = match file {
        None => DiffusionModel::shipped().map_err(|e| error(OTHER, chain(&e), json!({})))?,
        Some(file) => {
            let (weights, text) = tmpd_io::read_model_files(Path::new(file)).map_err(|e| invalid(chain(&e)))?;
            DiffusionModel::from_bytes(&weights, &text)
                .map_err(|e| invalid(format!("invalid model {file}: {}", chain(&e))))?
        }
    };
    let m = Arc::new(if fast { m.with_fast_kernels() } else { m });
    if let Ok(mut f) = models.lock() {
        f.insert(key, m.clone());
    }
    Ok(m)
}

/// A planner of the registry with its settings, kept between calls (its caches too: Topo-VG's
/// tangent graph, Topo-A*'s triangulation), so that a loop of queries on one scene pays for them
/// once.
#[pyclass(name = "Planner", module = "tmpd._tmpd")]
struct PyPlanner {
    kind: PlannerKind,
    planner: Mutex<Box<dyn tmpd_plan::Planner + Send>>,
    threshold: f64,
    tether_length: Option<f64>,
    capstan: Option<tmpd_topo::CapstanVeto>,
}

#[pymethods]
impl PyPlanner {
    /// `name` as on the command line, `config` a JSON object merged over its defaults, `model` a
    /// `model.safetensors` file (MPD, TMPD; default: the shipped model), `fast_kernels` its
    /// network on the fast convolutions (`tmpd plan --fast-kernels`).
    #[new]
    #[pyo3(signature = (name, config, model_file=None, fast_kernels=false))]
    fn new(name: &str, config: &str, model_file: Option<&str>, fast_kernels: bool) -> PyResult<Self> {
        let kind = PlannerKind::from_str(name).map_err(|e| invalid(chain(&e)))?;
        let overrides: Value = serde_json::from_str(config).map_err(|e| invalid(format!("config is not JSON: {e}")))?;
        let prior = if kind.uses_model() { Some(model(model_file, fast_kernels)? as Arc<dyn Prior>) } else { None };
        let planner = kind.build(prior, &overrides).map_err(|e| invalid(chain(&e)))?;
        let settings = planner.settings();
        let tether_length = kind.tether_setting(&settings, "tether_length").and_then(Value::as_f64);
        let capstan = kind.tether_setting(&settings, "capstan").and_then(|v| serde_json::from_value(v.clone()).ok());
        // Reported at the paper's threshold when the planner has none or lifted it (capstan alone).
        let threshold = kind
            .tether_setting(&settings, "threshold")
            .and_then(Value::as_f64)
            .filter(|&t| t < f64::MAX)
            .unwrap_or(DEFAULT_THRESHOLD);
        Ok(Self { kind, planner: Mutex::new(planner), threshold, tether_length, capstan })
    }

    fn name(&self) -> &'static str {
        self.kind.name()
    }

    /// Its effective settings, as JSON (`config.json` → `settings`).
    fn settings(&self) -> PyResult<String> {
        let p = self.planner.lock().map_err(|_| error(OTHER, "the planner is poisoned", json!({})))?;
        Ok(p.settings().to_string())
    }

    /// Plans one query; returns (the report as JSON without the path, the path as bytes).
    #[pyo3(signature = (scene, start, goal, tether, robot_radius, seed, timeout))]
    #[allow(clippy::too_many_arguments)]
    fn plan<'py>(
        &self,
        py: Python<'py>,
        scene: &PyScene,
        start: (f64, f64),
        goal: (f64, f64),
        tether: Option<PyRef<'py, PyTetherState>>,
        robot_radius: f64,
        seed: u64,
        timeout: f64,
    ) -> PyResult<(String, Bound<'py, PyBytes>)> {
        let (start, goal) = (point("start", start)?, point("goal", goal)?);
        if timeout.is_nan() || timeout <= 0.0 {
            return Err(invalid(format!("timeout {timeout} is not a positive number of seconds")));
        }
        // The query first, as the command line checks it: its errors name the start and goal.
        PlanRequest { scene: &scene.scene, robot_radius, start, goal, tether: None }
            .validate()
            .map_err(|e| plan_error(&e))?;
        let tether = match tether {
            Some(t) => t.state.clone(),
            None => TetherState::new(scene.space()?, start).map_err(|e| invalid(chain(&e)))?,
        };
        let (threshold, limit, capstan) = (self.threshold, self.tether_length, self.capstan);
        let mut report = released(py, || {
            let mut planner = self.planner.lock().map_err(|_| error(OTHER, "the planner is poisoned", json!({})))?;
            let req = PlanRequest { scene: &scene.scene, robot_radius, start, goal, tether: Some(&tether) };
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let out = planner.plan(&req, &StopCondition::time(timeout), &mut rng).map_err(|e| plan_error(&e))?;
            judge(planner.name(), &tether, out, threshold, limit, capstan).map_err(|e| plan_error(&e))
        })?;
        // The path crosses as bytes, the rest as JSON.
        let path: Vec<Vec2> = std::mem::take(&mut report.path).iter().map(|&[x, y]| Vec2::new(x, y)).collect();
        let text = serde_json::to_string(&report).map_err(|e| error(OTHER, e, json!({})))?;
        Ok((text, to_bytes(py, &path)))
    }
}

/// A benchmark trial on `scene` (`tmpd bench`'s sampler: an anchor and `waypoints` goals, each
/// reachable, spread out): the anchor and the goals, flattened.
#[pyfunction]
fn sample_trial<'py>(py: Python<'py>, scene: &PyScene, seed: u64, waypoints: usize) -> PyResult<Bound<'py, PyBytes>> {
    let cfg = tmpd_geom::TrialConfig { waypoints, ..Default::default() };
    let t = tmpd_geom::sample_trial(&scene.scene, &cfg, seed).map_err(|e| invalid(chain(&e)))?;
    let mut pts = vec![t.anchor];
    pts.extend(t.waypoints);
    Ok(to_bytes(py, &pts))
}

/// The registry's planner names.
#[pyfunction]
fn planners() -> Vec<&'static str> {
    PlannerKind::ALL.iter().map(|k| k.name()).collect()
}

/// `tmpd tether-sim`'s report of a cable dragged along `path` (anchor first), as JSON; `config`
/// is a JSON object of `CableConfig` fields over the defaults.
#[pyfunction]
fn simulate_cable(py: Python<'_>, scene: &PyScene, pts: &[u8], config: &str) -> PyResult<String> {
    let path = points("path", pts)?;
    let mut cfg = serde_json::to_value(tmpd_tether::CableConfig::default()).map_err(|e| error(OTHER, e, json!({})))?;
    let extra: Value = serde_json::from_str(config).map_err(|e| invalid(format!("cable config is not JSON: {e}")))?;
    let Value::Object(extra) = extra else { return Err(invalid("cable config must be an object")) };
    for (k, v) in extra {
        cfg[k] = v;
    }
    let cfg: tmpd_tether::CableConfig =
        serde_json::from_value(cfg).map_err(|e| invalid(format!("cable config: {e}")))?;
    cfg.validate().map_err(|e| invalid(format!("cable config: {}", chain(&e))))?;
    let scene = &scene.scene;
    released(py, || {
        let t0 = std::time::Instant::now();
        let reports = tmpd_tether::simulate(scene, &path, &[], &cfg, &mut |_| {}).map_err(|e| invalid(chain(&e)))?;
        let wall = t0.elapsed().as_secs_f64();
        let r = reports.last().ok_or_else(|| invalid("no simulated step"))?;
        let mut v = serde_json::to_value(r).map_err(|e| error(OTHER, e, json!({})))?;
        v["wall_time_s"] = json!(wall);
        v["real_time_factor"] = json!(r.sim_time_s / r.wall_time_s.max(1e-9));
        v["particles"] = json!(cfg.particles);
        Ok(v.to_string())
    })
}

#[pymodule]
fn _tmpd(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("NativeError", m.py().get_type::<NativeError>())?;
    m.add_class::<PyScene>()?;
    m.add_class::<PyHomotopyKey>()?;
    m.add_class::<PyTetherState>()?;
    m.add_class::<PyPlanner>()?;
    m.add_function(wrap_pyfunction!(winding, m)?)?;
    m.add_function(wrap_pyfunction!(taut_tether, m)?)?;
    m.add_function(wrap_pyfunction!(homotopy_key, m)?)?;
    m.add_function(wrap_pyfunction!(topo, m)?)?;
    m.add_function(wrap_pyfunction!(planners, m)?)?;
    m.add_function(wrap_pyfunction!(sample_trial, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_cable, m)?)?;
    Ok(())
}
