//! Liveness by leases: which nodes are alive, found from their heartbeats, never guessed
//! from how long an answer takes.
//!
//! A *node* is the set of agents one robotic platform (or operator station) runs: in one
//! process every node of the team, in distributed mode one node per process. Each node
//! holds a lease that its heartbeats renew; a node whose lease runs out is *lost*, for good
//! (a node that beats again later is not taken back: its old work has been repaired around,
//! [`Liveness::beat`] says so and the caller fences it).
//!
//! The beats of this process's own nodes come from the platform's keeper thread, not from
//! the agents' arbiters, so a handler that is busy (or a machine that is loaded) does not
//! stop them; a node stops beating when it is [`Liveness::silence`]d (fault injection: the
//! platform is lost) or when its process stops (another process's nodes, beating over a
//! transport). A keeper that itself ran late (the whole machine stalled: a loaded machine,
//! a debugger) does not count its own lateness against anyone: every lease is extended by
//! the time the keeper could not watch ([`Liveness::tick`]). So a busy machine alone never
//! makes a node lost.
//!
//! This type is plain (no threads, no clock of its own): the platform drives it.

use std::time::{Duration, Instant};

use dashmap::DashMap;

/// How long a lease lasts and how often nodes beat.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LivenessConfig {
    /// A node that has not beaten for this long is lost (1 s by default, the same at every
    /// depth of a TST: nothing waits less because it is deeper).
    pub lease: Duration,
    /// How often a node beats and the keeper looks (a quarter of the lease by default).
    pub beat: Duration,
}

impl Default for LivenessConfig {
    fn default() -> Self {
        LivenessConfig::with_lease(Duration::from_secs(1))
    }
}

impl LivenessConfig {
    /// A lease of `lease`, beating four times within it.
    pub fn with_lease(lease: Duration) -> Self {
        let lease = lease.max(Duration::from_millis(4));
        LivenessConfig {
            lease,
            beat: lease / 4,
        }
    }
}

#[derive(Debug, Clone)]
struct Lease {
    last: Instant,
    local: bool,
    silenced: bool,
    lost: bool,
}

/// A node found lost by [`Liveness::tick`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Lost {
    /// The node.
    pub node: String,
    /// Why, for the failures its conversations end with.
    pub why: String,
}

/// The leases of every node this process knows of.
#[derive(Debug)]
pub struct Liveness {
    config: LivenessConfig,
    leases: DashMap<String, Lease>,
    /// The transport cannot hear other processes (its connection is down): their silence
    /// is not theirs, so their leases are held until it hears again.
    blind: std::sync::atomic::AtomicBool,
}

impl Liveness {
    /// No nodes yet.
    pub fn new(config: LivenessConfig) -> Self {
        Liveness {
            config,
            leases: DashMap::new(),
            blind: std::sync::atomic::AtomicBool::new(false),
        }
    }

    /// The lease and beat period.
    pub fn config(&self) -> LivenessConfig {
        self.config
    }

    /// A node of this process: it beats as long as it is not silenced.
    pub fn host(&self, node: &str, now: Instant) {
        self.leases.entry(node.to_string()).or_insert(Lease {
            last: now,
            local: true,
            silenced: false,
            lost: false,
        });
    }

    /// A heartbeat from a node of another process. Returns false if that node was already
    /// found lost: it is not taken back (its work was repaired around), and the caller
    /// should tell it so.
    pub fn beat(&self, node: &str, now: Instant) -> bool {
        let mut e = self.leases.entry(node.to_string()).or_insert(Lease {
            last: now,
            local: false,
            silenced: false,
            lost: false,
        });
        if e.lost {
            return false;
        }
        e.last = now;
        true
    }

    /// Stops a node of this process beating: from now on it is as if its platform were
    /// gone, and it is found lost one lease later. For fault injection.
    pub fn silence(&self, node: &str) {
        if let Some(mut e) = self.leases.get_mut(node) {
            e.silenced = true;
        }
    }

    /// The transport's connection is down (`true`) or back (`false`): while it is down, no
    /// other process's node is found lost for its silence.
    pub fn set_blind(&self, blind: bool) {
        self.blind.store(blind, std::sync::atomic::Ordering::SeqCst);
    }

    /// This process's nodes that beat now (not silenced, not lost): what a transport
    /// announces to the others.
    pub fn beating(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .leases
            .iter()
            .filter(|e| e.local && !e.silenced && !e.lost)
            .map(|e| e.key().clone())
            .collect();
        v.sort();
        v
    }

    /// Whether this process hosts any node.
    pub fn hosts_any(&self) -> bool {
        self.leases.iter().any(|e| e.local)
    }

    /// Whether `node` is one of this process's.
    pub fn is_local(&self, node: &str) -> bool {
        self.leases.get(node).is_some_and(|e| e.local)
    }

    /// Undoes [`Liveness::silence`] of a node not found lost yet: it beats again (a fault
    /// that stops the node's process some other way takes over from the silence).
    pub fn resume(&self, node: &str) {
        if let Some(mut e) = self.leases.get_mut(node) {
            if !e.lost {
                e.silenced = false;
            }
        }
    }

    /// Whether `node` was found lost.
    pub fn is_lost(&self, node: &str) -> bool {
        self.leases.get(node).is_some_and(|e| e.lost)
    }

    /// Whether `node` is known and not lost.
    pub fn is_alive(&self, node: &str) -> bool {
        self.leases.get(node).is_some_and(|e| !e.lost)
    }

    /// Marks `node` lost now (a transport that learnt it for sure, say its process
    /// exited). Returns true if it was not lost before.
    pub fn declare_lost(&self, node: &str) -> bool {
        match self.leases.get_mut(node) {
            Some(mut e) if !e.lost => {
                e.lost = true;
                true
            }
            _ => false,
        }
    }

    /// The keeper's turn at `now`, `late` after it meant to run (how long the machine kept
    /// it from watching): beats this process's nodes, extends every lease by `late`, and
    /// returns the nodes whose lease ran out, each once.
    pub fn tick(&self, now: Instant, late: Duration) -> Vec<Lost> {
        let mut lost = Vec::new();
        let blind = self.blind.load(std::sync::atomic::Ordering::SeqCst);
        for mut e in self.leases.iter_mut() {
            if e.lost {
                continue;
            }
            if (e.local && !e.silenced) || (blind && !e.local) {
                e.last = now;
                continue;
            }
            // The keeper's own stall is nobody's fault.
            e.last = e.last.checked_add(late).unwrap_or(e.last).min(now);
            let silent_for = now.saturating_duration_since(e.last);
            if silent_for > self.config.lease {
                e.lost = true;
                lost.push(Lost {
                    node: e.key().clone(),
                    // No wall-clock figure: what a loss says must not depend on how busy
                    // the machine was.
                    why: format!(
                        "{} lost: no heartbeat within its lease of {:.1} s",
                        e.key(),
                        self.config.lease.as_secs_f64()
                    ),
                });
            }
        }
        lost.sort_by(|a, b| a.node.cmp(&b.node));
        lost
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn a_local_node_is_never_lost_until_silenced_then_after_one_lease() {
        let l = Liveness::new(LivenessConfig::with_lease(ms(1000)));
        let t0 = Instant::now();
        l.host("P0", t0);
        for i in 1..=20 {
            assert!(l.tick(t0 + ms(250 * i), Duration::ZERO).is_empty());
        }
        l.silence("P0");
        let t1 = t0 + ms(5000);
        assert!(l.tick(t1 + ms(900), Duration::ZERO).is_empty());
        let lost = l.tick(t1 + ms(1300), Duration::ZERO);
        assert_eq!(lost.len(), 1, "{lost:?}");
        assert!(lost[0].why.contains("P0 lost"), "{}", lost[0].why);
        assert!(l.is_lost("P0"));
        // Reported once.
        assert!(l.tick(t1 + ms(3000), Duration::ZERO).is_empty());
    }

    #[test]
    fn a_remote_node_is_lost_when_its_beats_stop_and_not_taken_back() {
        let l = Liveness::new(LivenessConfig::with_lease(ms(1000)));
        let t0 = Instant::now();
        assert!(l.beat("P1", t0));
        assert!(l.tick(t0 + ms(800), Duration::ZERO).is_empty());
        assert!(l.beat("P1", t0 + ms(900)));
        assert!(l.tick(t0 + ms(1800), Duration::ZERO).is_empty());
        assert_eq!(l.tick(t0 + ms(2000), Duration::ZERO).len(), 1);
        assert!(!l.beat("P1", t0 + ms(2100)), "a lost node is fenced");
        assert!(l.is_lost("P1"));
    }

    #[test]
    fn the_keepers_own_stall_does_not_count_against_a_node() {
        let l = Liveness::new(LivenessConfig::with_lease(ms(1000)));
        let t0 = Instant::now();
        l.beat("P1", t0);
        // The machine stalled for 5 s: the keeper ran 5 s late, and so did the beats.
        assert!(l.tick(t0 + ms(5200), ms(5000)).is_empty());
        // With no beat after the stall, the lease runs out one lease later.
        assert!(l.tick(t0 + ms(5900), Duration::ZERO).is_empty());
        assert_eq!(l.tick(t0 + ms(6300), Duration::ZERO).len(), 1);
    }

    #[test]
    fn while_blind_no_remote_node_is_lost() {
        let l = Liveness::new(LivenessConfig::with_lease(ms(1000)));
        let t0 = Instant::now();
        l.beat("P1", t0);
        l.set_blind(true);
        assert!(l.tick(t0 + ms(5000), Duration::ZERO).is_empty());
        l.set_blind(false);
        assert!(l.tick(t0 + ms(5500), Duration::ZERO).is_empty());
        assert_eq!(l.tick(t0 + ms(6100), Duration::ZERO).len(), 1);
    }

    #[test]
    fn declared_lost_is_reported_once() {
        let l = Liveness::new(LivenessConfig::default());
        let t0 = Instant::now();
        l.beat("P2", t0);
        assert!(l.declare_lost("P2"));
        assert!(!l.declare_lost("P2"));
        assert!(!l.declare_lost("nobody"));
        assert!(l.tick(t0 + ms(5000), Duration::ZERO).is_empty());
    }
}
