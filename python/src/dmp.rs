//! `metaprim.Dmp`: the core's discrete dynamical movement primitive (paper eq. 1-4, Appendix A),
//! fitted by imitation from one demonstration and rolled out with new meta-parameters.
//!
//! The core's `Dmp<f64, DOF, NB>` has its sizes as const generics (nothing allocates); the
//! Python class dispatches to DOF 1..=7 (a 7-DoF arm is the largest the paper uses) and NB in
//! {10, 20, 25, 50} bases per DoF (25 is the darts' and table tennis' choice), each compiled
//! once. Fitting and rolling out run without the GIL.

use metaprim_core::dmp::{
    Amplitude, Dmp, DmpConfig, DmpError, FitError, Fitter, Formulation, Integrator, MetaParams,
};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::arrays;
use crate::errors;

/// Supported bases per DoF.
pub const BASES: [usize; 4] = [10, 20, 25, 50];
/// Largest DoF.
pub const MAX_DOF: usize = 7;
/// Largest number of values a rollout returns per array (points x DoF).
pub const MAX_ROLLOUT_VALUES: usize = 50_000_000;

/// Meta-parameters of Appendix A at run time.
#[derive(Clone, Debug)]
struct Meta {
    start: Vec<f64>,
    start_velocity: Vec<f64>,
    goal: Vec<f64>,
    goal_velocity: Vec<f64>,
    amplitude: Option<Vec<f64>>,
    duration: f64,
}

/// A rollout, `points x dof` row-major.
struct Rollout {
    t: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

trait DynDmp: Send + Sync {
    fn weights(&self) -> Vec<f64>;
    fn demo(&self) -> Meta;
    fn rollout(
        &self,
        m: &Meta,
        dt: f64,
        integ: Integrator,
        steps: usize,
    ) -> Result<Rollout, DmpError>;
}

struct Fitted<const D: usize, const NB: usize> {
    dmp: Dmp<f64, D, NB>,
    meta: MetaParams<f64, D>,
}

fn arr<const D: usize>(v: &[f64]) -> [f64; D] {
    let mut a = [0.0; D];
    a.copy_from_slice(&v[..D]);
    a
}

impl<const D: usize, const NB: usize> DynDmp for Fitted<D, NB> {
    fn weights(&self) -> Vec<f64> {
        self.dmp.weights().iter().flatten().copied().collect()
    }
    fn demo(&self) -> Meta {
        let m = &self.meta;
        Meta {
            start: m.start.to_vec(),
            start_velocity: m.start_velocity.to_vec(),
            goal: m.goal.to_vec(),
            goal_velocity: m.goal_velocity.to_vec(),
            amplitude: match m.amplitude {
                Amplitude::GoalMinusStart => None,
                Amplitude::Explicit(a) => Some(a.to_vec()),
            },
            duration: m.duration_s,
        }
    }
    fn rollout(
        &self,
        m: &Meta,
        dt: f64,
        integ: Integrator,
        steps: usize,
    ) -> Result<Rollout, DmpError> {
        let meta = MetaParams {
            start: arr(&m.start),
            start_velocity: arr(&m.start_velocity),
            goal: arr(&m.goal),
            goal_velocity: arr(&m.goal_velocity),
            amplitude: match &m.amplitude {
                None => Amplitude::GoalMinusStart,
                Some(a) => Amplitude::Explicit(arr(a)),
            },
            duration_s: m.duration,
        };
        let mut st = self.dmp.begin(&meta)?;
        let n = steps + 1;
        let mut r = Rollout {
            t: Vec::with_capacity(n),
            q: Vec::with_capacity(n * D),
            qd: Vec::with_capacity(n * D),
            qdd: Vec::with_capacity(n * D),
        };
        for k in 0..n {
            if k > 0 {
                self.dmp.step(&mut st, dt, integ)?;
            }
            r.t.push(st.elapsed_s());
            r.q.extend_from_slice(st.position());
            r.qd.extend_from_slice(st.velocity());
            r.qdd.extend_from_slice(st.acceleration());
        }
        Ok(r)
    }
}

fn fit<const D: usize, const NB: usize>(
    t: &[f64],
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    formulation: Formulation,
) -> Result<Box<dyn DynDmp>, FitError> {
    if t.len() < 2 {
        return Err(FitError::TooFewSamples);
    }
    let duration = t[t.len() - 1] - t[0];
    let mut f = Fitter::<f64, D, NB>::new(DmpConfig::new(formulation), duration)?;
    for i in 0..t.len() {
        let r = i * D..(i + 1) * D;
        f.feed(
            t[i],
            &arr(&q[r.clone()]),
            &arr(&qd[r.clone()]),
            &arr(&qdd[r]),
        )?;
    }
    let (dmp, meta) = f.finish()?;
    Ok(Box::new(Fitted { dmp, meta }))
}

macro_rules! by_bases {
    ($d:literal, $nb:expr, $($a:expr),*) => {
        match $nb {
            10 => fit::<$d, 10>($($a),*),
            20 => fit::<$d, 20>($($a),*),
            25 => fit::<$d, 25>($($a),*),
            50 => fit::<$d, 50>($($a),*),
            _ => Err(FitError::InvalidConfig),
        }
    };
}

/// Reads a `(N, dof)` (or `(N,)` for one DoF) array as row-major values.
fn samples(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<(usize, Vec<f64>)> {
    use numpy::{AllowTypeChange, PyArrayLikeDyn, PyUntypedArrayMethods};
    let a: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj.extract()?;
    let shape = a.shape().to_vec();
    let dof = match shape.as_slice() {
        [m] if *m == n => 1,
        [m, d] if *m == n => *d,
        _ => {
            return Err(errors::shape(format!(
                "{what}: expected shape ({n}, dof) or ({n},) to match t, got {shape:?}"
            )))
        }
    };
    Ok((dof, a.as_array().iter().copied().collect()))
}

/// A discrete dynamical movement primitive fitted to one demonstration (paper sec. 2.1,
/// eq. 1-4; imitation by locally weighted regression).
///
/// Dmp(t, q, qd, qdd, *, bases=25, goal_velocity=False)
///
/// `t` has shape (N,), strictly increasing and evenly spaced; `q`, `qd`, `qdd` (positions,
/// velocities per second, accelerations per second²) shape (N, dof) or (N,) for one DoF, dof
/// 1..=7; `bases` one of 10, 20, 25, 50. `goal_velocity=True` fits the goal-velocity variant
/// (moving goal, Mülling et al. 2013), whose demonstration may end moving. The demonstration's
/// meta-parameters are `meta`; `rollout` runs the primitive with any of them changed.
#[pyclass(module = "metaprim", name = "Dmp", frozen)]
pub struct PyDmp {
    inner: Box<dyn DynDmp>,
    dof: usize,
    bases: usize,
    moving: bool,
}

#[pymethods]
impl PyDmp {
    #[new]
    #[pyo3(signature = (t, q, qd, qdd, *, bases=25, goal_velocity=false))]
    fn new(
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        qdd: &Bound<'_, PyAny>,
        bases: usize,
        goal_velocity: bool,
    ) -> PyResult<Self> {
        let t = arrays::any_vector(t, "t")?;
        let n = t.len();
        let (dof, q) = samples(q, n, "q")?;
        let (dv, qd) = samples(qd, n, "qd")?;
        let (da, qdd) = samples(qdd, n, "qdd")?;
        if dv != dof || da != dof {
            return Err(errors::shape(format!(
                "qd and qdd must have the DoF of q ({dof}), got {dv} and {da}"
            )));
        }
        if !(1..=MAX_DOF).contains(&dof) {
            return Err(errors::config(format!(
                "dof must be 1..={MAX_DOF}, got {dof}"
            )));
        }
        if !BASES.contains(&bases) {
            return Err(errors::config(format!(
                "bases must be one of {BASES:?}, got {bases}"
            )));
        }
        let form = if goal_velocity {
            Formulation::MovingGoal
        } else {
            Formulation::FixedGoal
        };
        let r = py.detach(|| match dof {
            1 => by_bases!(1, bases, &t, &q, &qd, &qdd, form),
            2 => by_bases!(2, bases, &t, &q, &qd, &qdd, form),
            3 => by_bases!(3, bases, &t, &q, &qd, &qdd, form),
            4 => by_bases!(4, bases, &t, &q, &qd, &qdd, form),
            5 => by_bases!(5, bases, &t, &q, &qd, &qdd, form),
            6 => by_bases!(6, bases, &t, &q, &qd, &qdd, form),
            _ => by_bases!(7, bases, &t, &q, &qd, &qdd, form),
        });
        Ok(Self {
            inner: r.map_err(errors::fit)?,
            dof,
            bases,
            moving: goal_velocity,
        })
    }

    /// Degrees of freedom.
    #[getter]
    fn dof(&self) -> usize {
        self.dof
    }
    /// Bases per DoF.
    #[getter]
    fn bases(&self) -> usize {
        self.bases
    }
    /// Whether this is the goal-velocity (moving goal) formulation.
    #[getter]
    fn goal_velocity(&self) -> bool {
        self.moving
    }
    /// The shape weights θ, shape (bases, dof).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        arrays::out2(py, self.bases, self.inner.weights())
    }
    /// The demonstration's meta-parameters: a dict of `start`, `start_velocity`, `goal`,
    /// `goal_velocity` (arrays of shape (dof,)), `amplitude` (None: g − x0) and `duration` (s).
    #[getter]
    fn meta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = self.inner.demo();
        let d = PyDict::new(py);
        d.set_item("start", arrays::out1(py, m.start))?;
        d.set_item("start_velocity", arrays::out1(py, m.start_velocity))?;
        d.set_item("goal", arrays::out1(py, m.goal))?;
        d.set_item("goal_velocity", arrays::out1(py, m.goal_velocity))?;
        d.set_item("amplitude", m.amplitude.map(|a| arrays::out1(py, a)))?;
        d.set_item("duration", m.duration)?;
        Ok(d)
    }

    /// Runs the primitive from rest state `start` for `steps` steps of `dt` seconds (default:
    /// duration / dt, rounded) with the given integrator ("rk4" or "euler"). Meta-parameters
    /// not given are the demonstration's. Returns `(t, q, qd, qdd)`: shapes (steps + 1,) and
    /// (steps + 1, dof), the start included.
    #[pyo3(signature = (dt, integrator="rk4", *, start=None, start_velocity=None, goal=None, goal_velocity=None, amplitude=None, duration=None, steps=None))]
    fn rollout<'py>(
        &self,
        py: Python<'py>,
        dt: f64,
        integrator: &str,
        start: Option<&Bound<'py, PyAny>>,
        start_velocity: Option<&Bound<'py, PyAny>>,
        goal: Option<&Bound<'py, PyAny>>,
        goal_velocity: Option<&Bound<'py, PyAny>>,
        amplitude: Option<&Bound<'py, PyAny>>,
        duration: Option<f64>,
        steps: Option<usize>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let integ = match integrator {
            "rk4" => Integrator::Rk4,
            "euler" => Integrator::Euler,
            _ => {
                return Err(errors::config(format!(
                    "integrator {integrator:?}: expected \"rk4\" or \"euler\""
                )))
            }
        };
        if !(dt.is_finite() && dt > 0.0) {
            return Err(errors::config(format!(
                "dt must be finite and > 0, got {dt}"
            )));
        }
        let mut m = self.inner.demo();
        let d = self.dof;
        let set = |o: Option<&Bound<'py, PyAny>>, v: &mut Vec<f64>, w: &str| -> PyResult<()> {
            if let Some(o) = o {
                *v = arrays::vector(o, d, w)?;
            }
            Ok(())
        };
        set(start, &mut m.start, "start")?;
        set(start_velocity, &mut m.start_velocity, "start_velocity")?;
        set(goal, &mut m.goal, "goal")?;
        set(goal_velocity, &mut m.goal_velocity, "goal_velocity")?;
        if let Some(a) = amplitude {
            m.amplitude = Some(arrays::vector(a, d, "amplitude")?);
        }
        if let Some(t) = duration {
            m.duration = t;
        }
        let steps = match steps {
            Some(s) => s,
            None => {
                let s = (m.duration / dt).round();
                if !(s.is_finite() && s >= 0.0 && s < MAX_ROLLOUT_VALUES as f64) {
                    return Err(errors::config(format!(
                        "duration / dt = {s} steps: give a positive duration and dt (at most {MAX_ROLLOUT_VALUES} values per array)"
                    )));
                }
                s as usize
            }
        };
        if steps.saturating_add(1).saturating_mul(d) > MAX_ROLLOUT_VALUES {
            return Err(errors::config(format!(
                "steps = {steps}: at most {MAX_ROLLOUT_VALUES} values per array ({} steps at {d} DoF)",
                MAX_ROLLOUT_VALUES / d - 1
            )));
        }
        let r = py
            .detach(|| self.inner.rollout(&m, dt, integ, steps))
            .map_err(errors::dmp)?;
        let n = r.t.len();
        let t: Bound<'py, PyArray1<f64>> = arrays::out1(py, r.t);
        (
            t,
            arrays::out2(py, n, r.q)?,
            arrays::out2(py, n, r.qd)?,
            arrays::out2(py, n, r.qdd)?,
        )
            .into_pyobject(py)
    }

    fn __repr__(&self) -> String {
        format!(
            "Dmp(dof={}, bases={}, goal_velocity={})",
            self.dof,
            self.bases,
            if self.moving { "True" } else { "False" }
        )
    }
}
