//! Robot table tennis (paper sec. 3.3, Fig. 11-15): a simulated Barrett WAM hits balls served
//! by a ball gun, with 15 hitting meta-parameters learned over a 6-D ball state.

pub mod ball;
pub mod table;
