//! The real-time side of a board: a DMP stepped once per control period (from a timer interrupt)
//! while the learner is served in thread mode, with the meta-parameters handed over between
//! episodes.
//!
//! The paper's robots run the motor primitive at the control rate and learn between episodes
//! (Algorithm 1: draw γ from CrKR, execute the DMP with γ, observe the cost, update CrKR). On a
//! board that splits into two contexts:
//! - the *control* context, a periodic interrupt, calls [`Episodes::tick`] once per period: one
//!   Euler step of the 7-DoF, 25-basis DMP (paper eq. 1-3, moving goal eq. 7-8), and at the end
//!   of an episode the hand-over of the next meta-parameters (taken atomically from a slot the
//!   thread fills; none pending: the same episode again);
//! - *thread mode* serves the link ([`crate::serve()`]) through a [`Tap`], which watches the
//!   replies the handler sends: each [`Response::Sampled`] (a CrKR draw, Algorithm 1) becomes
//!   the next episode's meta-parameters ([`meta_params`]'s layouts).
//!
//! Nothing here blocks or allocates; the slot's hand-over is the caller's (the `metaprim-firmware-rt`
//! image uses an RTIC resource lock, a few dozen instructions under BASEPRI). Target-independent,
//! so the host tests it like the handler.

use embedded_io::{ErrorType, Read, Write};
use metaprim_core::dmp::{Dmp, DmpConfig, DmpError, DmpState, Formulation, Integrator, MetaParams};
use metaprim_core::protocol::{decode, Reply, Response, MAX_FRAME};

use crate::handler::{meta_params, DMP_BASES, DMP_DOFS};

/// The next episode's meta-parameters and the DMP formulation they need.
pub type NextEpisode = (MetaParams<f32, DMP_DOFS>, Formulation);

/// Counters of the control context.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EpisodeCounters {
    /// Control periods stepped.
    pub steps: u32,
    /// Episodes started (the first included).
    pub episodes: u32,
    /// Episodes started with new meta-parameters from the slot.
    pub swaps: u32,
    /// Meta-parameters refused at the hand-over (invalid for the DMP: the episode repeats).
    pub refused: u32,
}

/// A DMP run episode after episode at a fixed step (see the module docs).
pub struct Episodes {
    weights: [[f32; DMP_DOFS]; DMP_BASES],
    dmp: Dmp<f32, DMP_DOFS, DMP_BASES>,
    meta: MetaParams<f32, DMP_DOFS>,
    state: DmpState<f32, DMP_DOFS>,
    dt_s: f32,
    diverged: bool,
    counters: EpisodeCounters,
}

impl Episodes {
    /// The first episode: the shape `weights` (`weights[n][d]`, basis n, DoF d) with `first`'s
    /// meta-parameters, stepped every `dt_s` seconds (the control period). Errors as the core's
    /// `Dmp::from_weights` and `Dmp::begin`.
    pub fn new(
        weights: [[f32; DMP_DOFS]; DMP_BASES],
        first: NextEpisode,
        dt_s: f32,
    ) -> Result<Self, DmpError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(DmpError::NonPositiveStep);
        }
        let (meta, formulation) = first;
        let dmp = Dmp::from_weights(DmpConfig::new(formulation), weights)?;
        let state = dmp.begin(&meta)?;
        Ok(Self {
            weights,
            dmp,
            meta,
            state,
            dt_s,
            diverged: false,
            counters: EpisodeCounters {
                episodes: 1,
                ..EpisodeCounters::default()
            },
        })
    }

    /// One control period. At the end of an episode first starts the next one: with `next()`'s
    /// meta-parameters if it gives some the DMP accepts (counted as a swap), else with the last
    /// ones again (a refusal is counted); then one Euler step of `dt_s`. `next` is called at
    /// most once, and only at an episode's end, so the slot is looked at once per episode.
    /// Errors: a step that diverges (the episode is over then; the next tick starts another).
    pub fn tick(&mut self, next: impl FnOnce() -> Option<NextEpisode>) -> Result<(), DmpError> {
        if self.diverged || self.state.is_finished() {
            self.diverged = false;
            self.counters.episodes = self.counters.episodes.wrapping_add(1);
            let started = next().map(|(meta, formulation)| {
                let dmp = Dmp::from_weights(DmpConfig::new(formulation), self.weights).ok()?;
                let state = dmp.begin(&meta).ok()?;
                Some((dmp, meta, state))
            });
            match started {
                Some(Some((dmp, meta, state))) => {
                    self.counters.swaps = self.counters.swaps.wrapping_add(1);
                    (self.dmp, self.meta, self.state) = (dmp, meta, state);
                }
                refused => {
                    if refused.is_some() {
                        self.counters.refused = self.counters.refused.wrapping_add(1);
                    }
                    self.state = self.dmp.begin(&self.meta)?;
                }
            }
        }
        self.counters.steps = self.counters.steps.wrapping_add(1);
        let r = self.dmp.step(&mut self.state, self.dt_s, Integrator::Euler);
        // Diverged: end the episode, so that the next tick starts a fresh one.
        self.diverged = r.is_err();
        r
    }

    /// Joint positions now (the set-points a controller would track).
    pub fn position(&self) -> &[f32; DMP_DOFS] {
        self.state.position()
    }

    /// The meta-parameters of the running episode.
    pub fn meta(&self) -> &MetaParams<f32, DMP_DOFS> {
        &self.meta
    }

    /// The counters so far.
    pub fn counters(&self) -> EpisodeCounters {
        self.counters
    }
}

/// The next episode from a CrKR draw `meta` (already clamped by the handler): [`meta_params`]
/// with the shape's `start` and `goal`; `None` for a length it has no layout for.
pub fn next_episode(
    meta: &[f32],
    start: [f32; DMP_DOFS],
    goal: [f32; DMP_DOFS],
) -> Option<NextEpisode> {
    meta_params(meta, start, goal).ok()
}

/// A link that passes everything through and shows each reply frame the board writes,
/// decoded, to `on_reply` (the thread-mode half of the loop: a `Sampled` reply becomes the next
/// episode). A frame that does not decode (it is the board's own, so it always does) is skipped.
pub struct Tap<U, F> {
    inner: U,
    frame: [u8; MAX_FRAME],
    len: usize,
    on_reply: F,
}

impl<U, F: FnMut(&Response)> Tap<U, F> {
    /// Wraps `inner`.
    pub fn new(inner: U, on_reply: F) -> Self {
        Self {
            inner,
            frame: [0; MAX_FRAME],
            len: 0,
            on_reply,
        }
    }

    fn watch(&mut self, bytes: &[u8]) {
        for &b in bytes {
            if b != 0 {
                match self.frame.get_mut(self.len) {
                    Some(slot) => {
                        *slot = b;
                        self.len += 1;
                    }
                    None => self.len = MAX_FRAME + 1, // too long: not a reply of ours
                }
                continue;
            }
            let len = core::mem::replace(&mut self.len, 0);
            if let Some(body) = self.frame.get_mut(..len) {
                if let Ok(Reply { result: Ok(r), .. }) = decode::<Reply>(body) {
                    (self.on_reply)(&r);
                }
            }
        }
    }
}

impl<U: ErrorType, F> ErrorType for Tap<U, F> {
    type Error = U::Error;
}

impl<U: Read, F> Read for Tap<U, F> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Self::Error> {
        self.inner.read(buf)
    }
}

impl<U: Write, F: FnMut(&Response)> Write for Tap<U, F> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Self::Error> {
        let n = self.inner.write(buf)?;
        self.watch(buf.get(..n).unwrap_or(buf));
        Ok(n)
    }

    fn flush(&mut self) -> Result<(), Self::Error> {
        self.inner.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use metaprim_core::protocol::{encode, Vector};

    #[test]
    fn a_sampled_reply_becomes_the_next_episode_when_the_running_one_ends() {
        let (start, goal) = ([0.0f32; DMP_DOFS], [1.0f32; DMP_DOFS]);
        // A 10 ms first episode (goals 0.5, fixed goal) at 1 ms steps.
        let mut first = [0.5f32; DMP_DOFS + 1];
        first[DMP_DOFS] = 0.01;
        let first = next_episode(&first, start, goal).expect("a valid layout");
        let mut episodes = Episodes::new([[0.0; DMP_DOFS]; DMP_BASES], first, 1e-3).unwrap();
        // The board writes a Sampled reply (goals, goal velocities, 0.2 s): the tap sees it.
        let mut next = None;
        let mut sink = [0u8; MAX_FRAME];
        {
            let mut tap = Tap::new(&mut sink[..], |r: &Response| {
                if let Response::Sampled { meta, .. } = r {
                    next = next_episode(meta, start, goal);
                }
            });
            let mut drawn = [0.25f32; 2 * DMP_DOFS + 1];
            drawn[2 * DMP_DOFS] = 0.2;
            let reply = Reply {
                seq: 1,
                result: Ok(Response::Sampled {
                    meta: Vector::from_slice(&drawn).unwrap(),
                    variance: 0.1,
                    clamped: false,
                    rng: None,
                }),
            };
            let mut frame = [0u8; MAX_FRAME];
            let n = encode(&reply, &mut frame).unwrap();
            tap.write_all(&frame[..n]).unwrap();
        }
        assert!(next.is_some(), "the tap decoded the Sampled reply");
        // The slot is looked at only when the running episode ends.
        let mut looked = 0;
        while episodes.counters().episodes == 1 {
            episodes
                .tick(|| {
                    looked += 1;
                    next.take()
                })
                .unwrap();
        }
        assert_eq!(looked, 1);
        let c = episodes.counters();
        assert_eq!((c.episodes, c.swaps, c.refused), (2, 1, 0));
        assert_eq!(
            c.steps, 11,
            "10 steps of 1 ms, then the first of the new episode"
        );
        assert_eq!(episodes.meta().duration_s, 0.2);
        assert_eq!(episodes.meta().goal_velocity, [0.25; DMP_DOFS]);
        // Invalid meta-parameters (a negative duration) are refused: the episode repeats.
        let mut bad = [0.5f32; DMP_DOFS + 1];
        bad[DMP_DOFS] = -1.0;
        let bad = next_episode(&bad, start, goal);
        let mut bad = Some(bad.expect("the layout is valid; the DMP refuses it"));
        while episodes.counters().episodes == 2 {
            episodes.tick(|| bad.take()).unwrap();
        }
        assert_eq!(episodes.counters().refused, 1);
        assert_eq!(episodes.meta().duration_s, 0.2);
    }
}
