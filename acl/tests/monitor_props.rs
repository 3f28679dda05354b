//! Property tests of the conformance monitor against an independent model.
//!
//! The model below does not use the session table: it lists, per protocol, the complete
//! legal sessions as explicit scripts (the base flows of the FIPA diagrams, plus
//! not-understood from either party at any point, plus cancel at any waiting point with the
//! responder's crossing messages and the cancel answer). Generated traces interleave several
//! conversations built from these scripts; the monitor must accept every one. Each mutation
//! (a changed performative, a stranger as sender, a broken in-reply-to, a duplicated message)
//! that leaves the model's language must be rejected at exactly the mutated message.

use proptest::prelude::*;

use rade_acl::protocol::monitor::{check_trace, Verdict};
use rade_acl::protocol::{Party, Protocol};
use rade_acl::{AclMessage, Performative as P};

/// One step of a script: who sends what, and whether it answers the cancel.
type Tok = (Party, P, bool);

const I: Party = Party::Initiator;
const R: Party = Party::Responder;

/// The base flows: (script, whether it ends the session).
fn base_scripts(proto: Protocol) -> Vec<(Vec<(Party, P)>, bool)> {
    match proto {
        Protocol::Request | Protocol::Query | Protocol::RequestWhen => vec![
            (vec![(R, P::Refuse)], true),
            (vec![(R, P::Inform)], true),
            (vec![(R, P::Failure)], true),
            (vec![(R, P::Agree), (R, P::Inform)], true),
            (vec![(R, P::Agree), (R, P::Failure)], true),
        ],
        Protocol::ContractNet => vec![
            (vec![(R, P::Refuse)], true),
            (vec![(R, P::Failure)], true),
            (vec![(R, P::Propose), (I, P::RejectProposal)], true),
            (
                vec![(R, P::Propose), (I, P::AcceptProposal), (R, P::Inform)],
                true,
            ),
            (
                vec![(R, P::Propose), (I, P::AcceptProposal), (R, P::Failure)],
                true,
            ),
        ],
        Protocol::Subscribe => {
            let mut v = vec![(vec![(R, P::Refuse)], true), (vec![(R, P::Failure)], true)];
            for first in [P::Agree, P::Inform] {
                for n in 0..3 {
                    let mut s = vec![(R, first)];
                    s.extend(std::iter::repeat_n((R, P::Inform), n));
                    v.push((s.clone(), false));
                    s.push((R, P::Failure));
                    v.push((s, true));
                }
            }
            v
        }
        Protocol::Propose => vec![
            (vec![(R, P::AcceptProposal)], true),
            (vec![(R, P::RejectProposal)], true),
        ],
    }
}

fn all_scripts(proto: Protocol) -> Vec<Vec<Tok>> {
    let mut out = Vec::new();
    let tok = |(p, q): (Party, P)| (p, q, false);
    for (base, complete) in base_scripts(proto) {
        let n = base.len();
        out.push(base.iter().copied().map(tok).collect::<Vec<_>>());
        for k in 0..=n {
            if k == n && complete {
                break;
            }
            let prefix: Vec<Tok> = base[..k].iter().copied().map(tok).collect();
            for party in [I, R] {
                let mut s = prefix.clone();
                s.push((party, P::NotUnderstood, false));
                out.push(s);
            }
            if proto == Protocol::Propose {
                continue;
            }
            let mut c = prefix.clone();
            c.push((I, P::Cancel, false));
            out.push(c.clone());
            let mut j = k;
            loop {
                let mut s = c.clone();
                s.extend(base[k..j].iter().copied().map(tok));
                if j == n && complete {
                    out.push(s);
                    break;
                }
                for ans in [P::Inform, P::Failure, P::NotUnderstood] {
                    let mut t = s.clone();
                    t.push((R, ans, true));
                    out.push(t);
                }
                out.push(s.clone());
                let mut t = s;
                t.push((I, P::NotUnderstood, false));
                out.push(t);
                if j < n && base[j].0 == R {
                    j += 1;
                } else {
                    break;
                }
            }
        }
    }
    out
}

/// Puts a token sequence in the model's normal form: not-understood ends a session whether
/// or not it answers a cancel, and a run of subscription notifications counts as one (they loop).
fn norm(proto: Protocol, toks: &[Tok]) -> Vec<Tok> {
    let mut out: Vec<Tok> = Vec::new();
    for &(party, p, answers) in toks {
        let t = (party, p, answers && p != P::NotUnderstood);
        let n = out.len();
        let notification = (R, P::Inform, false);
        if proto == Protocol::Subscribe && t == notification && n >= 1 && out[n - 1] == t {
            continue;
        }
        out.push(t);
    }
    out
}

fn legal_prefix(proto: Protocol, toks: &[Tok]) -> bool {
    let toks = norm(proto, toks);
    all_scripts(proto)
        .iter()
        .map(|s| norm(proto, s))
        .any(|s| s.len() >= toks.len() && s[..toks.len()] == *toks)
}

#[derive(Debug, Clone)]
struct Conv {
    proto: Protocol,
    opening: P,
    script: Vec<Tok>,
}

fn conv() -> impl Strategy<Value = Conv> {
    prop::sample::select(Protocol::ALL.to_vec()).prop_flat_map(|proto| {
        let scripts = all_scripts(proto);
        (
            prop::sample::select(scripts),
            prop::sample::select(proto.initiating().to_vec()),
        )
            .prop_map(move |(script, opening)| Conv {
                proto,
                opening,
                script,
            })
    })
}

/// Builds the messages of conversation `k` with correct reply chaining.
fn messages(k: usize, c: &Conv) -> Vec<AclMessage> {
    let cid = format!("c{k}");
    let (ini, res) = (format!("i{k}"), format!("r{k}"));
    let base = |p: P, from: &str, to: &str| {
        AclMessage::new(p)
            .with_sender(from)
            .with_receiver(to)
            .with_conversation_id(cid.clone())
            .with_protocol(c.proto.name())
    };
    let mut out = vec![base(c.opening, &ini, &res).with_reply_with(format!("{cid}.i0"))];
    let mut last_i = format!("{cid}.i0");
    let mut last_r: Option<String> = None;
    let mut cancel_rw: Option<String> = None;
    for (n, (party, p, answers_cancel)) in c.script.iter().enumerate() {
        let m = match party {
            Party::Initiator => {
                let rw = format!("{cid}.i{}", n + 1);
                let mut m = base(*p, &ini, &res).with_reply_with(rw.clone());
                if *p == P::Cancel {
                    cancel_rw = Some(rw);
                } else {
                    if let Some(r) = &last_r {
                        m = m.with_in_reply_to(r.clone());
                    }
                    last_i = rw;
                }
                m
            }
            Party::Responder => {
                let rw = format!("{cid}.r{}", n + 1);
                let irt = if *answers_cancel {
                    cancel_rw.clone().unwrap_or_default()
                } else {
                    last_i.clone()
                };
                last_r = Some(rw.clone());
                base(*p, &res, &ini)
                    .with_reply_with(rw)
                    .with_in_reply_to(irt)
            }
        };
        out.push(m);
    }
    out
}

/// Interleaves conversations: `picks` chooses which conversation moves next.
fn interleave(convs: &[Vec<AclMessage>], picks: &[usize]) -> Vec<(usize, usize, AclMessage)> {
    let mut next = vec![0; convs.len()];
    let mut out = Vec::new();
    let mut pi = 0;
    while out.len() < convs.iter().map(Vec::len).sum::<usize>() {
        let mut k = picks.get(pi).copied().unwrap_or(0) % convs.len();
        pi += 1;
        while next[k] >= convs[k].len() {
            k = (k + 1) % convs.len();
        }
        out.push((k, next[k], convs[k][next[k]].clone()));
        next[k] += 1;
    }
    out
}

fn violation_index(trace: &[AclMessage], cid: &str) -> Option<usize> {
    check_trace(trace)
        .into_iter()
        .find(|r| r.conversation_id == cid)
        .and_then(|r| match r.verdict {
            Verdict::Violation { index, .. } => Some(index),
            _ => None,
        })
}

fn tokens_of(c: &Conv) -> Vec<Tok> {
    c.script.clone()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1024, .. ProptestConfig::default() })]

    #[test]
    fn legal_traces_conform(convs in prop::collection::vec(conv(), 1..5), picks in prop::collection::vec(any::<usize>(), 0..40)) {
        let built: Vec<_> = convs.iter().enumerate().map(|(k, c)| messages(k, c)).collect();
        let trace: Vec<_> = interleave(&built, &picks).into_iter().map(|(_, _, m)| m).collect();
        for r in check_trace(&trace) {
            prop_assert!(r.is_ok(), "{}", r);
        }
    }

    #[test]
    fn mutated_performative_is_rejected_where_it_happens(
        convs in prop::collection::vec(conv(), 1..4),
        picks in prop::collection::vec(any::<usize>(), 0..40),
        which in any::<prop::sample::Index>(),
        newp in prop::sample::select(P::ALL.to_vec()),
    ) {
        let built: Vec<_> = convs.iter().enumerate().map(|(k, c)| messages(k, c)).collect();
        let mut trace = interleave(&built, &picks);
        let at = which.index(trace.len());
        let (k, pos, _) = trace[at].clone();
        let c = &convs[k];
        // What the model says of the mutated conversation prefix.
        let legal = if pos == 0 {
            c.proto.initiating().contains(&newp)
        } else {
            let mut toks = tokens_of(c)[..pos].to_vec();
            let orig = tokens_of(c)[pos - 1];
            toks[pos - 1] = (orig.0, newp, orig.2);
            legal_prefix(c.proto, &toks)
        };
        prop_assume!(!legal);
        trace[at].2.performative = newp;
        let msgs: Vec<_> = trace.into_iter().map(|(_, _, m)| m).collect();
        prop_assert_eq!(violation_index(&msgs, &format!("c{k}")), Some(at));
    }

    #[test]
    fn strangers_and_broken_replies_are_rejected(
        c in conv(),
        which in any::<prop::sample::Index>(),
        kind in 0u8..3,
    ) {
        let mut msgs = messages(0, &c);
        prop_assume!(msgs.len() > 1);
        let at = 1 + which.index(msgs.len() - 1);
        let answers = msgs[at].sender_name() == "r0"
            || matches!(msgs[at].performative, P::AcceptProposal | P::RejectProposal);
        match kind {
            0 => msgs[at].sender = Some("mallory".into()),
            1 if answers => msgs[at].in_reply_to = Some("bogus".into()),
            1 => return Ok(()),
            _ => {
                // Duplicate the message: illegal exactly when the model says so.
                let toks = tokens_of(&c);
                let mut dup = toks[..at].to_vec();
                dup.push(toks[at - 1]);
                prop_assume!(!legal_prefix(c.proto, &dup));
                let m = msgs[at].clone();
                msgs.insert(at + 1, m);
                prop_assert_eq!(violation_index(&msgs, "c0"), Some(at + 1));
                return Ok(());
            }
        }
        prop_assert_eq!(violation_index(&msgs, "c0"), Some(at));
    }
}
