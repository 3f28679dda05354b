//! The contents of the execution protocol (ontology [`EXECUTION_ONTOLOGY`]), plain
//! types that read and write SL expressions:
//!
//! ```text
//! (execute-tst :mission "M" :tst "<sub-TST>" :allocation (sequence (node ...) ...))
//!     the delegation agent hands its execution agent an accepted sub-TST; inform done
//! (start-node :mission "M" :node N :at T :within MS [:monitor AGENT])
//!     start held root N at virtual time T (AGENT monitors the mission: see `absorb`);
//!     answered, when it is over, by
//!     inform  (node-done :node N :start S :end E :executed (sequence (executed ...) ...))
//!     failure (node-failed :node N :reason "..." :executed (...))
//! (await-node :mission "M" :node N)
//!     from the platform's delegation agent, for a held root it handed over: answered
//!     when that node is over as `start-node` is (at once if it is over already), so
//!     that the Delegation Protocol's final answer reports the execution
//! (absorb :mission "M" :node N :platform P :start S :end E)
//!     to the mission's monitor, from the execution agent of P, whose elementary node N
//!     started at S ends at E, past its booked end even at its best: may the delay stand?
//!     inform (absorbed :node N :mission-end T) if the mission's constraints hold with it
//!     (what follows starts later), refuse with the constraint it breaks otherwise (N
//!     fails at its booked end); `rade_allocate::monitor` decides
//! (tasks)
//!     inform (sequence (task :node N :start S :end E) ...): every node held, as planned
//! (abort-mission :mission "M")
//!     the platform stops its part of M (the starts it serves fail "aborted"), releases
//!     its bookings of M's nodes that did not run, from when it is free again (its
//!     resource agent's `cancel-mission`, which publishes it in the DF), and answers
//!     inform (mission-aborted :mission "M" :platform P :free-from F :executed (...))
//!     with the records of its own elementary nodes; a lost platform answers nothing
//! ```
//!
//! `:within` is how long the asker waits for the answer (milliseconds); the asked platform
//! waits less for its own children, so that the platform nearest a silent one notices it
//! first. Each `executed` is one elementary node: `(executed :node N :action A :platform P
//! :planned-start S :planned-end E :actual-start S|none :actual-end E|none :status done
//! :reason "..." :parameters (sequence (parameter :name Speed2 :value "8") ...))`.

use rade_acl::{content, Expr};

use std::time::Duration;

use rade_acl::{AclMessage, AgentId, Performative};
use rade_allocate::{Entry, Executed, NodeOutcome};
use rade_tst::Node;

use crate::records::{entries_expr, read_entries};
use crate::resource::{parameters_expr, read_parameters};

/// The ontology of the execution protocol.
pub const EXECUTION_ONTOLOGY: &str = "rade-execution";

/// How much less a platform waits for its children than its asker waits for it. A
/// backstop only, for a platform that is alive but never answers: a lost platform is found
/// by its lease (`rade_runtime::liveness`, 1 s by default at every depth), so this is long
/// enough that a loaded machine never reaches it.
pub const WAIT_STEP: Duration = Duration::from_secs(20);

/// How many [`WAIT_STEP`]s the operator waits for a mission of `tst`: one per level, and
/// two more (the deepest platform's own work, and the answer's way up).
pub fn levels(tst: &Node) -> u32 {
    fn depth(n: &Node) -> u32 {
        1 + n.children().into_iter().map(depth).max().unwrap_or(0)
    }
    depth(tst).min(1_000) + 2
}

/// A `fipa-request` of the execution protocol to `to`, answered within `within`.
pub fn request(to: &AgentId, act: Expr, within: Duration) -> AclMessage {
    let mut m = AclMessage::new(Performative::Request)
        .with_receiver(to.clone())
        .with_protocol("fipa-request")
        .with_language(content::SL0)
        .with_ontology(EXECUTION_ONTOLOGY)
        .with_content(content::content_of([content::action(to, act)]));
    m.reply_by = Some(rade_acl::AclDateTime::from_timestamp(
        rade_acl::Timestamp::now().after(within),
    ));
    m
}

/// An execution-protocol request `act` to `to` (a platform's interface), awaited for
/// `within` (an `abort-mission`, say).
pub fn abort_request(to: &AgentId, act: Expr, within: Duration) -> AclMessage {
    request(to, act, within)
}

/// `execute-tst` for `mission` to the execution agent `to` (the delegation agent's
/// hand-over).
pub fn hand_over(to: &AgentId, mission: &str, tst: &Node, entries: &[Entry]) -> AclMessage {
    request(
        to,
        execute_tst_act(mission, tst, entries),
        Duration::from_secs(30),
    )
}

/// `start-node` for held root `node` of `mission` at virtual time `at`, to `to` (a
/// platform's interface), whose answer is awaited for `within`; with `realtime`, actions
/// run against the wall clock that many time steps a second.
pub fn start_request(
    to: &AgentId,
    mission: &str,
    node: &str,
    at: i64,
    within: Duration,
    realtime: Option<f64>,
    monitor: Option<&str>,
) -> AclMessage {
    request(
        to,
        with_monitor(
            start_node_act(mission, node, at, within.as_millis() as u64, realtime),
            monitor,
        ),
        within,
    )
}

/// A `(start-node ...)` with `:monitor AGENT` (the agent late actions ask), if any.
pub fn with_monitor(act: Expr, monitor: Option<&str>) -> Expr {
    match (act, monitor) {
        (Expr::List(mut v), Some(m)) => {
            v.extend([Expr::word(":monitor"), Expr::string(m.to_string())]);
            Expr::List(v)
        }
        (act, _) => act,
    }
}

/// The `:monitor` of a `(start-node ...)`, if it names one.
pub fn monitor_of(f: &rade_acl::expr::Frame<'_>) -> Option<String> {
    f.slot("monitor")
        .and_then(Expr::as_text)
        .filter(|m| !m.is_empty())
        .map(str::to_string)
}

/// `(await-node :mission "M" :node N)`.
pub fn await_node_act(mission: &str, node: &str) -> Expr {
    Expr::list([
        Expr::word("await-node"),
        Expr::word(":mission"),
        Expr::string(mission.to_string()),
        Expr::word(":node"),
        Expr::word(node.to_string()),
    ])
}

/// Reads `(await-node ...)`: mission and node.
pub fn read_await_node(f: &rade_acl::expr::Frame<'_>) -> Result<(String, String), String> {
    Ok((text(f, "mission")?, text(f, "node")?))
}

/// `(absorb ...)`: `platform`'s `node` of `mission`, started at `start`, ends at `end`.
pub fn absorb_act(mission: &str, node: &str, platform: &str, start: i64, end: i64) -> Expr {
    Expr::list([
        Expr::word("absorb"),
        Expr::word(":mission"),
        Expr::string(mission.to_string()),
        Expr::word(":node"),
        Expr::word(node.to_string()),
        Expr::word(":platform"),
        Expr::word(platform.to_string()),
        Expr::word(":start"),
        Expr::Num(start.to_string()),
        Expr::word(":end"),
        Expr::Num(end.to_string()),
    ])
}

/// What an `absorb` asks: mission, node, platform, start, end.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Absorb {
    pub mission: String,
    pub node: String,
    pub platform: String,
    pub start: i64,
    pub end: i64,
}

/// Reads `(absorb ...)`, saying which slot is missing or wrong.
pub fn read_absorb(f: &rade_acl::expr::Frame<'_>) -> Result<Absorb, String> {
    let time = |s: &str| {
        num(f.slot(s))
            .filter(|t| (0..=rade_constraints::limits::MAX_TIME).contains(t))
            .ok_or_else(|| format!(":{s} is missing, not an integer, or outside 0..2^40"))
    };
    Ok(Absorb {
        mission: text(f, "mission")?,
        node: text(f, "node")?,
        platform: text(f, "platform")?,
        start: time("start")?,
        end: time("end")?,
    })
}

/// The monitor's leave: `(absorbed :node N :mission-end T)`.
pub fn absorbed_expr(node: &str, mission_end: i64) -> Expr {
    Expr::list([
        Expr::word("absorbed"),
        Expr::word(":node"),
        Expr::word(node.to_string()),
        Expr::word(":mission-end"),
        Expr::Num(mission_end.to_string()),
    ])
}

/// `(tasks)`: asks an execution agent for the tasks it holds.
pub fn tasks_act() -> Expr {
    Expr::list([Expr::word("tasks")])
}

/// The answer to [`tasks_act`]: `(sequence (task :node N :start S :end E) ...)`, every node
/// held as (node, start, end), as planned.
pub fn tasks_answer(tasks: &[(String, i64, i64)]) -> Expr {
    crate::resource::intervals_expr("task", tasks)
}

fn num(e: Option<&Expr>) -> Option<i64> {
    e.and_then(Expr::as_text).and_then(|t| t.parse().ok())
}

fn text(f: &rade_acl::expr::Frame<'_>, slot: &str) -> Result<String, String> {
    f.slot(slot)
        .and_then(Expr::as_text)
        .map(str::to_string)
        .ok_or_else(|| format!(":{slot} is missing or not a word"))
}

fn maybe(v: Option<i64>) -> Expr {
    match v {
        Some(v) => Expr::Num(v.to_string()),
        None => Expr::word("none"),
    }
}

/// `(execute-tst ...)`.
pub fn execute_tst_act(mission: &str, tst: &rade_tst::Node, entries: &[Entry]) -> Expr {
    Expr::list([
        Expr::word("execute-tst"),
        Expr::word(":mission"),
        Expr::string(mission.to_string()),
        Expr::word(":tst"),
        Expr::string(rade_tst::print(tst)),
        Expr::word(":allocation"),
        entries_expr(entries),
    ])
}

/// Reads `(execute-tst ...)`: mission, sub-TST, allocation.
pub fn read_execute_tst(
    f: &rade_acl::expr::Frame<'_>,
) -> Result<(String, rade_tst::Node, Vec<Entry>), String> {
    let mission = text(f, "mission")?;
    let tst = rade_tst::parse(&text(f, "tst")?).map_err(|e| format!("the sub-TST: {e}"))?;
    let entries = read_entries(f.slot("allocation").ok_or(":allocation is missing")?)?;
    Ok((mission, tst, entries))
}

/// `(start-node ...)`.
pub fn start_node_act(
    mission: &str,
    node: &str,
    at: i64,
    within_ms: u64,
    realtime: Option<f64>,
) -> Expr {
    let mut v = vec![
        Expr::word("start-node"),
        Expr::word(":mission"),
        Expr::string(mission.to_string()),
        Expr::word(":node"),
        Expr::word(node.to_string()),
        Expr::word(":at"),
        Expr::Num(at.to_string()),
        Expr::word(":within"),
        Expr::Num(within_ms.to_string()),
    ];
    if let Some(f) = realtime {
        v.extend([Expr::word(":realtime"), Expr::Num(f.to_string())]);
    }
    Expr::List(v)
}

/// What a `start-node` asks: mission, node, virtual time, how long the asker waits
/// (milliseconds), the real-time factor if any.
pub type StartNode = (String, String, i64, u64, Option<f64>);

/// Reads `(start-node ...)`.
pub fn read_start_node(f: &rade_acl::expr::Frame<'_>) -> Result<StartNode, String> {
    let at = num(f.slot("at")).ok_or(":at is missing or not an integer")?;
    let within = num(f.slot("within")).unwrap_or(0).clamp(0, 86_400_000) as u64;
    let realtime = match f.slot("realtime").and_then(Expr::as_text) {
        None => None,
        Some(t) => Some(
            t.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x > 0.0)
                .ok_or_else(|| format!(":realtime {t:?} is not a positive number"))?,
        ),
    };
    Ok((text(f, "mission")?, text(f, "node")?, at, within, realtime))
}

fn executed_expr(e: &Executed) -> Expr {
    let mut v = vec![
        Expr::word("executed"),
        Expr::word(":node"),
        Expr::word(e.node.clone()),
        Expr::word(":action"),
        Expr::word(e.action.clone()),
        Expr::word(":platform"),
        Expr::word(e.platform.clone()),
        Expr::word(":planned-start"),
        Expr::Num(e.planned_start.to_string()),
        Expr::word(":planned-end"),
        Expr::Num(e.planned_end.to_string()),
        Expr::word(":actual-start"),
        maybe(e.actual_start),
        Expr::word(":actual-end"),
        maybe(e.actual_end),
        Expr::word(":status"),
        Expr::word(e.status.clone()),
    ];
    if let Some(r) = &e.reason {
        v.extend([Expr::word(":reason"), Expr::string(r.clone())]);
    }
    v.extend([Expr::word(":parameters"), parameters_expr(&e.parameters)]);
    Expr::List(v)
}

fn read_executed(e: &Expr) -> Result<Executed, String> {
    let f = e
        .frame()
        .filter(|f| f.is("executed"))
        .ok_or("not an (executed ...)")?;
    let need = |s: &str| num(f.slot(s)).ok_or_else(|| format!(":{s} is missing"));
    Ok(Executed {
        node: text(&f, "node")?,
        action: text(&f, "action")?,
        platform: text(&f, "platform")?,
        planned_start: need("planned-start")?,
        planned_end: need("planned-end")?,
        actual_start: num(f.slot("actual-start")),
        actual_end: num(f.slot("actual-end")),
        status: text(&f, "status")?,
        reason: f.slot("reason").and_then(Expr::as_text).map(str::to_string),
        parameters: match f.slot("parameters") {
            Some(p) => read_parameters(p)?,
            None => Vec::new(),
        },
    })
}

pub fn executed_list(v: &[Executed]) -> Expr {
    let mut l = vec![Expr::word("sequence")];
    l.extend(v.iter().map(executed_expr));
    Expr::List(l)
}

pub fn read_executed_list(e: Option<&Expr>) -> Result<Vec<Executed>, String> {
    let l = e
        .and_then(Expr::as_list)
        .filter(|l| l.first().is_some_and(|h| h.is_word("sequence")))
        .ok_or(":executed is not (sequence ...)")?;
    l[1..].iter().map(read_executed).collect()
}

/// `(abort-mission :mission "M")`.
pub fn abort_act(mission: &str) -> Expr {
    Expr::list([
        Expr::word("abort-mission"),
        Expr::word(":mission"),
        Expr::string(mission.to_string()),
    ])
}

/// `(mission-aborted ...)`: what an aborting platform answers.
pub fn aborted_expr(mission: &str, platform: &str, free_from: i64, executed: &[Executed]) -> Expr {
    Expr::list([
        Expr::word("mission-aborted"),
        Expr::word(":mission"),
        Expr::string(mission.to_string()),
        Expr::word(":platform"),
        Expr::word(platform.to_string()),
        Expr::word(":free-from"),
        Expr::Num(free_from.to_string()),
        Expr::word(":executed"),
        executed_list(executed),
    ])
}

/// What an aborting platform said: its name, when it is free again, its records.
pub type Aborted = (String, i64, Vec<Executed>);

/// Reads an `inform` `((result A (mission-aborted ...)))`.
pub fn read_aborted(content_text: &str) -> Result<Aborted, String> {
    let terms = content::terms(content_text).map_err(|e| e.to_string())?;
    let value = terms
        .first()
        .and_then(Expr::as_list)
        .and_then(|l| l.last())
        .ok_or("not an answer of the execution protocol")?;
    let f = value
        .frame()
        .filter(|f| f.is("mission-aborted"))
        .ok_or("not (mission-aborted ...)")?;
    let free = num(f.slot("free-from")).ok_or(":free-from is missing")?;
    Ok((
        text(&f, "platform")?,
        free,
        read_executed_list(f.slot("executed"))?,
    ))
}

/// The value of a held root's answer: `(node-done ...)` or `(node-failed ...)`.
pub fn outcome_expr(
    node: &str,
    outcome: &Result<(i64, i64), String>,
    executed: &[Executed],
) -> Expr {
    let mut v = match outcome {
        Ok((s, e)) => vec![
            Expr::word("node-done"),
            Expr::word(":node"),
            Expr::word(node.to_string()),
            Expr::word(":start"),
            Expr::Num(s.to_string()),
            Expr::word(":end"),
            Expr::Num(e.to_string()),
        ],
        Err(why) => vec![
            Expr::word("node-failed"),
            Expr::word(":node"),
            Expr::word(node.to_string()),
            Expr::word(":reason"),
            Expr::string(why.clone()),
        ],
    };
    v.extend([Expr::word(":executed"), executed_list(executed)]);
    Expr::List(v)
}

/// `value` (a `(node-failed ...)`) with `:silent (P ...)`: the platforms found silent below
/// the node, so that whoever repairs the mission need not wait for them again.
pub fn with_silent(value: Expr, silent: &[String]) -> Expr {
    if silent.is_empty() {
        return value;
    }
    let mut v = value.as_list().map(<[Expr]>::to_vec).unwrap_or_default();
    v.push(Expr::word(":silent"));
    v.push(Expr::list(silent.iter().map(|p| Expr::word(p.clone()))));
    Expr::List(v)
}

/// The `:silent` platforms of an answer's `(node-failed ...)` value (none if absent).
pub fn silent_of(content_text: &str) -> Vec<String> {
    let Ok(terms) = content::terms(content_text) else {
        return Vec::new();
    };
    let value = match terms.as_slice() {
        [one] => one.as_list().and_then(|l| l.last()).cloned(),
        [_, v] => Some(v.clone()),
        _ => None,
    };
    value
        .as_ref()
        .and_then(Expr::frame)
        .and_then(|f| {
            f.slot("silent")
                .and_then(Expr::as_list)
                .map(<[Expr]>::to_vec)
        })
        .unwrap_or_default()
        .iter()
        .filter_map(|e| e.as_text().map(str::to_string))
        .collect()
}

/// Reads an answer's content (`inform` `((result A V))` or `failure` `(A V)`): the node's
/// outcome and the records, if the value is `(node-done ...)` or `(node-failed ...)`.
pub fn read_outcome(content_text: &str) -> Result<(String, NodeOutcome, Vec<Executed>), String> {
    let terms = content::terms(content_text).map_err(|e| e.to_string())?;
    let value = match terms.as_slice() {
        [one] => one.as_list().and_then(|l| l.last()).cloned(),
        [_, v] => Some(v.clone()),
        _ => None,
    }
    .ok_or("not an answer of the execution protocol")?;
    let f = value.frame().ok_or("the answer's value is not a term")?;
    let node = text(&f, "node")?;
    let executed = read_executed_list(f.slot("executed"))?;
    if f.is("node-done") {
        let s = num(f.slot("start")).ok_or(":start is missing")?;
        let e = num(f.slot("end")).ok_or(":end is missing")?;
        Ok((node, Ok((s, e)), executed))
    } else if f.is("node-failed") {
        Ok((node, Err(text(&f, "reason")?), executed))
    } else {
        Err(format!("{:?} is not node-done or node-failed", f.head))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rade_acl::AgentId;

    #[test]
    fn an_absorb_reads_back_and_a_bad_one_says_what_is_wrong() {
        let act = absorb_act("m-1", "tau2", "P1", 10, 25);
        let read = |e: &Expr| read_absorb(&e.frame().expect("a frame"));
        assert_eq!(
            read(&act),
            Ok(Absorb {
                mission: "m-1".into(),
                node: "tau2".into(),
                platform: "P1".into(),
                start: 10,
                end: 25
            })
        );
        for (bad, slot) in [
            ("(absorb :mission m :node n :platform P :start 1)", ":end"),
            (
                "(absorb :mission m :node n :platform P :start -1 :end 3)",
                ":start",
            ),
            (
                "(absorb :mission m :node n :platform P :start 1 :end 2000000000000)",
                ":end",
            ),
            ("(absorb :mission m :platform P :start 1 :end 3)", ":node"),
        ] {
            let e = read(&Expr::parse(bad).expect("parses")).expect_err(bad);
            assert!(e.contains(slot), "{bad}: {e}");
        }
        let start = with_monitor(
            start_node_act("m", "tau0", 0, 5, None),
            Some("OP-delegation"),
        );
        assert_eq!(
            monitor_of(&start.frame().expect("a frame")).as_deref(),
            Some("OP-delegation")
        );
        let plain = start_node_act("m", "tau0", 0, 5, None);
        assert_eq!(monitor_of(&plain.frame().expect("a frame")), None);
    }

    #[test]
    fn outcomes_read_back_what_was_written() {
        let ex = vec![Executed {
            node: "tau2".into(),
            action: "scan".into(),
            platform: "P1".into(),
            planned_start: 0,
            planned_end: 10,
            actual_start: Some(0),
            actual_end: None,
            status: "failed".into(),
            reason: Some("lost".into()),
            parameters: vec![("Speed2".into(), "4".into())],
        }];
        let action = content::action(
            &AgentId::new("P0-execution@x"),
            start_node_act("m", "tau0", 0, 5, None),
        );
        for o in [Ok((0, 12)), Err("P1 stopped answering".to_string())] {
            let v = outcome_expr("tau0", &o, &ex);
            let text = match &o {
                Ok(_) => content::result(&action, v),
                Err(_) => content::content_of([action.clone(), v]),
            };
            assert_eq!(read_outcome(&text), Ok(("tau0".to_string(), o, ex.clone())));
        }
        let failed = outcome_expr("tau0", &Err("P1 stopped answering".into()), &ex);
        let failed = content::content_of([action.clone(), with_silent(failed, &["P1".into()])]);
        assert_eq!(silent_of(&failed), ["P1"]);
        assert!(
            read_outcome(&failed).is_ok(),
            "the slot does not disturb the reader"
        );
        let aborted = content::result(&action, aborted_expr("m", "P1", 40, &ex));
        assert_eq!(read_aborted(&aborted), Ok(("P1".into(), 40, ex.clone())));
        assert!(read_aborted("((result x (mission-aborted :platform P1)))")
            .is_err_and(|e| e.contains(":free-from")));
        let e = read_outcome("((result x (node-done :node a)))").expect_err("no records");
        assert!(e.contains(":executed"), "{e}");
    }
}
