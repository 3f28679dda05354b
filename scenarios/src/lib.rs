//! The `rade` command and the programs built on the whole stack: ACL tools, the trace
//! checker, the Contract Net demonstration and the messaging benchmark.
//!
//! Binaries only wire the layers below together; what is reusable lives in those layers.
//! `anyhow` is allowed here and nowhere below.

pub mod allocate;
pub mod baseline;
pub mod bench;
pub mod bench_constraints;
pub mod bench_load;
pub mod cnet;
pub mod distributed;
pub mod execute;
pub mod guard;
pub mod node;
pub mod offers;
pub mod profile;
pub mod report_check;
pub mod study;
pub mod supply;

/// When this run of the program began (the first call; `rade`'s `main` makes it the
/// first thing it does): `--time-limit` counts from here, so reading and checking the
/// input are inside it.
pub fn started() -> std::time::Instant {
    static STARTED: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    *STARTED.get_or_init(std::time::Instant::now)
}

/// What is left of a time limit counted from [`started`].
pub fn time_left(limit: std::time::Duration) -> std::time::Duration {
    limit.saturating_sub(started().elapsed())
}
