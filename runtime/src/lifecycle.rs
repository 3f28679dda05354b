//! The FIPA agent life cycle (SC00023K) as the AMS keeps it: the states ([`AgentState`]),
//! the transitions ([`Transition`]) and their table ([`AgentState::apply`]), and the errors
//! of agent management ([`AmsError`]). Plain values, shared by the AMS (`ams.rs`), the
//! platform's directory and the agent actor, which reports its own transitions.

use std::fmt;

/// The FIPA agent platform life-cycle states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AgentState {
    /// Created; `setup` has not run yet.
    Initiated,
    /// Running and receiving messages.
    Active,
    /// Stopped by the AMS; messages are kept until it resumes.
    Suspended,
    /// Idle until a message or a wake-up; a message wakes it.
    Waiting,
    /// Gone; messages to it fail.
    Deleted,
}

impl AgentState {
    /// The FIPA name (`active`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            AgentState::Initiated => "initiated",
            AgentState::Active => "active",
            AgentState::Suspended => "suspended",
            AgentState::Waiting => "waiting",
            AgentState::Deleted => "deleted",
        }
    }

    /// Looks a FIPA name up.
    pub fn from_name(s: &str) -> Option<AgentState> {
        [
            AgentState::Initiated,
            AgentState::Active,
            AgentState::Suspended,
            AgentState::Waiting,
            AgentState::Deleted,
        ]
        .into_iter()
        .find(|st| st.as_str().eq_ignore_ascii_case(s))
    }

    /// Applies a transition, or says why it is not allowed from this state.
    pub fn apply(self, t: Transition) -> Result<AgentState, AmsError> {
        use AgentState as S;
        use Transition as T;
        let next = match (self, t) {
            (S::Initiated, T::Invoke) => S::Active,
            (S::Active | S::Waiting, T::Suspend) => S::Suspended,
            (S::Suspended, T::Resume) => S::Active,
            (S::Active, T::Wait) => S::Waiting,
            (S::Waiting, T::WakeUp) => S::Active,
            (s, T::Destroy | T::Quit) if s != S::Deleted => S::Deleted,
            (from, t) => {
                return Err(AmsError::IllegalTransition {
                    from,
                    transition: t,
                })
            }
        };
        Ok(next)
    }
}

impl fmt::Display for AgentState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The FIPA life-cycle transitions (mobility's move/execute are not supported).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Transition {
    /// Initiated → Active: the agent starts.
    Invoke,
    /// Active → Suspended (by the AMS).
    Suspend,
    /// Suspended → Active.
    Resume,
    /// Active → Waiting (the agent waits for a message).
    Wait,
    /// Waiting → Active (a message arrived).
    WakeUp,
    /// Forced deletion by the AMS.
    Destroy,
    /// The agent ends itself.
    Quit,
}

/// Errors of agent management.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum AmsError {
    /// The name is taken.
    #[error("an agent named {0} is already registered")]
    AlreadyRegistered(String),
    /// No agent has this name.
    #[error("no agent named {0} is registered")]
    NotRegistered(String),
    /// The name is not an SL word.
    #[error("agent names must be non-empty words without white space or parentheses: {0:?}")]
    BadName(String),
    /// The life cycle does not allow this transition from this state.
    #[error("transition {transition:?} is not allowed from state {from}")]
    IllegalTransition {
        /// The agent's state.
        from: AgentState,
        /// The transition asked for.
        transition: Transition,
    },
    /// The platform was shut down: no new agents.
    #[error("the agent platform is shut down")]
    ShutDown,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn life_cycle_table() {
        use AgentState as S;
        use Transition as T;
        assert_eq!(S::Initiated.apply(T::Invoke), Ok(S::Active));
        assert_eq!(S::Active.apply(T::Suspend), Ok(S::Suspended));
        assert_eq!(S::Waiting.apply(T::Suspend), Ok(S::Suspended));
        assert_eq!(S::Suspended.apply(T::Resume), Ok(S::Active));
        assert_eq!(S::Active.apply(T::Wait), Ok(S::Waiting));
        assert_eq!(S::Waiting.apply(T::WakeUp), Ok(S::Active));
        assert_eq!(S::Suspended.apply(T::Destroy), Ok(S::Deleted));
        assert!(S::Active.apply(T::Resume).is_err());
        assert!(S::Initiated.apply(T::Suspend).is_err());
        assert!(S::Deleted.apply(T::Quit).is_err());
    }
}
