//! Robot table tennis (paper sec. 3.3, Fig. 11-15): a simulated Barrett WAM hits balls served
//! by a ball gun, with 15 hitting meta-parameters learned over a 6-D ball state.

pub mod ball;
pub mod demo;
pub mod ik;
pub mod movement;
pub mod robot;
pub mod serve;
pub mod table;
pub mod task;

use core::fmt;
use metaprim_core::dmp::{DmpError, FitError};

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
