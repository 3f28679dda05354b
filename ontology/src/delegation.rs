//! The Delegation Protocol's contents (section 5.3.2, an extension of `fipa-contract-net`,
//! ontology [`crate::resource::ONTOLOGY`]): the `cfp` that offers a sub-TST with its
//! allocation ([`DelegateAct`]), the `propose` of the allocation a delegatee booked
//! ([`proposal_content`]), its final `inform` or `failure` (the sub-TST's execution, or
//! [`delegated_content`] for an allocation that is not executed), and the operator's
//! `abort-mission` to the delegator of a mission ([`operator_abort_act`]).

use rade_acl::{content, Expr};
use rade_allocate::Entry;

use crate::records::{entries_expr, read_entries};
use crate::slot;

/// The Delegation Protocol's `cfp`: `(delegate :tst "<sub-TST>" :allocation (sequence ...)
/// :mission "M" [:execute true])`, the sub-TST offered with its allocation; the mission's
/// id (unique across processes) names what the platforms execute. Accepted, it is
/// answered, with `:execute true`, once the sub-TST has executed (thesis 5.3.2: the
/// Contract Net's result is the task carried out): `inform ((result <action> (node-done
/// ...)))` or `failure (<action> (node-failed ...))` with the records of every elementary
/// node below it (`rade_ontology::execution::outcome_expr`); without, once every part is
/// booked and handed over, by `inform` [`delegated_content`].
#[derive(Debug, Clone, PartialEq)]
pub struct DelegateAct {
    pub tst: rade_tst::Node,
    pub entries: Vec<Entry>,
    /// `None` if the cfp names none (the conversation id stands for it then).
    pub mission: Option<String>,
    /// The sub-TST will be executed: the final answer reports its execution.
    pub execute: bool,
}

impl DelegateAct {
    pub fn to_act(&self) -> Expr {
        delegate_act(
            &self.tst,
            &self.entries,
            self.mission.as_deref(),
            self.execute,
        )
    }

    /// Reads what [`DelegateAct::to_act`] wrote, saying what is wrong with anything else.
    pub fn from_act(act: &Expr) -> Result<DelegateAct, String> {
        let f = act
            .frame()
            .filter(|f| f.is("delegate"))
            .ok_or("not a (delegate ...) act")?;
        let text = f
            .slot("tst")
            .and_then(Expr::as_text)
            .ok_or(":tst is missing")?;
        let tst = rade_tst::parse(text).map_err(|e| format!("the sub-TST: {e}"))?;
        let entries = read_entries(f.slot("allocation").ok_or(":allocation is missing")?)?;
        let mission = slot::text(&f, "mission")?.map(str::to_string);
        let execute = slot::flag(&f, "execute")?.unwrap_or(false);
        Ok(DelegateAct {
            tst,
            entries,
            mission,
            execute,
        })
    }
}

/// [`DelegateAct::to_act`] from borrowed parts (what a delegator sends, without copying
/// its sub-TST into a `DelegateAct` first).
pub fn delegate_act(
    tst: &rade_tst::Node,
    entries: &[Entry],
    mission: Option<&str>,
    execute: bool,
) -> Expr {
    let mut v = vec![
        Expr::word("delegate"),
        Expr::word(":tst"),
        Expr::string(rade_tst::print(tst)),
        Expr::word(":allocation"),
        entries_expr(entries),
    ];
    if let Some(m) = mission {
        v.extend([Expr::word(":mission"), Expr::string(m.to_string())]);
    }
    if execute {
        v.extend([Expr::word(":execute"), Expr::word("true")]);
    }
    Expr::List(v)
}

/// The delegatee's final `inform` in the Delegation Protocol: `((done delegate))`, every
/// part of its sub-TST booked and handed over.
pub fn delegated_content() -> String {
    content::content_of([Expr::list([Expr::word("done"), Expr::word("delegate")])])
}

/// `(abort-mission :mission "M" :reason "...")`: an operator's request to the delegator that
/// started mission `M` to stop it (its delegation agent then aborts the mission on its
/// platforms with [`crate::execution::abort_act`]).
pub fn operator_abort_act(mission: &str, reason: &str) -> Expr {
    Expr::list([
        Expr::word("abort-mission"),
        Expr::word(":mission"),
        Expr::string(mission.to_string()),
        Expr::word(":reason"),
        Expr::string(reason.to_string()),
    ])
}

/// Reads [`operator_abort_act`]: the mission and the reason (`"no reason given"` if none).
pub fn read_operator_abort(act: &Expr) -> Result<(String, String), String> {
    let f = act
        .frame()
        .filter(|f| f.is("abort-mission"))
        .ok_or("not an (abort-mission ...) act")?;
    let slot = |s: &str| f.slot(s).and_then(Expr::as_text).map(str::to_string);
    let mission = slot("mission").ok_or(":mission is missing")?;
    Ok((
        mission,
        slot("reason").unwrap_or_else(|| "no reason given".into()),
    ))
}

/// `((allocated (sequence (node ...) ...)))`.
pub fn proposal_content(entries: &[Entry]) -> String {
    content::content_of([Expr::list([Expr::word("allocated"), entries_expr(entries)])])
}

pub fn read_proposal(text: &str) -> Result<Vec<Entry>, String> {
    let terms = content::terms(text).map_err(|e| e.to_string())?;
    let l = terms
        .first()
        .and_then(Expr::as_list)
        .filter(|l| l.first().is_some_and(|h| h.is_word("allocated")))
        .ok_or("not (allocated ...)")?;
    read_entries(l.get(1).ok_or("(allocated) without entries")?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bad_execute() -> String {
        DelegateAct::from_act(
            &Expr::parse(
                "(delegate :tst \"t(TS, TE) = a(TS, TE)\" :allocation (sequence) :execute maybe)",
            )
            .expect("parses"),
        )
        .expect_err("not a flag")
    }

    #[test]
    fn a_delegate_act_and_an_abort_read_back() {
        let tst = rade_tst::parse("tau0(TS0, TE0) = scan(TS0, TE0, \"Area A\")").expect("parses");
        let d = DelegateAct {
            tst,
            entries: vec![Entry {
                node: "tau0".into(),
                platform: "P0".into(),
                start: 0,
                end: 9,
                parameters: Vec::new(),
            }],
            mission: Some("m-1".into()),
            execute: true,
        };
        let text = d.to_act().to_string();
        assert_eq!(
            DelegateAct::from_act(&Expr::parse(&text).expect("parses")),
            Ok(d.clone())
        );
        let plain = DelegateAct {
            execute: false,
            ..d
        };
        assert!(!plain.to_act().to_string().contains(":execute"));
        assert_eq!(
            DelegateAct::from_act(&Expr::parse(&plain.to_act().to_string()).expect("parses")),
            Ok(plain)
        );
        assert!(bad_execute().contains(":execute"));
        let bad = |t: &str| DelegateAct::from_act(&Expr::parse(t).expect("parses")).expect_err(t);
        assert_eq!(bad("(delegate :allocation (sequence))"), ":tst is missing");
        assert!(bad("(delegate :tst \"x(\" :allocation (sequence))").starts_with("the sub-TST"));
        assert_eq!(bad("(book :tst \"x\")"), "not a (delegate ...) act");
        let abort = operator_abort_act("m-1", "weather");
        assert_eq!(
            read_operator_abort(&abort),
            Ok(("m-1".into(), "weather".into()))
        );
        let no_reason = Expr::parse("(abort-mission :mission m-2)").expect("parses");
        assert_eq!(
            read_operator_abort(&no_reason),
            Ok(("m-2".into(), "no reason given".into()))
        );
    }
}
