//! The SL form of the plain records the messages carry (their types are `rade-allocate`'s):
//! an allocation's entries ([`entry_expr`], [`entries_expr`]), a repair ([`repair_expr`])
//! and a run-time expansion ([`expansion_expr`]), each with its reader.

use rade_acl::Expr;
use rade_allocate::expand::Expansion;
use rade_allocate::repair::Repair;
use rade_allocate::Entry;

use crate::resource::{parameters_expr, read_parameters};

/// Appends `:parameters (sequence ...)` to an entry's list when there are any.
trait WithParameters {
    fn with_parameters(self, parameters: &[(String, String)]) -> Expr;
}

impl WithParameters for Expr {
    fn with_parameters(self, parameters: &[(String, String)]) -> Expr {
        match self {
            Expr::List(mut v) if !parameters.is_empty() => {
                v.push(Expr::word(":parameters"));
                v.push(parameters_expr(parameters));
                Expr::List(v)
            }
            other => other,
        }
    }
}

/// `(node :name N :platform P :start S :end E [:parameters (sequence ...)])`.
pub fn entry_expr(entry: &Entry) -> Expr {
    Expr::list([
        Expr::word("node"),
        Expr::word(":name"),
        Expr::word(entry.node.clone()),
        Expr::word(":platform"),
        Expr::word(entry.platform.clone()),
        Expr::word(":start"),
        Expr::Num(entry.start.to_string()),
        Expr::word(":end"),
        Expr::Num(entry.end.to_string()),
    ])
    .with_parameters(&entry.parameters)
}

/// Reads what [`entry_expr`] wrote.
pub fn read_entry(e: &Expr) -> Result<Entry, String> {
    let f = e
        .frame()
        .filter(|f| f.is("node"))
        .ok_or("an allocation entry is not (node ...)")?;
    let text = |s: &str| {
        f.slot(s)
            .and_then(Expr::as_text)
            .map(str::to_string)
            .ok_or_else(|| format!("an allocation entry lacks :{s}"))
    };
    let time = |s: &str| -> Result<i64, String> {
        crate::slot::time(&f, s)
            .map_err(|why| format!("an allocation entry's {why}"))?
            .ok_or_else(|| format!("an allocation entry lacks :{s}"))
    };
    let (start, end) = (time("start")?, time("end")?);
    if end < start {
        return Err(format!(
            "an allocation entry ends ({end}) before it starts ({start})"
        ));
    }
    Ok(Entry {
        node: text("name")?,
        platform: text("platform")?,
        start,
        end,
        parameters: match f.slot("parameters") {
            Some(p) => read_parameters(p)?,
            None => Vec::new(),
        },
    })
}

/// `(sequence (node ...) ...)`.
pub fn entries_expr(entries: &[Entry]) -> Expr {
    let mut v = vec![Expr::word("sequence")];
    v.extend(entries.iter().map(entry_expr));
    Expr::List(v)
}

/// Reads what [`entries_expr`] wrote.
pub fn read_entries(e: &Expr) -> Result<Vec<Entry>, String> {
    let l = e
        .as_list()
        .filter(|l| l.first().is_some_and(|h| h.is_word("sequence")))
        .ok_or("an allocation is not (sequence ...)")?;
    l.iter().skip(1).map(read_entry).collect()
}

/// `(repair :mission "M" :failure "..." :at T :lost (P ...) :reallocated (N ...)
/// :allocation (sequence (node ...) ...) :outcome O [:reason "..."])`.
pub fn repair_expr(repair: &Repair) -> Expr {
    let words = |v: &[String]| Expr::list(v.iter().map(|p| Expr::word(p.clone())));
    let mut v = vec![
        Expr::word("repair"),
        Expr::word(":mission"),
        Expr::string(repair.mission.clone()),
        Expr::word(":failure"),
        Expr::string(repair.failure.clone()),
        Expr::word(":at"),
        Expr::Num(repair.at.to_string()),
        Expr::word(":lost"),
        words(&repair.lost),
        Expr::word(":reallocated"),
        words(&repair.reallocated),
        Expr::word(":allocation"),
        entries_expr(&repair.allocation),
        Expr::word(":outcome"),
        Expr::word(repair.outcome.clone()),
        Expr::word(":took-ms"),
        Expr::Num(repair.took_ms.to_string()),
    ];
    if let Some(r) = &repair.reason {
        v.extend([Expr::word(":reason"), Expr::string(r.clone())]);
    }
    Expr::List(v)
}

/// Reads what [`repair_expr`] wrote.
pub fn read_repair(e: &Expr) -> Result<Repair, String> {
    let f = e
        .frame()
        .filter(|f| f.is("repair"))
        .ok_or("not a (repair ...)")?;
    let text = |s: &str| {
        f.slot(s)
            .and_then(Expr::as_text)
            .map(str::to_string)
            .ok_or_else(|| format!("the repair's :{s} is missing"))
    };
    let words = |s: &str| -> Result<Vec<String>, String> {
        f.slot(s)
            .and_then(Expr::as_list)
            .ok_or_else(|| format!("the repair's :{s} is not a list"))?
            .iter()
            .map(|w| {
                w.as_text()
                    .map(str::to_string)
                    .ok_or_else(|| format!("the repair's :{s} holds a non-word"))
            })
            .collect()
    };
    Ok(Repair {
        mission: text("mission")?,
        failure: text("failure")?,
        at: text("at")?
            .parse()
            .map_err(|_| "the repair's :at is not an integer")?,
        lost: words("lost")?,
        reallocated: words("reallocated")?,
        allocation: read_entries(f.slot("allocation").ok_or("the repair's :allocation")?)?,
        outcome: text("outcome")?,
        reason: f.slot("reason").and_then(Expr::as_text).map(str::to_string),
        took_ms: text("took-ms")
            .ok()
            .and_then(|t| t.parse().ok())
            .unwrap_or(0),
    })
}

/// `(expansion :node N :holds true|false [:iteration K] :at T :asked A)`.
pub fn expansion_expr(expansion: &Expansion) -> Expr {
    let mut v = vec![
        Expr::word("expansion"),
        Expr::word(":node"),
        Expr::word(expansion.node.clone()),
        Expr::word(":holds"),
        Expr::word(expansion.holds.to_string()),
    ];
    if let Some(k) = expansion.iteration {
        v.extend([Expr::word(":iteration"), Expr::Num(k.to_string())]);
    }
    v.extend([
        Expr::word(":at"),
        Expr::Num(expansion.at.to_string()),
        Expr::word(":asked"),
        Expr::string(expansion.asked.clone()),
    ]);
    Expr::List(v)
}

/// `(deviation :node N :platform P :planned-start S :planned-end E :start S :end E
/// :absorbed true|false :why "...")`: one late action and what the monitor did.
pub fn deviation_expr(d: &rade_allocate::monitor::Deviation) -> Expr {
    Expr::list([
        Expr::word("deviation"),
        Expr::word(":node"),
        Expr::word(d.node.clone()),
        Expr::word(":platform"),
        Expr::word(d.platform.clone()),
        Expr::word(":planned-start"),
        Expr::Num(d.planned_start.to_string()),
        Expr::word(":planned-end"),
        Expr::Num(d.planned_end.to_string()),
        Expr::word(":start"),
        Expr::Num(d.start.to_string()),
        Expr::word(":end"),
        Expr::Num(d.end.to_string()),
        Expr::word(":absorbed"),
        Expr::word(d.absorbed.to_string()),
        Expr::word(":why"),
        Expr::string(d.why.clone()),
    ])
}

/// Reads what [`deviation_expr`] wrote.
pub fn read_deviation(e: &Expr) -> Result<rade_allocate::monitor::Deviation, String> {
    let f = e
        .frame()
        .filter(|f| f.is("deviation"))
        .ok_or("not a (deviation ...)")?;
    let text = |s: &str| {
        f.slot(s)
            .and_then(Expr::as_text)
            .map(str::to_string)
            .ok_or_else(|| format!("the deviation's :{s} is missing"))
    };
    let time = |s: &str| -> Result<i64, String> {
        text(s)?
            .parse()
            .map_err(|_| format!("the deviation's :{s} is not an integer"))
    };
    Ok(rade_allocate::monitor::Deviation {
        node: text("node")?,
        platform: text("platform")?,
        planned_start: time("planned-start")?,
        planned_end: time("planned-end")?,
        start: time("start")?,
        end: time("end")?,
        absorbed: match text("absorbed")?.as_str() {
            "true" => true,
            "false" => false,
            other => {
                return Err(format!(
                    "the deviation's :absorbed {other:?} is not true or false"
                ))
            }
        },
        why: text("why")?,
    })
}

/// Reads what [`expansion_expr`] wrote.
pub fn read_expansion(e: &Expr) -> Result<Expansion, String> {
    let f = e
        .frame()
        .filter(|f| f.is("expansion"))
        .ok_or("not an (expansion ...)")?;
    let text = |s: &str| {
        f.slot(s)
            .and_then(Expr::as_text)
            .map(str::to_string)
            .ok_or_else(|| format!("the expansion's :{s} is missing"))
    };
    Ok(Expansion {
        node: text("node")?,
        holds: text("holds")? == "true",
        iteration: f
            .slot("iteration")
            .and_then(Expr::as_text)
            .and_then(|t| t.parse().ok()),
        at: text("at")?
            .parse()
            .map_err(|_| "the expansion's :at is not an integer")?,
        asked: text("asked")?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_repair_reads_back_what_was_written() {
        let r = Repair {
            mission: "m/repair-1".into(),
            failure: "P1 stopped answering".into(),
            at: 300,
            lost: vec!["P1".into()],
            reallocated: vec!["tau3".into(), "tau4".into()],
            allocation: Vec::new(),
            outcome: "no-allocation".into(),
            reason: Some("no platform can scan".into()),
            took_ms: 12,
        };
        let back = read_repair(&Expr::parse(&repair_expr(&r).to_string()).expect("parses"));
        assert_eq!(back, Ok(r));
        assert!(read_repair(&Expr::parse("(repair :mission m)").expect("parses")).is_err());
    }
}
