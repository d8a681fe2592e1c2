//! # metaprim-host
//!
//! metaprim on a PC: the command line (`cli`), the paper's tasks as simulations (`sim`, one file
//! per task), learners and baselines and the experiment runner (`learn`), the link to a board
//! (`link`), and result files and plots (`report`).
#![deny(missing_docs)]

pub mod cli;
pub mod learn;
pub mod link;
pub mod report;
pub mod robot_urdf;
pub mod sim;
