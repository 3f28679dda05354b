//! The `rade` command and the programs built on the whole stack: ACL tools, the trace
//! checker, the Contract Net demonstration and the messaging benchmark.
//!
//! Binaries only wire the layers below together; what is reusable lives in those layers.
//! `anyhow` is allowed here and nowhere below.

pub mod allocate;
pub mod baseline;
pub mod bench;
pub mod bench_constraints;
pub mod cnet;
pub mod execute;
pub mod offers;
pub mod report_check;
pub mod study;
pub mod supply;
