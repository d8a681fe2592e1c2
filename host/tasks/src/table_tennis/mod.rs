//! Robot table tennis (paper sec. 3.3, Fig. 11-15): a simulated Barrett WAM hits balls served
//! by a ball gun, with 15 hitting meta-parameters learned over a 6-D ball state.
//!
//! Layers, bottom up (one file each):
//! - [`table`]: the ITTF table and net, coordinates, the table rebound.
//! - [`ball`]: the ball's flight (RK4, quadratic drag) with step-size-independent events.
//! - [`serve`]: the ball gun's launch distribution and the analysis of one serve.
//! - [`robot`]: the WAM's placement, the paddle frame, a numerical Jacobian.
//! - [`ik`]: damped-least-squares inverse kinematics of the paddle.
//! - [`movement`]: the three DMPs, the 15 meta-parameters, their clamp, 1 kHz execution.
//! - [`task`]: one episode: noisy state, cost, hit, return, trace.
//! - [`demo`]: the five demonstrations and the fitted primitives.
//! - this file: [`TableTennis`], the API a study's task wraps.
//! - [`study_task`]: [`TtTask`], the [`crate::Task`] of a study: kept serves and the 25 fixed
//!   test serves (the study crate's `table_tennis` evaluates on them every 50 episodes).
//!
//! # Using it
//! ```no_run
//! use metaprim_core::Rng;
//! use metaprim_tasks::table_tennis::{TableTennis, TtConfig};
//! let mut tt = TableTennis::new(TtConfig::default())?;
//! let mut rng = Rng::new(1);
//! let state = tt.draw_state(&mut rng)?; // draws a serve, keeps it, returns the noisy state
//! let meta = tt.demonstrations()[0].1; // a learner would map `state` to meta-parameters
//! let outcome = tt.run_current(&meta)?; // runs on the kept (true) serve
//! println!("{state:?} -> cost {} m, hit {}", outcome.cost_m, outcome.hit);
//! # Ok::<(), metaprim_tasks::table_tennis::TtError>(())
//! ```
//! **The true serve.** The learner sees only the noisy state; the episode runs on the true
//! serve. [`TableTennis::draw_state`] draws a serve, keeps it as the *current* serve and returns
//! its noisy state; [`TableTennis::run_current`] runs on the current serve. For evaluation
//! sets drawn once, keep the [`Serve`]s ([`TableTennis::draw_serve`], [`TableTennis::state_of`])
//! and call [`TableTennis::run`] with each; `run` takes `&self` and is deterministic, so
//! episodes can run on several threads.
//!
//! # Measured (see `initial_policy_report` in this file's tests)
//! `cargo test -p metaprim-host --lib sim::table_tennis::tests::initial_policy_report
//! -- --ignored --nocapture` runs the mean of the five demonstrations' meta-parameters (and,
//! per serve, the nearest demonstration's) on 200 serves and prints the miss rate, the mean
//! cost and the time per episode. Measured (200 serves from `Rng::new(2024)`):
//!
//! | initial policy | miss rate | return rate | mean cost | median | max |
//! |---|---|---|---|---|---|
//! | mean of the 5 demonstrations | 0.990 | 0.000 | 0.423 m | 0.412 m | 0.747 m |
//! | nearest demonstration (noisy state) | 0.915 | 0.075 | 0.266 m | 0.263 m | 0.656 m |
//!
//! The paper reports about 95 % misses at the start, by about 50 cm (sec. 3.3, Fig. 15). The
//! study's start is CrKR's mean over the five demonstrations (a kernel-weighted blend, closer
//! to the nearest one): 96-100 % misses of the 25 test serves, by about 23 cm on average (see
//! [`serve`] for the gun's width and why it is not wider). Time per episode (test profile, no
//! trace): 3.2 ms of CPU (9.7 ms wall on the shared 2-core machine at load average ≈ 3);
//! most of it is the DMPs' forcing terms.

pub mod ball;
pub mod demo;
pub mod ik;
pub mod movement;
pub mod robot;
pub mod serve;
pub mod study_task;
pub mod table;
pub mod task;

use core::fmt;
use metaprim_core::dmp::{DmpError, FitError};
use metaprim_core::Rng;

pub use ball::BallModel;
pub use demo::Demonstrations;
pub use movement::{HitMeta, META_DIM};
pub use serve::{Gun, Serve};
pub use study_task::TtTask;
pub use task::{TraceSample, TtOutcome};

/// Why the table-tennis simulation refused or failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum TtError {
    /// A state, launch or meta-parameter is NaN or infinite.
    NotFinite,
    /// A slice has the wrong length.
    WrongLength {
        /// The length expected.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A launch does not make a playable serve (net, no bounce on the robot's half, ...).
    BadServe,
    /// The inverse kinematics of a demonstration did not converge.
    IkFailed,
    /// The robot's forward kinematics refused (non-finite joints).
    Kinematics,
    /// A DMP refused to start or step.
    Dmp(DmpError),
    /// Imitation fitting failed.
    Fit(FitError),
    /// A demonstration replayed through the DMPs missed the ball.
    DemonstrationMissed,
    /// `run_current` was called before a serve was drawn.
    NoServe,
}

impl fmt::Display for TtError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotFinite => f.write_str("a state, launch or meta-parameter is not finite"),
            Self::WrongLength { expected, got } => {
                write!(f, "expected {expected} values, got {got}")
            }
            Self::BadServe => f.write_str("the launch is not a playable serve"),
            Self::IkFailed => f.write_str("inverse kinematics did not converge"),
            Self::Kinematics => f.write_str("forward kinematics refused the joint angles"),
            Self::Dmp(e) => write!(f, "movement primitive: {e}"),
            Self::Fit(e) => write!(f, "imitation: {e}"),
            Self::DemonstrationMissed => {
                f.write_str("a demonstration replayed through the DMPs missed the ball")
            }
            Self::NoServe => f.write_str("no serve has been drawn yet"),
        }
    }
}

impl std::error::Error for TtError {}

impl From<DmpError> for TtError {
    fn from(e: DmpError) -> Self {
        Self::Dmp(e)
    }
}

impl From<FitError> for TtError {
    fn from(e: FitError) -> Self {
        Self::Fit(e)
    }
}

/// Dimension of the state: the ball's position and velocity above the net.
pub const STATE_DIM: usize = 6;

/// The simulation's settings (no seed: serves are drawn from the caller's [`Rng`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TtConfig {
    /// The ball's equations of motion (default: gravity and the drag of [`ball::DRAG_PER_M`]).
    pub ball: BallModel,
    /// Whether [`TableTennis::state_of`] adds the observation noise of [`task`] (default true).
    pub observation_noise: bool,
    /// The ball gun's launch distribution (default: [`Gun::default`], see [`serve`]).
    pub gun: Gun,
}

impl Default for TtConfig {
    fn default() -> Self {
        Self {
            ball: BallModel::default(),
            observation_noise: true,
            gun: Gun::default(),
        }
    }
}

/// The table-tennis task: primitives fitted from the demonstrations, the ball model, and the
/// current serve (module docs).
#[derive(Clone, Debug)]
pub struct TableTennis {
    config: TtConfig,
    demos: Demonstrations,
    samples: Vec<([f64; STATE_DIM], [f64; META_DIM], f64)>,
    current: Option<Serve>,
}

impl TableTennis {
    /// Builds the task: makes the five demonstrations, fits the primitives and replays each
    /// demonstration (all must hit). Errors: a non-finite ball model or gun range ([`TtError::NotFinite`]);
    /// see [`Demonstrations::new`].
    pub fn new(config: TtConfig) -> Result<Self, TtError> {
        let b = config.ball;
        if !(b.gravity_m_s2.is_finite()
            && b.gravity_m_s2 > 0.0
            && b.drag_per_m.is_finite()
            && b.drag_per_m >= 0.0
            && config.gun.is_valid())
        {
            return Err(TtError::NotFinite);
        }
        let demos = Demonstrations::new_from(&config.ball, &config.gun)?;
        let samples = demos
            .demos
            .iter()
            .map(|d| (d.state, d.meta, d.outcome.cost_m))
            .collect();
        Ok(Self {
            config,
            demos,
            samples,
            current: None,
        })
    }

    /// 6: `[x, y, z, vx, vy, vz]` of the ball above the net.
    pub fn state_dim(&self) -> usize {
        STATE_DIM
    }
    /// 15: `[g (7), ġ (7), t_hit]`.
    pub fn meta_dim(&self) -> usize {
        META_DIM
    }
    /// Per meta-parameter `(low, high)` ([`movement::meta_limits`]).
    pub fn meta_limits(&self) -> [(f64, f64); META_DIM] {
        movement::meta_limits()
    }
    /// Clamps meta-parameters to [`TableTennis::meta_limits`] ([`movement::clamp_meta`]).
    pub fn clamp_meta(&self, meta: &[f64]) -> Result<([f64; META_DIM], bool), TtError> {
        movement::clamp_meta(meta)
    }
    /// The demonstrations as training samples `(true state, meta-parameters, cost)`.
    pub fn demonstrations(&self) -> &[([f64; STATE_DIM], [f64; META_DIM], f64)] {
        &self.samples
    }
    /// The demonstrations in full (serves, replays) and the fitted primitives.
    pub fn demonstration_details(&self) -> &Demonstrations {
        &self.demos
    }
    /// The configuration.
    pub fn config(&self) -> &TtConfig {
        &self.config
    }

    /// Draws a serve from the gun ([`serve`], [`Serve::draw_from`]).
    pub fn draw_serve(&self, rng: &mut Rng) -> Result<Serve, TtError> {
        Serve::draw_from(&self.config.ball, &self.config.gun, rng)
    }
    /// The state the learner sees for `serve`: the ball above the net plus observation noise
    /// (if configured).
    pub fn state_of(&self, serve: &Serve, rng: &mut Rng) -> [f64; STATE_DIM] {
        if self.config.observation_noise {
            task::observe(serve, rng)
        } else {
            *serve.at_net()
        }
    }
    /// Draws a serve, keeps it as the current serve, and returns its observed state.
    pub fn draw_state(&mut self, rng: &mut Rng) -> Result<[f64; STATE_DIM], TtError> {
        let s = self.draw_serve(rng)?;
        self.current = Some(s);
        Ok(self.state_of(&s, rng))
    }
    /// Makes `serve` the current serve.
    pub fn set_current(&mut self, serve: Serve) {
        self.current = Some(serve);
    }
    /// The current serve, if one was drawn or set.
    pub fn current(&self) -> Option<&Serve> {
        self.current.as_ref()
    }

    /// Runs one episode on `serve` with meta-parameters `meta` (clamped first; the outcome
    /// says whether they were). Errors: wrong length, non-finite meta-parameters, a DMP that
    /// refuses.
    pub fn run(&self, serve: &Serve, meta: &[f64]) -> Result<TtOutcome, TtError> {
        let (m, clamped) = movement::clamp_meta(meta)?;
        let hm = HitMeta::from_slice(&m)?;
        task::run_episode(
            &self.demos.primitives,
            &self.config.ball,
            serve,
            &hm,
            clamped,
            None,
        )
    }
    /// [`TableTennis::run`] on the current serve. Errors: [`TtError::NoServe`] before any.
    pub fn run_current(&self, meta: &[f64]) -> Result<TtOutcome, TtError> {
        let s = self.current.ok_or(TtError::NoServe)?;
        self.run(&s, meta)
    }
    /// [`TableTennis::run`] with a trace of every 1 ms sample (joints, paddle, ball) through
    /// the return, for the figures (Fig. 12: draw [`robot::arm_points`] of the trace's `q` at
    /// `t_hit` with the ball's path). The outcome equals `run`'s.
    pub fn run_traced(
        &self,
        serve: &Serve,
        meta: &[f64],
    ) -> Result<(TtOutcome, Vec<TraceSample>), TtError> {
        let (m, clamped) = movement::clamp_meta(meta)?;
        let hm = HitMeta::from_slice(&m)?;
        let mut trace = Vec::with_capacity(2000);
        let o = task::run_episode(
            &self.demos.primitives,
            &self.config.ball,
            serve,
            &hm,
            clamped,
            Some(&mut trace),
        )?;
        Ok((o, trace))
    }

    /// The ball's velocity towards the robot in a state, m/s (`−vy`; Fig. 14's abscissa).
    pub fn velocity_towards_robot(state: &[f64; STATE_DIM]) -> f64 {
        -state[4]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mean_meta(tt: &TableTennis) -> [f64; META_DIM] {
        let d = tt.demonstrations();
        core::array::from_fn(|i| d.iter().map(|s| s.1[i]).sum::<f64>() / d.len() as f64)
    }

    #[test]
    fn api_dimensions_errors_and_determinism() {
        let mut tt = TableTennis::new(TtConfig::default()).unwrap();
        assert_eq!((tt.state_dim(), tt.meta_dim()), (6, 15));
        assert_eq!(tt.demonstrations().len(), 5);
        let m = mean_meta(&tt);
        assert_eq!(tt.run_current(&m), Err(TtError::NoServe));
        let mut rng = Rng::new(5);
        let st = tt.draw_state(&mut rng).unwrap();
        assert!(st.iter().all(|v| v.is_finite()));
        let a = tt.run_current(&m).unwrap();
        let b = tt.run_current(&m).unwrap();
        assert_eq!(a, b);
        let (c, trace) = tt.run_traced(tt.current().unwrap(), &m).unwrap();
        assert_eq!(a, c);
        assert!(trace.len() > 500);
        assert_eq!(
            tt.run_current(&m[..14]),
            Err(TtError::WrongLength {
                expected: 15,
                got: 14
            })
        );
        let mut bad = m;
        bad[14] = f64::NAN;
        assert_eq!(tt.run_current(&bad), Err(TtError::NotFinite));
        bad[14] = f64::INFINITY;
        assert_eq!(tt.run_current(&bad), Err(TtError::NotFinite));
        // Out of range: clamped, reported, and still an episode.
        let mut far = m;
        far[0] = 100.0;
        far[14] = -3.0;
        let o = tt.run_current(&far).unwrap();
        assert!(o.clamped && o.t_hit_s == movement::T_HIT_RANGE_S.0);
        let bad_model = TtConfig {
            ball: BallModel {
                gravity_m_s2: f64::NAN,
                drag_per_m: 0.1,
            },
            ..TtConfig::default()
        };
        assert_eq!(TableTennis::new(bad_model).unwrap_err(), TtError::NotFinite);
    }

    #[test]
    fn the_demonstrations_hit_their_own_serves_through_the_api() {
        let tt = TableTennis::new(TtConfig::default()).unwrap();
        for d in &tt.demonstration_details().demos {
            let o = tt.run(&d.serve, &d.meta).unwrap();
            assert!(o.hit && o.cost_m < 0.01, "{o:?}");
        }
    }

    /// The measurement of the module docs: the initial policy on 200 serves.
    #[test]
    #[ignore]
    fn initial_policy_report() {
        let tt = TableTennis::new(TtConfig::default()).unwrap();
        println!(
            "skipped serves while making the demonstrations: {}",
            tt.demonstration_details().skipped
        );
        for (i, d) in tt.demonstrations().iter().enumerate() {
            println!(
                "demo {i}: state {:?} t_hit {:.3} cost {:.2e}",
                d.0.map(|v| (v * 1000.0).round() / 1000.0),
                d.1[14],
                d.2
            );
        }
        let mean = mean_meta(&tt);
        let mut rng = Rng::new(2024);
        let serves: Vec<Serve> = (0..200).map(|_| tt.draw_serve(&mut rng).unwrap()).collect();
        // Wall time and this thread's CPU time (the latter robust to other load on the machine).
        let cpu = || {
            let mut ts = libc::timespec {
                tv_sec: 0,
                tv_nsec: 0,
            };
            // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant.
            unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
            ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
        };
        let (t0, c0) = (std::time::Instant::now(), cpu());
        let outs: Vec<TtOutcome> = serves.iter().map(|s| tt.run(s, &mean).unwrap()).collect();
        let us = t0.elapsed().as_secs_f64() * 1e6 / serves.len() as f64;
        let cpu_us = (cpu() - c0) * 1e6 / serves.len() as f64;
        let report = |name: &str, outs: &[TtOutcome]| {
            let n = outs.len() as f64;
            let hits = outs.iter().filter(|o| o.hit).count() as f64;
            let ret = outs.iter().filter(|o| o.returned).count() as f64;
            let cost = outs.iter().map(|o| o.cost_m).sum::<f64>() / n;
            let mut c: Vec<f64> = outs.iter().map(|o| o.cost_m).collect();
            c.sort_by(f64::total_cmp);
            println!(
                "{name}: miss rate {:.3}, return rate {:.3}, mean cost {:.3} m, median {:.3} m, max {:.3} m",
                1.0 - hits / n, ret / n, cost, c[c.len() / 2], c[c.len() - 1]
            );
        };
        report("mean of the 5 demonstrations", &outs);
        println!("time per episode: {us:.0} us wall, {cpu_us:.0} us thread CPU");
        let mut obs_rng = Rng::new(7);
        let nearest: Vec<TtOutcome> = serves
            .iter()
            .map(|s| {
                let st = tt.state_of(s, &mut obs_rng);
                let d = tt
                    .demonstrations()
                    .iter()
                    .min_by(|a, b| {
                        let da: f64 = (0..6).map(|i| (a.0[i] - st[i]).powi(2)).sum();
                        let db: f64 = (0..6).map(|i| (b.0[i] - st[i]).powi(2)).sum();
                        da.total_cmp(&db)
                    })
                    .unwrap();
                tt.run(s, &d.1).unwrap()
            })
            .collect();
        report("nearest demonstration (noisy state)", &nearest);
    }
}
