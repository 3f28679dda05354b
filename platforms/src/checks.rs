//! An executed carrier mission re-validated (issue 14): the actual times of a `rade
//! execute --json` report (or a mission binary's) against the benchmark's rules and the
//! faults of the run, independent of the agents that produced them. Each platform did its
//! actions one at a time, in the order they started, each from where its previous one
//! ended (from its start position at first); every action took at least its minimum
//! duration from that position (the README's table, as [`crate::carrier::recompute`]
//! writes it out), times the slowdown of its action if the run had one; a pattern's loads
//! ended before its carrier flew and the flight before its unloads. A repaired run is
//! checked the same way: who did an action is whoever the record says.

use std::collections::HashMap;

use crate::carrier::{readme_duration, Instance};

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
            let least = readme_duration(instance, p, pos, job);
            let f = slow(job.action.name());
            let least = if f == 1.0 {
                least
            } else {
                ((least as f64) * f).ceil() as i64
            };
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
}
