//! dempar's driver: case files, the YADE bridge, our engine's runner, and the comparison.

pub mod bench;
pub mod case;
pub mod compare;
pub mod error;
pub mod fsutil;
pub mod hard_cases;
pub mod loadtest;
pub mod parity;
pub mod references;
pub mod report;
pub mod run;
pub mod specimen;
pub mod svg;
pub mod sweep;
pub mod table;
pub mod trace;
pub mod validate;
pub mod yade;
