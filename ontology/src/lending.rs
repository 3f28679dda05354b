//! The contents of lending requests (ontology [`LENDING_ONTOLOGY`], section 6.3.1's
//! borrowed platform):
//!
//! ```text
//! (lend :platform P3 :to (sequence OP1 P1 P2))
//!     inform done: P3 now takes requests from OP1's station and platforms P1, P2
//!     refuse: P3 is not this station's, or is lent to another operator already
//! (admit :names (sequence OP1 P1 P2))
//!     the lender to the lent platform's interface (in the platform's own process):
//!     inform done, or refuse if the sender is not the platform's owner
//! ```

use rade_acl::{content, AclMessage, AgentId, Expr};

/// The ontology of lending requests.
pub const LENDING_ONTOLOGY: &str = "rade-lending";

/// A `lend` act: lend `platform` to the station and platforms in `to` (the borrowing
/// station first).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LendAct {
    pub platform: String,
    pub to: Vec<String>,
}

impl LendAct {
    /// `(lend :platform P :to (sequence BORROWER ...))`.
    pub fn to_act(&self) -> Expr {
        let mut l = vec![Expr::word("sequence")];
        l.extend(self.to.iter().map(|b| Expr::word(b.clone())));
        Expr::list([
            Expr::word("lend"),
            Expr::word(":platform"),
            Expr::word(self.platform.clone()),
            Expr::word(":to"),
            Expr::List(l),
        ])
    }

    /// Reads a `lend` act: `None` if `act` is another act, `Some(Err(why))` if it is a
    /// `lend` that says too little.
    pub fn from_act(act: &Expr) -> Option<Result<LendAct, String>> {
        let f = act.frame().filter(|f| f.is("lend"))?;
        let Some(platform) = f.slot("platform").and_then(Expr::as_text) else {
            return Some(Err(":platform is missing".into()));
        };
        let to: Vec<String> = match f.slot("to").and_then(Expr::as_list) {
            Some(l) => l
                .iter()
                .filter(|e| !e.is_word("sequence") && !e.is_word("set"))
                .filter_map(|e| e.as_text().map(str::to_string))
                .collect(),
            None => {
                return Some(Err(
                    ":to (the borrower's station and platforms) is missing".into()
                ))
            }
        };
        if to.is_empty() {
            return Some(Err(":to names nobody".into()));
        }
        Some(Ok(LendAct {
            platform: platform.to_string(),
            to,
        }))
    }
}

/// `(lend :platform P :to (sequence BORROWER ...))` to station `to`'s interface.
pub fn lend_request(to: &AgentId, platform: &str, borrowers: &[&str]) -> AclMessage {
    let act = LendAct {
        platform: platform.to_string(),
        to: borrowers.iter().map(|b| b.to_string()).collect(),
    }
    .to_act();
    AclMessage::new(rade_acl::Performative::Request)
        .with_receiver(to.clone())
        .with_protocol("fipa-request")
        .with_language(content::SL0)
        .with_ontology(LENDING_ONTOLOGY)
        .with_content(content::content_of([content::action(to, act)]))
}

/// An `admit` act: the platform's owner tells its interface to take requests from these
/// stations and platforms too.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdmitAct {
    pub names: Vec<String>,
}

impl AdmitAct {
    /// `(admit :names (sequence N ...))`.
    pub fn to_act(&self) -> Expr {
        let mut l = vec![Expr::word("sequence")];
        l.extend(self.names.iter().map(|b| Expr::word(b.clone())));
        Expr::list([Expr::word("admit"), Expr::word(":names"), Expr::List(l)])
    }

    /// Reads an `admit` act: `None` if `act` is another act.
    pub fn from_act(act: &Expr) -> Option<Result<AdmitAct, String>> {
        let f = act.frame().filter(|f| f.is("admit"))?;
        let Some(l) = f.slot("names").and_then(Expr::as_list) else {
            return Some(Err(":names is missing".into()));
        };
        let names: Vec<String> = l
            .iter()
            .filter(|e| !e.is_word("sequence") && !e.is_word("set"))
            .filter_map(|e| e.as_text().map(str::to_string))
            .collect();
        if names.is_empty() {
            return Some(Err(":names names nobody".into()));
        }
        Some(Ok(AdmitAct { names }))
    }
}

/// `(admit :names (sequence ...))` to platform `interface`.
pub fn admit_request(interface: &AgentId, names: &[String]) -> AclMessage {
    let act = AdmitAct {
        names: names.to_vec(),
    }
    .to_act();
    AclMessage::new(rade_acl::Performative::Request)
        .with_receiver(interface.clone())
        .with_protocol("fipa-request")
        .with_language(content::SL0)
        .with_ontology(LENDING_ONTOLOGY)
        .with_content(content::content_of([content::action(interface, act)]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lend_act_reads_back_and_says_what_it_lacks() {
        let act = LendAct {
            platform: "P3".into(),
            to: vec!["OP1".into(), "P1".into()],
        };
        let text = act.to_act().to_string();
        let back = LendAct::from_act(&Expr::parse(&text).expect("parses"));
        assert_eq!(back, Some(Ok(act)));
        let read = |t: &str| LendAct::from_act(&Expr::parse(t).expect("parses"));
        assert_eq!(read("(borrow :platform P3)"), None);
        assert_eq!(
            read("(lend :to (sequence OP1))"),
            Some(Err(":platform is missing".into()))
        );
        assert_eq!(
            read("(lend :platform P3 :to (sequence))"),
            Some(Err(":to names nobody".into()))
        );
    }

    #[test]
    fn an_admit_act_reads_back_and_says_what_it_lacks() {
        let act = AdmitAct {
            names: vec!["OP1".into(), "P1".into()],
        };
        let back = AdmitAct::from_act(&Expr::parse(&act.to_act().to_string()).expect("parses"));
        assert_eq!(back, Some(Ok(act)));
        let read = |t: &str| AdmitAct::from_act(&Expr::parse(t).expect("parses"));
        assert_eq!(read("(lend :platform P3)"), None);
        assert_eq!(read("(admit)"), Some(Err(":names is missing".into())));
        assert_eq!(
            read("(admit :names (sequence))"),
            Some(Err(":names names nobody".into()))
        );
    }
}
