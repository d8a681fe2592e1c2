//! `metaprim.Crkr`: the core's Cost-regularized Kernel Regression learner (paper sec. 2.3,
//! Algorithm 1) at f64, with its own seeded generator, behind numpy arrays.
//!
//! It is `metaprim_core::crkr::Crkr<f64, Vec<f64>>` itself: the bounded buffer, the
//! incrementally updated Cholesky factor, the eviction policies and the forgetting window are
//! the core's, so the numbers are those of the Rust tests and of the CLI's in-process learner
//! (`--scalar f64`). `insert` is the core's `observe` with a sample (every call is one
//! observation of the forgetting window's clock, as in the CLI), `tick` an observation without
//! one (a shot the caller's acceptance rule does not offer to the buffer).
//!
//! The defaults are the core's: the variance with "+ λ" (the paper's text; `variance="box"`
//! is Algorithm 1's box), no prior mean (the paper's zero-mean formula), `local:8` eviction,
//! unit exploration scale, no forgetting window. One extra policy, `eviction="none"`, refuses
//! a sample when the buffer is full (`BufferFullError`) instead of evicting.
//!
//! Calls that cost O(n²) (`sample`, `insert`, `predict`, `remove`, `restore`) run without the
//! GIL, so other Python threads proceed meanwhile; the learner itself is behind a mutex, so
//! two threads using one learner take turns.

use metaprim_core::crkr::{storage_len, Config, Crkr, Dims, Eviction, Insertion, VarianceMode};
use metaprim_core::protocol::frame::CRC32;
use metaprim_core::Rng;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyTuple};
use serde_json::{json, Value};
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::arrays::{self, States};
use crate::errors;
use crate::locked::{Interrupt, Locked};
use crate::tasks::json_to_py;

/// Largest capacity: the factor of 8192 samples is 33.6 M f64 words (268 MB).
pub const MAX_CAPACITY: usize = 8192;

/// Snapshot bytes start with this.
const MAGIC: &[u8; 8] = b"MPCRKR64";
/// Format number of the snapshots this code writes and reads.
const FORMAT: u16 = 1;

/// Parses an eviction policy: `none`, or the CLI's `oldest`, `worst-cost`, `local[:K]`,
/// `cell:WIDTH`. Returns the policy and whether a full buffer refuses (`none`).
pub fn parse_eviction(s: &str) -> PyResult<(Eviction<f64>, bool)> {
    if s == "none" {
        return Ok((Eviction::default(), true));
    }
    metaprim_host::cli::args::parse_eviction(s)
        .map(|e| (e, false))
        .map_err(|_| {
            errors::config(format!(
                "eviction {s:?}: expected none, oldest, worst-cost, local[:K] or cell:WIDTH"
            ))
        })
}

/// The policy's name as [`parse_eviction`] reads it.
pub fn eviction_name(e: Eviction<f64>, refuse: bool) -> String {
    if refuse {
        return "none".into();
    }
    match e {
        Eviction::Oldest => "oldest".into(),
        Eviction::WorstCost => "worst-cost".into(),
        Eviction::LocalWorst { k } => format!("local:{k}"),
        Eviction::Cell { width } => format!("cell:{width}"),
    }
}

/// Parses `text` or `box`.
pub fn parse_variance(s: &str) -> PyResult<VarianceMode> {
    match s {
        "text" => Ok(VarianceMode::Text),
        "box" => Ok(VarianceMode::Box),
        _ => Err(errors::config(format!(
            "variance {s:?}: expected \"text\" (k(s,s) + lambda - k'(K + lambda C)^-1 k) or \"box\" (without + lambda)"
        ))),
    }
}

/// The learner's hyper-parameters as given in Python, checked.
pub struct Settings {
    /// The core's configuration.
    pub config: Config<f64>,
    /// `eviction="none"`.
    pub refuse_when_full: bool,
    /// Bandwidths, state_dim of them.
    pub bandwidths: Vec<f64>,
    /// Exploration scale, meta_dim of them.
    pub exploration: Vec<f64>,
    /// Prior mean, meta_dim of them.
    pub prior: Option<Vec<f64>>,
}

/// Reads and checks the learner arguments shared by `Crkr` and `Board.configure`.
pub fn settings(
    capacity: usize,
    state_dim: usize,
    meta_dim: usize,
    bandwidths: &Bound<'_, PyAny>,
    lam: f64,
    eviction: &str,
    prior: Option<&Bound<'_, PyAny>>,
    variance: &str,
    exploration_scale: Option<&Bound<'_, PyAny>>,
    max_age: Option<u32>,
) -> PyResult<Settings> {
    use metaprim_core::crkr::{MAX_META_DIM, MAX_STATE_DIM};
    if !(1..=MAX_CAPACITY).contains(&capacity) {
        return Err(errors::config(format!(
            "capacity must be between 1 and {MAX_CAPACITY}, got {capacity}"
        )));
    }
    if !(1..=MAX_STATE_DIM).contains(&state_dim) || !(1..=MAX_META_DIM).contains(&meta_dim) {
        return Err(errors::config(format!(
            "state_dim and meta_dim must be between 1 and {MAX_STATE_DIM}, got {state_dim} and {meta_dim}"
        )));
    }
    let bw = match arrays::scalar(bandwidths)? {
        Some(h) => vec![h; state_dim],
        None => arrays::vector(bandwidths, state_dim, "bandwidths")?,
    };
    let mut config = Config::new(&bw, lam).map_err(|_| {
        errors::config(format!(
            "bandwidths and lam must be finite and > 0, got {bw:?} and {lam}"
        ))
    })?;
    config.variance = parse_variance(variance)?;
    let (ev, refuse) = parse_eviction(eviction)?;
    config.eviction = ev;
    let exploration = match exploration_scale {
        None => vec![1.0; meta_dim],
        Some(o) => match arrays::scalar(o)? {
            Some(v) => vec![v; meta_dim],
            None => arrays::vector(o, meta_dim, "exploration_scale")?,
        },
    };
    if !exploration.iter().all(|v| v.is_finite() && *v >= 0.0) {
        return Err(errors::config(format!(
            "exploration_scale must be finite and >= 0, got {exploration:?}"
        )));
    }
    config.exploration_scale[..meta_dim].copy_from_slice(&exploration);
    let prior = match prior {
        None => None,
        Some(p) if p.is_none() => None,
        Some(p) => {
            let v = arrays::vector(p, meta_dim, "prior")?;
            if !v.iter().all(|x| x.is_finite()) {
                return Err(errors::NotFiniteError::new_err(format!(
                    "prior must be finite, got {v:?}"
                )));
            }
            let mut m = [0.0; MAX_META_DIM];
            m[..meta_dim].copy_from_slice(&v);
            config.prior_mean = Some(m);
            Some(v)
        }
    };
    config.max_age = max_age;
    Ok(Settings {
        config,
        refuse_when_full: refuse,
        bandwidths: bw,
        exploration,
        prior,
    })
}

/// Checks the integer arguments shared by `Crkr` and `Board.configure`: `(capacity,
/// state_dim, meta_dim, max_age)`, each a `ConfigError` naming it when out of range.
pub fn dimensions(
    capacity: i128,
    state_dim: i128,
    meta_dim: i128,
    max_age: Option<i128>,
) -> PyResult<(usize, usize, usize, Option<u32>)> {
    use metaprim_core::crkr::{MAX_META_DIM, MAX_STATE_DIM};
    Ok((
        arrays::size(capacity, 1, MAX_CAPACITY, "capacity")?,
        arrays::size(state_dim, 1, MAX_STATE_DIM, "state_dim")?,
        arrays::size(meta_dim, 1, MAX_META_DIM, "meta_dim")?,
        match max_age {
            None => None,
            Some(a) => Some(arrays::count(a, 0, u64::from(u32::MAX), "max_age")? as u32),
        },
    ))
}

/// The name of an insertion.
pub fn insertion_name(i: Insertion) -> &'static str {
    match i {
        Insertion::Appended => "appended",
        Insertion::Replaced { .. } => "replaced",
        Insertion::Rejected => "rejected",
    }
}

struct State {
    crkr: Crkr<f64, Vec<f64>>,
    rng: Rng,
}

/// Cost-regularized Kernel Regression (Kober et al. 2012, sec. 2.3, Algorithm 1).
///
/// Crkr(capacity, state_dim, meta_dim, bandwidths, lam, eviction="local:8", prior=None, seed=0,
///      *, variance="text", exploration_scale=None, max_age=None)
///
/// The policy at state s is N(mean(s), var(s) diag(exploration_scale²)) with
/// mean(s) = prior + k(s)ᵀ(K + λC)⁻¹(Γ − prior) and var(s) = k(s,s) + λ − k(s)ᵀ(K + λC)⁻¹k(s)
/// (`variance="box"`: without + λ). The buffer holds at most `capacity` samples; when it is full
/// `eviction` decides (`local:K`, `cell:WIDTH`, `oldest`, `worst-cost`, or `none`: refuse).
/// `max_age=N` forgets samples stored more than N observations ago. `seed` seeds the generator
/// of `sample`.
#[pyclass(module = "metaprim", name = "Crkr", frozen)]
pub struct PyCrkr {
    st: Locked<State>,
    len: AtomicUsize,
    cap: usize,
    ds: usize,
    dg: usize,
    refuse_when_full: bool,
    bandwidths: Vec<f64>,
    exploration: Vec<f64>,
    prior: Option<Vec<f64>>,
    config: Config<f64>,
    /// The seed the learner was made with (`None`: restored from a snapshot that does not
    /// record it).
    seed: Option<u64>,
}

impl PyCrkr {
    fn from_parts(crkr: Crkr<f64, Vec<f64>>, rng: Rng, seed: Option<u64>, s: Settings) -> Self {
        let (cap, ds, dg, len) = (
            crkr.capacity(),
            crkr.state_dim(),
            crkr.meta_dim(),
            crkr.len(),
        );
        Self {
            st: Locked::new(State { crkr, rng }),
            len: AtomicUsize::new(len),
            cap,
            ds,
            dg,
            refuse_when_full: s.refuse_when_full,
            bandwidths: s.bandwidths,
            exploration: s.exploration,
            prior: s.prior,
            config: s.config,
            seed,
        }
    }

    fn header(&self, st: &State) -> Value {
        json!({
            "capacity": self.cap,
            "state_dim": self.ds,
            "meta_dim": self.dg,
            "len": st.crkr.len(),
            "bandwidths": self.bandwidths,
            "lam": self.config.lambda,
            "variance": match self.config.variance { VarianceMode::Text => "text", VarianceMode::Box => "box" },
            "eviction": eviction_name(self.config.eviction, self.refuse_when_full),
            "prior": self.prior,
            "exploration_scale": self.exploration,
            "max_age": self.config.max_age,
            "rng": st.rng,
            "seed": self.seed,
        })
    }

    /// What `other`'s configuration has that this one's has not, as `name snapshot X, this Y`
    /// items (empty: the same learner).
    fn differences(&self, other: &Self) -> Vec<String> {
        let (a, b) = (self.params_json(), other.params_json());
        let mut out = Vec::new();
        if let (Value::Object(a), Value::Object(b)) = (&a, &b) {
            for (k, va) in a {
                if k == "seed" {
                    continue; // the generator's position is part of the state restored
                }
                let vb = &b[k];
                if va != vb {
                    out.push(format!("{k} (snapshot {vb}, this learner {va})"));
                }
            }
        }
        out
    }

    /// The constructor's arguments that made this learner (what `get_params` returns).
    fn params_json(&self) -> Value {
        json!({
            "capacity": self.cap,
            "state_dim": self.ds,
            "meta_dim": self.dg,
            "bandwidths": self.bandwidths,
            "lam": self.config.lambda,
            "eviction": eviction_name(self.config.eviction, self.refuse_when_full),
            "prior": self.prior,
            "seed": self.seed,
            "variance": match self.config.variance { VarianceMode::Text => "text", VarianceMode::Box => "box" },
            "exploration_scale": self.exploration,
            "max_age": self.config.max_age,
        })
    }

    /// Rebuilds a learner from snapshot bytes (see `snapshot`).
    fn decode(py: Python<'_>, bytes: &[u8]) -> PyResult<Self> {
        let bad = |m: &str| errors::snapshot(format!("not a metaprim Crkr snapshot: {m}"));
        if bytes.len() < 18 || &bytes[..8] != MAGIC {
            return Err(bad("wrong magic bytes"));
        }
        let (body, crc) = bytes.split_at(bytes.len() - 4);
        if CRC32.checksum(body).to_le_bytes() != crc {
            return Err(bad("CRC-32 mismatch (corrupt or truncated)"));
        }
        let format = u16::from_le_bytes([body[8], body[9]]);
        if format != FORMAT {
            return Err(errors::snapshot(format!(
                "Crkr snapshot format {format}; this metaprim reads format {FORMAT}"
            )));
        }
        let hl = u32::from_le_bytes([body[10], body[11], body[12], body[13]]) as usize;
        let rest = &body[14..];
        if rest.len() < hl {
            return Err(bad("header longer than the snapshot"));
        }
        let h: Value =
            serde_json::from_slice(&rest[..hl]).map_err(|_| bad("header is not JSON"))?;
        let words = &rest[hl..];
        let us = |k: &str| {
            h[k].as_u64()
                .and_then(|v| usize::try_from(v).ok())
                .ok_or_else(|| bad(k))
        };
        let (cap, ds, dg, len) = (
            us("capacity")?,
            us("state_dim")?,
            us("meta_dim")?,
            us("len")?,
        );
        let floats = |k: &str| -> PyResult<Vec<f64>> {
            h[k].as_array()
                .ok_or_else(|| bad(k))?
                .iter()
                .map(|v| v.as_f64().ok_or_else(|| bad(k)))
                .collect()
        };
        let bw = floats("bandwidths")?;
        let ex = floats("exploration_scale")?;
        let prior = if h["prior"].is_null() {
            None
        } else {
            Some(floats("prior")?)
        };
        let lam = h["lam"].as_f64().ok_or_else(|| bad("lam"))?;
        let max_age = match &h["max_age"] {
            Value::Null => None,
            v => Some(
                v.as_u64()
                    .and_then(|a| u32::try_from(a).ok())
                    .ok_or_else(|| bad("max_age"))?,
            ),
        };
        let rng: Rng = serde_json::from_value(h["rng"].clone()).map_err(|_| bad("rng"))?;
        let s = (|| {
            let bwo = pyo3::types::PyList::new(py, &bw)?;
            let exo = pyo3::types::PyList::new(py, &ex)?;
            let po = match &prior {
                Some(p) => Some(pyo3::types::PyList::new(py, p)?.into_any()),
                None => None,
            };
            settings(
                cap,
                ds,
                dg,
                bwo.as_any(),
                lam,
                h["eviction"].as_str().unwrap_or("?"),
                po.as_ref(),
                h["variance"].as_str().unwrap_or("?"),
                Some(exo.as_any()),
                max_age,
            )
        })()
        .map_err(|e| errors::snapshot(format!("Crkr snapshot with a bad configuration: {e}")))?;
        let dims = Dims {
            capacity: cap,
            state_dim: ds,
            meta_dim: dg,
        };
        let n = storage_len(dims);
        if words.len() != n * 8 {
            return Err(bad("storage length does not match its dimensions"));
        }
        let storage: Vec<f64> = words
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .collect();
        let crkr = py
            .detach(|| Crkr::from_raw(storage, dims, len, s.config))
            .map_err(|(e, _)| errors::snapshot(format!("Crkr snapshot refused: {e}")))?;
        Ok(Self::from_parts(crkr, rng, h["seed"].as_u64(), s))
    }

    fn encode(&self, py: Python<'_>) -> PyResult<Vec<u8>> {
        self.st.long(py, |st| {
            let header = self.header(st).to_string().into_bytes();
            let words = st.crkr.raw_storage();
            let mut out = Vec::with_capacity(18 + header.len() + 8 * words.len());
            out.extend_from_slice(MAGIC);
            out.extend_from_slice(&FORMAT.to_le_bytes());
            out.extend_from_slice(&(header.len() as u32).to_le_bytes());
            out.extend_from_slice(&header);
            for w in words {
                out.extend_from_slice(&w.to_le_bytes());
            }
            let crc = CRC32.checksum(&out);
            out.extend_from_slice(&crc.to_le_bytes());
            out
        })
    }
}

#[pymethods]
impl PyCrkr {
    #[new]
    #[pyo3(signature = (capacity, state_dim, meta_dim, bandwidths, lam, eviction="local:8", prior=None, seed=0, *, variance="text", exploration_scale=None, max_age=None))]
    fn new(
        py: Python<'_>,
        capacity: i128,
        state_dim: i128,
        meta_dim: i128,
        bandwidths: &Bound<'_, PyAny>,
        lam: f64,
        eviction: &str,
        prior: Option<&Bound<'_, PyAny>>,
        seed: i128,
        variance: &str,
        exploration_scale: Option<&Bound<'_, PyAny>>,
        max_age: Option<i128>,
    ) -> PyResult<Self> {
        let (capacity, state_dim, meta_dim, max_age) =
            dimensions(capacity, state_dim, meta_dim, max_age)?;
        let seed = arrays::seed(seed, "seed")?;
        let s = settings(
            capacity,
            state_dim,
            meta_dim,
            bandwidths,
            lam,
            eviction,
            prior,
            variance,
            exploration_scale,
            max_age,
        )?;
        let dims = Dims {
            capacity,
            state_dim,
            meta_dim,
        };
        let n = storage_len(dims);
        let cfg = s.config;
        let crkr = py
            .detach(|| Crkr::new(vec![0.0; n], dims, cfg))
            .map_err(|(e, _)| errors::crkr(e, "Crkr"))?;
        Ok(Self::from_parts(crkr, Rng::new(seed), Some(seed), s))
    }

    /// Draws meta-parameters γ ~ N(mean(s), var(s) diag(exploration_scale²)) for state `s`
    /// (shape (state_dim,)); returns them, shape (meta_dim,). Consumes meta_dim Gaussian draws.
    fn sample<'py>(
        &self,
        py: Python<'py>,
        s: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let s = arrays::vector(s, self.ds, "s")?;
        let dg = self.dg;
        let out = self.st.long(py, |st| {
            let mut out = vec![0.0; dg];
            st.crkr.sample(&s, &mut st.rng, &mut out).map(|_| out)
        })?;
        Ok(arrays::out1(
            py,
            out.map_err(|e| errors::crkr(e, "sample"))?,
        ))
    }

    /// The mean policy and its variance at `s`: `(mean, variance)`, mean of shape (meta_dim,)
    /// and a float; for a batch of states of shape (k, state_dim), means of shape (k, meta_dim)
    /// and variances of shape (k,). Deterministic; consumes no randomness.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        s: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let (ds, dg) = (self.ds, self.dg);
        match arrays::states(s, ds, "s")? {
            States::Single(s) => {
                let r = self.st.long(py, |st| {
                    let mut m = vec![0.0; dg];
                    st.crkr.predict(&s, &mut m).map(|v| (m, v))
                })?;
                let (m, v) = r.map_err(|e| errors::crkr(e, "predict"))?;
                (arrays::out1(py, m), v).into_pyobject(py)
            }
            States::Batch(k, s) => {
                // Ctrl-C is polled between states (one state costs O(n²): 0.05 s at n = 8192).
                let r = self.st.long(py, |st| {
                    let mut signals = Interrupt::new();
                    let mut m = vec![0.0; k * dg];
                    let mut v = vec![0.0; k];
                    for i in 0..k {
                        signals.poll()?;
                        v[i] = st
                            .crkr
                            .predict(&s[i * ds..(i + 1) * ds], &mut m[i * dg..(i + 1) * dg])
                            .map_err(|e| errors::crkr(e, "predict"))?;
                    }
                    Ok::<_, PyErr>((m, v))
                })?;
                let (m, v) = r?;
                (arrays::out2(py, k, dg, m)?, arrays::out1(py, v)).into_pyobject(py)
            }
        }
    }

    /// Algorithm 1's update: offers the sample (s, meta, cost) to the buffer (one observation:
    /// the forgetting window ages the samples first). Returns "appended", "replaced" (the
    /// eviction policy dropped a sample) or "rejected" (the policy kept the old samples).
    /// Raises NonPositiveCostError for cost <= 0, NotFiniteError for NaN or infinity,
    /// ShapeError for wrong lengths, BufferFullError when full with eviction="none".
    fn insert(
        &self,
        py: Python<'_>,
        s: &Bound<'_, PyAny>,
        meta: &Bound<'_, PyAny>,
        cost: f64,
    ) -> PyResult<&'static str> {
        let s = arrays::vector(s, self.ds, "s")?;
        let g = arrays::vector(meta, self.dg, "meta")?;
        let refuse = self.refuse_when_full;
        let r = self.st.long(py, |st| {
            if refuse && st.crkr.is_full() {
                // Validate first so that bad input is reported as such, then refuse.
                st.crkr.push(&s, &g, cost)?;
            }
            let o = st.crkr.observe(Some((&s, &g, cost)));
            self.len.store(st.crkr.len(), Ordering::Relaxed);
            o
        })?;
        let o = r.map_err(|e| errors::crkr(e, "insert"))?;
        Ok(o.insertion.map_or("rejected", insertion_name))
    }

    /// An observation not offered to the buffer (a shot the caller's acceptance rule rejects):
    /// advances the forgetting window's clock; returns how many samples it forgot.
    fn tick(&self, py: Python<'_>) -> PyResult<usize> {
        let r = self.st.long(py, |st| {
            let o = st.crkr.observe(None);
            self.len.store(st.crkr.len(), Ordering::Relaxed);
            o
        })?;
        Ok(r.map_err(|e| errors::crkr(e, "tick"))?.forgotten)
    }

    /// Removes sample `i` (later samples shift down). Raises SampleIndexError past the end.
    fn remove(&self, py: Python<'_>, i: i128) -> PyResult<()> {
        let len = self.__len__();
        let i = usize::try_from(i).map_err(|_| {
            errors::SampleIndexError::new_err(format!(
                "remove: index {i} out of range 0..{len} (negative indices are not counted from the end)"
            ))
        })?;
        let r = self.st.long(py, |st| {
            let o = st.crkr.remove(i);
            self.len.store(st.crkr.len(), Ordering::Relaxed);
            o
        })?;
        r.map_err(|e| errors::crkr(e, "remove"))
    }

    /// The samples held, in insertion order: `(states, metas, costs)` of shapes
    /// (len, state_dim), (len, meta_dim) and (len,).
    fn samples<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let (s, g, c, n) = self.st.long(py, |st| {
            let n = st.crkr.len();
            let mut s = Vec::with_capacity(n * self.ds);
            let mut g = Vec::with_capacity(n * self.dg);
            let mut c = Vec::with_capacity(n);
            for i in 0..n {
                // i < len: every accessor is Some.
                s.extend_from_slice(st.crkr.state(i).unwrap_or_default());
                g.extend_from_slice(st.crkr.meta(i).unwrap_or_default());
                c.push(st.crkr.cost(i).unwrap_or(f64::NAN));
            }
            (s, g, c, n)
        })?;
        let s: Bound<'py, PyArray2<f64>> = arrays::out2(py, n, self.ds, s)?;
        (s, arrays::out2(py, n, self.dg, g)?, arrays::out1(py, c)).into_pyobject(py)
    }

    /// The whole learner (samples, factor, forgetting window, configuration and the
    /// generator's position) as bytes; `restore` or `Crkr.from_snapshot` bring it back with
    /// bit-identical predictions and the same random stream. The eviction and rejection
    /// counters are not kept.
    fn snapshot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let b = self.encode(py)?;
        Ok(PyBytes::new(py, &b))
    }

    /// A learner from `snapshot()` bytes. Raises SnapshotError for corrupt or foreign bytes.
    #[staticmethod]
    fn from_snapshot(py: Python<'_>, data: &[u8]) -> PyResult<Self> {
        Self::decode(py, data)
    }

    /// Replaces this learner's state by a snapshot of a learner with the same capacity and
    /// dimensions. Raises SnapshotError for corrupt or foreign bytes, ConfigError for a
    /// snapshot of other dimensions (the learner is then unchanged).
    fn restore(&self, py: Python<'_>, data: &[u8]) -> PyResult<()> {
        let other = Self::decode(py, data)?;
        let differ = self.differences(&other);
        if !differ.is_empty() {
            return Err(errors::config(format!(
                "restore: the snapshot's learner differs from this one in {} (use Crkr.from_snapshot for a learner of its own configuration)",
                differ.join(", ")
            )));
        }
        let mut moved = other.st.into_inner()?;
        self.st.long(py, |st| {
            std::mem::swap(st, &mut moved);
            self.len.store(st.crkr.len(), Ordering::Relaxed);
        })
    }

    /// The constructor's arguments of this learner as a dict (scikit-learn's `get_params`):
    /// `Crkr(**c.get_params())` makes a fresh, empty learner of the same configuration and
    /// seed. `deep` is accepted for scikit-learn's signature; there are no nested estimators.
    /// `seed` is None for a learner restored from a snapshot that does not record it.
    #[pyo3(signature = (deep=true))]
    fn get_params<'py>(&self, py: Python<'py>, deep: bool) -> PyResult<Bound<'py, PyAny>> {
        let _ = deep;
        json_to_py(py, &self.params_json())
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let f = slf.get_type().getattr("from_snapshot")?;
        let b = slf.get().snapshot(py)?;
        (f, (b,)).into_pyobject(py)
    }

    fn __len__(&self) -> usize {
        self.len.load(Ordering::Relaxed)
    }

    /// Maximum number of samples.
    #[getter]
    fn capacity(&self) -> usize {
        self.cap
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
    /// λ.
    #[getter]
    fn lam(&self) -> f64 {
        self.config.lambda
    }
    /// Kernel bandwidths, one per state dimension.
    #[getter]
    fn bandwidths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::out1(py, self.bandwidths.clone())
    }
    /// The prior mean, or None.
    #[getter]
    fn prior<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.prior.clone().map(|p| arrays::out1(py, p))
    }
    /// The eviction policy (as the constructor reads it).
    #[getter]
    fn eviction(&self) -> String {
        eviction_name(self.config.eviction, self.refuse_when_full)
    }
    /// "text" or "box".
    #[getter]
    fn variance(&self) -> &'static str {
        match self.config.variance {
            VarianceMode::Text => "text",
            VarianceMode::Box => "box",
        }
    }
    /// The forgetting window in observations, or None.
    #[getter]
    fn max_age(&self) -> Option<u32> {
        self.config.max_age
    }
    /// Observations so far (`insert` and `tick` calls).
    #[getter]
    fn clock(&self, py: Python<'_>) -> PyResult<u32> {
        self.st.long(py, |st| st.crkr.clock())
    }
    /// Samples the eviction policy dropped so far.
    #[getter]
    fn evictions(&self, py: Python<'_>) -> PyResult<u64> {
        self.st.long(py, |st| st.crkr.evictions())
    }
    /// New samples the eviction policy refused so far.
    #[getter]
    fn rejections(&self, py: Python<'_>) -> PyResult<u64> {
        self.st.long(py, |st| st.crkr.rejections())
    }

    fn __repr__(&self) -> String {
        format!(
            "Crkr(capacity={}, state_dim={}, meta_dim={}, lam={}, eviction={:?}, len={})",
            self.cap,
            self.ds,
            self.dg,
            self.config.lambda,
            self.eviction(),
            self.__len__()
        )
    }
}
