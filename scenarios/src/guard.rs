//! Bounds on a whole run of `rade` (issue 24): its memory, and, for the commands with a
//! `--time-limit`, its wall time. A thread samples the process every 50 ms; when the
//! resident memory passes the limit (`--memory-limit`, default three quarters of the
//! machine's memory), or the run passes its time limit and grace (the search and the
//! solvers keep their own deadline; this catches the phases that do not look at one:
//! reading, starting a team of agents, a solver's setup), it prints what was hit and how
//! far the run had got, and ends the process with exit status 3, the status of a run a
//! limit stopped. Under `ulimit -v` it also stops the run at two thirds of that limit, before
//! an allocation past it aborts the process. Not a kernel limit: memory can grow past it by
//! what 50 ms allocate (one allocation larger than a third of the address space still
//! aborts).

use std::time::Duration;

/// The exit status of a run a limit stopped.
pub const STOPPED: i32 = 3;

/// Resident memory of this process in bytes (Linux `/proc/self/statm`), if known.
pub fn resident() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

/// Virtual memory of this process in bytes (`/proc/self/statm`), if known.
pub fn virtual_size() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().next()?.parse().ok()?;
    Some(pages * 4096)
}

/// The soft limit on this process's address space (`ulimit -v`), if one is set.
pub fn address_space_limit() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max address space"))?;
    line.split_whitespace().nth(3)?.parse().ok()
}

/// The machine's memory in bytes (`/proc/meminfo`), if known.
pub fn machine_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The default memory limit: three quarters of the machine's memory (none if unknown).
pub fn default_memory_limit() -> Option<u64> {
    machine_memory().map(|m| m / 4 * 3)
}

/// What the guard watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Resident bytes the run may use.
    pub memory: Option<u64>,
    /// When the run must have ended, from [`crate::started`] ([`time_bound`] of its
    /// `--time-limit`).
    pub time: Option<Duration>,
}

/// The grace a run gets past its `--time-limit` before the guard stops it: the limit
/// bounds the search, and what follows it (the DisCSP check, the report) needs a moment.
pub fn grace(limit: Duration) -> Duration {
    (limit / 5).max(Duration::from_secs(5))
}

/// Starts the guard thread for `limits` (nothing if neither is set); `what` names the
/// run in the message.
pub fn watch(limits: Limits, what: String) {
    let address_space = address_space_limit();
    if limits.memory.is_none() && limits.time.is_none() && address_space.is_none() {
        return;
    }
    let spawned = std::thread::Builder::new()
        .name("rade-guard".into())
        .spawn(move || loop {
            std::thread::sleep(Duration::from_millis(50));
            // Under `ulimit -v` an allocation past it aborts the process: stop first, at
            // two thirds of it (a growing vector's next step is half of what it holds).
            if let (Some(limit), Some(now)) = (address_space, virtual_size()) {
                if now > limit / 3 * 2 {
                    stop(&format!(
                        "{what}: stopped near the address-space limit: {} MB of virtual \
                         memory, the limit (ulimit -v) is {} MB",
                        now >> 20,
                        limit >> 20
                    ));
                }
            }
            if let (Some(limit), Some(now)) = (limits.memory, resident()) {
                if now > limit {
                    stop(&format!(
                        "{what}: stopped at the memory limit: {} MB resident, the limit is {} MB \
                         (--memory-limit MB sets it)",
                        now >> 20,
                        limit >> 20
                    ));
                }
            }
            if let Some(limit) = limits.time {
                let elapsed = crate::started().elapsed();
                if elapsed > limit {
                    stop(&format!(
                        "{what}: stopped at the time limit: {:.1} s since the run began, past \
                         its --time-limit and the grace after it ({:.1} s in all)",
                        elapsed.as_secs_f64(),
                        limit.as_secs_f64()
                    ));
                }
            }
        });
    if let Err(e) = spawned {
        eprintln!("rade: cannot watch the run's limits: {e}");
    }
}

/// Says why and ends the process (stderr may be closed: the message is then lost, the
/// exit status is not).
fn stop(message: &str) -> ! {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{message}");
    std::process::exit(STOPPED)
}

/// The deadline of a run with `--time-limit` `limit`: the limit plus its grace.
pub fn time_bound(limit: Duration) -> Duration {
    limit + grace(limit)
}

/// Reads `--memory-limit` (MB; 0: none) into bytes, the default if not given.
pub fn memory_limit(mb: Option<u64>) -> Option<u64> {
    match mb {
        Some(0) => None,
        Some(mb) => Some(mb.saturating_mul(1 << 20)),
        None => default_memory_limit(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_process_has_a_resident_size_and_the_machine_a_memory() {
        let r = resident().expect("Linux /proc");
        assert!(r > 1 << 20, "{r}");
        let m = machine_memory().expect("Linux /proc");
        assert!(m > r);
        assert_eq!(default_memory_limit(), Some(m / 4 * 3));
    }

    #[test]
    fn the_grace_is_five_seconds_or_a_fifth() {
        assert_eq!(grace(Duration::from_secs(2)), Duration::from_secs(5));
        assert_eq!(grace(Duration::from_secs(60)), Duration::from_secs(12));
        assert_eq!(time_bound(Duration::from_secs(60)), Duration::from_secs(72));
    }
}
