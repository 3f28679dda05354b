//! What a platform's legacy system does: the trait the execution agent runs elementary
//! actions through (`rade_agents::execution`), implemented by the simulated UAVs of
//! `rade_platforms::legacy`. Here, beside [`crate::PlatformModel`], so that platforms
//! implement both without knowing the agents.

use crate::Node;

/// What the legacy system did with an elementary action.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LeafRun {
    /// It ran: its actual end and the parameters used.
    Done {
        end: i64,
        parameters: Vec<(String, String)>,
    },
    /// It could not be done, and why.
    Failed { at: i64, reason: String },
    /// It ran, but even at its best (its fastest speed) it ends past the window, at `end`:
    /// done if the mission's monitor lets the delay stand (thesis section 4.2, step 4),
    /// failed at the window's end otherwise; `reason` says how late and why.
    Late {
        end: i64,
        parameters: Vec<(String, String)>,
        reason: String,
    },
}

/// A platform's legacy system, which runs elementary actions (thesis section 5.1: the
/// platform's own software, below the delegation framework).
pub trait LegacySystem: Send {
    /// Runs elementary `node` from virtual time `start` after this platform's `history`
    /// (its tasks executed before, in order), with `window` time steps left until the end
    /// it booked (`planned` steps were booked; `booked` are the parameters it booked with):
    /// what it did. A platform may change its own parameters (fly faster within its range)
    /// to end within the window; if it cannot, the action fails, or, if the system can go
    /// on past its booked end, ends [`LeafRun::Late`].
    fn run(
        &mut self,
        node: &Node,
        history: &[Node],
        start: i64,
        window: i64,
        planned: i64,
        booked: &[(String, String)],
    ) -> LeafRun;

    /// The action [`LegacySystem::run`] said would end [`LeafRun::Late`] went on to its
    /// late end (the mission's monitor let the delay stand): the platform is where the
    /// action leaves it. Not called when the delay is refused (the action fails, as if it
    /// had not been flown).
    fn ran_late(&mut self, _node: &Node) {}

    /// The virtual time from which the platform is lost (it stops answering), if it is.
    fn lost_at(&self) -> Option<i64> {
        None
    }
}
