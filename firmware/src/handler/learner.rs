//! The CrKR requests of the handler: configure the learner, load the limits, sample, predict,
//! report an observation and tick (the core's `Crkr::observe`, forgetting window included).

use metaprim_core::crkr::{self, Crkr};
use metaprim_core::protocol::convert::{
    crkr_error_to_wire as map_crkr, dims_of, schedule_of, to_core_config,
};
use metaprim_core::protocol::{Insertion, LearnerConfig, Response, Vector, WireError, MAX_DIM};
use metaprim_core::Rng;
use metaprim_robots::Limits;

use super::{finite, padded, Handler, Slot};

impl<'a> Handler<'a> {
    pub(super) fn check_config_dims(&self, c: &LearnerConfig) -> Result<(), WireError> {
        let (ds, dg) = (c.state_dim(), c.meta_dim());
        if ds == 0 || dg == 0 || ds > self.max_state_dim || dg > self.max_meta_dim {
            return Err(WireError::WrongDims);
        }
        if c.capacity == 0 || c.capacity as usize > self.capacity {
            return Err(WireError::BadConfig);
        }
        Ok(())
    }

    pub(super) fn configure(&mut self, c: LearnerConfig) -> Result<Response, WireError> {
        self.check_config_dims(&c)?;
        let cfg = to_core_config(&c)?;
        let schedule = self.schedule_of(&c)?;
        let storage = self.take_storage();
        let dg = c.meta_dim();
        match Crkr::new(storage, dims_of(&c), cfg) {
            Ok(l) => {
                if self.limits.is_some_and(|(n, _)| n != dg) {
                    self.limits = None;
                }
                self.slot = Slot::Ready(l, c);
                self.schedule = schedule;
                Ok(Response::Ok)
            }
            Err((e, storage)) => {
                self.slot = Slot::Empty(storage);
                Err(map_crkr(e))
            }
        }
    }

    /// The samples schedule of a configuration, refused (`BadConfig`) above the board's
    /// schedule capacity.
    pub(super) fn schedule_of(
        &self,
        c: &LearnerConfig,
    ) -> Result<Option<crkr::widths::Schedule<f32>>, WireError> {
        let s = schedule_of(c)?;
        if s.is_some() && usize::from(c.capacity) > Self::schedule_capacity(self.capacity) {
            return Err(WireError::BadConfig);
        }
        Ok(s)
    }

    /// One step of the samples schedule after an observation, if one is configured (at a
    /// choice: the leave-one-out over every candidate and a refactorization).
    fn schedule_step(&mut self) -> Result<(), WireError> {
        let (Slot::Ready(l, _), Some(s)) = (&mut self.slot, &mut self.schedule) else {
            return Ok(());
        };
        s.observed(l, self.scratch).map(|_| ()).map_err(map_crkr)
    }

    pub(super) fn meta_dim(&self) -> Option<usize> {
        match &self.slot {
            Slot::Ready(l, _) => Some(l.meta_dim()),
            Slot::Empty(_) => None,
        }
    }

    pub(super) fn load_limits(&mut self, lo: &[f32], hi: &[f32]) -> Result<Response, WireError> {
        let dg = self.meta_dim().ok_or(WireError::NotConfigured)?;
        if lo.len() != dg || hi.len() != dg {
            return Err(WireError::WrongDims);
        }
        finite(lo)?;
        finite(hi)?;
        let l = Limits::new(padded(lo, 0.0), padded(hi, 0.0)).map_err(|_| WireError::BadConfig)?;
        self.limits = Some((dg, l));
        Ok(Response::Ok)
    }

    /// Clamps `v` (the first `meta_dim` entries of a padded array) to the limits.
    pub(super) fn clamp(&self, v: &mut [f32; MAX_DIM], dg: usize) -> Result<bool, WireError> {
        let (n, limits) = self.limits.as_ref().ok_or(WireError::NotConfigured)?;
        if *n != dg {
            return Err(WireError::NotConfigured);
        }
        Ok(limits.clamp(v))
    }

    pub(super) fn learner(&mut self) -> Result<&mut Crkr<f32, &'a mut [f32]>, WireError> {
        match &mut self.slot {
            Slot::Ready(l, _) => Ok(l),
            Slot::Empty(_) => Err(WireError::NotConfigured),
        }
    }

    pub(super) fn check_state(&mut self, state: &[f32]) -> Result<usize, WireError> {
        let l = self.learner()?;
        if state.len() != l.state_dim() {
            return Err(WireError::WrongDims);
        }
        finite(state)?;
        Ok(l.meta_dim())
    }

    pub(super) fn sample(
        &mut self,
        state: &[f32],
        rng: Option<Rng>,
    ) -> Result<Response, WireError> {
        let dg = self.check_state(state)?;
        if self.limits.is_none_or(|(n, _)| n != dg) {
            return Err(WireError::NotConfigured);
        }
        let mut out = [0.0f32; MAX_DIM];
        // Draw from the host's stream if it sent one, else from the board's own.
        let (mut r, host) = match rng {
            Some(r) => (r, true),
            None => (core::mem::replace(&mut self.rng, Rng::new(0)), false),
        };
        let res = self.learner().and_then(|l| {
            let out = out.get_mut(..dg).ok_or(WireError::WrongDims)?;
            l.sample(state, &mut r, out).map_err(map_crkr)
        });
        let rng = if host {
            Some(r)
        } else {
            self.rng = r;
            None
        };
        let variance = res?;
        let clamped = self.clamp(&mut out, dg)?;
        self.samples = self.samples.wrapping_add(1);
        let meta = Vector::from_slice(&out[..dg]).map_err(|_| WireError::Internal)?;
        Ok(Response::Sampled {
            meta,
            variance,
            clamped,
            rng,
        })
    }

    pub(super) fn predict(&mut self, state: &[f32]) -> Result<Response, WireError> {
        let dg = self.check_state(state)?;
        if self.limits.is_none_or(|(n, _)| n != dg) {
            return Err(WireError::NotConfigured);
        }
        let mut out = [0.0f32; MAX_DIM];
        let variance = self
            .learner()?
            .predict(state, out.get_mut(..dg).ok_or(WireError::WrongDims)?)
            .map_err(map_crkr)?;
        let clamped = self.clamp(&mut out, dg)?;
        let mean = Vector::from_slice(&out[..dg]).map_err(|_| WireError::Internal)?;
        Ok(Response::Prediction {
            mean,
            variance,
            clamped,
        })
    }

    pub(super) fn report(
        &mut self,
        state: &[f32],
        meta: &[f32],
        cost: f32,
    ) -> Result<Response, WireError> {
        let dg = self.check_state(state)?;
        if meta.len() != dg {
            return Err(WireError::WrongDims);
        }
        finite(meta)?;
        if !cost.is_finite() {
            return Err(WireError::NotFinite);
        }
        if cost <= 0.0 {
            return Err(WireError::NonPositiveCost);
        }
        // The core's observation step, as the host's in-process learner takes it (forgetting
        // window, then the insertion), then the samples schedule's.
        let obs = self
            .learner()?
            .observe(Some((state, meta, cost)))
            .map_err(map_crkr)?;
        self.schedule_step()?;
        let len = self.learner()?.len() as u16;
        let forgotten = obs.forgotten as u16;
        self.reports = self.reports.wrapping_add(1);
        match obs.insertion.unwrap_or(crkr::Insertion::Rejected) {
            crkr::Insertion::Appended => Ok(Response::Reported {
                insertion: Insertion::Appended,
                len,
                forgotten,
            }),
            crkr::Insertion::Replaced { evicted } => Ok(Response::Reported {
                insertion: Insertion::Replaced {
                    evicted: evicted as u16,
                },
                len,
                forgotten,
            }),
            _ => Err(WireError::Refused),
        }
    }

    /// An observation not offered to the buffer: the core's `observe(None)`.
    pub(super) fn tick(&mut self) -> Result<Response, WireError> {
        let obs = self.learner()?.observe(None).map_err(map_crkr)?;
        self.schedule_step()?;
        Ok(Response::Ticked {
            forgotten: obs.forgotten as u16,
            len: self.learner()?.len() as u16,
        })
    }
}
