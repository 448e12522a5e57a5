//! dempar's driver: case files, both engines' runs, their results, the comparison and the
//! report. Data flows one way: `case` -> `runs` (ours, and YADE through `yade`) -> `results`
//! -> `compare` -> `report`; `cli` is the command line over `runs`.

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
