//! Figures: the paper's plots as PNG, drawn from the result files a study wrote (the files
//! themselves are the study crate's, `metaprim_study::files`).
//!
//! - [`plot`] / [`plot_darts`] / [`plot_tt`] / [`plot_game`]: the paper's figures as PNG.
//! - [`plot_illustrate`]: figures computed from the library (Fig. 3, Fig. 24).

pub mod plot;
pub mod plot_darts;
pub mod plot_game;
pub mod plot_illustrate;
pub mod plot_tt;

pub use metaprim_study::files::*;
