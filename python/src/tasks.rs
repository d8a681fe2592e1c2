//! The paper's tasks as environments (`metaprim.tasks`): the host's simulations behind its one
//! `Task` contract, stepped one episode at a time from Python.
//!
//! `reset(seed)` rebuilds the task as run 0 of a study with that seed builds it (its own noise
//! generators, e.g. the Kuka's release timing, seeded from `seed`) and seeds the state stream
//! with `Rng::new(seed)`; `sample_state()` draws the next state from that stream with the
//! task's own `draw_state` (uniform on the cannon's box, on the dart board's disc, a served
//! ball for table tennis, a target for the throwing game); `step(meta)` runs one episode at the
//! last sampled state (or the one given) and returns `(cost, info)`, with `info["accepted"]`
//! the task's acceptance rule (the cannon: landed in range). Meta-parameters are clamped to the
//! robot's limits where the task does so. Every call runs without the GIL.

use metaprim_core::Rng;
use metaprim_learners::{derive_seed, stream};
use metaprim_tasks::{self as sim, Sample, Task, TaskError};
use numpy::PyArray2;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use serde_json::{json, Value};

use crate::arrays;
use crate::errors;
use crate::locked::Locked;

/// A task stepped from Python, whatever its type.
trait Env: Send {
    fn name(&self) -> &'static str;
    fn state_dim(&self) -> usize;
    fn meta_dim(&self) -> usize;
    fn bounds(&self) -> Vec<(f64, f64)>;
    fn limits(&self) -> Vec<(f64, f64)>;
    fn demos(&self) -> Vec<Sample>;
    fn reset(&mut self, seed: u64) -> Result<(), String>;
    fn draw(&mut self) -> Vec<f64>;
    fn run(&mut self, state: &[f64], meta: &[f64]) -> Result<(f64, Value), TaskError>;
    fn optimum(&self, state: &[f64]) -> Option<(Vec<f64>, f64)>;
}

type Make<T> = Box<dyn Fn(u64) -> Result<T, String> + Send>;

struct TaskEnv<T: Task> {
    task: T,
    rng: Rng,
    make: Make<T>,
    info: fn(&T::Info) -> Value,
}

impl<T: Task> Env for TaskEnv<T> {
    fn name(&self) -> &'static str {
        self.task.name()
    }
    fn state_dim(&self) -> usize {
        self.task.state_dim()
    }
    fn meta_dim(&self) -> usize {
        self.task.meta_dim()
    }
    fn bounds(&self) -> Vec<(f64, f64)> {
        self.task.state_bounds().to_vec()
    }
    fn limits(&self) -> Vec<(f64, f64)> {
        self.task.meta_limits().to_vec()
    }
    fn demos(&self) -> Vec<Sample> {
        self.task.demonstrations().to_vec()
    }
    fn reset(&mut self, seed: u64) -> Result<(), String> {
        self.task = (self.make)(seed)?;
        self.rng = Rng::new(seed);
        Ok(())
    }
    fn draw(&mut self) -> Vec<f64> {
        let mut s = vec![0.0; self.task.state_dim()];
        self.task.draw_state(&mut self.rng, &mut s);
        s
    }
    fn run(&mut self, state: &[f64], meta: &[f64]) -> Result<(f64, Value), TaskError> {
        let o = self.task.run(state, meta)?;
        let mut info = (self.info)(&o.info);
        info["accepted"] = o.accepted.into();
        Ok((o.cost, info))
    }
    fn optimum(&self, state: &[f64]) -> Option<(Vec<f64>, f64)> {
        self.task.optimum(state).map(|o| (o.meta, o.cost))
    }
}

fn env<T: Task + 'static>(
    make: Make<T>,
    info: fn(&T::Info) -> Value,
    seed: u64,
) -> Result<Box<dyn Env>, String> {
    let task = make(seed)?;
    Ok(Box::new(TaskEnv {
        task,
        rng: Rng::new(seed),
        make,
        info,
    }))
}

fn cannon_info(i: &sim::cannon::Impact) -> Value {
    json!({ "bx_m": i.bx_m, "vx_mps": i.vx_mps, "vz_mps": i.vz_mps, "t_s": i.t_s })
}

fn darts_info(t: &sim::darts::DartThrow) -> Value {
    json!({
        "meta": t.meta,
        "impact": t.impact,
        "field": t.field.code(),
        "field_name": t.field.to_string(),
        "reached_wall": t.reached_wall,
        "steps": t.steps,
    })
}

fn tt_info(o: &sim::table_tennis::TtOutcome) -> Value {
    json!({
        "cost_m": o.cost_m,
        "hit": o.hit,
        "returned": o.returned,
        "t_hit_s": o.t_hit_s,
        "clamped": o.clamped,
        "landing": o.landing,
        "contact": o.contact.as_ref().map(|c| json!({
            "t_s": c.t_s, "ball": c.ball, "offset_m": c.offset_m, "velocity_out": c.velocity_out,
        })),
    })
}

fn game_info(o: &sim::throw_game::ThrowOutcome) -> Value {
    json!({ "hit": o.hit, "landing_x": o.landing_x })
}

fn build(kind: &str, robot: &str, seed: u64) -> Result<Box<dyn Env>, String> {
    use metaprim_study::darts::study_task;
    use sim::darts::{DartRobot, DartSetup};
    use sim::table_tennis::{TableTennis, TtConfig, TtTask};
    match kind {
        "cannon" => env::<sim::cannon::Cannon>(
            Box::new(|_: u64| Ok(sim::cannon::Cannon::new())),
            cannon_info,
            seed,
        ),
        "darts" => {
            let robot = match robot {
                "wam" => DartRobot::Wam,
                "cbi" => DartRobot::Cbi,
                "kuka" => DartRobot::Kuka,
                "kuka-speed" => DartRobot::KukaSpeed,
                r => {
                    return Err(format!(
                        "robot {r:?}: expected \"wam\", \"cbi\", \"kuka\" or \"kuka-speed\""
                    ))
                }
            };
            let setup = DartSetup::new(robot).map_err(|e| e.to_string())?;
            let make = move |s: u64| study_task(setup.clone(), s, 0, 10).map_err(|e| e.to_string());
            env::<sim::darts::DartTask>(Box::new(make), darts_info, seed)
        }
        "table-tennis" => {
            let tt = TableTennis::new(TtConfig::default()).map_err(|e| e.to_string())?;
            let every = metaprim_study::table_tennis::EVAL_EVERY;
            let make = move |s: u64| TtTask::new(tt.clone(), s, every).map_err(|e| e.to_string());
            env::<TtTask>(Box::new(make), tt_info, seed)
        }
        "throw-game" => {
            let make = |_: u64| {
                sim::throw_game::task::ThrowGameTask::new(sim::throw_game::ThrowGameSim::new())
                    .map_err(|e| e.to_string())
            };
            env::<sim::throw_game::task::ThrowGameTask>(Box::new(make), game_info, seed)
        }
        k => Err(format!(
            "task {k:?}: expected {}",
            metaprim_study::registry::names()
        )),
    }
}

/// A JSON value as a Python object (dicts, lists, floats, ints, bools, None, str).
pub fn json_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (_, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(json_to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

struct EnvState {
    env: Box<dyn Env>,
    current: Option<Vec<f64>>,
}

/// One of the paper's tasks as an environment (use the classes of `metaprim.tasks`).
#[pyclass(module = "metaprim._native", name = "_Task", frozen)]
pub struct PyTask {
    st: Locked<EnvState>,
    name: &'static str,
    ds: usize,
    dg: usize,
    bounds: Vec<(f64, f64)>,
    limits: Vec<(f64, f64)>,
    demos: Vec<Sample>,
}

fn pairs<'py>(py: Python<'py>, v: &[(f64, f64)]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    arrays::out2(
        py,
        v.len(),
        2,
        v.iter().flat_map(|&(a, b)| [a, b]).collect(),
    )
}

#[pymethods]
impl PyTask {
    #[new]
    #[pyo3(signature = (kind, robot="wam", seed=0))]
    fn new(py: Python<'_>, kind: &str, robot: &str, seed: i128) -> PyResult<Self> {
        let seed = arrays::seed(seed, "seed")?;
        let (kind, robot) = (kind.to_string(), robot.to_string());
        let env = py
            .detach(|| build(&kind, &robot, seed))
            .map_err(errors::config)?;
        Ok(Self {
            name: env.name(),
            ds: env.state_dim(),
            dg: env.meta_dim(),
            bounds: env.bounds(),
            limits: env.limits(),
            demos: env.demos(),
            st: Locked::new(EnvState { env, current: None }),
        })
    }

    /// Rebuilds the task as run 0 of a study with `seed` and seeds the state stream; with
    /// `seed=None` (gymnasium's convention) keeps the task and its state stream where they are
    /// and only forgets the last sampled state.
    #[pyo3(signature = (seed=None))]
    fn reset(&self, py: Python<'_>, seed: Option<i128>) -> PyResult<()> {
        let seed = seed.map(|s| arrays::seed(s, "seed")).transpose()?;
        self.st
            .long(py, |st| {
                st.current = None;
                match seed {
                    Some(s) => st.env.reset(s),
                    None => Ok(()),
                }
            })?
            .map_err(errors::config)
    }

    /// Draws the next state from the state stream; `step` runs at it.
    fn sample_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let s = self.st.long(py, |st| {
            let s = st.env.draw();
            st.current = Some(s.clone());
            s
        })?;
        Ok(arrays::out1(py, s))
    }

    /// Runs one episode with meta-parameters `meta` at the last sampled state (or `state`);
    /// returns `(cost, info)`. `meta` is first clamped to `meta_limits`, as the robot's
    /// controller clamps a command (and as the CLI's learners clamp what they sample):
    /// `info["meta_used"]` is what ran and `info["meta_clamped"]` whether it differs from
    /// `meta`.
    #[pyo3(signature = (meta, state=None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        meta: &Bound<'py, PyAny>,
        state: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let asked = arrays::vector(meta, self.dg, "meta")?;
        let g: Vec<f64> = asked
            .iter()
            .zip(&self.limits)
            .map(|(&x, &(lo, hi))| if x.is_nan() { x } else { x.clamp(lo, hi) })
            .collect();
        let clamped = g.iter().zip(&asked).any(|(a, b)| a != b);
        let s = match state {
            Some(s) => Some(arrays::vector(s, self.ds, "state")?),
            None => None,
        };
        let r = self.st.long(py, |st| {
            let s = s.or_else(|| st.current.clone())?;
            Some(st.env.run(&s, &g))
        })?;
        let (cost, mut info) = r
            .ok_or_else(|| {
                errors::config("step: no state: call sample_state() first or pass state=")
            })?
            .map_err(errors::task)?;
        info["meta_used"] = json!(g);
        info["meta_clamped"] = clamped.into();
        (cost, json_to_py(py, &info)?).into_pyobject(py)
    }

    /// The task's per-state optimum `(meta, cost)` if it knows one (the cannon), else None.
    fn optimum<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyTuple>>> {
        let s = arrays::vector(state, self.ds, "state")?;
        match self.st.long(py, |st| st.env.optimum(&s))? {
            Some((m, c)) => Ok(Some((arrays::out1(py, m), c).into_pyobject(py)?)),
            None => Ok(None),
        }
    }

    /// The last sampled state, or None.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, numpy::PyArray1<f64>>>> {
        Ok(self
            .st
            .long(py, |st| st.current.clone())?
            .map(|s| arrays::out1(py, s)))
    }
    /// The task's name.
    #[getter]
    fn name(&self) -> &'static str {
        self.name
    }
    /// State dimension.
    #[getter]
    fn state_dim(&self) -> usize {
        self.ds
    }
    /// Meta-parameter dimension.
    #[getter]
    fn meta_dim(&self) -> usize {
        self.dg
    }
    /// The learning states' range, shape (state_dim, 2): low, high.
    #[getter]
    fn state_bounds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        pairs(py, &self.bounds)
    }
    /// The meta-parameter limits (the robot's), shape (meta_dim, 2): low, high.
    #[getter]
    fn meta_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        pairs(py, &self.limits)
    }
    /// The demonstrations `[(state, meta, cost), ...]`; the first is the initial example.
    #[getter]
    fn demonstrations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for d in &self.demos {
            l.append((
                arrays::out1(py, d.state.clone()),
                arrays::out1(py, d.meta.clone()),
                d.cost,
            ))?;
        }
        Ok(l)
    }
}

/// `derive_seed(seed, tag, index)`: the seed of stream `tag` (1 states, 2 learner, 3 test set,
/// 4 cross-validation, 5 teacher, 6 link faults) of run `index` of a study with `seed`, as the
/// CLI derives it.
#[pyfunction]
#[pyo3(name = "derive_seed")]
pub fn py_derive_seed(seed: i128, tag: i128, index: i128) -> PyResult<u64> {
    Ok(derive_seed(
        arrays::seed(seed, "seed")?,
        arrays::seed(tag, "tag")?,
        arrays::seed(index, "index")?,
    ))
}

/// The stream tags of [`py_derive_seed`].
pub fn stream_tags() -> [(&'static str, u64); 6] {
    [
        ("STATES", stream::STATES),
        ("LEARNER", stream::LEARNER),
        ("TEST", stream::TEST),
        ("CV", stream::CV),
        ("TEACHER", stream::TEACHER),
        ("LINK", stream::LINK),
    ]
}
