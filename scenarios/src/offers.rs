//! Who was offered which subtree during the allocation, and what they answered: the
//! subtree allocation protocol's `allocate-subtree` requests (`rade_ontology::subtree`) and
//! their answers, read from the messages as they are routed. This is how a mission shows
//! the thesis's Figure 6.22: a platform in charge of a subtree finds that the subtree does
//! not fit with what it already does in the mission (its flight to a second relay point
//! overlaps its hold of the first), answers `allocation-failed` with the decisions the
//! failure depends on (the thesis's `refuse`), and its delegator offers the subtree to the
//! next candidate of its auction.
//!
//! [`Offers::observe`] takes one message at a time (so a test, or a trace read back, can
//! feed it); [`watch`] installs it as an observer of an agent platform. Only requests sent
//! by a delegation agent count (the interface's relay hop to its own delegation agent
//! carries the same request), and an answer is matched to its request by the receiver and
//! the conversation id.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use rade_acl::{content, AclMessage, Performative};
use rade_ontology::names;
use rade_ontology::subtree::SubtreeReply;
use rade_runtime::Platform;
use serde::Serialize;

/// One offer of a subtree and its answer.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct Offer {
    /// The subtree's root.
    pub node: String,
    /// The platform (or operator station) whose delegation agent asked.
    pub by: String,
    /// The platform asked to be in charge of the subtree.
    pub to: String,
    /// `allocated`, `refused` (no allocation of the subtree fits), `failure-point`
    /// (section 5.4.9's Search Upwards goes on in the asker), `stopped` (out of time),
    /// `pending` (no answer seen).
    pub answer: String,
    /// A refusal's conflict: the decisions given to the asked platform that its failure
    /// depends on.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub conflict: Vec<String>,
    /// A `failure` or `refuse` of the request itself: its content.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// The offers of one run, in the order they were made.
#[derive(Debug, Default)]
pub struct Offers {
    /// Open requests: (asker's agent name, conversation id) to the offer's index.
    open: HashMap<(String, String), usize>,
    offers: Vec<Offer>,
    /// When each offer was made (µs since the epoch): offers seen in several processes
    /// are merged in this order.
    opened: Vec<u64>,
}

impl Offers {
    /// Reads one routed message: an `allocate-subtree` request from a delegation agent
    /// opens an offer; the answer to it (to that agent, in that conversation) settles it.
    pub fn observe(&mut self, m: &AclMessage) {
        self.observe_directed(m, false)
    }

    /// [`Offers::observe`] for a message that came in from another process (`inbound`):
    /// an offer is opened only where its asker runs, so that each is counted once.
    pub fn observe_directed(&mut self, m: &AclMessage, inbound: bool) {
        if m.ontology.as_deref() != Some(rade_ontology::subtree::ALLOCATION_ONTOLOGY) {
            return;
        }
        let (Some(text), Some(conv)) = (m.content.as_deref(), m.conversation_id.as_deref()) else {
            return;
        };
        let sender = m.sender_name();
        if m.performative == Performative::Request {
            if inbound {
                return;
            }
            if !sender
                .split('@')
                .next()
                .is_some_and(|n| n.ends_with("-delegation"))
            {
                return;
            }
            let Ok((_, act)) = content::read_request(text) else {
                return;
            };
            let Some(frame) = act.frame() else {
                return;
            };
            if !frame.head.eq_ignore_ascii_case("allocate-subtree") {
                return;
            }
            let Some(root) = frame.slot("root").and_then(|x| x.as_text()) else {
                return;
            };
            let Some(to) = m
                .receivers
                .first()
                .and_then(|r| names::platform_of(&r.name))
            else {
                return;
            };
            self.open
                .insert((sender.to_string(), conv.to_string()), self.offers.len());
            self.opened.push(
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_micros() as u64),
            );
            self.offers.push(Offer {
                node: root.to_string(),
                by: names::platform_of(sender).unwrap_or(sender).to_string(),
                to: to.to_string(),
                answer: "pending".into(),
                conflict: Vec::new(),
                reason: None,
            });
            return;
        }
        let Some(receiver) = m.receivers.first() else {
            return;
        };
        let Some(&k) = self.open.get(&(receiver.name.clone(), conv.to_string())) else {
            return;
        };
        let offer = &mut self.offers[k];
        match m.performative {
            Performative::Inform => match SubtreeReply::read(text) {
                Ok((SubtreeReply::Succeeded { .. }, _, _)) => offer.answer = "allocated".into(),
                Ok((SubtreeReply::Failed { conflict }, _, _)) => {
                    offer.answer = "refused".into();
                    offer.conflict = conflict;
                }
                Ok((SubtreeReply::FailurePoint { .. }, _, _)) => {
                    offer.answer = "failure-point".into()
                }
                Ok((SubtreeReply::Stopped, _, _)) => offer.answer = "stopped".into(),
                // An `agree` or another inform of the conversation: not the answer.
                Err(_) => return,
            },
            Performative::Refuse => {
                offer.answer = "refused".into();
                match SubtreeReply::read(text) {
                    Ok((SubtreeReply::Failed { conflict }, _, _)) => offer.conflict = conflict,
                    _ => offer.reason = Some(text.to_string()),
                }
            }
            Performative::Failure | Performative::NotUnderstood => {
                offer.answer = "refused".into();
                offer.reason = Some(text.to_string());
            }
            _ => return,
        }
        self.open.remove(&(receiver.name.clone(), conv.to_string()));
    }

    /// The offers so far, in the order they were made.
    pub fn offers(&self) -> &[Offer] {
        &self.offers
    }

    /// The offers with when each was made (µs since the epoch).
    pub fn timed(&self) -> Vec<(u64, Offer)> {
        self.opened
            .iter()
            .copied()
            .zip(self.offers.iter().cloned())
            .collect()
    }

    /// The offers as text, one line per subtree offered, its candidates in the order they
    /// were asked: `OBS offered tau1_relay2 to R1: refused (conflict tau1_hold1
    /// tau1_relay2), then to R2: allocated`. Empty if nothing was offered.
    pub fn text(&self) -> String {
        Self::text_of(&self.offers)
    }

    /// [`Offers::text`] of a list of offers.
    pub fn text_of(offers: &[Offer]) -> String {
        let mut out = String::new();
        let mut k = 0;
        while k < offers.len() {
            let first = &offers[k];
            let mut line = format!("  {} offered {}", first.by, first.node);
            let mut then = "";
            while k < offers.len() && offers[k].node == first.node && offers[k].by == first.by {
                let o = &offers[k];
                line.push_str(&format!("{then} to {}: {}", o.to, o.answer));
                if !o.conflict.is_empty() {
                    line.push_str(&format!(" (conflict {})", o.conflict.join(" ")));
                }
                then = ", then";
                k += 1;
            }
            out.push_str(&line);
            out.push('\n');
        }
        if out.is_empty() {
            return out;
        }
        format!("subtrees offered to the platforms in charge (allocate-subtree):\n{out}")
    }
}

/// Records the offers made on agent platform `p` from now on.
pub fn watch(p: &Platform) -> Arc<Mutex<Offers>> {
    let offers = Arc::new(Mutex::new(Offers::default()));
    let o = offers.clone();
    p.observe_directed(move |m, inbound| {
        if let Ok(mut o) = o.lock() {
            o.observe_directed(m, inbound);
        }
    });
    offers
}

#[cfg(test)]
mod tests {
    use super::*;
    use rade_acl::{AgentId, Expr};

    fn request(from: &str, to: &str, conv: &str, root: &str) -> AclMessage {
        let to = AgentId::new(to);
        let act = Expr::list([
            Expr::word("allocate-subtree"),
            Expr::word(":root"),
            Expr::word(root),
        ]);
        AclMessage::new(Performative::Request)
            .with_sender(AgentId::new(from))
            .with_receiver(to.clone())
            .with_ontology(rade_ontology::subtree::ALLOCATION_ONTOLOGY)
            .with_conversation_id(conv)
            .with_content(content::content_of([content::action(&to, act)]))
    }

    fn answer(from: &str, to: &str, conv: &str, reply: SubtreeReply) -> AclMessage {
        let action = Expr::list([Expr::word("allocate-subtree")]);
        let value = reply.to_expr(&Default::default(), &Default::default());
        AclMessage::new(Performative::Inform)
            .with_sender(AgentId::new(from))
            .with_receiver(AgentId::new(to))
            .with_ontology(rade_ontology::subtree::ALLOCATION_ONTOLOGY)
            .with_conversation_id(conv)
            .with_content(content::result(&action, value))
    }

    #[test]
    fn a_refusal_and_the_next_candidate_are_read_from_the_messages() {
        let mut o = Offers::default();
        o.observe(&request(
            "OBS-delegation@rade",
            "R1-interface@rade",
            "c1",
            "relay2",
        ));
        // The interface's relay hop to its delegation agent is not a second offer.
        o.observe(&request(
            "R1-interface@rade",
            "R1-delegation@rade",
            "c2",
            "relay2",
        ));
        o.observe(&answer(
            "R1-interface@rade",
            "OBS-delegation@rade",
            "c1",
            SubtreeReply::Failed {
                conflict: vec!["hold1".into(), "relay2".into()],
            },
        ));
        o.observe(&request(
            "OBS-delegation@rade",
            "R2-interface@rade",
            "c3",
            "relay2",
        ));
        // An answer in another conversation settles nothing.
        o.observe(&answer(
            "R2-interface@rade",
            "OBS-delegation@rade",
            "c9",
            SubtreeReply::Stopped,
        ));
        assert_eq!(o.offers()[1].answer, "pending");
        o.observe(&answer(
            "R2-interface@rade",
            "OBS-delegation@rade",
            "c3",
            SubtreeReply::Succeeded {
                handle: 1,
                nodes: Vec::new(),
            },
        ));
        let got: Vec<(&str, &str, &str)> = o
            .offers()
            .iter()
            .map(|x| (x.node.as_str(), x.to.as_str(), x.answer.as_str()))
            .collect();
        assert_eq!(
            got,
            [("relay2", "R1", "refused"), ("relay2", "R2", "allocated")]
        );
        assert_eq!(o.offers()[0].conflict, ["hold1", "relay2"]);
        assert_eq!(o.offers()[0].by, "OBS");
        let text = o.text();
        assert!(
            text.contains(
                "OBS offered relay2 to R1: refused (conflict hold1 relay2), then to R2: allocated"
            ),
            "{text}"
        );
    }
}
