//! `metaprim.Dmp`: the core's discrete dynamical movement primitive (paper eq. 1-4, Appendix A),
//! fitted by imitation from one demonstration and rolled out with new meta-parameters.
//!
//! The core's `Dmp<f64, DOF, NB>` has its sizes as const generics (nothing allocates). The
//! Python class uses one DoF count, [`MAX_DOF`] = 7 (a 7-DoF arm is the largest the paper
//! uses), and dispatches on the number of bases, [`MIN_BASES`]..=[`MAX_BASES`] (the core's
//! bound is NB ≥ 2; 25 is the darts' and table tennis' choice), each compiled once. A primitive
//! of fewer DoFs fills the others with a demonstration that stays at 0: the core fits a DoF
//! that does not move with θ = 0 and rolls it out at 0. The DoFs' transformation systems
//! (eq. 2) are independent given the phase, so the padding changes none of the DoFs asked
//! for; it costs six cheap transformation systems per step, while the phase and the basis
//! activations (eq. 1, 3), the costly part, are computed once. Fitting and rolling out run
//! without the GIL; a rollout polls for Ctrl-C.
//!
//! Names a movement_primitives user looks for: its `DMP.imitate(T, Y)` is `Dmp(t, q)` here
//! (velocities and accelerations by finite differences when not given),
//! `configure(start_y=, goal_y=, start_yd=, goal_yd=)` and `open_loop()` are the keyword
//! arguments of one `rollout(dt, start=, goal=, start_velocity=, goal_velocity=,
//! duration=)` call, `n_weights_per_dim` is `bases`, `execution_time` is `duration`. No alias
//! layer: the mapping is one line each.

use metaprim_core::dmp::{
    Amplitude, Dmp, DmpConfig, DmpError, FitError, Fitter, Formulation, Integrator, MetaParams,
};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::arrays;
use crate::errors;
use crate::locked::Interrupt;

/// Fewest bases per DoF (the core's bound).
pub const MIN_BASES: usize = 2;
/// Most bases per DoF this package compiles.
pub const MAX_BASES: usize = 64;
/// Largest DoF, the size every primitive is computed at.
pub const MAX_DOF: usize = 7;
/// Largest number of values a rollout returns per array (points x DoF).
pub const MAX_ROLLOUT_VALUES: usize = 50_000_000;

/// Meta-parameters of Appendix A at run time, [`MAX_DOF`] values each.
#[derive(Clone, Debug)]
struct Meta {
    start: Vec<f64>,
    start_velocity: Vec<f64>,
    goal: Vec<f64>,
    goal_velocity: Vec<f64>,
    amplitude: Option<Vec<f64>>,
    duration: f64,
}

/// A rollout, `points x dof` row-major (the DoFs asked for only).
struct Rollout {
    t: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

/// Why a rollout stopped.
enum RollError {
    Dmp(DmpError),
    Py(PyErr),
}

trait DynDmp: Send + Sync {
    fn weights(&self) -> Vec<f64>;
    fn demo(&self) -> Meta;
    fn rollout(
        &self,
        m: &Meta,
        dt: f64,
        integ: Integrator,
        steps_dof: (usize, usize),
    ) -> Result<Rollout, RollError>;
}

struct Fitted<const NB: usize> {
    dmp: Dmp<f64, MAX_DOF, NB>,
    meta: MetaParams<f64, MAX_DOF>,
}

fn arr(v: &[f64]) -> [f64; MAX_DOF] {
    let mut a = [0.0; MAX_DOF];
    a.copy_from_slice(&v[..MAX_DOF]);
    a
}

impl<const NB: usize> DynDmp for Fitted<NB> {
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
        (steps, dof): (usize, usize),
    ) -> Result<Rollout, RollError> {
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
        let mut st = self.dmp.begin(&meta).map_err(RollError::Dmp)?;
        let n = steps + 1;
        let mut r = Rollout {
            t: Vec::with_capacity(n),
            q: Vec::with_capacity(n * dof),
            qd: Vec::with_capacity(n * dof),
            qdd: Vec::with_capacity(n * dof),
        };
        let mut signals = Interrupt::new();
        for k in 0..n {
            if k > 0 {
                self.dmp.step(&mut st, dt, integ).map_err(RollError::Dmp)?;
            }
            if k % 4096 == 0 {
                signals.poll().map_err(RollError::Py)?;
            }
            r.t.push(st.elapsed_s());
            r.q.extend_from_slice(&st.position()[..dof]);
            r.qd.extend_from_slice(&st.velocity()[..dof]);
            r.qdd.extend_from_slice(&st.acceleration()[..dof]);
        }
        Ok(r)
    }
}

/// The demonstration, `MAX_DOF` values per sample (row-major).
struct Demo<'a> {
    t: &'a [f64],
    q: &'a [f64],
    qd: &'a [f64],
    qdd: &'a [f64],
}

fn fit<const NB: usize>(
    d: &Demo<'_>,
    formulation: Formulation,
    amplitude: Option<[f64; MAX_DOF]>,
) -> Result<Box<dyn DynDmp>, FitError> {
    let t = d.t;
    if t.len() < 2 {
        return Err(FitError::TooFewSamples);
    }
    let duration = t[t.len() - 1] - t[0];
    let mut f = Fitter::<f64, MAX_DOF, NB>::new(DmpConfig::new(formulation), duration)?;
    for i in 0..t.len() {
        let r = i * MAX_DOF..(i + 1) * MAX_DOF;
        f.feed(
            t[i],
            &arr(&d.q[r.clone()]),
            &arr(&d.qd[r.clone()]),
            &arr(&d.qdd[r]),
        )?;
    }
    let (dmp, meta) = f.finish_with(match amplitude {
        None => Amplitude::GoalMinusStart,
        Some(a) => Amplitude::Explicit(a),
    })?;
    Ok(Box::new(Fitted { dmp, meta }))
}

macro_rules! by_bases {
    ($nb:expr, $args:tt, [$($n:literal)*]) => {
        match $nb {
            $($n => fit::<$n> $args,)*
            _ => Err(FitError::InvalidConfig),
        }
    };
}

/// Central differences of `v` (`rows x cols`, row-major) over the times `t`, one-sided at the
/// ends: `(v[i+1] − v[i−1]) / (t[i+1] − t[i−1])`, numpy's `gradient(v, t, axis=0,
/// edge_order=1)` for evenly spaced times. Needs at least two strictly increasing times.
fn gradient(t: &[f64], v: &[f64], cols: usize) -> Vec<f64> {
    let n = t.len();
    let mut out = vec![0.0; v.len()];
    for i in 0..n {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        let dt = t[b] - t[a];
        for c in 0..cols {
            out[i * cols + c] = (v[b * cols + c] - v[a * cols + c]) / dt;
        }
    }
    out
}

/// `v` (`rows x cols`) widened to `MAX_DOF` columns with zeros.
fn pad(v: &[f64], cols: usize) -> Vec<f64> {
    v.chunks(cols)
        .flat_map(|row| {
            let mut r = [0.0; MAX_DOF];
            r[..cols].copy_from_slice(row);
            r
        })
        .collect()
}

/// The first `cols` of every row of `v` (`rows x MAX_DOF`).
fn narrow(v: &[f64], cols: usize) -> Vec<f64> {
    v.chunks(MAX_DOF)
        .flat_map(|row| row[..cols].iter().copied())
        .collect()
}

/// A discrete dynamical movement primitive fitted to one demonstration (paper sec. 2.1,
/// eq. 1-4; imitation by locally weighted regression).
///
/// Dmp(t, q, qd=None, qdd=None, *, bases=25, goal_velocity=False, amplitude=None)
///
/// `t` has shape (N,), strictly increasing and evenly spaced; `q`, `qd`, `qdd` (positions,
/// velocities per second, accelerations per second²) shape (N, dof) or (N,) for one DoF, dof
/// 1..=7. Without `qd` (`qdd`), the velocities (accelerations) are central finite differences
/// of `q` (`qd`) over `t`, one-sided at the ends (numpy's `gradient(q, t, axis=0)`).
/// `bases` (keyword only) is 2..=64 per DoF. `amplitude` (shape (dof,)) fixes eq. 2's `a`
/// instead of `g − x0`: needed when a DoF's demonstration ends where it starts; rollouts then
/// keep it unless given another. `goal_velocity=True` fits the goal-velocity variant (moving
/// goal, Mülling et al. 2013), whose demonstration may end moving. The demonstration's
/// meta-parameters are `meta`; `rollout` runs the primitive with any of them changed. A Dmp
/// pickles and deep-copies (it keeps its demonstration and refits, to the same bits).
#[pyclass(module = "metaprim", name = "Dmp", frozen)]
pub struct PyDmp {
    inner: Box<dyn DynDmp>,
    dof: usize,
    bases: usize,
    moving: bool,
    /// The demonstration as fitted (t; q, qd, qdd of `dof` columns) and the explicit
    /// amplitude, for pickling.
    t: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    amplitude: Option<Vec<f64>>,
}

impl PyDmp {
    fn build(
        py: Python<'_>,
        t: Vec<f64>,
        (dof, q, qd, qdd): (usize, Vec<f64>, Vec<f64>, Vec<f64>),
        bases: usize,
        goal_velocity: bool,
        amplitude: Option<Vec<f64>>,
    ) -> PyResult<Self> {
        let form = if goal_velocity {
            Formulation::MovingGoal
        } else {
            Formulation::FixedGoal
        };
        let (pq, pqd, pqdd) = (pad(&q, dof), pad(&qd, dof), pad(&qdd, dof));
        let amp = amplitude.as_ref().map(|a| {
            let mut v = [1.0; MAX_DOF];
            v[..dof].copy_from_slice(a);
            v
        });
        let demo = Demo {
            t: &t,
            q: &pq,
            qd: &pqd,
            qdd: &pqdd,
        };
        let r = py.detach(|| {
            by_bases!(bases, (&demo, form, amp), [
                2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30
                31 32 33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56
                57 58 59 60 61 62 63 64
            ])
        });
        let inner = r.map_err(|e| match e {
            FitError::DegenerateAmplitude { dof: d } => errors::FitError::new_err(format!(
                "the demonstration of DoF {d} ends where it starts (amplitude g - x0 = 0): give amplitude= (one value per DoF, e.g. its range of motion)"
            )),
            e => errors::fit(e),
        })?;
        Ok(Self {
            inner,
            dof,
            bases,
            moving: goal_velocity,
            t,
            q,
            qd,
            qdd,
            amplitude,
        })
    }

    fn array2<'py>(&self, py: Python<'py>, v: &[f64]) -> PyResult<Bound<'py, PyAny>> {
        Ok(arrays::out2(py, self.t.len(), self.dof, v.to_vec())?.into_any())
    }
}

#[pymethods]
impl PyDmp {
    #[new]
    #[pyo3(signature = (t, q, qd=None, qdd=None, *, bases=25, goal_velocity=false, amplitude=None))]
    fn new(
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        qd: Option<&Bound<'_, PyAny>>,
        qdd: Option<&Bound<'_, PyAny>>,
        bases: i128,
        goal_velocity: bool,
        amplitude: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let bases = arrays::size(bases, MIN_BASES, MAX_BASES, "bases")?;
        let t = arrays::any_vector(t, "t")?;
        let n = t.len();
        let (dof, q) = arrays::rows(q, n, "q")?;
        if !(1..=MAX_DOF).contains(&dof) {
            return Err(errors::config(format!(
                "dof must be 1..={MAX_DOF}, got {dof}"
            )));
        }
        let derive = qd.is_none() || qdd.is_none();
        if derive {
            if n < 2 {
                return Err(errors::fit(FitError::TooFewSamples));
            }
            if !t.windows(2).all(|w| w[1] > w[0]) {
                return Err(errors::fit(FitError::TimeNotIncreasing));
            }
        }
        let (dv, qd) = match qd {
            Some(o) => arrays::rows(o, n, "qd")?,
            None => (dof, gradient(&t, &q, dof)),
        };
        let (da, qdd) = match qdd {
            Some(o) => arrays::rows(o, n, "qdd")?,
            None if dv == dof => (dof, gradient(&t, &qd, dof)),
            None => (dv, Vec::new()),
        };
        if dv != dof || da != dof {
            return Err(errors::shape(format!(
                "qd and qdd must have the DoF of q ({dof}), got {dv} and {da}"
            )));
        }
        let amplitude = match amplitude {
            None => None,
            Some(a) if a.is_none() => None,
            Some(a) => {
                let a = arrays::vector(a, dof, "amplitude")?;
                if !a.iter().all(|x| x.is_finite() && *x != 0.0) {
                    return Err(errors::config(format!(
                        "amplitude must be finite and non-zero, got {a:?}"
                    )));
                }
                Some(a)
            }
        };
        Self::build(py, t, (dof, q, qd, qdd), bases, goal_velocity, amplitude)
    }

    /// A Dmp from the arguments it was fitted with (what pickling stores).
    #[staticmethod]
    #[pyo3(signature = (t, q, qd, qdd, bases, goal_velocity, amplitude))]
    fn _from_demonstration(
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        qdd: &Bound<'_, PyAny>,
        bases: i128,
        goal_velocity: bool,
        amplitude: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        Self::new(
            py,
            t,
            q,
            Some(qd),
            Some(qdd),
            bases,
            goal_velocity,
            amplitude,
        )
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let me = slf.get();
        let f = slf.get_type().getattr("_from_demonstration")?;
        let args = (
            arrays::out1(py, me.t.clone()),
            me.array2(py, &me.q)?,
            me.array2(py, &me.qd)?,
            me.array2(py, &me.qdd)?,
            me.bases,
            me.moving,
            me.amplitude.clone().map(|a| arrays::out1(py, a)),
        );
        (f, args).into_pyobject(py)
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
        arrays::out2(
            py,
            self.bases,
            self.dof,
            narrow(&self.inner.weights(), self.dof),
        )
    }
    /// The demonstration's meta-parameters: a dict of `start`, `start_velocity`, `goal`,
    /// `goal_velocity` (arrays of shape (dof,)), `amplitude` (None: g − x0) and `duration` (s).
    #[getter]
    fn meta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = self.inner.demo();
        let d = self.dof;
        let cut = |v: Vec<f64>| arrays::out1(py, v[..d].to_vec());
        let out = PyDict::new(py);
        out.set_item("start", cut(m.start))?;
        out.set_item("start_velocity", cut(m.start_velocity))?;
        out.set_item("goal", cut(m.goal))?;
        out.set_item("goal_velocity", cut(m.goal_velocity))?;
        out.set_item("amplitude", m.amplitude.map(cut))?;
        out.set_item("duration", m.duration)?;
        Ok(out)
    }

    /// Runs the primitive from rest state `start` for `steps` steps of `dt` seconds (default:
    /// duration / dt, rounded; at least one) with the given integrator ("rk4" or "euler").
    /// Meta-parameters not given are the demonstration's. Returns `(t, q, qd, qdd)`: shapes
    /// (steps + 1,) and (steps + 1, dof), the start included. A `dt` longer than the duration
    /// (less than one step) and `steps=0` are refused (ConfigError). Ctrl-C stops a long
    /// rollout (KeyboardInterrupt).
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
        steps: Option<i128>,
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
                v[..d].copy_from_slice(&arrays::vector(o, d, w)?);
            }
            Ok(())
        };
        set(start, &mut m.start, "start")?;
        set(start_velocity, &mut m.start_velocity, "start_velocity")?;
        set(goal, &mut m.goal, "goal")?;
        set(goal_velocity, &mut m.goal_velocity, "goal_velocity")?;
        if let Some(a) = amplitude {
            let mut v = m.amplitude.take().unwrap_or_else(|| vec![1.0; MAX_DOF]);
            v[..d].copy_from_slice(&arrays::vector(a, d, "amplitude")?);
            m.amplitude = Some(v);
        }
        if let Some(t) = duration {
            m.duration = t;
        }
        let most = MAX_ROLLOUT_VALUES / d - 1;
        let steps = match steps {
            Some(s) => arrays::size(s, 1, most, "steps")?,
            None => {
                let s = (m.duration / dt).round();
                if !(s.is_finite() && s >= 0.0) {
                    return Err(errors::config(format!(
                        "duration / dt = {s} steps: give a positive duration and dt"
                    )));
                }
                if s < 1.0 {
                    return Err(errors::config(format!(
                        "dt = {dt} s is longer than the movement ({} s): less than one step; give a smaller dt or steps=",
                        m.duration
                    )));
                }
                if s > most as f64 {
                    return Err(errors::config(format!(
                        "duration / dt = {s} steps: at most {most} at {d} DoF ({MAX_ROLLOUT_VALUES} values per array)"
                    )));
                }
                s as usize
            }
        };
        let r = py
            .detach(|| self.inner.rollout(&m, dt, integ, (steps, d)))
            .map_err(|e| match e {
                RollError::Dmp(e) => errors::dmp(e),
                RollError::Py(e) => e,
            })?;
        let n = r.t.len();
        let t: Bound<'py, PyArray1<f64>> = arrays::out1(py, r.t);
        (
            t,
            arrays::out2(py, n, d, r.q)?,
            arrays::out2(py, n, d, r.qd)?,
            arrays::out2(py, n, d, r.qdd)?,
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
