//! An executed mission re-validated (issue 14), independent of the agents that ran it:
//! the actual times of a `rade execute --json` report (or a mission binary's) against the
//! rules and the faults of the run. [`check_execution`], a carrier mission by the
//! benchmark's rules: each platform did its actions one at a time, in the order they
//! started, each from where its previous one ended (from its start position at first);
//! every action took at least its minimum duration from that position (the README's
//! table, as [`crate::carrier::recompute`] writes it out), times the slowdown of its
//! action if the run had one; a pattern's loads ended before its carrier flew and the
//! flight before its unloads. [`check_nodes_executed`], a scenario mission by its platform
//! models: the same per platform with the model's durations after what the platform did
//! before, every sequence's children in order, the TST's `where` relations on the actual
//! times, and its platform constraints on who did what (`tau4.P = P2`, `tau2.P != tau3.P`,
//! compound tasks). Both refuse a time outside 0..=2^40 or an end before its start before
//! any arithmetic (no difference can wrap); [`missing_nodes`] and [`missing_jobs`] say
//! what a completed mission left undone. A repaired run is checked the same way: who did
//! an action is whoever the record says. [`SpecModel`] is the scenario's platforms read
//! from its specification by the checker's own code, so that a scenario report is checked
//! against the format, not against the planner's durations.

use std::collections::HashMap;

use rade_constraints::limits::MAX_TIME;

mod spec;
pub use spec::SpecModel;

use crate::carrier::{readme_duration, Instance};

/// Why an actual interval is out of range, if it is: every time from 0 to
/// [`MAX_TIME`] (2^40, the limit every allocation keeps), and the end not before the start.
/// Checked before any arithmetic on the times, so that no difference can wrap.
fn out_of_range(start: i64, end: i64) -> Option<String> {
    if !(0..=MAX_TIME).contains(&start) || !(0..=MAX_TIME).contains(&end) {
        Some(format!(
            "runs from {start} to {end}; times must be from 0 to {MAX_TIME} (2^40)"
        ))
    } else if end < start {
        Some(format!("ends at {end}, before it starts at {start}"))
    } else {
        None
    }
}

/// One action as executed: the job (its index in [`Instance::jobs`]), the platform that
/// did it, and its actual start and end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Done {
    pub job: usize,
    pub platform: usize,
    pub start: i64,
    pub end: i64,
}

/// Every rule `done` breaks (empty: consistent), given each action's slowdown factor
/// (`slow("unload-box")`, 1.0 for none). Jobs not in `done` are not checked (a failed
/// mission's undone ones); a job done twice is an error.
pub fn check_execution(
    instance: &Instance,
    done: &[Done],
    slow: &dyn Fn(&str) -> f64,
) -> Vec<String> {
    let jobs = instance.jobs();
    let mut errors = Vec::new();
    let mut seen: HashMap<usize, usize> = HashMap::new();
    for (k, d) in done.iter().enumerate() {
        if d.job >= jobs.len() || d.platform >= instance.platforms.len() {
            errors.push(format!(
                "record {k}: job {} on platform {} is not in the instance",
                d.job, d.platform
            ));
            continue;
        }
        if let Some(why) = out_of_range(d.start, d.end) {
            errors.push(format!("record {k}: job {} {why}", d.job));
            continue;
        }
        if let Some(other) = seen.insert(d.job, k) {
            errors.push(format!(
                "job {} is done twice (records {other} and {k})",
                d.job
            ));
        }
        if !instance.capable(d.platform, &jobs[d.job]) {
            errors.push(format!(
                "job {} ({}) was done by {}, which cannot",
                d.job,
                jobs[d.job].action.name(),
                instance.platforms[d.platform].id
            ));
        }
    }
    if !errors.is_empty() {
        return errors;
    }
    // Per platform, in the order its actions started.
    let mut by: Vec<Vec<&Done>> = vec![Vec::new(); instance.platforms.len()];
    for d in done {
        by[d.platform].push(d);
    }
    for (p, list) in by.iter_mut().enumerate() {
        list.sort_by_key(|d| (d.start, d.end));
        let id = &instance.platforms[p].id;
        let mut pos = instance.platforms[p].start;
        let mut free = 0;
        for d in list.iter() {
            let job = &jobs[d.job];
            if d.start < free {
                errors.push(format!(
                    "{id}: job {} ({}) starts at {} before its previous action ended at {free}",
                    d.job,
                    job.action.name(),
                    d.start
                ));
            }
            let least = slowed(
                readme_duration(instance, p, pos, job),
                slow(job.action.name()),
            );
            if d.end - d.start < least {
                errors.push(format!(
                    "{id}: job {} ({}) took {} from {:?}; it takes at least {least}",
                    d.job,
                    job.action.name(),
                    d.end - d.start,
                    pos
                ));
            }
            pos = job.to;
            free = d.end;
        }
    }
    // A pattern's phases in order.
    let mut phase: HashMap<(usize, usize), (i64, i64)> = HashMap::new();
    for d in done {
        let job = &jobs[d.job];
        let e = phase
            .entry((job.pattern, job.action.phase()))
            .or_insert((i64::MAX, i64::MIN));
        e.0 = e.0.min(d.start);
        e.1 = e.1.max(d.end);
    }
    for (&(k, ph), &(first, _)) in &phase {
        if ph == 0 {
            continue;
        }
        if let Some(&(_, last)) = phase.get(&(k, ph - 1)) {
            if first < last {
                errors.push(format!(
                    "pattern {k}: phase {ph} starts at {first}, before phase {} ended at {last}",
                    ph - 1
                ));
            }
        }
    }
    errors.sort();
    errors
}

/// A minimum duration under a slowdown factor (1.0: none), rounded up.
fn slowed(least: i64, factor: f64) -> i64 {
    if factor == 1.0 {
        least
    } else {
        ((least as f64) * factor).ceil() as i64
    }
}

/// One elementary node as executed in a scenario mission: its name in the (planned) TST,
/// the platform that did it (its index in the model), its actual start and end.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DoneNode {
    pub node: String,
    pub platform: usize,
    pub start: i64,
    pub end: i64,
}

/// Every rule an executed scenario mission breaks (empty: consistent), for any platform
/// model: each elementary node of `tst` done at most once, by a platform capable of it;
/// per platform, its exclusive actions one at a time in the order they started, each at
/// least its model's minimum duration after what that platform did before (times the
/// slowdown of its action); a sequence's children one after the other (every action
/// under a child ends before any under the next starts); and the TST's `where` relations
/// between node starts and ends on the actual times (see `relations`). Nodes not in
/// `done` are not checked (a failed mission's undone ones).
pub fn check_nodes_executed(
    model: &dyn rade_tst::PlatformModel,
    tst: &rade_tst::Node,
    done: &[DoneNode],
    slow: &dyn Fn(&str) -> f64,
) -> Vec<String> {
    use rade_tst::Task;
    let mut errors = Vec::new();
    let mut seen: HashMap<&str, usize> = HashMap::new();
    let mut nodes = Vec::with_capacity(done.len());
    let by_name: HashMap<&str, &rade_tst::Node> = tst
        .walk()
        .into_iter()
        .map(|n| (n.name.as_str(), n))
        .collect();
    for (k, d) in done.iter().enumerate() {
        let Some(&node) = by_name.get(d.node.as_str()) else {
            errors.push(format!("record {k}: no node {:?} in the TST", d.node));
            continue;
        };
        if !matches!(node.task, Task::Action { .. }) {
            errors.push(format!("record {k}: {} is not an elementary node", d.node));
            continue;
        }
        if d.platform >= model.platforms() {
            errors.push(format!(
                "record {k}: platform {} is not in the model",
                d.platform
            ));
            continue;
        }
        if let Some(why) = out_of_range(d.start, d.end) {
            errors.push(format!("record {k}: {} {why}", d.node));
            continue;
        }
        if let Some(other) = seen.insert(d.node.as_str(), k) {
            errors.push(format!(
                "{} is done twice (records {other} and {k})",
                d.node
            ));
        }
        if !model.capable(d.platform, node) {
            errors.push(format!(
                "{} was done by {}, which cannot",
                d.node,
                model.name(d.platform)
            ));
        }
        nodes.push((d, node));
    }
    if !errors.is_empty() {
        return errors;
    }
    let mut by_platform: Vec<Vec<&(&DoneNode, &rade_tst::Node)>> =
        vec![Vec::new(); model.platforms()];
    for x in &nodes {
        by_platform[x.0.platform].push(x);
    }
    for (p, mut mine) in by_platform.into_iter().enumerate() {
        mine.sort_by_key(|(d, _)| (d.start, d.end));
        let mut history: Vec<&rade_tst::Node> = Vec::new();
        let mut free = i64::MIN;
        for (d, node) in mine {
            let exclusive = model.exclusive(node);
            if exclusive && d.start < free {
                errors.push(format!(
                    "{}: {} starts at {} before its previous action ended at {free}",
                    model.name(p),
                    d.node,
                    d.start
                ));
            }
            // After the previous action alone where the model can say exactly (linear in
            // the records), else after the whole history.
            let after = history
                .last()
                .and_then(|prev| model.exact_duration_after(p, prev, node));
            let least = slowed(
                after.unwrap_or_else(|| model.duration(p, &history, node)),
                slow(&model.capability(node)),
            );
            if d.end - d.start < least {
                errors.push(format!(
                    "{}: {} took {}; it takes at least {least}",
                    model.name(p),
                    d.node,
                    d.end - d.start
                ));
            }
            if exclusive {
                free = free.max(d.end);
            }
            history.push(node);
        }
    }
    // Sequences: the actions under each child before those under the next.
    let times: HashMap<&str, (i64, i64)> = done
        .iter()
        .map(|d| (d.node.as_str(), (d.start, d.end)))
        .collect();
    // Every node's span (of the actions done under it), bottom up once.
    fn spans<'t>(
        n: &'t rade_tst::Node,
        times: &HashMap<&str, (i64, i64)>,
        out: &mut HashMap<&'t str, (i64, i64)>,
    ) -> Option<(i64, i64)> {
        let mut t = times.get(n.name.as_str()).copied();
        for c in n.children() {
            if let Some((a, b)) = spans(c, times, out) {
                t = Some(t.map_or((a, b), |(x, y)| (x.min(a), y.max(b))));
            }
        }
        if let Some(t) = t {
            out.insert(n.name.as_str(), t);
        }
        t
    }
    let mut spanned = HashMap::new();
    spans(tst, &times, &mut spanned);
    let span = |n: &rade_tst::Node| spanned.get(n.name.as_str()).copied();
    for n in tst.walk() {
        if let Task::Sequence(children) = &n.task {
            let spans: Vec<(&str, (i64, i64))> = children
                .iter()
                .filter_map(|c| span(c).map(|s| (c.name.as_str(), s)))
                .collect();
            for w in spans.windows(2) {
                let ((a, (_, a_end)), (b, (b_start, _))) = (w[0], w[1]);
                if b_start < a_end {
                    errors.push(format!(
                        "{}: {b} starts at {b_start}, before {a} ended at {a_end}",
                        n.name
                    ));
                }
            }
        }
    }
    relations(tst, &span, &mut errors);
    platform_rules(model, tst, done, &mut errors);
    errors.sort();
    errors
}

/// The TST's platform constraints on who did its elementary nodes (thesis section 3.3): a
/// node assigned in advance (`tau4.P = P2`) done by that platform, the nodes of one compound
/// task (`N.P = M.P`) by one platform, and every `N.P = M.P`, `N.P != M.P`, `N.P = name`,
/// `N.P != name` left in a `where` clause holding between the nodes done. A constraint on
/// a composite node's platform (the one in charge of it, which a report does not name) or
/// on a node not done is not checked here.
fn platform_rules(
    model: &dyn rade_tst::PlatformModel,
    tst: &rade_tst::Node,
    done: &[DoneNode],
    errors: &mut Vec<String>,
) {
    use rade_tst::semantics::{platform_relation, PlatformTerm};
    let by: HashMap<&str, &str> = done
        .iter()
        .map(|d| (d.node.as_str(), model.name(d.platform)))
        .collect();
    let mut compound: HashMap<&str, (&str, &str)> = HashMap::new();
    for n in tst.walk() {
        let Some(&who) = by.get(n.name.as_str()) else {
            continue;
        };
        if let Some(p) = n.platform.as_deref().filter(|&p| p != who) {
            errors.push(format!(
                "{} was done by {who}; the TST assigns it to {p}",
                n.name
            ));
        }
        if let Some(group) = n.compound.as_deref() {
            match compound.get(group) {
                Some(&(first, other)) if other != who => errors.push(format!(
                    "{} was done by {who} and {first}, of the same compound task {group}, by \
                     {other}",
                    n.name
                )),
                Some(_) => {}
                None => {
                    compound.insert(group, (n.name.as_str(), who));
                }
            }
        }
    }
    for n in tst.walk() {
        for r in &n.constraints {
            let Some(rel) = platform_relation(r) else {
                continue;
            };
            let Some(&who) = by.get(rel.node.as_str()) else {
                continue;
            };
            let other = match &rel.other {
                PlatformTerm::Node(m) => match by.get(m.as_str()) {
                    Some(&o) => o,
                    None => continue,
                },
                PlatformTerm::Named(p) => p.as_str(),
            };
            if (who == other) != rel.equal {
                errors.push(format!(
                    "{}: {r} does not hold: {} was done by {who}{}",
                    n.name,
                    rel.node,
                    match &rel.other {
                        PlatformTerm::Node(m) => format!(", {m} by {other}"),
                        PlatformTerm::Named(_) => String::new(),
                    }
                ));
            }
        }
    }
}

/// The elementary nodes of `tst` that `done` does not account for: a completed mission
/// has done every one (checked with [`check_nodes_executed`], which refuses any done
/// twice), in the TST's depth-first order.
pub fn missing_nodes(tst: &rade_tst::Node, done: &[DoneNode]) -> Vec<String> {
    let seen: std::collections::HashSet<&str> = done.iter().map(|d| d.node.as_str()).collect();
    tst.walk()
        .into_iter()
        .filter(|n| {
            matches!(n.task, rade_tst::Task::Action { .. }) && !seen.contains(n.name.as_str())
        })
        .map(|n| n.name.clone())
        .collect()
}

/// The jobs of `instance` (their indices in [`Instance::jobs`]) that `done` does not
/// account for: a completed carrier mission has done every one.
pub fn missing_jobs(instance: &Instance, done: &[Done]) -> Vec<usize> {
    let seen: std::collections::HashSet<usize> = done.iter().map(|d| d.job).collect();
    (0..instance.jobs().len())
        .filter(|j| !seen.contains(j))
        .collect()
}

/// The TST's own `where` relations between its nodes' starts and ends, on the actual
/// times (Figure 6.11's relays: each hold covers the surveyor's send): a node's interval is
/// its action's, or a composite's the span of the actions done under it. A relation is
/// checked on the nodes of its own node's subtree; one naming anything else (a platform,
/// a parameter), a node nothing under which was done, or a name two nodes there share is
/// skipped.
fn relations(
    tst: &rade_tst::Node,
    span: &dyn Fn(&rade_tst::Node) -> Option<(i64, i64)>,
    errors: &mut Vec<String>,
) {
    use rade_constraints::expr::{evaluate, Env, Expr, Op};
    struct Actual<'a>(&'a HashMap<String, Option<i64>>);
    impl Env for Actual<'_> {
        fn var(&self, _: &str) -> Option<rade_constraints::Var> {
            None
        }
        fn constant(&self, name: &str) -> Option<i64> {
            self.0.get(name).copied().flatten()
        }
    }
    for n in tst.walk() {
        if n.constraints.is_empty() {
            continue;
        }
        // Each start and end name of the subtree: its actual time (None: two nodes share it).
        let mut at: HashMap<String, Option<i64>> = HashMap::new();
        for m in n.walk() {
            let Some((s, e)) = span(m) else {
                continue;
            };
            for (name, t) in [(m.start(), s), (m.end(), e)] {
                at.entry(name)
                    .and_modify(|v| {
                        if *v != Some(t) {
                            *v = None
                        }
                    })
                    .or_insert(Some(t));
            }
        }
        for r in &n.constraints {
            let mut names = Vec::new();
            r.lhs.names(&mut names);
            r.rhs.names(&mut names);
            if names.iter().any(|x| at.get(x).copied().flatten().is_none()) {
                continue;
            }
            let diff = Expr::bin(Op::Sub, r.lhs.clone(), r.rhs.clone());
            let Ok(v) = evaluate(&diff, &Actual(&at)) else {
                continue;
            };
            if !r.cmp.holds(v) {
                names.sort();
                names.dedup();
                let values: Vec<String> = names
                    .iter()
                    .map(|x| format!("{x} = {}", at[x].unwrap_or_default()))
                    .collect();
                errors.push(format!(
                    "{}: {r} does not hold on the actual times ({})",
                    n.name,
                    values.join(", ")
                ));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_earliest_start_schedule_passes_and_each_broken_rule_is_named() {
        let inst = crate::carrier::canonical(1, 2);
        let assignment = vec![0; inst.jobs().len()];
        let (_, times) = crate::carrier::recompute(&inst, &assignment).expect("valid");
        let done: Vec<Done> = times
            .iter()
            .enumerate()
            .map(|(job, &(start, end))| Done {
                job,
                platform: 0,
                start,
                end,
            })
            .collect();
        let plain = |_: &str| 1.0;
        assert_eq!(check_execution(&inst, &done, &plain), Vec::<String>::new());
        // Too fast.
        let mut fast = done.clone();
        fast[0].end -= 1;
        let e = check_execution(&inst, &fast, &plain);
        assert!(e.iter().any(|x| x.contains("it takes at least")), "{e:?}");
        // The same times are too fast for a run where loading was slowed.
        let slow = |a: &str| if a == "load-box" { 2.0 } else { 1.0 };
        assert!(!check_execution(&inst, &done, &slow).is_empty());
        // Twice, and phases out of order.
        let mut twice = done.clone();
        twice.push(done[0]);
        assert!(check_execution(&inst, &twice, &plain)
            .iter()
            .any(|x| x.contains("twice")));
        let mut early = done.clone();
        let fly = inst
            .jobs()
            .iter()
            .position(|j| j.action.phase() == 1)
            .expect("a flight");
        early[fly].start = 0;
        let e = check_execution(&inst, &early, &plain);
        assert!(e.iter().any(|x| x.contains("phase 1 starts")), "{e:?}");
    }

    /// The TST's `where` relations on the actual times: a hold that must cover a send.
    #[test]
    fn a_relation_the_actual_times_break_is_named() {
        let s = crate::scenario::Scenario::load(include_str!(
            "../../data/scenarios/comm_relay_goal_6_4.json"
        ))
        .expect("loads");
        let tst = rade_tst::parse(
            "root(TS0, TE0) = with YS, YE, HS, HE concurrent { \
               send(YS, YE) = send-data(YS, YE, 20) where send.P = OBS; \
               hold(HS, HE) = relay(HS, HE, SurveyArea, 0) } \
             where TS0 <= YS and TS0 <= HS and HS <= YS and YE <= HE",
        )
        .expect("parses");
        let plain = |_: &str| 1.0;
        let node = |n: &str, platform, start, end| DoneNode {
            node: n.into(),
            platform,
            start,
            end,
        };
        let covered = [node("send", 0, 500, 520), node("hold", 1, 300, 600)];
        assert_eq!(
            check_nodes_executed(&s, &tst, &covered, &plain),
            Vec::<String>::new()
        );
        let late = [node("send", 0, 500, 520), node("hold", 1, 630, 630)];
        let e = check_nodes_executed(&s, &tst, &late, &plain);
        assert!(
            e.iter()
                .any(|x| x.contains("HS <= YS does not hold") && x.contains("HS = 630")),
            "{e:?}"
        );
    }
}
