//! `vts_env._native.PendulumEnv`: the Rust `vts_pendulum::PendulumEnv` itself (Gymnasium's
//! `Pendulum-v1` ported, with variable time steps), so that its port can be checked against
//! Gymnasium's own environment from Python (tests/test_pendulum.py).

use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use vts_core::{Action, VtsEnv};
use vts_pendulum::{PendulumConfig, PendulumEnv};

use crate::{from_kwargs, step_error, toml_to_py};

/// Gymnasium's `Pendulum-v1` with variable time steps, the Rust `vts_pendulum::PendulumEnv`.
///
/// `PendulumEnv(**config)` takes the keys of `PendulumConfig` as keyword arguments (`g`, `m`,
/// `l`, `dt`, `max_speed`, `max_torque`, `max_episode_steps`, `t_min`, `t_max`, and `reward`:
/// `"gymnasium"`, the default, or `"shifted"`); a key left out keeps its default, Gymnasium's
/// value. Observations are float32 arrays `[cos(theta), sin(theta), thetadot]`, as Gymnasium's.
#[pyclass(module = "vts_env._native", name = "PendulumEnv")]
pub struct NativePendulum {
    env: PendulumEnv,
    /// The action passed to `step`, kept so that a step allocates no control vector.
    action: Action,
}

#[pymethods]
impl NativePendulum {
    #[new]
    #[pyo3(signature = (**config))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let config: PendulumConfig = match config {
            Some(kwargs) => from_kwargs(kwargs)?,
            None => PendulumConfig::default(),
        };
        let env = PendulumEnv::new(config).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self {
            env,
            action: Action::new(0.0, vec![0.0]),
        })
    }

    /// Draws the state from `seed` (the same state as `reset(seed)` in Rust; not numpy's draw)
    /// and starts an episode in it. Returns the first observation and `(theta, thetadot)`.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyTuple>> {
        let (_, s) = self.env.reset(seed);
        (self.observation(py), (s.theta, s.thetadot)).into_pyobject(py)
    }

    /// Starts an episode in the state `theta` (radians, finite) and `thetadot` (rad/s, at most
    /// `max_speed` in magnitude), as setting Gymnasium's `env.unwrapped.state` after a reset
    /// does. Returns the first observation; a bad state raises `ValueError` naming it.
    fn reset_to<'py>(
        &mut self,
        py: Python<'py>,
        theta: f64,
        thetadot: f64,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        self.env
            .reset_to(theta, thetadot)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(self.observation(py))
    }

    /// Holds `torque` (N m, rounded to float32 and clipped as Gymnasium does) for `duration`
    /// seconds, clamped to `[t_min, t_max]`: `round(duration / dt)` base steps, fewer at the time
    /// limit. NaN or infinite values raise `ValueError` and leave the state unchanged. Returns
    /// `(obs, reward, terminated, truncated, info)`: the reward is the configured task reward
    /// summed over the base steps; info holds `gymnasium_reward` (Gymnasium's reward summed
    /// over them), `base_steps`, `duration` (the duration held, base steps times dt before any
    /// cut by the time limit), `elapsed` (the time that passed) and `gymnasium_return` (the
    /// episode's so far).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        torque: f64,
        duration: f64,
    ) -> PyResult<Bound<'py, PyTuple>> {
        self.action.duration = duration;
        self.action.control[0] = torque;
        let held = self.env.hold(&self.action).map_err(step_error)?;
        let info = PyDict::new(py);
        info.set_item(intern!(py, "gymnasium_reward"), held.gymnasium_reward)?;
        info.set_item(intern!(py, "base_steps"), held.base_steps)?;
        info.set_item(intern!(py, "duration"), held.step.parts.duration)?;
        info.set_item(intern!(py, "elapsed"), held.step.parts.elapsed)?;
        info.set_item(intern!(py, "gymnasium_return"), self.env.gymnasium_return())?;
        (
            self.observation(py),
            held.step.parts.task_reward,
            held.step.terminated,
            held.step.truncated,
            info,
        )
            .into_pyobject(py)
    }

    /// The state `(theta, thetadot)`, in radians and rad/s, float64 as Gymnasium holds it.
    #[getter]
    fn state(&self) -> (f64, f64) {
        let s = self.env.state();
        (s.theta, s.thetadot)
    }

    /// The sum of Gymnasium's rewards over this episode's base steps so far.
    #[getter]
    fn gymnasium_return(&self) -> f64 {
        self.env.gymnasium_return()
    }

    /// The base steps run in this episode.
    #[getter]
    fn base_steps(&self) -> u32 {
        self.env.base_steps()
    }

    /// The actions taken in this episode (the paper's energy).
    #[getter]
    fn steps(&self) -> u32 {
        self.env.steps()
    }

    /// The time that has passed in this episode, in seconds.
    #[getter]
    fn elapsed(&self) -> f64 {
        self.env.elapsed()
    }

    /// Whether the episode is over (truncated): `step` raises until a reset.
    #[getter]
    fn done(&self) -> bool {
        self.env.is_done()
    }

    /// The largest cost of a base step, the shift of the `"shifted"` reward.
    #[getter]
    fn max_cost(&self) -> f64 {
        self.env.config().max_cost()
    }

    /// The configuration, every key of `PendulumConfig` with its value.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let value = toml::Value::try_from(self.env.config())
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let dict = PyDict::new(py);
        if let toml::Value::Table(table) = value {
            for (k, v) in &table {
                dict.set_item(k, toml_to_py(py, v)?)?;
            }
        }
        Ok(dict)
    }
}

impl NativePendulum {
    /// The observation as Gymnasium's float32 array.
    fn observation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, &self.env.state().observation())
    }
}
