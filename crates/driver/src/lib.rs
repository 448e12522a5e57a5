//! dempar's driver: case files, both engines' runs, their results, the comparison and the
//! report. Data flows one way: `case` -> `runs` (ours, and YADE through `yade`) -> `results`
//! -> `compare` -> `report`; `cli` is the command line over `runs`.

// `!(a > b)` on floats is meant: a NaN takes the branch that YADE's `if (a > b)` leaves it in,
// or fails a check of the input (a `partial_cmp` would hide which way it goes).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod case;
pub mod cli;
pub mod compare;
pub mod error;
pub mod fsutil;
pub mod interrupt;
pub mod report;
pub mod results;
pub mod runs;
pub mod yade;

/// Our engine's version, as results record it.
pub const ENGINE_VERSION: &str = env!("CARGO_PKG_VERSION");
