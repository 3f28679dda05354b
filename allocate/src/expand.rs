//! Run-time expansion of loop and select nodes as plain values (issue 14; thesis sections
//! 3.1-3.2): a mission whose TST holds `while COND body` or `if COND then A else B` runs in
//! *stages*. Each stage is the part of what is left that runs before the first such node
//! ([`prefix`]); once it is done, that node's condition (a FIPA `query-if` to the agent it
//! names) is asked, and the node is expanded by the answer ([`expand`]): a select keeps the
//! chosen branch, a loop that holds adds one copy of its body (nodes and variables renamed
//! `_K` for iteration K) before a continuation of itself (`<loop>_more`), which is asked
//! again after that iteration; a loop that does not hold ends. The operator's delegation
//! agent drives the stages (`delegation/repair.rs`): each stage is allocated by the same
//! machinery and executed from when the previous one ended.
//!
//! What stages mean for concurrency: a branch concurrent with a loop or select runs in the
//! stage it is in, and the expansion waits for it.

use std::collections::HashSet;

use rade_acl::AclMessage;
use rade_tst::{Arg, Node, Task};

/// The first loop or select node of `tst` in depth-first order, if any.
pub fn first_unexpanded(tst: &Node) -> Option<&Node> {
    tst.walk()
        .into_iter()
        .find(|n| matches!(n.task, Task::Loop { .. } | Task::Select { .. }))
}

/// The part of `tst` that runs before its first loop or select node: that node and what
/// follows it in every enclosing sequence are left out (a concurrent sibling stays), and so
/// are the constraints and `with` variables that name a node left out. `None` if nothing
/// runs before it. Without a loop or select, `tst` itself.
pub fn prefix(tst: &Node) -> Option<Node> {
    let (kept, _) = cut(tst);
    let kept = kept?;
    // The variables of the nodes left out (their own, not their parents' `with` lists).
    let staying: HashSet<&str> = kept.walk().into_iter().map(|n| n.name.as_str()).collect();
    let mut removed = HashSet::new();
    for n in tst.walk() {
        if !staying.contains(n.name.as_str()) {
            removed.extend(n.params.iter().cloned());
            removed.extend(n.with.iter().cloned());
            removed.extend([n.start(), n.end(), n.platform_var()]);
        }
    }
    Some(super::repair::drop_names(
        kept,
        &removed,
        &super::repair::Known::default(),
    ))
}

/// `n` up to its first loop or select, and whether one was met.
fn cut(n: &Node) -> (Option<Node>, bool) {
    match &n.task {
        Task::Loop { .. } | Task::Select { .. } => (None, true),
        Task::Sequence(children) => {
            let mut kept = Vec::new();
            let mut found = false;
            for c in children {
                let (k, f) = cut(c);
                kept.extend(k);
                if f {
                    found = true;
                    break;
                }
            }
            (with_children(n, kept, true), found)
        }
        Task::Concurrent(children) => {
            let mut kept = Vec::new();
            let mut found = false;
            for c in children {
                let (k, f) = cut(c);
                kept.extend(k);
                found |= f;
            }
            (with_children(n, kept, false), found)
        }
        _ => (Some(n.clone()), false),
    }
}

fn with_children(n: &Node, kept: Vec<Node>, sequence: bool) -> Option<Node> {
    if kept.is_empty() {
        return None;
    }
    let mut out = n.clone();
    out.task = if sequence {
        Task::Sequence(kept)
    } else {
        Task::Concurrent(kept)
    };
    Some(out)
}

/// Why a node cannot be expanded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ExpandError {
    #[error("no node {0} in the TST")]
    NoNode(String),
    #[error("{0} is not a loop or select node")]
    NotExpandable(String),
}

/// Expands loop or select node `name` of `tst` by its condition's answer `holds`; a loop's
/// new iteration is number `iteration` (its copies are named `_<iteration>`).
pub fn expand(tst: &mut Node, name: &str, holds: bool, iteration: u32) -> Result<(), ExpandError> {
    let mut dropped = HashSet::new();
    {
        let n = tst
            .find_mut(name)
            .ok_or_else(|| ExpandError::NoNode(name.to_string()))?;
        match std::mem::replace(&mut n.task, Task::Sequence(Vec::new())) {
            Task::Select {
                then, otherwise, ..
            } => {
                let (keep, drop) = if holds {
                    (then, otherwise)
                } else {
                    (otherwise, then)
                };
                super::repair::variables(&drop, &mut dropped);
                n.task = Task::Sequence(vec![*keep]);
            }
            Task::Loop { condition, body } => {
                if holds {
                    let copy = renamed(&body, &format!("_{iteration}"));
                    let more = Node::new(
                        continuation_of(base_loop(name)),
                        Task::Loop { condition, body },
                    );
                    n.task = Task::Sequence(vec![copy, more]);
                } else {
                    super::repair::variables(&body, &mut dropped);
                }
            }
            other => {
                n.task = other;
                return Err(ExpandError::NotExpandable(name.to_string()));
            }
        }
    }
    // A continuation is spliced into its loop's sequence: the loop stays flat.
    if name.ends_with(MORE) {
        splice(tst, name);
    }
    if !dropped.is_empty() {
        let t = std::mem::replace(tst, Node::new("", Task::Sequence(Vec::new())));
        *tst = super::repair::drop_names(t, &dropped, &super::repair::Known::default());
    }
    Ok(())
}

const MORE: &str = "_more";

fn continuation_of(lp: &str) -> String {
    format!("{lp}{MORE}")
}

/// The loop a node name continues (`patrol_more` → `patrol`), or the name itself.
pub fn base_loop(name: &str) -> &str {
    name.strip_suffix(MORE).unwrap_or(name)
}

/// Replaces continuation `name` (now a sequence of its expansion, or empty) by its
/// children in its parent's list.
fn splice(tst: &mut Node, name: &str) {
    fn go(n: &mut Node, name: &str) -> bool {
        if let Task::Sequence(children) = &mut n.task {
            if let Some(i) = children.iter().position(|c| c.name == name) {
                let c = children.remove(i);
                if let Task::Sequence(inner) = c.task {
                    for (k, x) in inner.into_iter().enumerate() {
                        children.insert(i + k, x);
                    }
                }
                return true;
            }
        }
        n.children_mut().into_iter().any(|c| go(c, name))
    }
    go(tst, name);
}

/// A copy of `body` with every node name and every variable of its nodes (parameters,
/// `with` variables, the action arguments that are such) suffixed with `suffix`.
fn renamed(body: &Node, suffix: &str) -> Node {
    let mut vars = HashSet::new();
    let mut names = HashSet::new();
    for n in body.walk() {
        vars.extend(n.params.iter().cloned());
        vars.extend(n.with.iter().cloned());
        names.insert(n.name.clone());
    }
    let map = |s: &str| -> String {
        if vars.contains(s) {
            return format!("{s}{suffix}");
        }
        // `node.TS`, `node.TE`, `node.P`
        if let Some((node, field)) = s.rsplit_once('.') {
            if names.contains(node) {
                return format!("{node}{suffix}.{field}");
            }
        }
        s.to_string()
    };
    fn go(n: &Node, suffix: &str, map: &dyn Fn(&str) -> String) -> Node {
        let mut out = n.clone();
        out.name = format!("{}{suffix}", n.name);
        out.params = n.params.iter().map(|p| map(p)).collect();
        out.with = n.with.iter().map(|p| map(p)).collect();
        let renamed = |x: &str| Some(map(x));
        for r in &mut out.constraints {
            r.lhs.rename(&renamed);
            r.rhs.rename(&renamed);
        }
        out.task = match &n.task {
            Task::Sequence(c) => Task::Sequence(c.iter().map(|c| go(c, suffix, map)).collect()),
            Task::Concurrent(c) => Task::Concurrent(c.iter().map(|c| go(c, suffix, map)).collect()),
            Task::Action { name, args } => Task::Action {
                name: name.clone(),
                args: rename_args(args, map),
            },
            Task::Goal { name, args } => Task::Goal {
                name: name.clone(),
                args: rename_args(args, map),
            },
            Task::Loop { condition, body } => Task::Loop {
                condition: condition.clone(),
                body: Box::new(go(body, suffix, map)),
            },
            Task::Select {
                condition,
                then,
                otherwise,
            } => Task::Select {
                condition: condition.clone(),
                then: Box::new(go(then, suffix, map)),
                otherwise: Box::new(go(otherwise, suffix, map)),
            },
        };
        out
    }
    go(body, suffix, &map)
}

fn rename_args(args: &[Arg], map: &dyn Fn(&str) -> String) -> Vec<Arg> {
    args.iter()
        .map(|a| match a {
            Arg::Name(n) => Arg::Name(map(n)),
            other => other.clone(),
        })
        .collect()
}

/// One expansion at run time: which node, what its condition's answer was, who was asked.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Expansion {
    /// The node expanded (a loop's later iterations are its continuation `<loop>_more`).
    pub node: String,
    pub holds: bool,
    /// For a loop: the iteration the answer is about (1 for the first).
    pub iteration: Option<u32>,
    /// The virtual time of the answer (what ran before it had ended by then).
    pub at: i64,
    /// The agent asked.
    pub asked: String,
}

/// The condition of loop or select node `n`: the `query-if` to send.
pub fn condition(n: &Node) -> Option<&AclMessage> {
    match &n.task {
        Task::Loop { condition, .. } | Task::Select { condition, .. } => Some(condition),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PATROL: &str = "m(TS0, TE0) = with TS1, TE1, TS2, TE2, TS3, TE3 sequence \
        a(TS1, TE1) = flyto(TS1, TE1, Speed1, Base); \
        p(TS2, TE2) = while (query-if :receiver (set (agent-identifier :name cond)) :content \"((more))\") \
          leg(T1, T2) = with T3, T4 sequence l1(T3, T4) = scan(T3, T4, S, Area) where T1 <= T3 and T4 <= T2; \
        z(TS3, TE3) = flyto(TS3, TE3, Speed3, Home) \
      where TS0 <= TS1 and TE1 <= TS2 and TE2 <= TS3 and TE3 <= TE0";

    fn names(n: &Node) -> Vec<String> {
        n.walk().into_iter().map(|n| n.name.clone()).collect()
    }

    #[test]
    fn a_loop_runs_in_stages_one_iteration_at_a_time() {
        let mut t = rade_tst::parse(PATROL).expect("parses");
        assert_eq!(first_unexpanded(&t).map(|n| n.name.as_str()), Some("p"));
        let before = prefix(&t).expect("a runs first");
        assert_eq!(names(&before), ["m", "a"]);
        // Constraints naming p or z went with them.
        assert_eq!(before.constraints.len(), 1, "{:?}", before.constraints);
        rade_tst::parse(&rade_tst::print(&before)).expect("a TST again");

        for k in 1..=3 {
            let at = if k == 1 {
                "p".to_string()
            } else {
                "p_more".to_string()
            };
            expand(&mut t, &at, true, k).expect("expands");
            rade_tst::parse(&rade_tst::print(&t)).expect("a TST again");
        }
        let p = t.find("p").expect("p");
        let kids: Vec<&str> = p.children().iter().map(|c| c.name.as_str()).collect();
        assert_eq!(kids, ["leg_1", "leg_2", "leg_3", "p_more"], "flat");
        let leg2 = t.find("leg_2").expect("leg_2");
        assert_eq!(leg2.params, ["T1_2", "T2_2"]);
        let text = rade_tst::print(leg2);
        assert!(
            text.contains("l1_2(T3_2, T4_2)") && text.contains("T1_2 <= T3_2"),
            "{text}"
        );
        // The fourth answer is no: the loop ends, z follows.
        expand(&mut t, "p_more", false, 4).expect("ends");
        assert_eq!(first_unexpanded(&t), None);
        let kids: Vec<String> = t
            .find("p")
            .expect("p")
            .children()
            .iter()
            .map(|c| c.name.clone())
            .collect();
        assert_eq!(kids, ["leg_1", "leg_2", "leg_3"]);
        assert_eq!(prefix(&t).as_ref(), Some(&t), "nothing left to expand");
        let net = rade_tst::derive(&t);
        assert!(net.variables.iter().any(|v| v == "T4_3"));
    }

    #[test]
    fn a_select_keeps_the_chosen_branch_and_a_false_loop_is_empty() {
        let sel = "s(TS, TE) = with A1, A2, B1, B2 if (query-if :content \"((found))\") \
            then a(A1, A2) = help(A1, A2, X) else b(B1, B2) = search(B1, B2, Y) \
            where TS <= A1 and TS <= B1";
        for (holds, kept) in [(true, "a"), (false, "b")] {
            let mut t = rade_tst::parse(sel).expect("parses");
            assert_eq!(prefix(&t), None, "the select runs first");
            expand(&mut t, "s", holds, 1).expect("expands");
            assert_eq!(names(&t), ["s", kept]);
            assert_eq!(t.constraints.len(), 1, "{:?}", t.constraints);
            assert_eq!(t.with.len(), 2);
            rade_tst::parse(&rade_tst::print(&t)).expect("a TST again");
        }
        let mut t = rade_tst::parse(PATROL).expect("parses");
        expand(&mut t, "p", false, 1).expect("never runs");
        assert!(t.find("p").is_some_and(|p| p.children().is_empty()));
        assert_eq!(
            expand(&mut t, "a", true, 1),
            Err(ExpandError::NotExpandable("a".into()))
        );
        assert_eq!(
            expand(&mut t, "q", true, 1),
            Err(ExpandError::NoNode("q".into()))
        );
    }
}
