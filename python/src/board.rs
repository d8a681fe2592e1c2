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
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use crate::arrays::{self, States};
use crate::crkr::{dimensions, insertion_name, settings};
use crate::errors;
use crate::locked::{self as locked, Interrupt, Locked};
use crate::tasks::json_to_py;

struct Conn {
    /// `None` after `close()`.
    client: Option<BoardClient>,
    rng: Rng,
    /// (state_dim, meta_dim) once configured.
    dims: Option<(usize, usize)>,
    len: usize,
}

impl Conn {
    /// The open link, or the error every request after `close()` gets.
    fn client(&mut self) -> Result<&mut BoardClient, ClientError> {
        self.client.as_mut().ok_or_else(|| {
            ClientError::Io(std::io::Error::new(
                std::io::ErrorKind::NotConnected,
                "the Board is closed (close() or the end of its with block): open a new one",
            ))
        })
    }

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
/// shakes hands (`capabilities`); then `configure` the learner and `load_limits` (required: the
/// board hands out no meta-parameters without the robot's limits), and use `sample`,
/// `insert`, `predict` as with `Crkr`. `close()` (or the end of a `with Board(...) as b:`
/// block) closes the link. Link failures raise LinkError; bad input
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
        capacity: i128,
        timeout_ms: i128,
        seed: i128,
        token: Option<&str>,
    ) -> PyResult<Self> {
        let capacity = arrays::size(capacity, 1, usize::from(u16::MAX), "capacity")?;
        let timeout_ms = arrays::count(timeout_ms, 1, 60_000, "timeout_ms")?;
        let seed = arrays::seed(seed, "seed")?;
        // A networked board's session token (`metaprim link serve --token`); without one, the
        // client sends METAPRIM_TOKEN if it is set.
        let token = match token {
            Some(t) => link::client::parse_token(t).map_err(|e| errors::config(e.to_string()))?,
            None => None,
        };
        let v: Via = via
            .parse()
            .map_err(|e: String| errors::config(e.replace("--via ", "via ")))?;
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
                client: Some(client),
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
    ) -> PyResult<()> {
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
                c.client()?.request(endpoints::Configure { config })?;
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
            .long(py, |c| {
                c.client()?.request(endpoints::LoadLimits { lo, hi })
            })?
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
            let rng = Some(c.rng.clone());
            let r = c.client()?.request(endpoints::Sample { state, rng })?;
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

    /// The board's mean policy and variance at `s` (clamped to its limits): `(mean,
    /// variance)`, mean of shape (meta_dim,) and a float; for a batch of states of shape
    /// (k, state_dim), one request per state, means of shape (k, meta_dim) and variances of
    /// shape (k,). Ctrl-C stops a batch between requests (KeyboardInterrupt).
    fn predict<'py>(
        &self,
        py: Python<'py>,
        s: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let (ds, dg) = self.conn.long(py, |c| c.dims("predict"))??;
        let (batch, values) = match arrays::states(s, ds, "s")? {
            States::Single(v) => (None, v),
            States::Batch(k, v) => (Some(k), v),
        };
        let states = values.chunks(ds).map(wire).collect::<PyResult<Vec<_>>>()?;
        let r = self.conn.long(py, |c| {
            let mut signals = Interrupt::new();
            let mut means = Vec::with_capacity(states.len() * dg);
            let mut vars = Vec::with_capacity(states.len());
            for state in states {
                signals.poll()?;
                let r = c
                    .client()
                    .and_then(|cl| cl.request(endpoints::Predict { state }))
                    .map_err(|e| errors::client(e, "predict"))?;
                means.extend(f32s(&r.mean));
                vars.push(f64::from(r.variance));
            }
            Ok::<_, PyErr>((means, vars))
        })?;
        let (means, vars) = r?;
        match batch {
            None => (arrays::out1(py, means), vars[0]).into_pyobject(py),
            Some(k) => (arrays::out2(py, k, dg, means)?, arrays::out1(py, vars)).into_pyobject(py),
        }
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
            match c.client()?.request(endpoints::Report {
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
            let (forgotten, len) = c.client()?.request(endpoints::Tick)?;
            c.len = usize::from(len);
            Ok::<_, ClientError>(forgotten)
        })?;
        r.map_err(|e| errors::client(e, "tick"))
    }

    /// The board's learner as snapshot bytes (board format, with its CRC-32).
    fn snapshot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let b = self
            .conn
            .long(py, |c| c.client()?.snapshot())?
            .map_err(|e| errors::client(e, "snapshot"))?;
        Ok(PyBytes::new(py, &b))
    }

    /// Restores a snapshot taken with `snapshot()`; returns the samples restored. Foreign or
    /// damaged bytes raise SnapshotError or LinkError and leave the board without a learner.
    fn restore(&self, py: Python<'_>, data: Vec<u8>) -> PyResult<u16> {
        let r = self.conn.long(py, |c| {
            let n = c.client()?.restore(&data)?;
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
                c.client()?.request(endpoints::Reset)?;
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
                let cl = c.client()?;
                cl.request(endpoints::Stats).map(|s| (s, cl.stats()))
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

    /// Closes the link (a TCP connection, a serial port, a QEMU process, the in-process
    /// handler); later requests raise LinkError. Closing twice is harmless.
    fn close(&self, py: Python<'_>) -> PyResult<()> {
        let client = self.conn.long(py, |c| c.client.take())?;
        py.detach(|| drop(client));
        Ok(())
    }

    /// Whether `close()` was called.
    #[getter]
    fn closed(&self, py: Python<'_>) -> PyResult<bool> {
        self.conn.long(py, |c| c.client.is_none())
    }

    fn __enter__(slf: Bound<'_, Self>) -> Bound<'_, Self> {
        slf
    }

    /// Closes the link at the end of a `with` block; exceptions propagate.
    #[pyo3(signature = (exc_type=None, exc_value=None, traceback=None))]
    fn __exit__(
        &self,
        py: Python<'_>,
        exc_type: Option<&Bound<'_, PyAny>>,
        exc_value: Option<&Bound<'_, PyAny>>,
        traceback: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<bool> {
        let _ = (exc_type, exc_value, traceback);
        self.close(py)?;
        Ok(false)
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

/// A simulated board (the firmware's handler) on a local TCP port, for `Board("tcp:...")`:
/// the server of `metaprim link serve` (`metaprim_link::serve_tcp`), with its rules.
///
/// BoardServer(listen="127.0.0.1:0", *, seed=0, idle_ms=5000, io_timeout_ms=2000, token=None)
///
/// One session at a time (a second client gets a `Busy` reply and is disconnected); a session
/// that completes no valid request for `idle_ms` is dropped (a forgotten `Board` does not hold
/// the server), and so is one whose replies cannot be written for `io_timeout_ms`. With a
/// `token`, a session's first request must be a Hello carrying it; without one, only loopback
/// addresses may be listened on. `address` is "HOST:PORT"; `serve(connections=1)` serves that
/// many sessions (blocking, without the GIL) and returns the bytes received; `stop()` (from
/// another thread) or Ctrl-C (KeyboardInterrupt) ends it.
#[pyclass(module = "metaprim", name = "BoardServer", frozen)]
pub struct PyBoardServer {
    listener: Locked<TcpListener>,
    address: String,
    seed: u64,
    config: link::ServeConfig,
    stop: AtomicBool,
}

#[pymethods]
impl PyBoardServer {
    #[new]
    #[pyo3(signature = (listen="127.0.0.1:0", *, seed=0, idle_ms=5000, io_timeout_ms=2000, token=None))]
    fn new(
        listen: &str,
        seed: i128,
        idle_ms: i128,
        io_timeout_ms: i128,
        token: Option<&str>,
    ) -> PyResult<Self> {
        let seed = arrays::seed(seed, "seed")?;
        let idle = arrays::count(idle_ms, 1, 3_600_000, "idle_ms")?;
        let io = arrays::count(io_timeout_ms, 1, 3_600_000, "io_timeout_ms")?;
        let token = match token {
            Some(t) => link::client::parse_token(t).map_err(|e| errors::config(e.to_string()))?,
            None => None,
        };
        link::check_listen(listen, token.is_some()).map_err(|e| errors::config(e.to_string()))?;
        let l = TcpListener::bind(listen)
            .map_err(|e| errors::link(format!("cannot listen on {listen}: {e}")))?;
        let address = l
            .local_addr()
            .map_err(|e| errors::link(e.to_string()))?
            .to_string();
        // Accepting polls (every `poll`) so that the stop flag is seen without a connection.
        l.set_nonblocking(true)
            .map_err(|e| errors::link(e.to_string()))?;
        let config = link::ServeConfig {
            idle: Duration::from_millis(idle),
            io_timeout: Duration::from_millis(io),
            token,
            ..link::ServeConfig::default()
        };
        Ok(Self {
            listener: Locked::new(l),
            address,
            seed,
            config,
            stop: AtomicBool::new(false),
        })
    }

    /// "HOST:PORT" it listens on.
    #[getter]
    fn address(&self) -> String {
        self.address.clone()
    }

    /// Serves `connections` sessions, one after the other (a client that connects during a
    /// session is refused as busy, and not counted); returns the bytes received. Returns
    /// early on `stop()`; Ctrl-C stops it and raises KeyboardInterrupt.
    #[pyo3(signature = (connections=1))]
    fn serve(&self, py: Python<'_>, connections: i128) -> PyResult<u64> {
        let connections = arrays::count(connections, 0, u64::MAX, "connections")?;
        self.stop.store(false, Ordering::SeqCst);
        let (stop, config, seed) = (&self.stop, &self.config, self.seed);
        let sessions = AtomicU64::new(0);
        let bytes = AtomicU64::new(0);
        let r = self.listener.long(py, |l| {
            locked::interruptible_detached(
                || -> Result<(), String> {
                    if connections == 0 {
                        return Ok(());
                    }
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
                    .map_err(|e| e.to_string())?;
                    let log = |e: link::serve::Event| {
                        if let link::serve::Event::Session(_, b, _) = e {
                            bytes.fetch_add(b, Ordering::SeqCst);
                            if sessions.fetch_add(1, Ordering::SeqCst) + 1 >= connections {
                                stop.store(true, Ordering::SeqCst);
                            }
                        }
                    };
                    link::serve_tcp(l, &mut handler, config, stop, &log);
                    Ok(())
                },
                || stop.store(true, Ordering::SeqCst),
            )
        })?;
        self.stop.store(false, Ordering::SeqCst);
        match r? {
            (_, Some(e)) => Err(e),
            (Err(e), None) => Err(errors::link(format!("board server: {e}"))),
            (Ok(()), None) => Ok(bytes.load(Ordering::SeqCst)),
        }
    }

    /// Makes a running `serve` return (within its poll interval, 50 ms).
    fn stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
    }
}
