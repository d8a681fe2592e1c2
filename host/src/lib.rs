//! # metaprim-host
//!
//! metaprim on a PC: the command line (`cli`), the paper's tasks as simulations behind one task
//! contract (`sim`, one file or folder per task), learners and baselines behind one learner
//! contract (`learn`), the one study runner over any task and learner (`study`), the link to a
//! board (`link`), and result files and plots (`report`).
#![deny(missing_docs)]

pub mod cli;
pub mod learn;
pub mod link;
pub mod report;
pub mod robot_urdf;
pub mod sim;
pub mod study;
