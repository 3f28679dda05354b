//! The resource agent's message contents: how a task is described (`task_expr`, so that a
//! platform prices any mission without a copy of its TST), the request acts (`bid`, `book`,
//! `constraints`) and readers of their answers. Plain functions over `rade_acl::Expr`.

use rade_acl::content;
use rade_acl::{AclMessage, Expr};
use rade_tst::Node;

/// The ontology of the delegation framework's messages.
pub const ONTOLOGY: &str = "rade-delegation";

/// A frame slot's integer value.
pub fn number(f: &rade_acl::expr::Frame<'_>, slot: &str) -> Option<i64> {
    f.slot(slot)
        .and_then(Expr::as_text)
        .and_then(|t| t.parse().ok())
}

/// Reads `(task :node N :task T)`.
pub fn read_named_task(e: &Expr) -> Result<Node, String> {
    let f = e
        .frame()
        .filter(|f| f.is("task"))
        .ok_or_else(|| format!("expected (task :node N :task T), got {e}"))?;
    let name = f
        .slot("node")
        .and_then(Expr::as_text)
        .ok_or("a task without :node")?;
    let task = f.slot("task").ok_or("a task without :task")?;
    read_task(name, task)
}

/// `(task :node N :task T)`: a node named and described for a resource agent.
pub fn named_task_expr(node: &Node) -> Expr {
    Expr::list([
        Expr::word("task"),
        Expr::word(":node"),
        Expr::word(node.name.clone()),
        Expr::word(":task"),
        task_expr(node),
    ])
}

/// What a node does, as a resource agent is told it: a leaf `(elementary NAME ARG ...)` or
/// `(goal NAME ARG ...)` (names as words, numbers as numbers, strings as strings), a
/// composite node its kind alone (`(sequence)`, `(concurrent)`, `(while)`, `(if)`): what a
/// platform needs to price a node it has never seen, whatever TST it belongs to.
pub fn task_expr(node: &Node) -> Expr {
    use rade_tst::{Arg, Task};
    let (head, name, args) = match &node.task {
        Task::Action { name, args } => ("elementary", name, args),
        Task::Goal { name, args } => ("goal", name, args),
        _ => return Expr::list([Expr::word(node.kind())]),
    };
    let mut items = vec![Expr::word(head), Expr::word(name.clone())];
    items.extend(args.iter().map(|a| match a {
        Arg::Name(n) => Expr::word(n.clone()),
        Arg::Num(x) => Expr::Num(x.to_string()),
        Arg::Str(s) => Expr::string(s.clone()),
    }));
    Expr::List(items)
}

/// Reads [`task_expr`]'s form back as a node named `name` (a composite one without
/// children: only its kind matters to a resource model).
pub fn read_task(name: &str, e: &Expr) -> Result<Node, String> {
    use rade_tst::{Arg, Task};
    let bad = || format!("{name}: unreadable task {e}");
    let items = e.as_list().ok_or_else(bad)?;
    let head = match items.first() {
        Some(Expr::Word(w)) => w.as_str(),
        _ => return Err(bad()),
    };
    let leaf = |items: &[Expr]| -> Result<(String, Vec<Arg>), String> {
        let Some(Expr::Word(n)) = items.first() else {
            return Err(bad());
        };
        let args = items[1..]
            .iter()
            .map(|a| match a {
                Expr::Word(w) => Ok(Arg::Name(w.clone())),
                Expr::Str(s) => Ok(Arg::Str(s.clone())),
                Expr::Num(x) => x
                    .parse()
                    .map(Arg::Num)
                    .map_err(|_| format!("{name}: {x} is not a whole number")),
                _ => Err(bad()),
            })
            .collect::<Result<_, _>>()?;
        Ok((n.clone(), args))
    };
    let task = match head {
        "elementary" => {
            let (name, args) = leaf(&items[1..])?;
            Task::Action { name, args }
        }
        "goal" => {
            let (name, args) = leaf(&items[1..])?;
            Task::Goal { name, args }
        }
        "sequence" if items.len() == 1 => Task::Sequence(Vec::new()),
        "concurrent" if items.len() == 1 => Task::Concurrent(Vec::new()),
        // A loop or select node takes no time itself; as a resource model sees it, it is a
        // composite node like the others.
        "while" | "if" if items.len() == 1 => Task::Sequence(Vec::new()),
        _ => return Err(bad()),
    };
    Ok(Node::new(name, task))
}

/// A request to a resource agent.
pub fn request(to: &rade_acl::AgentId, act: Expr) -> AclMessage {
    AclMessage::new(rade_acl::Performative::Request)
        .with_receiver(to.clone())
        .with_protocol("fipa-request")
        .with_language(content::SL0)
        .with_ontology(ONTOLOGY)
        .with_content(content::content_of([content::action(to, act)]))
}

/// `(HEAD :node N :task T SLOT VALUE ...)`: an act about one described node.
fn node_act(head: &str, node: &Node, slots: &[(&str, Expr)]) -> Expr {
    let mut v = vec![
        Expr::word(head),
        Expr::word(":node"),
        Expr::word(node.name.clone()),
        Expr::word(":task"),
        task_expr(node),
    ];
    for (slot, value) in slots {
        v.push(Expr::word(format!(":{slot}")));
        v.push(value.clone());
    }
    Expr::List(v)
}

/// `(bid :node N :task T :earliest E)`: what `node` would cost this platform, starting no
/// earlier than `earliest`.
pub fn bid_act(node: &Node, earliest: i64) -> Expr {
    node_act(
        "bid",
        node,
        &[("earliest", Expr::Num(earliest.to_string()))],
    )
}

/// `(bid :node N :task T :earliest E :free F :after (sequence (task :node A :task TA) ...))`:
/// a bid within an allocation in progress, where the platform is free from `F` after the
/// tentative tasks `after`, in order. Every task is described, not only named: the bidder
/// needs no copy of the TST.
pub fn what_if_bid_act(node: &Node, earliest: i64, free: i64, after: &[&Node]) -> Expr {
    let mut seq = vec![Expr::word("sequence")];
    seq.extend(after.iter().map(|n| named_task_expr(n)));
    node_act(
        "bid",
        node,
        &[
            ("earliest", Expr::Num(earliest.to_string())),
            ("free", Expr::Num(free.to_string())),
            ("after", Expr::List(seq)),
        ],
    )
}

/// [`what_if_bid_act`] for a composite node at the head of a compound task, with
/// `:compound (sequence (task :node A :task TA) ...)`: the compound's leaves below it
/// ([`Node::compound_leaves`]), the work the platform in charge of the subtree would do
/// itself. The bidder prices them after its tentative tasks, one after another (its
/// marginal cost for the compound), so a platform near the work bids low; it does not see
/// the subtree's timing, which its allocation of the subtree then checks (Figure 6.22).
pub fn compound_bid_act(
    node: &Node,
    earliest: i64,
    free: i64,
    after: &[&Node],
    work: &[&Node],
) -> Expr {
    let mut act = what_if_bid_act(node, earliest, free, after);
    if let Expr::List(v) = &mut act {
        let mut seq = vec![Expr::word("sequence")];
        seq.extend(work.iter().map(|n| named_task_expr(n)));
        v.push(Expr::word(":compound"));
        v.push(Expr::List(seq));
    }
    act
}

/// `(book :node N :task T :start S :end E)`: a booking outside any mission (the empty
/// mission's).
pub fn book_act(node: &Node, start: i64, end: i64) -> Expr {
    node_act(
        "book",
        node,
        &[
            ("start", Expr::Num(start.to_string())),
            ("end", Expr::Num(end.to_string())),
        ],
    )
}

/// `(book :node N :task T :start S :end E :mission M)`: a booking of mission `M`'s node
/// `N`. Node names are unique within a mission, not across missions: the same TST
/// delegated twice books the same names under two missions.
pub fn book_for(mission: &str, node: &Node, start: i64, end: i64) -> Expr {
    node_act(
        "book",
        node,
        &[
            ("start", Expr::Num(start.to_string())),
            ("end", Expr::Num(end.to_string())),
            ("mission", Expr::string(mission.to_string())),
        ],
    )
}

/// `(cancel-mission :mission M :keep (sequence N ...) :free-from F)`.
pub fn cancel_mission_act(mission: &str, keep: &[String], free_from: i64) -> Expr {
    let mut k = vec![Expr::word("sequence")];
    k.extend(keep.iter().map(|n| Expr::word(n.clone())));
    Expr::list([
        Expr::word("cancel-mission"),
        Expr::word(":mission"),
        Expr::string(mission.to_string()),
        Expr::word(":keep"),
        Expr::List(k),
        Expr::word(":free-from"),
        Expr::Num(free_from.to_string()),
    ])
}

/// `(unbook :node N :mission M)`: removes mission `M`'s booking of `N`.
pub fn unbook_act(mission: &str, node: &str) -> Expr {
    Expr::list([
        Expr::word("unbook"),
        Expr::word(":node"),
        Expr::word(node.to_string()),
        Expr::word(":mission"),
        Expr::string(mission.to_string()),
    ])
}

/// Reads `(bid :cost C :start S :end E)` out of an auction answer.
pub fn read_bid(content_text: &str) -> Option<(i64, i64, i64)> {
    let terms = content::terms(content_text).ok()?;
    let items = terms.first()?.as_list()?;
    let bid = items.last()?.frame()?;
    if !bid.is("bid") {
        return None;
    }
    Some((
        number(&bid, "cost")?,
        number(&bid, "start")?,
        number(&bid, "end")?,
    ))
}

/// `(constraints :tasks (sequence (task :node N :task T) ...))`: asks a platform for its own
/// constraints on `tasks` (in the order it would do them).
pub fn constraints_act(tasks: &[&Node]) -> Expr {
    let mut seq = vec![Expr::word("sequence")];
    seq.extend(tasks.iter().map(|n| named_task_expr(n)));
    Expr::list([
        Expr::word("constraints"),
        Expr::word(":tasks"),
        Expr::List(seq),
    ])
}

/// A platform's own constraints on the tasks of an allocation (see [`constraints_act`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OwnConstraints {
    /// No task starts before this (the end of the platform's bookings).
    pub free: i64,
    /// Each exclusive leaf's least duration, by node name.
    pub least: Vec<(String, i64)>,
}

/// The answer to [`constraints_act`]: `(constraints :free F :least (sequence (least :node N
/// :duration D) ...))`, read by [`read_constraints`].
pub fn constraints_answer(own: &OwnConstraints) -> Expr {
    let mut least = vec![Expr::word("sequence")];
    least.extend(own.least.iter().map(|(node, d)| {
        Expr::list([
            Expr::word("least"),
            Expr::word(":node"),
            Expr::word(node.clone()),
            Expr::word(":duration"),
            Expr::Num(d.to_string()),
        ])
    }));
    Expr::list([
        Expr::word("constraints"),
        Expr::word(":free"),
        Expr::Num(own.free.to_string()),
        Expr::word(":least"),
        Expr::List(least),
    ])
}

/// The answer to a `bid`: `(bid :node N :cost C :start S :end E)`, read by [`read_bid`].
pub fn bid_answer(node: &str, cost: i64, start: i64, end: i64) -> Expr {
    Expr::list([
        Expr::word("bid"),
        Expr::word(":node"),
        Expr::word(node.to_string()),
        Expr::word(":cost"),
        Expr::Num(cost.to_string()),
        Expr::word(":start"),
        Expr::Num(start.to_string()),
        Expr::word(":end"),
        Expr::Num(end.to_string()),
    ])
}

/// The answer to a `book`: `(booked :node N :parameters (sequence ...))`, the values the
/// platform gave the task's free parameters; read by [`read_booked`].
pub fn booked_answer(node: &str, parameters: &[(String, String)]) -> Expr {
    Expr::list([
        Expr::word("booked"),
        Expr::word(":node"),
        Expr::word(node.to_string()),
        Expr::word(":parameters"),
        parameters_expr(parameters),
    ])
}

/// The answer to `(bookings)`: `(sequence (booking :node N :start S :end E) ...)`, one per
/// booking as (node, start, end), in booking order.
pub fn bookings_answer(bookings: &[(String, i64, i64)]) -> Expr {
    intervals_expr("booking", bookings)
}

/// `(sequence (HEAD :node N :start S :end E) ...)`, one per (node, start, end).
pub(crate) fn intervals_expr(head: &str, intervals: &[(String, i64, i64)]) -> Expr {
    let mut seq = vec![Expr::word("sequence")];
    seq.extend(intervals.iter().map(|(node, start, end)| {
        Expr::list([
            Expr::word(head.to_string()),
            Expr::word(":node"),
            Expr::word(node.clone()),
            Expr::word(":start"),
            Expr::Num(start.to_string()),
            Expr::word(":end"),
            Expr::Num(end.to_string()),
        ])
    }));
    Expr::List(seq)
}

/// `(publish-state)`: asks a resource agent to publish its state after its bookings in the
/// DF (a delegator sends it once a mission is booked).
pub fn publish_state_act() -> Expr {
    Expr::list([Expr::word("publish-state")])
}

/// Reads the answer to [`constraints_act`].
pub fn read_constraints(content_text: &str) -> Result<OwnConstraints, String> {
    in_result(content_text, "constraints", |f| read_own(&f))
}

/// Reads `(constraints :free F :least (sequence (least :node N :duration D) ...))`.
fn read_own(f: &rade_acl::expr::Frame<'_>) -> Result<OwnConstraints, String> {
    let free = number(f, "free").ok_or("no :free")?;
    let mut least = Vec::new();
    let items = f.slot("least").and_then(Expr::as_list).ok_or("no :least")?;
    for e in items.iter().skip(1) {
        let l = e
            .frame()
            .filter(|l| l.is("least"))
            .ok_or_else(|| format!("expected (least :node N :duration D), got {e}"))?;
        let node = l.slot("node").and_then(Expr::as_text).ok_or("no :node")?;
        let d = number(&l, "duration").ok_or("no :duration")?;
        least.push((node.to_string(), d));
    }
    Ok(OwnConstraints { free, least })
}

/// `(sequence (parameter :name V :value X) ...)`.
pub fn parameters_expr(parameters: &[(String, String)]) -> Expr {
    let mut seq = vec![Expr::word("sequence")];
    seq.extend(parameters.iter().map(|(k, v)| {
        Expr::list([
            Expr::word("parameter"),
            Expr::word(":name"),
            Expr::word(k.clone()),
            Expr::word(":value"),
            Expr::string(v.clone()),
        ])
    }));
    Expr::List(seq)
}

/// Reads [`parameters_expr`]'s form.
pub fn read_parameters(e: &Expr) -> Result<Vec<(String, String)>, String> {
    let items = e
        .as_list()
        .filter(|l| l.first().is_some_and(|h| h.is_word("sequence")))
        .ok_or("parameters are not (sequence ...)")?;
    items
        .iter()
        .skip(1)
        .map(|p| {
            let f = p
                .frame()
                .filter(|f| f.is("parameter"))
                .ok_or_else(|| format!("expected (parameter :name V :value X), got {p}"))?;
            let text = |k: &str| {
                f.slot(k)
                    .and_then(Expr::as_text)
                    .map(str::to_string)
                    .ok_or_else(|| format!("a parameter without :{k}"))
            };
            Ok((text("name")?, text("value")?))
        })
        .collect()
}

/// The parameters a `book` answer gives (empty if it names none).
pub fn read_booked(content_text: &str) -> Result<Vec<(String, String)>, String> {
    in_result(content_text, "booked", |f| match f.slot("parameters") {
        Some(p) => read_parameters(p),
        None => Ok(Vec::new()),
    })
}

/// Reads the `(HEAD ...)` frame of an answer `((result <action> (HEAD ...)))` with `read`.
fn in_result<T>(
    content_text: &str,
    head: &str,
    read: impl FnOnce(rade_acl::expr::Frame<'_>) -> Result<T, String>,
) -> Result<T, String> {
    let terms = content::terms(content_text).map_err(|e| e.to_string())?;
    let f = terms
        .first()
        .and_then(Expr::as_list)
        .and_then(|items| items.last())
        .and_then(Expr::frame)
        .filter(|f| f.is(head))
        .ok_or_else(|| format!("not a (result ... ({head} ...)) answer"))?;
    read(f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rade_tst::{Arg, Task};

    #[test]
    fn the_answers_read_back_as_they_were_written() {
        let aid = rade_acl::AgentId::new("P0-resource@rade");
        let action = content::action(&aid, Expr::word("x"));
        let answer = |e: Expr| content::result(&action, e);
        assert_eq!(
            read_bid(&answer(bid_answer("tau3", 12, 40, 52))),
            Some((12, 40, 52))
        );
        let params = vec![("Speed3".to_string(), "7".to_string())];
        assert_eq!(
            read_booked(&answer(booked_answer("tau3", &params))),
            Ok(params)
        );
        let own = OwnConstraints {
            free: 30,
            least: vec![("tau3".into(), 12), ("tau5".into(), 4)],
        };
        assert_eq!(read_constraints(&answer(constraints_answer(&own))), Ok(own));
        // A bid answer that is another act's is not a bid.
        assert_eq!(read_bid(&answer(booked_answer("tau3", &[]))), None);
    }

    #[test]
    fn a_task_reads_back_as_it_was_described() {
        let leaf = Node::new(
            "tau3",
            Task::Action {
                name: "fly-to".into(),
                args: vec![
                    Arg::Name("AreaA".into()),
                    Arg::Num(-7),
                    Arg::Str("a \"b\"".into()),
                ],
            },
        );
        let back = read_task("tau3", &task_expr(&leaf)).expect("reads");
        assert_eq!(back, leaf);
        let goal = Node::new(
            "g",
            Task::Goal {
                name: "relay".into(),
                args: vec![Arg::Num(3)],
            },
        );
        assert_eq!(read_task("g", &task_expr(&goal)).expect("reads"), goal);
        let seq = Node::new("s", Task::Sequence(vec![leaf.clone()]));
        let back = read_task("s", &task_expr(&seq)).expect("reads");
        assert_eq!(back.kind(), "sequence");
        assert!(!back.is_leaf());
        // Through the text form, as a peer sends it.
        let text = named_task_expr(&leaf).to_string();
        let parsed = rade_acl::codec::parse_expr(&text).expect("SL");
        assert_eq!(read_named_task(&parsed).expect("reads"), leaf);
    }

    #[test]
    fn unreadable_tasks_are_errors_with_the_node_named() {
        for text in [
            "(elementary)",
            "(elementary load-box 1.5)",
            "(sequence x)",
            "(jump 3)",
            "load-box",
            "(elementary (a b))",
        ] {
            let e = rade_acl::codec::parse_expr(text).expect("SL");
            let err = read_task("tau9", &e).expect_err(text);
            assert!(err.contains("tau9"), "{text}: {err}");
        }
    }
}
