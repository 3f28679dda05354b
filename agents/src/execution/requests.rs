//! The requests an execution agent serves (ontology `rade-execution`): `execute-tst`
//! (a hand-over, which also lets a start that came first go on), `start-node`,
//! `await-node`, `abort-mission` and `tasks`.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use rade_acl::{content, AclMessage, Expr};
use rade_ontology::execution::{read_execute_tst, read_start_node, tasks_answer, WAIT_STEP};
use rade_runtime::{AgentContext, Reply, ResponderHandler};

use super::{ExecutionAgent, Mission, MissionState, Start, Starter};

pub(super) struct Requests;

impl ResponderHandler<ExecutionAgent> for Requests {
    fn prepare_response(
        &mut self,
        agent: &mut ExecutionAgent,
        request: &AclMessage,
        ctx: &mut AgentContext<ExecutionAgent>,
    ) -> Reply {
        let (action, act) = match content::read_request(request.content.as_deref().unwrap_or("")) {
            Ok(x) => x,
            Err(why) => return Reply::NotUnderstood(why),
        };
        let Some(f) = act.frame() else {
            return Reply::NotUnderstood(content::reason(Some(&action), "unsupported-act", None));
        };
        let refuse = |why: String| {
            Reply::Refuse(content::reason(
                Some(&action),
                "unrecognised-value",
                Some(&why),
            ))
        };
        match f.head {
            "execute-tst" => {
                let (mission, tst, entries) = match read_execute_tst(&f) {
                    Ok(x) => x,
                    Err(why) => return refuse(why),
                };
                let me = agent.platform();
                let state = agent
                    .missions
                    .entry(mission.clone())
                    .or_insert_with(|| MissionState {
                        m: Mission::new(&me),
                        starters: HashMap::new(),
                        silent: false,
                        aborted: false,
                        silent_seen: Vec::new(),
                        realtime: None,
                        monitor: None,
                        awaiters: HashMap::new(),
                        over: HashMap::new(),
                    });
                if let Err(e) = state.m.hold(&tst, &entries) {
                    return refuse(e.to_string());
                }
                // A start of this sub-TST that came before its hand-over goes on now.
                let early: Vec<u64> = agent
                    .waiting
                    .iter()
                    .filter(|(_, w)| w.mission == mission && w.node == tst.name)
                    .map(|(t, _)| *t)
                    .collect();
                for tag in early {
                    if let Some(w) = agent.waiting.remove(&tag) {
                        let (cid, initiator) = (w.starter.cid.clone(), w.starter.initiator.clone());
                        if let Err(why) = agent.begin(w, ctx) {
                            let r = Reply::Refuse(content::reason(
                                None,
                                "unrecognised-value",
                                Some(&why),
                            ));
                            let _ = ctx.respond(&cid, &initiator, r);
                        }
                    }
                }
                Reply::Inform(content::done(&action))
            }
            "start-node" => {
                let (mission, node, at, within, realtime) = match read_start_node(&f) {
                    Ok(x) => x,
                    Err(why) => return refuse(why),
                };
                let start = Start {
                    mission,
                    node,
                    at,
                    realtime,
                    monitor: rade_ontology::execution::monitor_of(&f),
                    starter: Starter {
                        cid: request.conversation_id.clone().unwrap_or_default(),
                        initiator: request.sender_name().to_string(),
                        act: act.clone(),
                        deadline: Instant::now() + Duration::from_millis(within),
                    },
                    // Half the asker's wait, so that a refusal reaches it before it gives up.
                    hold_by: Instant::now() + Duration::from_millis(within / 2),
                };
                match agent.begin(start, ctx) {
                    Ok(()) => Reply::Later,
                    Err(why) => refuse(why),
                }
            }
            "await-node" => {
                let (mission, node) = match rade_ontology::execution::read_await_node(&f) {
                    Ok(x) => x,
                    Err(why) => return refuse(why),
                };
                let Some(state) = agent.missions.get_mut(&mission) else {
                    return refuse(format!("no mission {mission} is held here"));
                };
                if !state.m.roots().any(|r| r == node) {
                    return refuse(format!("{node} is not the root of a sub-TST held here"));
                }
                let w = Starter {
                    cid: request.conversation_id.clone().unwrap_or_default(),
                    initiator: request.sender_name().to_string(),
                    act: act.clone(),
                    // Until the asker's reply-by (a step if it sets none).
                    deadline: Instant::now()
                        + request.reply_by.map_or(WAIT_STEP, |t| {
                            let now = rade_acl::Timestamp::now();
                            now.until(t.resolve(now))
                        }),
                };
                if let Some((outcome, executed)) = state.over.get(&node) {
                    // Over already: answered after this `Later` is registered.
                    let (outcome, executed) = (outcome.clone(), executed.clone());
                    let silent = state.silent_seen.clone();
                    agent.answers.push((w, node, outcome, executed, silent));
                    ctx.schedule(Duration::ZERO, 0);
                } else {
                    state.awaiters.entry(node).or_default().push(w);
                }
                Reply::Later
            }
            "abort-mission" => match f.slot("mission").and_then(Expr::as_text) {
                None => refuse(":mission is missing or not a word".into()),
                Some(mission) => agent.abort(mission.to_string(), request, &action, ctx),
            },
            "tasks" => {
                let held: Vec<(String, i64, i64)> = agent
                    .held()
                    .into_iter()
                    .map(|t| (t.node, t.start, t.end))
                    .collect();
                Reply::Inform(content::result(&action, tasks_answer(&held)))
            }
            other => Reply::Refuse(content::reason(
                Some(&action),
                "unsupported-function",
                Some(other),
            )),
        }
    }
}
