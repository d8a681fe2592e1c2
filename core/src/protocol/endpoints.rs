//! Each request paired with its reply type, in the manner of postcard-rpc's `Endpoint`: a
//! request type knows the [`RequestBody`] it sends and how to take its answer out of a
//! [`Response`], so a host asks `client.request(Stats)` and gets a [`super::Stats`] or a typed
//! "unexpected reply" error, in one place instead of a `match` at every call site.
//!
//! The wire is unchanged by this module: it only names the pairs of [`RequestBody`] and
//! [`Response`] variants the board's handler already answers with.

use super::{
    Capabilities, Chunk, DmpShape, Insertion, LearnerConfig, RequestBody, Response, Token,
    TrajPoint, Vector, TRAJ_POINTS,
};
use crate::rng::Rng;

/// A request with a known reply type.
pub trait Endpoint {
    /// What a successful answer holds.
    type Reply;
    /// The request as sent.
    fn into_body(self) -> RequestBody;
    /// The reply out of the board's response; the response back if it is of another kind.
    /// (The error is the whole `Response`, a few hundred bytes: no allocator to box it, and it
    /// is the rare path.)
    #[allow(clippy::result_large_err)]
    fn reply(r: Response) -> Result<Self::Reply, Response>;
}

/// Defines a request type, its [`Endpoint`] impl and its reply extraction.
macro_rules! endpoint {
    (
        $(#[$m:meta])* $name:ident { $($(#[$fm:meta])* $f:ident : $t:ty),* $(,)? }
        => $body:expr, $reply:ty, |$r:ident| $extract:expr
    ) => {
        $(#[$m])*
        #[derive(Clone, Debug, PartialEq)]
        pub struct $name { $($(#[$fm])* pub $f: $t),* }

        impl Endpoint for $name {
            type Reply = $reply;
            fn into_body(self) -> RequestBody {
                let $name { $($f),* } = self;
                $body
            }
            fn reply($r: Response) -> Result<Self::Reply, Response> {
                $extract
            }
        }
    };
    (
        $(#[$m:meta])* $name:ident => $body:expr, $reply:ty, |$r:ident| $extract:expr
    ) => {
        $(#[$m])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub struct $name;

        impl Endpoint for $name {
            type Reply = $reply;
            fn into_body(self) -> RequestBody {
                $body
            }
            fn reply($r: Response) -> Result<Self::Reply, Response> {
                $extract
            }
        }
    };
}

/// [`Response::Ok`] as `()`.
#[allow(clippy::result_large_err)]
fn ok(r: Response) -> Result<(), Response> {
    match r {
        Response::Ok => Ok(()),
        other => Err(other),
    }
}

endpoint!(
    /// [`RequestBody::Hello`]: the handshake.
    Hello {
        /// The host's protocol version.
        version: u16,
        /// The session token of a networked board.
        token: Option<Token>,
    } => RequestBody::Hello { version, token }, Capabilities, |r| match r {
        Response::Hello(c) => Ok(c),
        other => Err(other),
    }
);

endpoint!(
    /// [`RequestBody::Configure`].
    Configure {
        /// The learner's configuration.
        config: LearnerConfig,
    } => RequestBody::Configure(config), (), |r| ok(r)
);

endpoint!(
    /// [`RequestBody::LoadLimits`].
    LoadLimits {
        /// Lower bounds.
        lo: Vector,
        /// Upper bounds.
        hi: Vector,
    } => RequestBody::LoadLimits { lo, hi }, (), |r| ok(r)
);

endpoint!(
    /// [`RequestBody::LoadDmp`].
    LoadDmp {
        /// One DoF's shape.
        shape: DmpShape,
    } => RequestBody::LoadDmp(shape), (), |r| ok(r)
);

endpoint!(
    /// [`RequestBody::Seed`].
    Seed {
        /// The seed.
        seed: u64,
    } => RequestBody::Seed { seed }, (), |r| ok(r)
);

/// The answer to [`Sample`] ([`Response::Sampled`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Sampled {
    /// γ, clamped to the limits.
    pub meta: Vector,
    /// σ²(s).
    pub variance: f32,
    /// Whether the limits changed γ.
    pub clamped: bool,
    /// The request's random source, advanced.
    pub rng: Option<Rng>,
}

endpoint!(
    /// [`RequestBody::Sample`].
    Sample {
        /// The state.
        state: Vector,
        /// The random source to draw from (`None`: the board's).
        rng: Option<Rng>,
    } => RequestBody::Sample { state, rng }, Sampled, |r| match r {
        Response::Sampled { meta, variance, clamped, rng } => Ok(Sampled { meta, variance, clamped, rng }),
        other => Err(other),
    }
);

/// The answer to [`Report`] ([`Response::Reported`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Reported {
    /// How the sample entered the buffer.
    pub insertion: Insertion,
    /// Samples held now.
    pub len: u16,
    /// Samples the forgetting window removed first.
    pub forgotten: u16,
}

endpoint!(
    /// [`RequestBody::Report`] (a refusal by the buffer's policy is the error `Refused`).
    Report {
        /// State.
        state: Vector,
        /// Meta-parameters run.
        meta: Vector,
        /// Cost.
        cost: f32,
    } => RequestBody::Report { state, meta, cost }, Reported, |r| match r {
        Response::Reported { insertion, len, forgotten } => Ok(Reported { insertion, len, forgotten }),
        other => Err(other),
    }
);

/// The answer to [`Predict`] ([`Response::Prediction`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Prediction {
    /// γ̄(s), clamped.
    pub mean: Vector,
    /// σ²(s).
    pub variance: f32,
    /// Whether the limits changed the mean.
    pub clamped: bool,
}

endpoint!(
    /// [`RequestBody::Predict`].
    Predict {
        /// The state.
        state: Vector,
    } => RequestBody::Predict { state }, Prediction, |r| match r {
        Response::Prediction { mean, variance, clamped } => Ok(Prediction { mean, variance, clamped }),
        other => Err(other),
    }
);

endpoint!(
    /// [`RequestBody::RunDmp`]; the reply is (points to stream, clamped).
    RunDmp {
        /// Meta-parameters.
        meta: Vector,
        /// Step in seconds.
        dt_s: f32,
    } => RequestBody::RunDmp { meta, dt_s }, (u32, bool), |r| match r {
        Response::DmpStarted { steps, clamped } => Ok((steps, clamped)),
        other => Err(other),
    }
);

endpoint!(
    /// [`RequestBody::StepDmp`]; the reply is (the points, whether the last one is among them).
    StepDmp {
        /// First step wanted.
        step: u32,
    } => RequestBody::StepDmp { step }, (heapless::Vec<TrajPoint, TRAJ_POINTS>, bool), |r| match r {
        Response::Trajectory { points, done, .. } => Ok((points, done)),
        other => Err(other),
    }
);

endpoint!(
    /// [`RequestBody::Stats`].
    Stats => RequestBody::Stats, super::Stats, |r| match r {
        Response::Stats(s) => Ok(s),
        other => Err(other),
    }
);

endpoint!(
    /// [`RequestBody::SnapshotBegin`]; the reply is (total bytes, CRC-32).
    SnapshotBegin => RequestBody::SnapshotBegin, (u32, u32), |r| match r {
        Response::SnapshotInfo { total_bytes, crc } => Ok((total_bytes, crc)),
        other => Err(other),
    }
);

endpoint!(
    /// [`RequestBody::SnapshotChunk`]; the reply is (offset, bytes).
    SnapshotChunk {
        /// Byte offset.
        offset: u32,
    } => RequestBody::SnapshotChunk { offset }, (u32, Chunk), |r| match r {
        Response::Chunk { offset, bytes } => Ok((offset, bytes)),
        other => Err(other),
    }
);

endpoint!(
    /// [`RequestBody::RestoreBegin`].
    RestoreBegin {
        /// Snapshot length.
        total_bytes: u32,
    } => RequestBody::RestoreBegin { total_bytes }, (), |r| ok(r)
);

endpoint!(
    /// [`RequestBody::RestoreChunk`].
    RestoreChunk {
        /// Byte offset.
        offset: u32,
        /// The bytes.
        bytes: Chunk,
    } => RequestBody::RestoreChunk { offset, bytes }, (), |r| ok(r)
);

endpoint!(
    /// [`RequestBody::RestoreCommit`]; the reply is the samples restored.
    RestoreCommit {
        /// CRC-32 of the snapshot.
        crc: u32,
    } => RequestBody::RestoreCommit { crc }, u16, |r| match r {
        Response::Restored { len } => Ok(len),
        other => Err(other),
    }
);

endpoint!(
    /// [`RequestBody::Reset`].
    Reset => RequestBody::Reset, (), |r| ok(r)
);

endpoint!(
    /// [`RequestBody::Tick`]; the reply is (forgotten, samples held).
    Tick => RequestBody::Tick, (u16, u16), |r| match r {
        Response::Ticked { forgotten, len } => Ok((forgotten, len)),
        other => Err(other),
    }
);
