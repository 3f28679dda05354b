//! The first building block of repair (issue 14; section 4.2 steps 4-5): the part of a TST
//! still to do once some elementary nodes are done, as a TST that AllocateTST can take
//! again. Nothing calls it yet: re-allocating this part among the platforms still able,
//! from the failure's time on, is the next step (see the note).

use std::collections::HashSet;

use rade_tst::{Node, Task};

/// The part of `tst` still to do when the elementary nodes named in `done` are: done leaves
/// are removed, and so are composite nodes left without children; the `where` constraints
/// that name a variable of a removed node (its start, end, parameters or platform) are
/// dropped, and so are such variables in the `with` lists. `None` if nothing is left.
///
/// What the dropped constraints said about the removed nodes' times (a sequence's order
/// after a done child, say) is the caller's to restate as "not before the failure", since
/// the done nodes ended before it.
pub fn remaining(tst: &Node, done: &HashSet<String>) -> Option<Node> {
    let mut removed = HashSet::new();
    let kept = prune(tst, done, &mut removed)?;
    Some(drop_names(kept, &removed))
}

/// Every variable of `n` and its subtree.
fn variables(n: &Node, out: &mut HashSet<String>) {
    out.extend(n.params.iter().cloned());
    out.extend(n.with.iter().cloned());
    out.insert(n.start());
    out.insert(n.end());
    out.insert(n.platform_var());
    for c in n.children() {
        variables(c, out);
    }
}

fn prune(n: &Node, done: &HashSet<String>, removed: &mut HashSet<String>) -> Option<Node> {
    let children = match &n.task {
        Task::Sequence(c) | Task::Concurrent(c) => c,
        _ => {
            if n.is_leaf() && done.contains(&n.name) {
                variables(n, removed);
                return None;
            }
            return Some(n.clone());
        }
    };
    let kept: Vec<Node> = children
        .iter()
        .filter_map(|c| prune(c, done, removed))
        .collect();
    if kept.is_empty() {
        variables(n, removed);
        return None;
    }
    let mut out = n.clone();
    out.task = match &n.task {
        Task::Sequence(_) => Task::Sequence(kept),
        _ => Task::Concurrent(kept),
    };
    Some(out)
}

/// `n` without the constraints and `with` variables that name a removed variable.
fn drop_names(mut n: Node, removed: &HashSet<String>) -> Node {
    n.with.retain(|v| !removed.contains(v));
    n.constraints.retain(|r| {
        let mut names = Vec::new();
        r.lhs.names(&mut names);
        r.rhs.names(&mut names);
        !names.iter().any(|x| removed.contains(x))
    });
    n.task = match std::mem::replace(&mut n.task, Task::Sequence(Vec::new())) {
        Task::Sequence(c) => {
            Task::Sequence(c.into_iter().map(|c| drop_names(c, removed)).collect())
        }
        Task::Concurrent(c) => {
            Task::Concurrent(c.into_iter().map(|c| drop_names(c, removed)).collect())
        }
        other => other,
    };
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    const FIGURE_3_1: &str = "tau0(TS0, TE0) = with TS1, TE1, TS4, TE4 sequence \
        tau1(TS1, TE1) = with TS2, TE2, TS3, TE3 concurrent \
          tau2(TS2, TE2) = scan(TS2, TE2, Speed2, AreaA); \
          tau3(TS3, TE3) = scan(TS3, TE3, Speed3, AreaB) \
        where TS1 <= TS2 and TS2 <= TE2 and TE2 <= TE1 and TS1 <= TS3 and TS3 <= TE3 and TE3 <= TE1; \
        tau4(TS4, TE4) = flyto(TS4, TE4, Speed4, Dest4) \
      where TS0 <= TS1 and TS1 <= TE1 and TE1 <= TS4 and TS4 <= TE4 and TE4 <= TE0";

    fn names(n: &Node) -> Vec<String> {
        n.walk().into_iter().map(|n| n.name.clone()).collect()
    }

    #[test]
    fn what_is_left_is_a_tst_again() {
        let tst = rade_tst::parse(FIGURE_3_1).expect("parses");
        let done: HashSet<String> = ["tau2".to_string()].into();
        let left = remaining(&tst, &done).expect("something is left");
        assert_eq!(names(&left), ["tau0", "tau1", "tau3", "tau4"]);
        // tau1's constraints on tau2 are gone, those on tau3 stay.
        let tau1 = left.find("tau1").expect("tau1");
        assert_eq!(tau1.constraints.len(), 3, "{:?}", tau1.constraints);
        assert!(!tau1.with.iter().any(|v| v == "TS2" || v == "TE2"));
        // It prints, parses back to itself, and has a constraint network.
        let text = rade_tst::print(&left);
        assert_eq!(rade_tst::parse(&text).expect("parses"), left);
        let net = rade_tst::derive(&left);
        assert!(
            !net.variables.iter().any(|v| v == "TS2" || v == "TE2"),
            "{:?}",
            net.variables
        );

        // Both scans done: tau1 goes, and the root's constraints on it.
        let done: HashSet<String> = ["tau2".to_string(), "tau3".into()].into();
        let left = remaining(&tst, &done).expect("tau4 is left");
        assert_eq!(names(&left), ["tau0", "tau4"]);
        assert_eq!(left.constraints.len(), 2, "{:?}", left.constraints);
        rade_tst::parse(&rade_tst::print(&left)).expect("parses");

        let all: HashSet<String> = ["tau2", "tau3", "tau4"].map(String::from).into();
        assert_eq!(remaining(&tst, &all), None);
        assert_eq!(remaining(&tst, &HashSet::new()).as_ref(), Some(&tst));
    }
}
