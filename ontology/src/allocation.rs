//! The contents of the `allocate` request and the Delegation Protocol (ontology
//! [`crate::resource::ONTOLOGY`]): what a delegation agent is asked ([`AllocateRequest`]),
//! what it answers ([`AllocationResult`]), and the allocated nodes they carry ([`Entry`], whose
//! SL form is in [`crate::records`]).
//! Plain types that read and write SL expressions, beside [`crate::subtree`]'s, so that the
//! two protocols' contents import neither agent's code.

use std::time::Duration;

use rade_acl::{content, Expr};

use rade_allocate::{AuctionStrategy, Backtracking, Counters, Entry, Prune, LOOKAHEAD};

use crate::records::{entries_expr, read_entries};
use crate::slot;

/// What a delegator is asked to do.
#[derive(Debug, Clone, PartialEq)]
pub struct AllocateRequest {
    /// The TST, in the text syntax.
    pub tst: String,
    /// `None`: the portfolio of every strategy, keeping the best allocation.
    pub strategy: Option<AuctionStrategy>,
    pub backtracking: Backtracking,
    pub bound: Option<i64>,
    /// Tighten the bound below each allocation found until a search proves none is tighter.
    pub tightest: bool,
    pub time_limit: Duration,
    pub lookahead: usize,
    /// At most how many allocations to try (`:attempts A`): offered to the platforms or
    /// rejected by the DisCSP check before that. `None`, the default: as section 4.2's
    /// step 2 says, the next consistent allocation after every refusal, until none is left
    /// (or the time limit stops the search).
    pub attempts: Option<u32>,
    /// When the platforms' DisCSP nodes check the constraint network.
    pub discsp: DisCspMode,
    /// Their algorithm: distributed bounds propagation (`false`, complete for temporal
    /// networks and fast) or AWCS (`true`, the thesis's; enumerates the time points' values,
    /// so only for small networks).
    pub awcs: bool,
    /// Without a bound or `tightest`: after the portfolio, search neighbourhoods of the best
    /// allocation for at most this long ([`rade_allocate::Windows`]) and keep the best
    /// allocation found (zero: none).
    pub improve: Duration,
    /// Distribute the search by who is in charge (`true`, the default; thesis section
    /// 4.5): a composite node allocated to another platform is delegated with its subtree,
    /// which that platform's delegation agent allocates (see [`crate::subtree::ALLOCATION_ONTOLOGY`]).
    /// `false`: this delegator searches the whole TST itself, with auctions by ACL.
    pub in_charge: bool,
    /// With a bound, try first the candidate the chain bound's assignment suggests
    /// ([`rade_allocate::Settings::steer`]; `:order chains`, the default) or strictly in bid order
    /// (`:order bids`, the thesis's).
    pub steer: bool,
    /// Which of rade's prunings the searches use (`:prune all`, the default; `:prune none`:
    /// the thesis's search; [`rade_allocate::Prune`]).
    pub prune: Prune,
    /// Once the allocation is delegated and accepted, execute it (`:execute true`): the
    /// answer then comes when the mission is over, with its report
    /// ([`AllocationResult::mission`]).
    pub execute: bool,
    /// With `execute`: run the actions against the wall clock, this many time steps a
    /// second (`:realtime F`); `None`: virtual time only.
    pub realtime: Option<f64>,
    /// Platforms not to allocate anything to (`:exclude (P1 P2)`), whatever the DF says of
    /// them: a repair leaves out the platforms lost (and an operator may leave out any).
    pub exclude: Vec<String>,
    /// With `execute`: when the mission fails, re-allocate what is left to do among the
    /// platforms still able and go on (`true`, the default; `:repair false`: the first
    /// failure ends the mission).
    pub repair: bool,
    /// The mission's id (`:mission "M"`), chosen by the asker so that it can abort it
    /// while it runs; `None`: a new UUID.
    pub mission: Option<String>,
}

impl AllocateRequest {
    /// A request with the defaults: portfolio, backjumping, no bound, 60 s.
    pub fn new(tst: String) -> Self {
        AllocateRequest {
            tst,
            strategy: None,
            backtracking: Backtracking::Backjumping,
            bound: None,
            tightest: false,
            time_limit: Duration::from_secs(60),
            lookahead: LOOKAHEAD,
            attempts: None,
            discsp: DisCspMode::Final,
            awcs: false,
            improve: Duration::ZERO,
            in_charge: true,
            steer: true,
            prune: Prune::All,
            execute: false,
            realtime: None,
            exclude: Vec::new(),
            repair: true,
            mission: None,
        }
    }

    /// `(allocate :tst "..." :strategy S :backtracking B [:bound N] :tightest T
    /// :time-limit MS :lookahead K :attempts A)`.
    pub fn to_act(&self) -> Expr {
        let mut v = vec![
            Expr::word("allocate"),
            Expr::word(":tst"),
            Expr::string(self.tst.clone()),
            Expr::word(":strategy"),
            Expr::word(self.strategy.map(|s| s.name()).unwrap_or("portfolio")),
            Expr::word(":backtracking"),
            Expr::word(self.backtracking.name()),
        ];
        if let Some(b) = self.bound {
            v.push(Expr::word(":bound"));
            v.push(Expr::Num(b.to_string()));
        }
        v.extend([
            Expr::word(":tightest"),
            Expr::word(if self.tightest { "true" } else { "false" }),
            Expr::word(":time-limit"),
            Expr::Num(self.time_limit.as_millis().to_string()),
            Expr::word(":lookahead"),
            Expr::Num(self.lookahead.to_string()),
            Expr::word(":discsp"),
            Expr::word(self.discsp.name()),
            Expr::word(":discsp-strategy"),
            Expr::word(if self.awcs { "awcs" } else { "bounds" }),
            Expr::word(":improve"),
            Expr::Num(self.improve.as_millis().to_string()),
            Expr::word(":search"),
            Expr::word(if self.in_charge {
                "in-charge"
            } else {
                "delegator"
            }),
            Expr::word(":order"),
            Expr::word(if self.steer { "chains" } else { "bids" }),
        ]);
        if self.prune != Prune::All {
            v.extend([Expr::word(":prune"), Expr::word(self.prune.name())]);
        }
        if let Some(a) = self.attempts {
            v.extend([Expr::word(":attempts"), Expr::Num(a.to_string())]);
        }
        if self.execute {
            v.extend([Expr::word(":execute"), Expr::word("true")]);
        }
        if let Some(f) = self.realtime {
            v.extend([Expr::word(":realtime"), Expr::Num(f.to_string())]);
        }
        if !self.exclude.is_empty() {
            v.push(Expr::word(":exclude"));
            v.push(Expr::list(
                self.exclude.iter().map(|p| Expr::word(p.clone())),
            ));
        }
        if !self.repair {
            v.extend([Expr::word(":repair"), Expr::word("false")]);
        }
        if let Some(m) = &self.mission {
            v.extend([Expr::word(":mission"), Expr::string(m.clone())]);
        }
        Expr::List(v)
    }

    /// Reads the act; the error says which slot is wrong.
    pub fn from_act(act: &Expr) -> Result<Self, String> {
        let f = act
            .frame()
            .filter(|f| f.is("allocate"))
            .ok_or("not an (allocate ...) act")?;
        let tst = f
            .slot("tst")
            .and_then(Expr::as_text)
            .ok_or(":tst (the TST text) is missing")?
            .to_string();
        let mut r = AllocateRequest::new(tst);
        if let Some(s) = slot::text(&f, "strategy")? {
            r.strategy = match s {
                "portfolio" => None,
                other => Some(
                    AuctionStrategy::from_name(other)
                        .ok_or_else(|| format!(":strategy {other:?} is not a strategy"))?,
                ),
            };
        }
        if let Some(b) = slot::text(&f, "backtracking")? {
            r.backtracking = Backtracking::from_name(b)
                .ok_or_else(|| format!(":backtracking {b:?} is not a mode"))?;
        }
        r.bound = slot::number(&f, "bound")?;
        let limit = rade_constraints::limits::MAX_TIME;
        if let Some(b) = r.bound.filter(|b| !(0..=limit).contains(b)) {
            return Err(format!(
                ":bound {b} is not from 0 to {limit} (2^40) time steps"
            ));
        }
        r.tightest = slot::flag(&f, "tightest")?.unwrap_or(false);
        r.execute = slot::flag(&f, "execute")?.unwrap_or(false);
        if let Some(t) = slot::text(&f, "realtime")? {
            r.realtime = Some(
                t.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x > 0.0 && *x <= 1e9)
                    .ok_or_else(|| format!(":realtime {t:?} is not a positive number"))?,
            );
        }
        r.repair = slot::flag(&f, "repair")?.unwrap_or(true);
        r.mission = slot::text(&f, "mission")?.map(str::to_string);
        if let Some(list) = f.slot("exclude") {
            let items = list
                .as_list()
                .ok_or(":exclude is not a list of platform names")?;
            r.exclude = items
                .iter()
                .map(|e| {
                    e.as_text()
                        .map(str::to_string)
                        .ok_or(":exclude holds something that is not a platform name")
                })
                .collect::<Result<_, _>>()?;
        }
        // Milliseconds: at most a year of wall time.
        const MAX_MS: i64 = 366 * 24 * 3600 * 1000;
        if let Some(ms) = slot::integer(&f, "time-limit", 0, MAX_MS)? {
            r.time_limit = Duration::from_millis(ms as u64);
        }
        if let Some(k) = slot::integer(&f, "lookahead", 0, i64::from(u32::MAX))? {
            r.lookahead = k as usize;
        }
        if let Some(a) = slot::integer(&f, "attempts", 1, i64::from(u32::MAX))? {
            r.attempts = Some(a as u32);
        }
        if let Some(d) = slot::text(&f, "discsp")? {
            r.discsp = DisCspMode::from_name(d)
                .ok_or_else(|| format!(":discsp {d:?} is not off, final or each-step"))?;
        }
        if let Some(d) = slot::text(&f, "discsp-strategy")? {
            r.awcs = match d {
                "awcs" => true,
                "bounds" => false,
                other => return Err(format!(":discsp-strategy {other:?} is not awcs or bounds")),
            };
        }
        if let Some(ms) = slot::integer(&f, "improve", 0, MAX_MS)? {
            r.improve = Duration::from_millis(ms as u64);
        }
        if let Some(d) = slot::text(&f, "search")? {
            r.in_charge = match d {
                "in-charge" => true,
                "delegator" => false,
                other => return Err(format!(":search {other:?} is not in-charge or delegator")),
            };
        }
        if let Some(d) = slot::text(&f, "order")? {
            r.steer = match d {
                "chains" => true,
                "bids" => false,
                other => return Err(format!(":order {other:?} is not chains or bids")),
            };
        }
        if let Some(d) = slot::text(&f, "prune")? {
            r.prune = Prune::from_name(d)
                .ok_or_else(|| format!(":prune {d:?} is not none, bounds or all"))?;
        }
        Ok(r)
    }
}

/// When a delegator has the platforms' DisCSP nodes check the constraint network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DisCspMode {
    /// Never: the delegator's own temporal network decides alone.
    Off,
    /// Once per allocation found, before it is delegated.
    Final,
    /// After every allocation step too (before each auction), as the thesis does: the
    /// distributed check must agree with the delegator's temporal network every time.
    EachStep,
}

impl DisCspMode {
    pub fn name(self) -> &'static str {
        match self {
            DisCspMode::Off => "off",
            DisCspMode::Final => "final",
            DisCspMode::EachStep => "each-step",
        }
    }

    pub fn from_name(s: &str) -> Option<DisCspMode> {
        [DisCspMode::Off, DisCspMode::Final, DisCspMode::EachStep]
            .into_iter()
            .find(|m| m.name() == s)
    }
}

/// What a delegator reports.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AllocationResult {
    pub allocated: bool,
    /// The search was exhaustive (false: the time limit stopped it).
    pub complete: bool,
    pub makespan: Option<i64>,
    pub tightest_proven: Option<bool>,
    /// Every node, in depth-first order.
    pub nodes: Vec<Entry>,
    pub counters: Counters,
    /// Capability lookups (DF searches) made.
    pub lookups: u64,
    /// Allocations offered to the platforms (more than one when a delegation was refused
    /// or not approved).
    pub delegations: u64,
    /// Of those, the ones not taken (refused, not approved, or unanswered): with
    /// `allocated: false` and `complete: true`, every consistent allocation was offered and
    /// none was taken.
    pub refused: u64,
    /// The request's `:attempts` cap stopped the job before the allocations ran out
    /// (`complete` is then false: more may exist).
    pub capped: bool,
    /// Distributed consistency checks (DisCSP) of allocations and steps.
    pub discsp_checks: u64,
    /// How many of them ran AWCS.
    pub awcs_invocations: u64,
    /// Allocations the DisCSP check rejected: the platforms' own constraints (their
    /// bookings, their own durations) admit no schedule of it within the bound.
    pub check_rejections: u64,
    /// The platforms' own constraints moved the accepted allocation's schedule later than
    /// the delegator planned: `nodes` and `makespan` are the platforms' schedule.
    pub rescheduled: bool,
    /// Bids taken from the job's memory of earlier answers instead of asked again.
    pub cached_bids: u64,
    /// With [`AllocateRequest::execute`]: how the mission went.
    pub mission: Option<MissionReport>,
}

/// How an executed mission went.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MissionReport {
    /// The mission's id (a UUID).
    pub id: String,
    pub completed: bool,
    /// When the root ended, in virtual time, if it did.
    pub end: Option<i64>,
    /// Why it failed.
    pub reason: Option<String>,
    /// Every elementary node executed or attempted (those that never started are in the
    /// allocation but not here), one record each: after repairs, the attempt that counted
    /// (a node done before the failure, or by its repair); a mission that failed for good
    /// also has a `not-started` record, with the reason, for every node left undone.
    pub executed: Vec<rade_allocate::Executed>,
    /// The repairs, in order (empty if nothing failed, or with `:repair false`).
    pub repairs: Vec<rade_allocate::repair::Repair>,
    /// The loop and select nodes expanded at run time, in order.
    pub expansions: Vec<rade_allocate::expand::Expansion>,
    /// The actions that ended past their booked end even at their best, in the order the
    /// monitor was asked, and whether the delay stood (`rade_allocate::monitor`).
    pub deviations: Vec<rade_allocate::monitor::Deviation>,
}

impl AllocationResult {
    /// Nothing allocated, nothing counted.
    pub fn nothing() -> AllocationResult {
        AllocationResult {
            allocated: false,
            complete: false,
            makespan: None,
            tightest_proven: None,
            nodes: Vec::new(),
            counters: Counters::default(),
            lookups: 0,
            delegations: 0,
            refused: 0,
            capped: false,
            discsp_checks: 0,
            check_rejections: 0,
            rescheduled: false,
            awcs_invocations: 0,
            cached_bids: 0,
            mission: None,
        }
    }

    pub fn to_expr(&self) -> Expr {
        let c = &self.counters;
        let mut v = vec![
            Expr::word("allocation"),
            Expr::word(":allocated"),
            Expr::word(self.allocated.to_string()),
            Expr::word(":complete"),
            Expr::word(self.complete.to_string()),
        ];
        if let Some(m) = self.makespan {
            v.extend([Expr::word(":makespan"), Expr::Num(m.to_string())]);
        }
        if let Some(p) = self.tightest_proven {
            v.extend([Expr::word(":tightest-proven"), Expr::word(p.to_string())]);
        }
        if self.capped {
            v.extend([Expr::word(":capped"), Expr::word("true")]);
        }
        if self.rescheduled {
            v.extend([Expr::word(":rescheduled"), Expr::word("true")]);
        }
        for (k, n) in [
            ("auctions", c.auctions),
            ("tries", c.tries),
            ("checks", c.checks),
            ("undos", c.undos),
            ("backjumps", c.backjumps),
            ("energy-cuts", c.energy_cuts),
            ("dominance-cuts", c.dominance_cuts),
            ("subtree-delegations", c.subtree_delegations),
            ("activations", c.activations),
            ("failure-point-activations", c.failure_point_activations),
            ("downward-searches", c.downward_searches),
            ("lookups", self.lookups),
            ("delegations", self.delegations),
            ("refused", self.refused),
            ("discsp-checks", self.discsp_checks),
            ("check-rejections", self.check_rejections),
            ("awcs-invocations", self.awcs_invocations),
            ("cached-bids", self.cached_bids),
        ] {
            v.extend([Expr::word(format!(":{k}")), Expr::Num(n.to_string())]);
        }
        v.extend([Expr::word(":nodes"), entries_expr(&self.nodes)]);
        if let Some(m) = &self.mission {
            v.extend([
                Expr::word(":mission-id"),
                Expr::string(m.id.clone()),
                Expr::word(":mission"),
                Expr::word(if m.completed { "completed" } else { "failed" }),
            ]);
            if let Some(e) = m.end {
                v.extend([Expr::word(":mission-end"), Expr::Num(e.to_string())]);
            }
            if let Some(r) = &m.reason {
                v.extend([Expr::word(":mission-reason"), Expr::string(r.clone())]);
            }
            v.extend([
                Expr::word(":executed"),
                crate::execution::executed_list(&m.executed),
            ]);
            if !m.repairs.is_empty() {
                let mut l = vec![Expr::word("sequence")];
                l.extend(m.repairs.iter().map(crate::records::repair_expr));
                v.extend([Expr::word(":repairs"), Expr::List(l)]);
            }
            if !m.expansions.is_empty() {
                let mut l = vec![Expr::word("sequence")];
                l.extend(m.expansions.iter().map(crate::records::expansion_expr));
                v.extend([Expr::word(":expansions"), Expr::List(l)]);
            }
            if !m.deviations.is_empty() {
                let mut l = vec![Expr::word("sequence")];
                l.extend(m.deviations.iter().map(crate::records::deviation_expr));
                v.extend([Expr::word(":deviations"), Expr::List(l)]);
            }
        }
        Expr::List(v)
    }

    /// Reads a delegator's `inform` content.
    pub fn read(content_text: &str) -> Result<AllocationResult, String> {
        let terms = content::terms(content_text).map_err(|e| e.to_string())?;
        let items = terms
            .first()
            .and_then(Expr::as_list)
            .filter(|l| l.first().is_some_and(|h| h.is_word("result")))
            .ok_or("no (result ...) term")?;
        let f = items
            .last()
            .and_then(Expr::frame)
            .filter(|f| f.is("allocation"))
            .ok_or("no (allocation ...) in the result")?;
        let flag = |s: &str| slot::flag(&f, s);
        let num = |s: &str| slot::time(&f, s);
        let count = |s: &str| slot::count(&f, s);
        Ok(AllocationResult {
            allocated: flag("allocated")?.ok_or(":allocated is missing")?,
            complete: flag("complete")?.unwrap_or(false),
            makespan: num("makespan")?,
            tightest_proven: flag("tightest-proven")?,
            nodes: match f.slot("nodes") {
                Some(e) => read_entries(e)?,
                None => Vec::new(),
            },
            counters: Counters {
                auctions: count("auctions")?,
                tries: count("tries")?,
                checks: count("checks")?,
                undos: count("undos")?,
                backjumps: count("backjumps")?,
                energy_cuts: count("energy-cuts")?,
                dominance_cuts: count("dominance-cuts")?,
                subtree_delegations: count("subtree-delegations")?,
                activations: count("activations")?,
                failure_point_activations: count("failure-point-activations")?,
                downward_searches: count("downward-searches")?,
            },
            lookups: count("lookups")?,
            delegations: count("delegations")?,
            refused: count("refused")?,
            capped: flag("capped")?.unwrap_or(false),
            discsp_checks: count("discsp-checks")?,
            check_rejections: count("check-rejections")?,
            rescheduled: flag("rescheduled")?.unwrap_or(false),
            awcs_invocations: count("awcs-invocations")?,
            cached_bids: count("cached-bids")?,
            mission: match slot::text(&f, "mission")? {
                None => None,
                Some(state) => Some(MissionReport {
                    id: slot::text(&f, "mission-id")?.unwrap_or("").to_string(),
                    completed: match state {
                        "completed" => true,
                        "failed" => false,
                        other => {
                            return Err(format!(":mission {other:?} is not completed or failed"))
                        }
                    },
                    end: num("mission-end")?,
                    reason: slot::text(&f, "mission-reason")?.map(str::to_string),
                    executed: crate::execution::read_executed_list(f.slot("executed"))?,
                    repairs: match f.slot("repairs").and_then(Expr::as_list) {
                        None => Vec::new(),
                        Some(l) => l
                            .iter()
                            .skip(1)
                            .map(crate::records::read_repair)
                            .collect::<Result<_, _>>()?,
                    },
                    expansions: match f.slot("expansions").and_then(Expr::as_list) {
                        None => Vec::new(),
                        Some(l) => l
                            .iter()
                            .skip(1)
                            .map(crate::records::read_expansion)
                            .collect::<Result<_, _>>()?,
                    },
                    deviations: match f.slot("deviations").and_then(Expr::as_list) {
                        None => Vec::new(),
                        Some(l) => l
                            .iter()
                            .skip(1)
                            .map(crate::records::read_deviation)
                            .collect::<Result<_, _>>()?,
                    },
                }),
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rade_acl::AgentId;

    /// A peer's content is never read into a different value: a present slot that holds
    /// the wrong thing is refused, naming the slot (issue 23's stranger found these read
    /// silently: a negative time limit as 0, `:tightest yes` as false, an oversized
    /// makespan as none).
    #[test]
    fn odd_values_are_refused_not_read_into_others() {
        let req = |slots: &str| {
            AllocateRequest::from_act(
                &Expr::parse(&format!("(allocate :tst \"t\" {slots})")).expect("parses"),
            )
        };
        assert!(req(":bound 10 :tightest true :time-limit 500 :attempts 2").is_ok());
        for (slots, named) in [
            (":time-limit -5", ":time-limit"),
            (":attempts 0", ":attempts"),
            (":lookahead -3", ":lookahead"),
            (":tightest yes", ":tightest"),
            (":execute 1", ":execute"),
            (":repair no", ":repair"),
            (":strategy (a b)", ":strategy"),
            (":mission (a b)", ":mission"),
            (":improve 99999999999999999999", ":improve"),
        ] {
            let why = req(slots).expect_err(slots);
            assert!(why.contains(named), "{slots}: {why}");
        }
        let aid = AgentId::new("OP-delegation@rade");
        let action = content::action(&aid, Expr::word("allocate"));
        let result = |slots: &str| {
            let text = format!("((result {action} (allocation :allocated true {slots})))");
            AllocationResult::read(&text)
        };
        assert!(result(":makespan 42 :tries 7").is_ok());
        for (slots, named) in [
            (":makespan 99999999999999999999", ":makespan"),
            (":makespan -5", ":makespan"),
            (":tries -1", ":tries"),
            (":complete yes", ":complete"),
            (":mission-id m :mission aborted", ":mission"),
            (
                ":nodes (sequence (node :name a :platform P :start 9 :end 3))",
                "before it starts",
            ),
            (
                ":nodes (sequence (node :name a :platform P :start 0 :end 9223372036854775807))",
                ":end",
            ),
        ] {
            let why = result(slots).expect_err(slots);
            assert!(why.contains(named), "{slots}: {why}");
        }
        let not_a_result = format!("((resul {action} (allocation :allocated true)))");
        assert!(AllocationResult::read(&not_a_result).is_err());
        assert!(AllocationResult::read(&format!(
            "((result {action} (allocation :allocated yes)))"
        ))
        .is_err());
    }

    #[test]
    fn requests_and_results_read_back_what_was_written() {
        let mut r = AllocateRequest::new("tau0(TS0, TE0) = scan(TS0, TE0, \"Area A\")".into());
        r.strategy = Some(AuctionStrategy::MarginalCost);
        r.backtracking = Backtracking::SearchUpDown;
        r.bound = Some(300);
        r.tightest = true;
        r.time_limit = Duration::from_millis(1500);
        r.discsp = DisCspMode::EachStep;
        r.awcs = true;
        r.improve = Duration::from_millis(250);
        r.steer = false;
        r.prune = Prune::None;
        r.exclude = vec!["P1".into(), "uav-7".into()];
        r.repair = false;
        r.mission = Some("a mission".into());
        let text = r.to_act().to_string();
        let back = AllocateRequest::from_act(&Expr::parse(&text).expect("parses")).expect("reads");
        assert_eq!(back, r);
        // No cap by default (until none is left), and a cap reads back.
        assert_eq!(back.attempts, None);
        r.attempts = Some(3);
        let text = r.to_act().to_string();
        let back = AllocateRequest::from_act(&Expr::parse(&text).expect("parses")).expect("reads");
        assert_eq!(back.attempts, Some(3));

        let result = AllocationResult {
            allocated: true,
            complete: true,
            makespan: Some(42),
            tightest_proven: Some(false),
            nodes: vec![Entry {
                node: "tau0".into(),
                platform: "P0".into(),
                start: 0,
                end: 42,
                parameters: vec![("Speed0".into(), "7".into())],
            }],
            counters: Counters {
                auctions: 3,
                tries: 4,
                checks: 5,
                undos: 1,
                backjumps: 0,
                energy_cuts: 2,
                dominance_cuts: 7,
                subtree_delegations: 2,
                activations: 1,
                failure_point_activations: 6,
                downward_searches: 1,
            },
            lookups: 1,
            delegations: 2,
            refused: 1,
            capped: true,
            discsp_checks: 3,
            check_rejections: 2,
            rescheduled: true,
            awcs_invocations: 1,
            cached_bids: 9,
            mission: Some(MissionReport {
                id: "6f1c".into(),
                completed: false,
                end: None,
                reason: Some("P1 stopped answering".into()),
                executed: vec![rade_allocate::Executed {
                    node: "tau0".into(),
                    action: "flyto".into(),
                    platform: "P0".into(),
                    planned_start: 0,
                    planned_end: 42,
                    actual_start: Some(0),
                    actual_end: Some(40),
                    status: "done".into(),
                    reason: None,
                    parameters: vec![("Speed0".into(), "8".into())],
                }],
                repairs: vec![rade_allocate::repair::Repair {
                    mission: "6f1c/repair-1".into(),
                    failure: "P1 stopped answering".into(),
                    at: 40,
                    lost: vec!["P1".into()],
                    reallocated: vec!["tau1".into()],
                    allocation: Vec::new(),
                    outcome: "failed".into(),
                    reason: None,
                    took_ms: 3,
                }],
                expansions: vec![rade_allocate::expand::Expansion {
                    node: "patrol_more".into(),
                    holds: false,
                    iteration: Some(4),
                    at: 120,
                    asked: "cond".into(),
                }],
                deviations: vec![rade_allocate::monitor::Deviation {
                    node: "tau1".into(),
                    platform: "P2".into(),
                    planned_start: 10,
                    planned_end: 40,
                    start: 12,
                    end: 47,
                    absorbed: true,
                    why: "the constraints hold; the mission now ends at \"99\"".into(),
                }],
            }),
        };
        let aid = AgentId::new("OP-delegation@x");
        let content = content::result(&content::action(&aid, r.to_act()), result.to_expr());
        assert_eq!(AllocationResult::read(&content).expect("reads"), result);
    }

    #[test]
    fn bad_requests_say_which_slot_is_wrong() {
        let read = |t: &str| AllocateRequest::from_act(&Expr::parse(t).expect("parses"));
        assert!(read("(allocate)").err().is_some_and(|e| e.contains(":tst")));
        assert!(read("(allocate :tst \"x\" :bound soon)")
            .err()
            .is_some_and(|e| e.contains(":bound")));
        assert!(read("(allocate :tst \"x\" :backtracking sideways)")
            .err()
            .is_some_and(|e| e.contains(":backtracking")));
        assert!(read("(allocate :tst \"x\" :discsp sometimes)")
            .err()
            .is_some_and(|e| e.contains(":discsp")));
        assert!(read("(allocate :tst \"x\" :order random)")
            .err()
            .is_some_and(|e| e.contains(":order")));
        assert!(read("(dance)").is_err());
        assert!(AllocationResult::read("((done x))").is_err());
    }
}
