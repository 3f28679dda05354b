//! The contents of the subtree allocation protocol (ontology [`ALLOCATION_ONTOLOGY`]): how
//! a delegator asks the platform it allocated a composite node to allocate that node's
//! subtree, how a *subtree activation* asks for the next allocation of it, and the answers.
//! A subtree activation is rade's, not section 5.4.9's backjumping protocol: it goes from a
//! delegator to the allocator of a subtree it delegated, with the conflict that picked that
//! subtree (or the backjump point located inside it), and asks for the subtree's next
//! allocation; section 5.4.9's activation goes from the platform running Search
//! Upwards/Downwards to the *failure point allocator*, asking whether the failure point can
//! be allocated with parts of the network disconnected ([`crate::backjumping`], used with
//! `search-up-down`). Plain types that read and write SL expressions; the delegation agent
//! (`rade_agents::delegation`) sends and serves them.
//!
//! All three are `fipa-request`s answered by `inform` (an allocation found, or stopped) or
//! `refuse` (none fits: `allocation-failed` is the refusal's reason, as section 6.4's
//! platform refuses a relay it cannot take), as section 5.4.9's protocol "is based on the
//! FIPA-request protocol":
//!
//! ```text
//! (allocate-subtree :request (allocate ...) :root N :given ((tau0 P0 none) (tau1 P1 12) ...)
//!                   [:discrepancies K] :keep MS :job "OP-delegation@rade#1"
//!                   [:fixed ((tau4 P2) ...)])
//! (activate :handle H :conflict (tau3 tau5))
//! (release :handle H)
//! ```
//!
//! `:given` is the allocation of every node up to the subtree's root in depth-first order
//! (node, platform, the leaf's stated duration or `none`); the asked platform keeps its
//! search for `:keep` milliseconds after each answer (or until released), so that
//! activations can resume it. Answers: `(allocation-succeeded :handle H :nodes (...)
//! :work (...))`, `(allocation-failed :conflict (...) :work (...))` or
//! `(allocation-stopped :work (...))`; `:work` carries the search's counters, so that the
//! delegator's report counts the work of the whole team.

use std::time::Duration;

use rade_acl::{content, Expr};

use crate::allocation::AllocateRequest;
pub(crate) use crate::slot::number;
use rade_allocate::Counters;

/// The ontology of the subtree allocation protocol.
pub const ALLOCATION_ONTOLOGY: &str = "rade-allocation";

/// One node's allocation as the protocol carries it: node, platform, a leaf's duration.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeAllocation {
    pub node: String,
    pub platform: String,
    pub duration: Option<i64>,
}

impl NodeAllocation {
    fn to_expr(&self) -> Expr {
        Expr::list([
            Expr::word(self.node.clone()),
            Expr::word(self.platform.clone()),
            match self.duration {
                Some(d) => Expr::Num(d.to_string()),
                None => Expr::word("none"),
            },
        ])
    }

    fn from_expr(e: &Expr) -> Result<Self, String> {
        let l = e.as_list().ok_or("a node allocation is not a list")?;
        let [n, p, d] = l else {
            return Err("a node allocation is (node platform duration)".into());
        };
        let text = |e: &Expr, what: &str| {
            e.as_text()
                .map(str::to_string)
                .ok_or_else(|| format!("{what} is not a word"))
        };
        let d = text(d, "the duration")?;
        Ok(NodeAllocation {
            node: text(n, "the node")?,
            platform: text(p, "the platform")?,
            duration: match d.as_str() {
                "none" => None,
                t => Some(
                    t.parse()
                        .map_err(|_| format!("duration {t:?} is not an integer"))?,
                ),
            },
        })
    }
}

fn list_of(items: &[NodeAllocation]) -> Expr {
    Expr::list(items.iter().map(NodeAllocation::to_expr))
}

fn read_list(e: Option<&Expr>, slot: &str) -> Result<Vec<NodeAllocation>, String> {
    e.and_then(Expr::as_list)
        .ok_or_else(|| format!(":{slot} is missing or not a list"))?
        .iter()
        .map(NodeAllocation::from_expr)
        .collect()
}

pub(crate) fn word_list(names: &[String]) -> Expr {
    Expr::list(names.iter().map(|n| Expr::word(n.clone())))
}

pub(crate) fn read_names(e: Option<&Expr>, slot: &str) -> Result<Vec<String>, String> {
    e.and_then(Expr::as_list)
        .ok_or_else(|| format!(":{slot} is missing or not a list"))?
        .iter()
        .map(|n| {
            n.as_text()
                .map(str::to_string)
                .ok_or_else(|| format!(":{slot} holds a non-word"))
        })
        .collect()
}

/// The allocation of a subtree, asked of the platform allocated its root.
#[derive(Debug, Clone, PartialEq)]
pub struct SubtreeRequest {
    /// The whole TST and the search's settings (strategy, backtracking, bound, time limit,
    /// lookahead, DisCSP mode).
    pub request: AllocateRequest,
    /// The subtree's root.
    pub root: String,
    /// Every node up to and including the root, in depth-first order.
    pub given: Vec<NodeAllocation>,
    pub discrepancies: Option<u32>,
    /// How long the asked platform keeps its search after an answer.
    pub keep: Duration,
    /// The delegation job this is part of (its delegator's name and number): the asked
    /// platform shares what it learns about bids among the subtree searches of one job.
    pub job: String,
    /// Nodes of the subtree that must keep a platform (node, platform): the delegator
    /// searches a neighbourhood of an allocation (see [`rade_allocate::Windows`]).
    pub fixed: Vec<(String, String)>,
}

impl SubtreeRequest {
    pub fn to_act(&self) -> Expr {
        let mut v = vec![
            Expr::word("allocate-subtree"),
            Expr::word(":request"),
            self.request.to_act(),
            Expr::word(":root"),
            Expr::word(self.root.clone()),
            Expr::word(":given"),
            list_of(&self.given),
        ];
        if let Some(k) = self.discrepancies {
            v.push(Expr::word(":discrepancies"));
            v.push(Expr::Num(k.to_string()));
        }
        v.push(Expr::word(":keep"));
        v.push(Expr::Num(self.keep.as_millis().to_string()));
        v.push(Expr::word(":job"));
        v.push(Expr::string(self.job.clone()));
        if !self.fixed.is_empty() {
            v.push(Expr::word(":fixed"));
            v.push(Expr::list(self.fixed.iter().map(|(n, p)| {
                Expr::list([Expr::word(n.clone()), Expr::word(p.clone())])
            })));
        }
        Expr::List(v)
    }

    pub fn from_act(act: &Expr) -> Result<Self, String> {
        let f = act
            .frame()
            .filter(|f| f.is("allocate-subtree"))
            .ok_or("not an (allocate-subtree ...) act")?;
        let request = AllocateRequest::from_act(f.slot("request").ok_or(":request is missing")?)
            .map_err(|e| format!(":request: {e}"))?;
        let root = f
            .slot("root")
            .and_then(Expr::as_text)
            .ok_or(":root is missing")?
            .to_string();
        let given = read_list(f.slot("given"), "given")?;
        let discrepancies =
            crate::slot::integer(&f, "discrepancies", 0, i64::from(u32::MAX))?.map(|k| k as u32);
        // Milliseconds: a request's time limit and improvement (each at most a year) and a margin.
        let keep = crate::slot::integer(&f, "keep", 0, 3 * 366 * 24 * 3600 * 1000)?;
        let keep = Duration::from_millis(keep.unwrap_or(0) as u64);
        let job = f
            .slot("job")
            .and_then(Expr::as_text)
            .ok_or(":job is missing")?
            .to_string();
        let fixed = match f.slot("fixed") {
            None => Vec::new(),
            Some(e) => e
                .as_list()
                .ok_or(":fixed is not a list")?
                .iter()
                .map(|pair| match pair.as_list() {
                    Some([n, p]) => match (n.as_text(), p.as_text()) {
                        (Some(n), Some(p)) => Ok((n.to_string(), p.to_string())),
                        _ => Err(":fixed holds a non-word".to_string()),
                    },
                    _ => Err(":fixed is ((node platform) ...)".to_string()),
                })
                .collect::<Result<_, _>>()?,
        };
        Ok(SubtreeRequest {
            request,
            root,
            given,
            discrepancies,
            keep,
            job,
            fixed,
        })
    }
}

/// `(activate :handle H :conflict (...))`: a subtree activation, to the allocator of a
/// subtree that a failure depends on, for the subtree's next allocation (not section
/// 5.4.9's failure-point activation; see the module doc).
pub fn activate_act(handle: u64, conflict: &[String]) -> Expr {
    Expr::list([
        Expr::word("activate"),
        Expr::word(":handle"),
        Expr::Num(handle.to_string()),
        Expr::word(":conflict"),
        word_list(conflict),
    ])
}

/// `(release :handle H)`: the delegator no longer needs that subtree's search.
pub fn release_act(handle: u64) -> Expr {
    Expr::list([
        Expr::word("release"),
        Expr::word(":handle"),
        Expr::Num(handle.to_string()),
    ])
}

/// What an `activate` or `release` names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Control {
    Activate { handle: u64, conflict: Vec<String> },
    Release { handle: u64 },
}

impl Control {
    pub fn from_act(act: &Expr) -> Result<Self, String> {
        let f = act.frame().ok_or("not an act")?;
        let handle = number(&f, "handle")?
            .and_then(|h| u64::try_from(h).ok())
            .ok_or(":handle is missing")?;
        if f.is("activate") {
            Ok(Control::Activate {
                handle,
                conflict: read_names(f.slot("conflict"), "conflict")?,
            })
        } else if f.is("release") {
            Ok(Control::Release { handle })
        } else {
            Err("not an (activate ...) or (release ...) act".into())
        }
    }
}

/// The allocator's answer to `allocate-subtree` or `activate`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SubtreeReply {
    /// The subtree's allocation (every node below the root, in depth-first order), and the
    /// handle that activations and the release name.
    Succeeded {
        handle: u64,
        nodes: Vec<NodeAllocation>,
    },
    /// No allocation: the given nodes the failure depends on.
    Failed { conflict: Vec<String> },
    /// No allocation of failure point `node` with the levels of the subtree disconnected
    /// (`disconnected`): section 5.4.9's Search Upwards goes on in the delegator, which
    /// asks the failure point allocator (`allocator`'s job `allocator_handle`; see
    /// [`crate::backjumping`]). `handle` is the answering job, kept for the release.
    FailurePoint {
        node: String,
        disconnected: Vec<String>,
        allocator: String,
        allocator_handle: u64,
        handle: u64,
    },
    /// Out of time: nothing can be said.
    Stopped,
}

const WORK: [&str; 11] = [
    "auctions",
    "tries",
    "checks",
    "undos",
    "backjumps",
    "energy-cuts",
    "dominance-cuts",
    "subtree-delegations",
    "activations",
    "failure-point-activations",
    "downward-searches",
];

pub(crate) fn work_expr(c: &Counters, extra: &Extra) -> Expr {
    let values = [
        c.auctions,
        c.tries,
        c.checks,
        c.undos,
        c.backjumps,
        c.energy_cuts,
        c.dominance_cuts,
        c.subtree_delegations,
        c.activations,
        c.failure_point_activations,
        c.downward_searches,
    ];
    let mut v = Vec::new();
    for (k, n) in WORK.iter().zip(values).chain([
        (&"lookups", extra.lookups),
        (&"cached-bids", extra.cached_bids),
        (&"discsp-checks", extra.discsp_checks),
        (&"awcs-invocations", extra.awcs_invocations),
        (&"check-rejections", extra.check_rejections),
    ]) {
        v.push(Expr::word(format!(":{k}")));
        v.push(Expr::Num(n.to_string()));
    }
    let mut l = vec![Expr::word("work")];
    l.extend(v);
    Expr::List(l)
}

/// Work a job counts besides the search's counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Extra {
    pub lookups: u64,
    pub cached_bids: u64,
    pub discsp_checks: u64,
    /// Of those, the ones run by AWCS, and the ones that said no.
    pub awcs_invocations: u64,
    pub check_rejections: u64,
}

pub(crate) fn read_work(e: Option<&Expr>) -> Result<(Counters, Extra), String> {
    let Some(e) = e else {
        return Ok(Default::default());
    };
    let f = e
        .frame()
        .filter(|f| f.is("work"))
        .ok_or(":work is not (work ...)")?;
    let n = |k: &str| crate::slot::count(&f, k);
    let c = Counters {
        auctions: n("auctions")?,
        tries: n("tries")?,
        checks: n("checks")?,
        undos: n("undos")?,
        backjumps: n("backjumps")?,
        energy_cuts: n("energy-cuts")?,
        dominance_cuts: n("dominance-cuts")?,
        subtree_delegations: n("subtree-delegations")?,
        activations: n("activations")?,
        failure_point_activations: n("failure-point-activations")?,
        downward_searches: n("downward-searches")?,
    };
    Ok((
        c,
        Extra {
            lookups: n("lookups")?,
            cached_bids: n("cached-bids")?,
            discsp_checks: n("discsp-checks")?,
            awcs_invocations: n("awcs-invocations")?,
            check_rejections: n("check-rejections")?,
        },
    ))
}

impl SubtreeReply {
    /// The whole answer to `allocate-subtree` (or `activate`) sent by agent `by`:
    /// `((result (action by (allocate-subtree)) <the reply>))`, read by [`SubtreeReply::read`].
    pub fn to_content(&self, by: &rade_acl::AgentId, work: &Counters, extra: &Extra) -> String {
        let action = content::action(by, Expr::list([Expr::word("allocate-subtree")]));
        match self {
            // No allocation of the subtree fits: the request is refused (as section 6.4's
            // platform refuses the relay it cannot take), the value its reason.
            SubtreeReply::Failed { .. } => content::content_of([action, self.to_expr(work, extra)]),
            _ => content::result(&action, self.to_expr(work, extra)),
        }
    }

    /// Whether the answer is a refusal (`refuse`, not `inform`): no allocation fits.
    pub fn refuses(&self) -> bool {
        matches!(self, SubtreeReply::Failed { .. })
    }

    /// The answer with the work done for it.
    pub fn to_expr(&self, work: &Counters, extra: &Extra) -> Expr {
        let mut v = match self {
            SubtreeReply::Succeeded { handle, nodes } => vec![
                Expr::word("allocation-succeeded"),
                Expr::word(":handle"),
                Expr::Num(handle.to_string()),
                Expr::word(":nodes"),
                list_of(nodes),
            ],
            SubtreeReply::Failed { conflict } => vec![
                Expr::word("allocation-failed"),
                Expr::word(":conflict"),
                word_list(conflict),
            ],
            SubtreeReply::FailurePoint {
                node,
                disconnected,
                allocator,
                allocator_handle,
                handle,
            } => vec![
                Expr::word("allocation-failed"),
                Expr::word(":failure-point"),
                Expr::word(node.clone()),
                Expr::word(":disconnected"),
                word_list(disconnected),
                Expr::word(":allocator"),
                Expr::word(allocator.clone()),
                Expr::word(":allocator-handle"),
                Expr::Num(allocator_handle.to_string()),
                Expr::word(":handle"),
                Expr::Num(handle.to_string()),
            ],
            SubtreeReply::Stopped => vec![Expr::word("allocation-stopped")],
        };
        v.push(Expr::word(":work"));
        v.push(work_expr(work, extra));
        Expr::List(v)
    }

    /// Reads an `inform`'s content, `((result (action ...) (allocation-... ...)))`, or a
    /// `refuse`'s, `((action ...) (allocation-failed ...))`.
    pub fn read(content_text: &str) -> Result<(SubtreeReply, Counters, Extra), String> {
        let terms = content::terms(content_text).map_err(|e| e.to_string())?;
        let value = match terms.as_slice() {
            // A refusal: `(action ...) (allocation-failed ...)`.
            [_, reason] => Some(reason),
            _ => terms.first().and_then(Expr::as_list).and_then(|l| l.last()),
        }
        .ok_or("the answer is not (result (action ...) value) nor (action ...) reason")?;
        let f = value.frame().ok_or("the answer's value is not an act")?;
        let (work, extra) = read_work(f.slot("work"))?;
        let reply = if f.is("allocation-succeeded") {
            SubtreeReply::Succeeded {
                handle: number(&f, "handle")?
                    .and_then(|h| u64::try_from(h).ok())
                    .ok_or(":handle is missing")?,
                nodes: read_list(f.slot("nodes"), "nodes")?,
            }
        } else if f.is("allocation-failed") && f.slot("failure-point").is_some() {
            let word = |slot: &str| {
                f.slot(slot)
                    .and_then(Expr::as_text)
                    .map(str::to_string)
                    .ok_or_else(|| format!(":{slot} is missing or not a word"))
            };
            let handle = |slot: &str| {
                number(&f, slot)?
                    .and_then(|h| u64::try_from(h).ok())
                    .ok_or_else(|| format!(":{slot} is missing"))
            };
            SubtreeReply::FailurePoint {
                node: word("failure-point")?,
                disconnected: read_names(f.slot("disconnected"), "disconnected")?,
                allocator: word("allocator")?,
                allocator_handle: handle("allocator-handle")?,
                handle: handle("handle")?,
            }
        } else if f.is("allocation-failed") {
            SubtreeReply::Failed {
                conflict: read_names(f.slot("conflict"), "conflict")?,
            }
        } else if f.is("allocation-stopped") {
            SubtreeReply::Stopped
        } else {
            return Err(format!("{:?} is not an allocation answer", f.head));
        };
        Ok((reply, work, extra))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rade_acl::AgentId;

    #[test]
    fn requests_and_answers_read_back_what_was_written() {
        let r = SubtreeRequest {
            request: AllocateRequest::new("a = seq(b)".into()),
            root: "tau1".into(),
            given: vec![
                NodeAllocation {
                    node: "tau0".into(),
                    platform: "P0".into(),
                    duration: None,
                },
                NodeAllocation {
                    node: "tau1".into(),
                    platform: "P1".into(),
                    duration: Some(12),
                },
            ],
            discrepancies: Some(2),
            keep: Duration::from_millis(1500),
            job: "OP-delegation@x#3".into(),
            fixed: vec![("tau2".into(), "P1".into())],
        };
        assert_eq!(SubtreeRequest::from_act(&r.to_act()), Ok(r));
        for c in [
            activate_act(7, &["tau3".into(), "tau5".into()]),
            release_act(9),
        ] {
            let back = Control::from_act(&c).expect("readable");
            let again = match &back {
                Control::Activate { handle, conflict } => activate_act(*handle, conflict),
                Control::Release { handle } => release_act(*handle),
            };
            assert_eq!(again, c);
        }
        let work = Counters {
            auctions: 5,
            activations: 1,
            ..Default::default()
        };
        let extra = Extra {
            lookups: 2,
            cached_bids: 3,
            discsp_checks: 0,
            awcs_invocations: 0,
            check_rejections: 0,
        };
        let action = content::action(&AgentId::new("P0-delegation@x"), release_act(1));
        for reply in [
            SubtreeReply::Succeeded {
                handle: 4,
                nodes: vec![NodeAllocation {
                    node: "tau2".into(),
                    platform: "P1".into(),
                    duration: Some(3),
                }],
            },
            SubtreeReply::Failed {
                conflict: vec!["tau0".into()],
            },
            SubtreeReply::FailurePoint {
                node: "tau4".into(),
                disconnected: vec!["tau2".into()],
                allocator: "P1".into(),
                allocator_handle: 7,
                handle: 3,
            },
            SubtreeReply::Stopped,
        ] {
            let text = content::result(&action, reply.to_expr(&work, &extra));
            assert_eq!(SubtreeReply::read(&text), Ok((reply, work, extra)));
        }
    }

    #[test]
    fn bad_contents_say_what_is_wrong() {
        let act = |s: &str| content::terms(s).expect("parses").remove(0);
        let e = SubtreeRequest::from_act(&act("(allocate-subtree :root x)")).expect_err("an error");
        assert!(e.contains(":request"), "{e}");
        let e = Control::from_act(&act("(activate :conflict (a))")).expect_err("an error");
        assert!(e.contains(":handle"), "{e}");
        let e = Control::from_act(&act("(activate :handle 3 :conflict x)")).expect_err("an error");
        assert!(e.contains(":conflict"), "{e}");
        let e = SubtreeReply::read("((result x (allocation-done)))").expect_err("an error");
        assert!(e.contains("not an allocation answer"), "{e}");
        // Odd numbers are refused, naming the slot, not clamped into others.
        let req = |slots: &str| {
            let text = format!(
                "(allocate-subtree :request (allocate :tst \"t\") :root x :given () :job j {slots})"
            );
            SubtreeRequest::from_act(&act(&text))
        };
        assert!(req(":keep 500").is_ok(), "{:?}", req(":keep 500"));
        assert!(req(":keep -5").expect_err("negative").contains(":keep"));
        assert!(req(":discrepancies -1")
            .expect_err("negative")
            .contains(":discrepancies"));
        let e = read_work(Some(&act("(work :tries -3)"))).expect_err("negative");
        assert!(e.contains(":tries"), "{e}");
    }
}
