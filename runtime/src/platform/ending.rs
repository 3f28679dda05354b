//! Ending a platform: [`Platform::shutdown_and_wait`], which returns once every takedown
//! ran, and [`Platform::run_until_done`], which first waits for every agent but the
//! services ([`Platform::mark_service`]) to end by itself.

use std::sync::Arc;
use std::time::Duration;

use super::{Platform, ShutdownError};

impl Platform {
    /// [`Platform::shutdown`], then waits, for at most `deadline` in all, until every agent
    /// has ended with its takedown run. The error names the agents still running.
    pub async fn shutdown_and_wait(&self, deadline: Duration) -> Result<(), ShutdownError> {
        let endings: Vec<(String, Arc<crate::handle::Ending>)> = self
            .inner
            .directory
            .iter()
            .map(|e| (e.aid.name.clone(), e.ending.clone()))
            .collect();
        self.shutdown();
        let until = std::time::Instant::now() + deadline;
        let mut running = Vec::new();
        for (name, ending) in endings {
            let left = until.saturating_duration_since(std::time::Instant::now());
            if !ending.wait(left).await {
                running.push(name);
            }
        }
        if running.is_empty() {
            self.stop_pool();
            Ok(())
        } else {
            Err(ShutdownError { deadline, running })
        }
    }

    /// Marks the agent `local_name` as one of the platform's services: an agent that serves
    /// others and does not end by itself, which [`Platform::run_until_done`] does not wait
    /// for. The AMS is one; `rade_df::start` marks the DF.
    pub fn mark_service(&self, local_name: &str) {
        if let Ok(mut s) = self.inner.services.write() {
            s.insert(local_name.to_string());
        }
    }

    /// Runs until every agent but the services ([`Platform::mark_service`]) has ended,
    /// agents started meanwhile included, then shuts the platform down and waits for the
    /// services' takedowns: the `main` of a program whose agents finish by themselves. At
    /// most `deadline` in all; if it passes first, the platform is left running and the
    /// error names the agents that were (call [`Platform::shutdown_and_wait`] to stop them).
    pub async fn run_until_done(&self, deadline: Duration) -> Result<(), ShutdownError> {
        let until = std::time::Instant::now() + deadline;
        loop {
            let waiting: Vec<(String, Arc<crate::handle::Ending>)> = {
                let services = self
                    .inner
                    .services
                    .read()
                    .map(|s| s.clone())
                    .unwrap_or_default();
                self.inner
                    .directory
                    .iter()
                    .filter(|e| !services.contains(e.aid.local_name()) && !e.ending.ended())
                    .map(|e| (e.aid.name.clone(), e.ending.clone()))
                    .collect()
            };
            let Some((_, first)) = waiting.first() else {
                break;
            };
            let left = until.saturating_duration_since(std::time::Instant::now());
            if !first.wait(left).await {
                return Err(ShutdownError {
                    deadline,
                    running: waiting.into_iter().map(|(n, _)| n).collect(),
                });
            }
        }
        let left = until.saturating_duration_since(std::time::Instant::now());
        self.shutdown_and_wait(left).await
    }
}
