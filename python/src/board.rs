//! `metaprim.Board`: the CrKR learner on a controller board, driven request by request over the
//! host's link (`metaprim_link`: the same transports, client, retries and snapshot
//! transfer as `metaprim ... --via`), and `metaprim.BoardServer`, a simulated board on a TCP
//! port (what `metaprim link serve` runs).
//!
//! `Board("loopback")` links the firmware's target-independent request handler in process;
//! `"tcp:HOST:PORT"` and `"serial:PATH@BAUD"` reach a real or simulated board. The board
//! computes in f32 and clamps every sampled or predicted meta-parameter to the limits loaded
//! with `load_limits`. As in `metaprim_learners::remote::RemoteCrkr`, the random stream is
//! the host's: the `seed` of `configure` seeds a generator kept here and passed with every
//! `sample`, so the board draws what an in-process f32 learner with that seed would.

use metaprim_core::crkr::Insertion as CoreInsertion;
use metaprim_core::protocol::endpoints;
use metaprim_core::protocol::{Capabilities, Insertion, WireError};
use metaprim_core::Rng;
use metaprim_firmware::Handler;
use metaprim_learners::crkr::{Acceptance, CrkrOptions, InitialExample, Prior};
use metaprim_learners::remote::{self as remote, BoardClient};
use metaprim_link::{self as link, Client, ClientError, Via};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};
use std::net::TcpListener;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use crate::arrays;
use crate::crkr::{insertion_name, settings};
use crate::errors;
use crate::locked::Locked;
use crate::tasks::json_to_py;

struct Conn {
    client: BoardClient,
    rng: Rng,
    /// (state_dim, meta_dim) once configured.
    dims: Option<(usize, usize)>,
    len: usize,
}

impl Conn {
    fn dims(&self, what: &str) -> PyResult<(usize, usize)> {
        self.dims
            .ok_or_else(|| errors::config(format!("{what}: configure() the board's learner first")))
    }
}

fn f32s(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| f64::from(x)).collect()
}

fn wire(v: &[f64]) -> PyResult<metaprim_core::protocol::Vector> {
    remote::vector(v).map_err(|e| errors::learn(e, "board"))
}

/// A board's CrKR learner behind a link.
///
/// Board(via, *, capacity=128, timeout_ms=200, seed=0)
///
/// `via` is "loopback" (the firmware's handler in process, a board of `capacity` samples and
/// the real board's dimensions), "tcp:HOST:PORT" or "serial:PATH@BAUD". Opens the link and
/// shakes hands (`capabilities`); then `configure` the learner, optionally `load_limits`, and
/// use `sample`, `insert`, `predict` as with `Crkr`. Link failures raise LinkError; bad input
/// raises the same exceptions as `Crkr` (the board refuses it).
#[pyclass(module = "metaprim", name = "Board", frozen)]
pub struct PyBoard {
    conn: Locked<Conn>,
    caps: Capabilities,
    via: String,
}

#[pymethods]
impl PyBoard {
    #[new]
    #[pyo3(signature = (via, *, capacity=128, timeout_ms=200, seed=0, token=None))]
    fn new(
        py: Python<'_>,
        via: &str,
        capacity: usize,
        timeout_ms: u64,
        seed: u64,
        token: Option<&str>,
    ) -> PyResult<Self> {
        // A networked board's session token (`metaprim link serve --token`); without one, the
        // client sends METAPRIM_TOKEN if it is set.
        let token = match token {
            Some(t) => link::client::parse_token(t).map_err(|e| errors::config(e.to_string()))?,
            None => None,
        };
        let v: Via = via
            .parse()
            .map_err(|e: String| errors::config(e.replace("--via ", "via ")))?;
        if !(1..=usize::from(u16::MAX)).contains(&capacity) {
            return Err(errors::config(format!(
                "capacity must be between 1 and 65535, got {capacity}"
            )));
        }
        if !(1..=60_000).contains(&timeout_ms) {
            return Err(errors::config(format!(
                "timeout_ms must be between 1 and 60000, got {timeout_ms}"
            )));
        }
        let (client, caps) = py
            .detach(|| {
                let t = link::open(&v, capacity, seed).map_err(errors_link_open)?;
                let mut c = Client::new(
                    t,
                    link::client_config(&v, Duration::from_millis(timeout_ms)),
                );
                if token.is_some() {
                    c.set_token(token);
                }
                let caps = c.hello().map_err(Failure::Client)?;
                Ok::<_, Failure>((c, caps))
            })
            .map_err(|f| f.into_py("handshake"))?;
        Ok(Self {
            conn: Locked::new(Conn {
                client,
                rng: Rng::new(seed),
                dims: None,
                len: 0,
            }),
            caps,
            via: via.to_string(),
        })
    }

    /// What the board offers: protocol version, scalar, capacity, dimensions, DMP support.
    #[getter]
    fn capabilities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(self.caps).map_err(|e| errors::other(e.to_string()))?;
        json_to_py(py, &v)
    }

    /// (Re)creates the board's learner (empty), with the arguments of `Crkr` (the eviction
    /// policy "none" is not a board's). `seed` seeds the host-side generator of `sample`.
    #[pyo3(signature = (capacity, state_dim, meta_dim, bandwidths, lam, eviction="local:8", prior=None, seed=0, *, variance="text", exploration_scale=None, max_age=None))]
    fn configure(
        &self,
        py: Python<'_>,
        capacity: usize,
        state_dim: usize,
        meta_dim: usize,
        bandwidths: &Bound<'_, PyAny>,
        lam: f64,
        eviction: &str,
        prior: Option<&Bound<'_, PyAny>>,
        seed: u64,
        variance: &str,
        exploration_scale: Option<&Bound<'_, PyAny>>,
        max_age: Option<u32>,
    ) -> PyResult<()> {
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
        if s.refuse_when_full {
            return Err(errors::config(
                "eviction \"none\" is not available on a board: choose local:K, cell:W, oldest or worst-cost",
            ));
        }
        for (what, asked, board) in [
            ("capacity", capacity, usize::from(self.caps.capacity)),
            ("state_dim", state_dim, usize::from(self.caps.max_state_dim)),
            ("meta_dim", meta_dim, usize::from(self.caps.max_meta_dim)),
        ] {
            if asked > board {
                return Err(errors::config(format!(
                    "{what} {asked} exceeds the board's {board}"
                )));
            }
        }
        // The wire configuration as the CLI's board learner builds it: the prior mean is the
        // initial example's meta-parameters (`Prior::Initial`) or none (`Prior::Zero`).
        let opts = CrkrOptions {
            bandwidths: s.bandwidths.clone(),
            lambda: lam,
            capacity,
            eviction: s.config.eviction,
            variance: s.config.variance,
            prior: if s.prior.is_some() {
                Prior::Initial
            } else {
                Prior::Zero
            },
            acceptance: Acceptance::All,
            exploration_scale: s.exploration.clone(),
            max_age: max_age.map(u64::from),
            bandwidth_pilot: None,
            active: None,
        };
        let init = InitialExample {
            state: vec![0.0; state_dim],
            meta: s.prior.clone().unwrap_or_else(|| vec![0.0; meta_dim]),
            cost: 1.0,
        };
        let config =
            remote::learner_config(&opts, &init).map_err(|e| errors::learn(e, "configure"))?;
        self.conn
            .long(py, |c| {
                c.client.request(endpoints::Configure { config })?;
                c.rng = Rng::new(seed);
                c.dims = Some((state_dim, meta_dim));
                c.len = 0;
                Ok::<_, ClientError>(())
            })?
            .map_err(|e| errors::client(e, "configure"))
    }

    /// Loads the robot's limits (`lo`, `hi`: shape (meta_dim,)): every sampled or predicted
    /// meta-parameter is clamped to them on the board.
    fn load_limits(
        &self,
        py: Python<'_>,
        lo: &Bound<'_, PyAny>,
        hi: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let dg = self.conn.long(py, |c| c.dims("load_limits"))??.1;
        let (lo, hi) = (
            wire(&arrays::vector(lo, dg, "lo")?)?,
            wire(&arrays::vector(hi, dg, "hi")?)?,
        );
        self.conn
            .long(py, |c| c.client.request(endpoints::LoadLimits { lo, hi }))?
            .map_err(|e| errors::client(e, "load_limits"))
    }

    /// Draws meta-parameters for state `s` on the board (clamped to its limits).
    fn sample<'py>(
        &self,
        py: Python<'py>,
        s: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let ds = self.conn.long(py, |c| c.dims("sample"))??.0;
        let state = wire(&arrays::vector(s, ds, "s")?)?;
        let r = self.conn.long(py, |c| {
            let r = c.client.request(endpoints::Sample {
                state,
                rng: Some(c.rng.clone()),
            })?;
            if let Some(rng) = r.rng {
                c.rng = rng;
            }
            Ok::<_, ClientError>(f32s(&r.meta))
        })?;
        Ok(arrays::out1(
            py,
            r.map_err(|e| errors::client(e, "sample"))?,
        ))
    }

    /// The board's mean policy and variance at `s`: `(mean, variance)`.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        s: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let ds = self.conn.long(py, |c| c.dims("predict"))??.0;
        let state = wire(&arrays::vector(s, ds, "s")?)?;
        let r = self
            .conn
            .long(py, |c| c.client.request(endpoints::Predict { state }))?
            .map_err(|e| errors::client(e, "predict"))?;
        (arrays::out1(py, f32s(&r.mean)), f64::from(r.variance)).into_pyobject(py)
    }

    /// Reports an episode (s, meta, cost) to the board's learner: "appended", "replaced" or
    /// "rejected" (its eviction policy kept the old samples).
    fn insert(
        &self,
        py: Python<'_>,
        s: &Bound<'_, PyAny>,
        meta: &Bound<'_, PyAny>,
        cost: f64,
    ) -> PyResult<&'static str> {
        let (ds, dg) = self.conn.long(py, |c| c.dims("insert"))??;
        let state = wire(&arrays::vector(s, ds, "s")?)?;
        let meta = wire(&arrays::vector(meta, dg, "meta")?)?;
        let r = self.conn.long(py, |c| {
            match c.client.request(endpoints::Report {
                state,
                meta,
                cost: cost as f32,
            }) {
                Ok(r) => {
                    c.len = usize::from(r.len);
                    Ok(match r.insertion {
                        Insertion::Appended => CoreInsertion::Appended,
                        Insertion::Replaced { evicted } => CoreInsertion::Replaced {
                            evicted: usize::from(evicted),
                        },
                    })
                }
                Err(ClientError::Board(WireError::Refused)) => Ok(CoreInsertion::Rejected),
                Err(e) => Err(e),
            }
        })?;
        Ok(insertion_name(r.map_err(|e| errors::client(e, "insert"))?))
    }

    /// An observation not offered to the buffer (advances the forgetting window); returns the
    /// samples it forgot.
    fn tick(&self, py: Python<'_>) -> PyResult<u16> {
        let r = self.conn.long(py, |c| {
            let (forgotten, len) = c.client.request(endpoints::Tick)?;
            c.len = usize::from(len);
            Ok::<_, ClientError>(forgotten)
        })?;
        r.map_err(|e| errors::client(e, "tick"))
    }

    /// The board's learner as snapshot bytes (board format, with its CRC-32).
    fn snapshot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let b = self
            .conn
            .long(py, |c| c.client.snapshot())?
            .map_err(|e| errors::client(e, "snapshot"))?;
        Ok(PyBytes::new(py, &b))
    }

    /// Restores a snapshot taken with `snapshot()`; returns the samples restored. Foreign or
    /// damaged bytes raise SnapshotError or LinkError and leave the board without a learner.
    fn restore(&self, py: Python<'_>, data: Vec<u8>) -> PyResult<u16> {
        let r = self.conn.long(py, |c| {
            let n = c.client.restore(&data)?;
            c.len = usize::from(n);
            Ok::<_, ClientError>(n)
        })?;
        r.map_err(|e| match e {
            ClientError::Board(w) => {
                errors::snapshot(format!("restore: the board refused the snapshot: {w}"))
            }
            e => errors::client(e, "restore"),
        })
    }

    /// Forgets the learner, the limits and the counters (as after boot).
    fn reset(&self, py: Python<'_>) -> PyResult<()> {
        self.conn
            .long(py, |c| {
                c.client.request(endpoints::Reset)?;
                c.dims = None;
                c.len = 0;
                Ok::<_, ClientError>(())
            })?
            .map_err(|e| errors::client(e, "reset"))
    }

    /// The board's counters and the link's traffic.
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (s, l) = self
            .conn
            .long(py, |c| {
                c.client
                    .request(endpoints::Stats)
                    .map(|s| (s, c.client.stats()))
            })?
            .map_err(|e| errors::client(e, "stats"))?;
        let v = serde_json::to_value(s).map_err(|e| errors::other(e.to_string()))?;
        let d = PyDict::new(py);
        d.set_item("board", json_to_py(py, &v)?)?;
        let link = PyDict::new(py);
        link.set_item("requests", l.requests)?;
        link.set_item("resends", l.resends)?;
        link.set_item("bytes_tx", l.bytes_tx)?;
        link.set_item("bytes_rx", l.bytes_rx)?;
        d.set_item("link", link)?;
        Ok(d)
    }

    fn __len__(&self, py: Python<'_>) -> PyResult<usize> {
        self.conn.long(py, |c| c.len)
    }

    fn __repr__(&self) -> String {
        format!("Board({:?})", self.via)
    }
}

/// Why opening a board failed, before it becomes a Python exception (made with the GIL).
enum Failure {
    Open(String),
    Client(ClientError),
}

fn errors_link_open(e: String) -> Failure {
    Failure::Open(e)
}

impl Failure {
    fn into_py(self, what: &str) -> PyErr {
        match self {
            Failure::Open(m) => errors::link(m),
            Failure::Client(e) => errors::client(e, what),
        }
    }
}

/// A simulated board (the firmware's handler) on a local TCP port, for `Board("tcp:...")`.
///
/// BoardServer(listen="127.0.0.1:0", *, seed=0); `address` is "HOST:PORT"; `serve(connections=1)`
/// serves that many connections one after the other (blocking, without the GIL) and returns
/// the bytes received; `stop()` (from another thread) ends it.
#[pyclass(module = "metaprim", name = "BoardServer", frozen)]
pub struct PyBoardServer {
    listener: Locked<TcpListener>,
    address: String,
    seed: u64,
    stop: AtomicBool,
}

#[pymethods]
impl PyBoardServer {
    #[new]
    #[pyo3(signature = (listen="127.0.0.1:0", *, seed=0))]
    fn new(listen: &str, seed: u64) -> PyResult<Self> {
        let l = TcpListener::bind(listen)
            .map_err(|e| errors::link(format!("cannot listen on {listen}: {e}")))?;
        let address = l
            .local_addr()
            .map_err(|e| errors::link(e.to_string()))?
            .to_string();
        l.set_nonblocking(true)
            .map_err(|e| errors::link(e.to_string()))?;
        Ok(Self {
            listener: Locked::new(l),
            address,
            seed,
            stop: AtomicBool::new(false),
        })
    }

    /// "HOST:PORT" it listens on.
    #[getter]
    fn address(&self) -> String {
        self.address.clone()
    }

    /// Serves `connections` connections, one after the other; returns the bytes received.
    #[pyo3(signature = (connections=1))]
    fn serve(&self, py: Python<'_>, connections: usize) -> PyResult<u64> {
        let stop = &self.stop;
        let seed = self.seed;
        self.listener
            .long(py, |l| -> std::io::Result<u64> {
                let n = Handler::storage_len(
                    link::BOARD_CAPACITY,
                    link::BOARD_STATE_DIM,
                    link::BOARD_META_DIM,
                );
                let mut storage = vec![0.0f32; n];
                let mut handler = Handler::new(
                    &mut storage,
                    link::BOARD_CAPACITY,
                    link::BOARD_STATE_DIM,
                    link::BOARD_META_DIM,
                    seed,
                )
                .map_err(|e| std::io::Error::other(e.to_string()))?;
                let mut total = 0;
                for _ in 0..connections {
                    let stream = loop {
                        if stop.load(Ordering::Relaxed) {
                            return Ok(total);
                        }
                        match l.accept() {
                            Ok((s, _)) => break s,
                            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                                std::thread::sleep(Duration::from_millis(5));
                            }
                            Err(e) => return Err(e),
                        }
                    };
                    stream.set_nonblocking(false)?;
                    stream.set_nodelay(true)?;
                    stream.set_read_timeout(Some(Duration::from_millis(20)))?;
                    let rx = stream.try_clone()?;
                    total += link::serve(&mut handler, rx, stream, stop)?;
                }
                Ok(total)
            })?
            .map_err(|e| errors::link(format!("board server: {e}")))
    }

    /// Makes a running `serve` return (within ~20 ms).
    fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}
