//! vts-env for Python: the Rust [`KinematicsEnv`] itself, compiled into a Python extension module
//! (`vts_env._native`) with pyo3, so that Python users step exactly the code that `vts train`
//! and `vts rollout` step, not a port of it.
//!
//! - `KinematicsEnv` (the Python class, [`NativeEnv`] here) holds one environment: built from
//!   keyword arguments that are the keys of [`EnvConfig`], it resets from a seed or an explicit
//!   task and steps an action `(duration, fx, fy)` into Gymnasium's five-tuple
//!   `(obs, reward, terminated, truncated, info)`.
//! - The Gymnasium side (the `gymnasium.Env` subclass, the spaces, seeding and the registration
//!   of `vts/Kinematics-v0`) is plain Python in `python/vts_env/__init__.py`.
//!
//! The design decision a newcomer asks about: why a Python class around a native object, rather
//! than everything in Rust? Gymnasium's checker and its wrappers require an instance of the
//! Python class `gymnasium.Env`, which a pyo3 class cannot subclass. So the Python class owns what
//! Gymnasium owns (spaces, `np_random`, options), and each `step` is one call into this module,
//! which builds the observation array and the info dict itself. Keyword arguments go through
//! serde, as TOML does: they become a TOML table deserialised into [`EnvConfig`], whose unknown
//! keys, wrong types and [`EnvConfig::validate`] messages come back as `ValueError`s naming the
//! key.

use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use pyo3::{IntoPyObjectExt, intern};
use vts_core::{Action, Event, StepError, VtsEnv};
use vts_env::{EnvConfig, KinematicsEnv, Task};

mod pendulum;
mod sched;

/// The kinematics environment of the MOSEAC paper, the Rust `vts_env::KinematicsEnv` itself.
///
/// `KinematicsEnv(**config)` takes the keys of `EnvConfig` as keyword arguments (`surface`,
/// `mass`, `gravity`, `t_min`, `t_max`, `max_force`, `max_speed`, `contact_radius`,
/// `world_half_extent`, `max_steps`, `collision`); a key left out keeps its default. Most users
/// want the Gymnasium environment `vts_env.KinematicsEnv` (`gymnasium.make("vts/Kinematics-v0")`),
/// which wraps this class.
#[pyclass(module = "vts_env._native", name = "KinematicsEnv")]
struct NativeEnv {
    env: KinematicsEnv,
    /// The action passed to `step`, kept so that a step allocates no control vector.
    action: Action,
}

#[pymethods]
impl NativeEnv {
    #[new]
    #[pyo3(signature = (**config))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let config = match config {
            Some(kwargs) => config_from_kwargs(kwargs)?,
            None => EnvConfig::default(),
        };
        let env = KinematicsEnv::new(config).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self::from_env(env))
    }

    /// Draws a task from `seed` (the same task as `reset(seed)` in Rust) and starts an episode on
    /// it. Returns the first observation and the task as a dict.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyTuple>> {
        let (obs, task) = self.env.reset(seed);
        (PyArray1::from_slice(py, &obs), task_dict(py, &task)?).into_pyobject(py)
    }

    /// Starts an episode on an explicit task: `agent`, `goal` and `obstacle` positions (x, y) in
    /// metres, inside the world. Returns the first observation and the task as a dict.
    fn reset_to<'py>(
        &mut self,
        py: Python<'py>,
        agent: &Bound<'py, PyAny>,
        goal: &Bound<'py, PyAny>,
        obstacle: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let task = Task {
            agent: read_point("agent", agent)?,
            goal: read_point("goal", goal)?,
            obstacle: read_point("obstacle", obstacle)?,
        };
        task.validate(self.env.config())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let obs = self.env.reset_to(task);
        (PyArray1::from_slice(py, &obs), task_dict(py, &task)?).into_pyobject(py)
    }

    /// Takes one action `(duration in s, fx in N, fy in N)`: a numpy array or any sequence of
    /// three numbers. Values outside the ranges are clamped; NaN or infinite values raise
    /// `ValueError` and leave the state unchanged. Returns `(obs, reward, terminated, truncated,
    /// info)`, the reward being the task reward R_t and info holding `event` (`none`, `goal`,
    /// `obstacle`, `wall`) and the reward parts `task_reward`, `duration`, `elapsed` and
    /// `terminal`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let [duration, fx, fy] = read_action(action)?;
        self.action.duration = duration;
        self.action.control[0] = fx;
        self.action.control[1] = fy;
        let step = self.env.step(&self.action).map_err(step_error)?;
        let info = PyDict::new(py);
        info.set_item(intern!(py, "event"), event_name(py, step.event))?;
        info.set_item(intern!(py, "task_reward"), step.parts.task_reward)?;
        info.set_item(intern!(py, "duration"), step.parts.duration)?;
        info.set_item(intern!(py, "elapsed"), step.parts.elapsed)?;
        info.set_item(intern!(py, "terminal"), step.parts.terminal)?;
        (
            PyArray1::from_slice(py, &step.obs),
            step.parts.task_reward,
            step.terminated,
            step.truncated,
            info,
        )
            .into_pyobject(py)
    }

    /// The configuration, every key of `EnvConfig` with its value in the order of the Rust
    /// struct (`surface` is a name, or a number for a bare friction coefficient).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let error = |e: &dyn std::fmt::Display| PyRuntimeError::new_err(e.to_string());
        let config = self.env.config();
        let toml::Value::Table(table) = toml::Value::try_from(config).map_err(|e| error(&e))?
        else {
            return Err(error(&"EnvConfig serialises to a table"));
        };
        // A `toml::Table` is sorted by key; the text keeps the struct's order, one `key = value`
        // line per field.
        let text = toml::to_string(config).map_err(|e| error(&e))?;
        let dict = PyDict::new(py);
        for key in text
            .lines()
            .filter_map(|l| l.split_once(" = ").map(|(k, _)| k))
        {
            if let Some(value) = table.get(key) {
                dict.set_item(key, toml_to_py(py, value)?)?;
            }
        }
        Ok(dict)
    }

    /// The current episode's task: `agent`, `goal` and `obstacle` positions in metres.
    #[getter]
    fn task<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        task_dict(py, self.env.task())
    }

    /// The agent's position (x, y), in metres.
    #[getter]
    fn position(&self) -> (f64, f64) {
        let [x, y] = self.env.position();
        (x, y)
    }

    /// The agent's velocity (vx, vy), in m/s.
    #[getter]
    fn velocity(&self) -> (f64, f64) {
        let [vx, vy] = self.env.velocity();
        (vx, vy)
    }

    /// The number of actions taken in this episode (the paper's energy cost).
    #[getter]
    fn steps(&self) -> u32 {
        self.env.steps()
    }

    /// The time that has passed in this episode, in seconds.
    #[getter]
    fn elapsed(&self) -> f64 {
        self.env.elapsed()
    }

    /// Whether the episode is over (terminated or truncated): `step` raises until a reset.
    #[getter]
    fn done(&self) -> bool {
        self.env.is_done()
    }

    /// Pickling and `copy.deepcopy` go through the Rust environment's serde form, so that a copy
    /// resumes mid-episode exactly.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let state =
            toml::to_string(&self.env).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let restore = py
            .import(intern!(py, "vts_env._native"))?
            .getattr("_restore")?;
        (restore, (state,)).into_pyobject(py)
    }
}

impl NativeEnv {
    fn from_env(env: KinematicsEnv) -> Self {
        Self {
            env,
            action: Action::new(0.0, vec![0.0; 2]),
        }
    }
}

/// Rebuilds a pickled `KinematicsEnv` from its serde form (the other half of `__reduce__`).
#[pyfunction]
fn _restore(state: &str) -> PyResult<NativeEnv> {
    let env: KinematicsEnv =
        toml::from_str(state).map_err(|e| PyValueError::new_err(e.to_string()))?;
    env.config()
        .validate()
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(NativeEnv::from_env(env))
}

/// A trained policy loaded from the file `vts export` writes: `vts-policy` itself, so a Python
/// user runs a policy with no torch, and its actions are those of `vts eval --policy`.
#[pyclass(module = "vts_env._native", name = "Policy")]
struct NativePolicy {
    policy: vts_policy::Policy,
}

/// A policy file's or an observation's error as the Python exception a user expects: a missing
/// or unreadable file is an `OSError` (`FileNotFoundError` for a missing one), everything else a
/// `ValueError` naming the problem.
fn policy_error(e: vts_policy::PolicyError) -> PyErr {
    use pyo3::exceptions::{PyFileNotFoundError, PyOSError};
    match &e {
        vts_policy::PolicyError::Io { source, .. }
            if source.kind() == std::io::ErrorKind::NotFound =>
        {
            PyFileNotFoundError::new_err(e.to_string())
        }
        vts_policy::PolicyError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

#[pymethods]
impl NativePolicy {
    /// Loads a policy file (`vts export --run RUN` writes `RUN/policy.safetensors`), checking
    /// its format version, checksum, tensors and values.
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        let policy = vts_policy::Policy::load(&path).map_err(policy_error)?;
        Ok(Self { policy })
    }

    /// The deterministic action for an observation of the environment (its 11 numbers as
    /// `reset` and `step` give them), in physical units: `[duration in s, fx in N, fy in N]`, the
    /// action `vts/Kinematics-v0` takes (a CTCO policy gives its option instead: the duration
    /// and `2 * n_basis` basis weights in N, which the environment does not take).
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let obs = self.read(obs)?;
        let a = self.policy.act_physical(&obs).map_err(policy_error)?;
        Ok(PyArray1::from_slice(py, a))
    }

    /// The same action as the training loop sees it, each entry in [-1, 1] (float32), the first
    /// in [0, 6] under the published code's relu6 duration head.
    fn act_normalised<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let obs = self.read(obs)?;
        let u = self.policy.act_normalised(&obs).map_err(policy_error)?;
        Ok(PyArray1::from_slice(py, u))
    }

    /// The algorithm that trained the policy (`moseac`, `seac`, ...).
    #[getter]
    fn algorithm(&self) -> String {
        self.policy.info().algorithm.clone()
    }

    /// The environment step of the checkpoint it was exported from.
    #[getter]
    fn env_step(&self) -> u64 {
        self.policy.info().env_step
    }

    /// The whole configuration of the run that trained it, as TOML.
    #[getter]
    fn config_toml(&self) -> String {
        self.policy.info().config_toml.clone()
    }

    /// The number of observation values it takes.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.policy.obs_dim()
    }

    fn __repr__(&self) -> String {
        format!(
            "Policy(algorithm={:?}, env_step={})",
            self.policy.info().algorithm,
            self.policy.info().env_step
        )
    }
}

impl NativePolicy {
    /// An observation as numbers (a numpy array or any sequence); its length and values are
    /// checked by the policy, whose errors name what is wrong.
    fn read(&self, obs: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        obs.extract().map_err(|_| {
            let shown = obs
                .repr()
                .map_or_else(|_| "?".to_owned(), |r| r.to_string());
            PyValueError::new_err(format!(
                "obs must be a sequence of {} numbers, got {shown}",
                self.policy.obs_dim()
            ))
        })
    }
}

/// The module `vts_env._native`.
#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeEnv>()?;
    m.add_class::<NativePolicy>()?;
    m.add_class::<sched::NativeScheduler>()?;
    m.add_class::<pendulum::NativePendulum>()?;
    m.add_function(wrap_pyfunction!(_restore, m)?)?;
    m.add_function(wrap_pyfunction!(sched::_restore_scheduler, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}

/// Builds an [`EnvConfig`] from keyword arguments, through serde as the TOML files are read (see
/// [`from_kwargs`]), then checks it with [`EnvConfig::validate`] for the ranges and the checks
/// between keys.
fn config_from_kwargs(kwargs: &Bound<'_, PyDict>) -> PyResult<EnvConfig> {
    let config: EnvConfig = from_kwargs(kwargs)?;
    config
        .validate()
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(config)
}

/// Deserialises a config struct from keyword arguments: they become a TOML table, as if read
/// from a file. A `None` argument is left out (an optional key's absence).
///
/// Each key is first deserialised alone, so that a wrong type or value is reported with the key
/// it belongs to (serde's message for a whole struct does not name the field); then the whole
/// table. `T` must give every field a default (`#[serde(default)]`), or the single-key pass
/// fails on the missing ones.
fn from_kwargs<T: serde::de::DeserializeOwned>(kwargs: &Bound<'_, PyDict>) -> PyResult<T> {
    let mut table = toml::Table::new();
    for (key, value) in kwargs.iter() {
        let key: String = key.extract()?;
        if value.is_none() {
            continue;
        }
        let value = py_to_toml(&value).map_err(|what| {
            PyValueError::new_err(format!(
                "{key}: {what} is not a number, bool, string, list or dict of them"
            ))
        })?;
        let single = toml::Table::from_iter([(key.clone(), value.clone())]);
        toml::Value::Table(single).try_into::<T>().map_err(|e| {
            // The message's first line; the next ones say where, which is `key`.
            let text = e.to_string();
            let message = text.lines().next().unwrap_or_default().trim();
            // serde names an unknown key itself, with the list of valid ones; to a Python
            // user the key is a keyword argument.
            if let Some(rest) = message.strip_prefix("unknown field") {
                PyValueError::new_err(format!("unknown keyword argument{rest}"))
            } else {
                PyValueError::new_err(format!("{key}: {message}"))
            }
        })?;
        table.insert(key, value);
    }
    toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| PyValueError::new_err(e.to_string()))
}

/// A Python scalar as a TOML value: bool, int, float or str; numpy scalars through `__index__`
/// and `__float__`; a dict with string keys as a table of them. On failure, the value's type name
/// for the message.
fn py_to_toml(value: &Bound<'_, PyAny>) -> Result<toml::Value, String> {
    if let Ok(dict) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in dict.iter() {
            let k: String = k.extract().map_err(|_| "a dict key".to_owned())?;
            table.insert(k, py_to_toml(&v)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = value.extract().map_err(|e: PyErr| e.to_string())?;
        return items
            .iter()
            .map(py_to_toml)
            .collect::<Result<_, _>>()
            .map(toml::Value::Array);
    }
    if value.is_instance_of::<PyBool>() {
        return value
            .extract::<bool>()
            .map(toml::Value::Boolean)
            .map_err(|e| e.to_string());
    }
    if value.is_instance_of::<PyString>() {
        return value
            .extract::<String>()
            .map(toml::Value::String)
            .map_err(|e| e.to_string());
    }
    if value.is_instance_of::<PyInt>() || !value.is_instance_of::<PyFloat>() {
        // numpy integers are no int subclass, but have `__index__`.
        if let Ok(i) = value.extract::<i64>() {
            return Ok(toml::Value::Integer(i));
        }
    }
    if let Ok(f) = value.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    Err(value.get_type().name().map_or_else(
        |_| "the value".to_owned(),
        |n| format!("a value of type {n}"),
    ))
}

/// A TOML value (a config value) as a Python object: a table as a dict.
fn toml_to_py<'py>(py: Python<'py>, value: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    match value {
        toml::Value::Table(table) => {
            let dict = PyDict::new(py);
            for (k, v) in table {
                dict.set_item(k, toml_to_py(py, v)?)?;
            }
            dict.into_bound_py_any(py)
        }
        toml::Value::Boolean(b) => b.into_bound_py_any(py),
        toml::Value::Integer(i) => i.into_bound_py_any(py),
        toml::Value::Float(f) => f.into_bound_py_any(py),
        toml::Value::String(s) => s.into_bound_py_any(py),
        toml::Value::Array(items) => {
            let list = items
                .iter()
                .map(|v| toml_to_py(py, v))
                .collect::<PyResult<Vec<_>>>()?;
            list.into_bound_py_any(py)
        }
        other => other.to_string().into_bound_py_any(py),
    }
}

/// Reads `(duration, fx, fy)`: a float64 numpy array directly, anything else as a sequence.
fn read_action(action: &Bound<'_, PyAny>) -> PyResult<[f64; 3]> {
    // Element copies need no borrow of the array (`readonly` registers one, which costs more
    // than the step).
    if let Ok(array) = action.cast::<PyArray1<f64>>()
        && array.len() == 3
        && let (Some(duration), Some(fx), Some(fy)) =
            (array.get_owned(0), array.get_owned(1), array.get_owned(2))
    {
        return Ok([duration, fx, fy]);
    }
    extract_numbers(
        action,
        "action must be three numbers (duration in s, fx in N, fy in N)",
    )
}

/// `N` numbers from any Python sequence of them, else a `ValueError` saying `what` and showing
/// what came (pyo3's own errors name no argument).
fn extract_numbers<const N: usize>(value: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; N]> {
    value.extract::<[f64; N]>().map_err(|_| {
        let shown = value
            .repr()
            .map_or_else(|_| "?".to_owned(), |r| r.to_string());
        PyValueError::new_err(format!("{what}, got {shown}"))
    })
}

/// A task's point `(x, y)`: any sequence of two numbers, else a `ValueError` naming the point
/// (pyo3's own error for a sequence of the wrong length names no argument).
fn read_point(name: &str, point: &Bound<'_, PyAny>) -> PyResult<[f64; 2]> {
    extract_numbers(
        point,
        &format!("{name} must be a point (x, y): two numbers in metres"),
    )
}

fn step_error(e: StepError) -> PyErr {
    match e {
        StepError::EpisodeOver => PyRuntimeError::new_err(e.to_string()),
        StepError::NonFinite { .. } | StepError::WrongDimension { .. } => {
            PyValueError::new_err(e.to_string())
        }
    }
}

fn event_name(py: Python<'_>, event: Event) -> &Bound<'_, PyString> {
    match event {
        Event::None => intern!(py, "none"),
        Event::Goal => intern!(py, "goal"),
        Event::Obstacle => intern!(py, "obstacle"),
        Event::Wall => intern!(py, "wall"),
    }
}

/// A task as `{"agent": (x, y), "goal": (x, y), "obstacle": (x, y)}`.
fn task_dict<'py>(py: Python<'py>, task: &Task) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    dict.set_item(intern!(py, "agent"), (task.agent[0], task.agent[1]))?;
    dict.set_item(intern!(py, "goal"), (task.goal[0], task.goal[1]))?;
    dict.set_item(
        intern!(py, "obstacle"),
        (task.obstacle[0], task.obstacle[1]),
    )?;
    Ok(dict)
}
