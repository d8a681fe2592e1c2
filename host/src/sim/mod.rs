//! The paper's tasks as simulations, one file per task.

pub mod darts;
