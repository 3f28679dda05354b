//! The contents of section 5.4.9's backjumping protocol (ontology
//! [`crate::subtree::ALLOCATION_ONTOLOGY`], beside the subtree allocation protocol): plain
//! types that read and write SL expressions. The delegation agent sends and serves them
//! (`delegation/backjump.rs`); the search's side is `rade_allocate::FailurePoint`.
//!
//! "The protocol is based on the FIPA-request protocol. The *request* message contains an
//! activation message, sent to the *failure point allocator*, an *inform* message containing
//! an *allocation failed* or *allocation succeed* is returned" (section 5.4.9):
//!
//! ```text
//! (activate-failure-point :handle H :failure-point tau4 :disconnected (tau1 tau2 tau3))
//!     answered (allocation-succeeded :failure-point tau4)
//!           or (allocation-failed :failure-point tau4)
//! ```
//!
//! `:handle` is the failure point allocator's job, as it gave it in the answer that
//! reported the failure point; the allocator answers anyone who names it (the failure
//! point is reported up the tree of delegators, and any of them may run a level of Search
//! Upwards). When Search Downwards locates the backjump point in a branch another platform
//! is in charge of, that platform searches downwards there, asking the failure point
//! allocator itself:
//!
//! ```text
//! (search-downwards :handle HD :branch tau1 :failure-point tau4 :allocator P0
//!                   :allocator-handle H :disconnected (tau5))
//!     answered (backjump-point :node tau2 :work (...))   or (backjump-point :node none ...)
//! ```
//!
//! A subtree's allocator whose Search Upwards left its part of the TST reports the failure
//! point in its answer to `allocate-subtree` or `activate` (see [`crate::subtree`]):
//! `(allocation-failed :failure-point tau4 :disconnected (...) :allocator P1
//! :allocator-handle H :handle HS :work (...))`, `:handle` being its own job (for the
//! release) and `:allocator` the failure point allocator's platform (itself, or one below
//! that reported to it).

use rade_acl::{content, Expr};

use crate::subtree::{number, read_names, read_work, word_list, work_expr, Extra};
use rade_allocate::Counters;

/// `(activate-failure-point ...)`: can the failure point be allocated with these nodes'
/// allocations disconnected?
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FitsQuestion {
    pub handle: u64,
    pub failure: String,
    pub disconnected: Vec<String>,
}

impl FitsQuestion {
    pub fn to_act(&self) -> Expr {
        Expr::list([
            Expr::word("activate-failure-point"),
            Expr::word(":handle"),
            Expr::Num(self.handle.to_string()),
            Expr::word(":failure-point"),
            Expr::word(self.failure.clone()),
            Expr::word(":disconnected"),
            word_list(&self.disconnected),
        ])
    }

    pub fn from_act(act: &Expr) -> Result<Self, String> {
        let f = act
            .frame()
            .filter(|f| f.is("activate-failure-point"))
            .ok_or("not an (activate-failure-point ...) act")?;
        Ok(FitsQuestion {
            handle: handle(&f, "handle")?,
            failure: word(&f, "failure-point")?,
            disconnected: read_names(f.slot("disconnected"), "disconnected")?,
        })
    }
}

/// The failure point allocator's answer: `(allocation-succeeded :failure-point N)` or
/// `(allocation-failed :failure-point N)`.
pub fn fits_answer(failure: &str, fits: bool) -> Expr {
    Expr::list([
        Expr::word(if fits {
            "allocation-succeeded"
        } else {
            "allocation-failed"
        }),
        Expr::word(":failure-point"),
        Expr::word(failure.to_string()),
    ])
}

/// Reads the failure point allocator's `inform`: whether the failure point fits.
pub fn read_fits_answer(content_text: &str, failure: &str) -> Result<bool, String> {
    let v = result_value(content_text)?;
    let f = frame_of(&v)?;
    let fits = if f.is("allocation-succeeded") {
        true
    } else if f.is("allocation-failed") {
        false
    } else {
        return Err(format!("{:?} is not an allocation answer", f.head));
    };
    let named = word(&f, "failure-point")?;
    if named != failure {
        return Err(format!("the answer is about {named}, not {failure}"));
    }
    Ok(fits)
}

/// `(search-downwards ...)`: locate the backjump point inside `branch`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DownwardsRequest {
    /// The asked platform's subtree job.
    pub handle: u64,
    pub branch: String,
    pub failure: String,
    /// The failure point allocator's platform and its job.
    pub allocator: String,
    pub allocator_handle: u64,
    /// Disconnected in every question.
    pub disconnected: Vec<String>,
}

impl DownwardsRequest {
    pub fn to_act(&self) -> Expr {
        Expr::list([
            Expr::word("search-downwards"),
            Expr::word(":handle"),
            Expr::Num(self.handle.to_string()),
            Expr::word(":branch"),
            Expr::word(self.branch.clone()),
            Expr::word(":failure-point"),
            Expr::word(self.failure.clone()),
            Expr::word(":allocator"),
            Expr::word(self.allocator.clone()),
            Expr::word(":allocator-handle"),
            Expr::Num(self.allocator_handle.to_string()),
            Expr::word(":disconnected"),
            word_list(&self.disconnected),
        ])
    }

    pub fn from_act(act: &Expr) -> Result<Self, String> {
        let f = act
            .frame()
            .filter(|f| f.is("search-downwards"))
            .ok_or("not a (search-downwards ...) act")?;
        Ok(DownwardsRequest {
            handle: handle(&f, "handle")?,
            branch: word(&f, "branch")?,
            failure: word(&f, "failure-point")?,
            allocator: word(&f, "allocator")?,
            allocator_handle: handle(&f, "allocator-handle")?,
            disconnected: read_names(f.slot("disconnected"), "disconnected")?,
        })
    }
}

/// `(backjump-point :node N :work (...))` (`None`: `:node none`, no point located).
pub fn backjump_point_answer(node: Option<&str>, work: &Counters, extra: &Extra) -> Expr {
    Expr::list([
        Expr::word("backjump-point"),
        Expr::word(":node"),
        Expr::word(node.unwrap_or("none").to_string()),
        Expr::word(":work"),
        work_expr(work, extra),
    ])
}

/// Reads a `(backjump-point ...)` answer.
pub fn read_backjump_point(
    content_text: &str,
) -> Result<(Option<String>, Counters, Extra), String> {
    let v = result_value(content_text)?;
    let f = frame_of(&v)?;
    if !f.is("backjump-point") {
        return Err(format!("{:?} is not a backjump point", f.head));
    }
    let node = word(&f, "node")?;
    let (work, extra) = read_work(f.slot("work"))?;
    Ok(((node != "none").then_some(node), work, extra))
}

/// The value of an `inform`'s `((result (action ...) value))`.
fn result_value(content_text: &str) -> Result<Expr, String> {
    let terms = content::terms(content_text).map_err(|e| e.to_string())?;
    terms
        .into_iter()
        .next()
        .and_then(|t| match t {
            Expr::List(l) => l.into_iter().last(),
            _ => None,
        })
        .ok_or_else(|| "the answer is not (result (action ...) value)".into())
}

fn frame_of(v: &Expr) -> Result<rade_acl::expr::Frame<'_>, String> {
    v.frame()
        .ok_or_else(|| "the answer's value is not an act".into())
}

fn word(f: &rade_acl::expr::Frame<'_>, slot: &str) -> Result<String, String> {
    f.slot(slot)
        .and_then(Expr::as_text)
        .map(str::to_string)
        .ok_or_else(|| format!(":{slot} is missing or not a word"))
}

fn handle(f: &rade_acl::expr::Frame<'_>, slot: &str) -> Result<u64, String> {
    number(f, slot)?
        .and_then(|h| u64::try_from(h).ok())
        .ok_or_else(|| format!(":{slot} is missing"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rade_acl::AgentId;

    #[test]
    fn questions_and_answers_read_back_what_was_written() {
        let q = FitsQuestion {
            handle: 7,
            failure: "tau4".into(),
            disconnected: vec!["tau1".into(), "tau2".into()],
        };
        assert_eq!(FitsQuestion::from_act(&q.to_act()), Ok(q.clone()));
        let action = content::action(&AgentId::new("P1-delegation@x"), q.to_act());
        for fits in [true, false] {
            let text = content::result(&action, fits_answer("tau4", fits));
            assert_eq!(read_fits_answer(&text, "tau4"), Ok(fits));
            let e = read_fits_answer(&text, "tau3").expect_err("about another node");
            assert!(e.contains("tau4"), "{e}");
        }
        let r = DownwardsRequest {
            handle: 3,
            branch: "tau1".into(),
            failure: "tau4".into(),
            allocator: "P0".into(),
            allocator_handle: 9,
            disconnected: vec![],
        };
        assert_eq!(DownwardsRequest::from_act(&r.to_act()), Ok(r.clone()));
        let work = Counters {
            failure_point_activations: 2,
            ..Default::default()
        };
        let extra = Extra::default();
        let action = content::action(&AgentId::new("P1-delegation@x"), r.to_act());
        for point in [Some("tau2"), None] {
            let text = content::result(&action, backjump_point_answer(point, &work, &extra));
            assert_eq!(
                read_backjump_point(&text),
                Ok((point.map(str::to_string), work, extra))
            );
        }
    }

    #[test]
    fn bad_contents_say_what_is_wrong() {
        let act = |s: &str| content::terms(s).expect("parses").remove(0);
        let e = FitsQuestion::from_act(&act("(activate-failure-point :failure-point tau4)"))
            .expect_err("an error");
        assert!(e.contains(":handle"), "{e}");
        let e = FitsQuestion::from_act(&act(
            "(activate-failure-point :handle 1 :failure-point tau4 :disconnected x)",
        ))
        .expect_err("an error");
        assert!(e.contains(":disconnected"), "{e}");
        let e = DownwardsRequest::from_act(&act("(search-downwards :handle 1 :branch tau1)"))
            .expect_err("an error");
        assert!(e.contains(":failure-point"), "{e}");
        let e = read_backjump_point("((result x (allocation-failed)))").expect_err("an error");
        assert!(e.contains("not a backjump point"), "{e}");
        let e = read_fits_answer("((result x (backjump-point :node a)))", "a").expect_err("no");
        assert!(e.contains("not an allocation answer"), "{e}");
    }
}
