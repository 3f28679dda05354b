//! The tightest allocation: the tightening plan's probes and bisection ([`TighteningPlan`],
//! [`next_bound`]), the searches at each bound, and the portfolio of strategies.

use super::*;

/// The result of a tightest-allocation search.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Tightest {
    pub best: Outcome,
    /// The search below the best makespan was exhaustive.
    pub proven: bool,
    pub counters: Counters,
    /// When each improving allocation was found (the first: when the tightening started,
    /// from the initial allocation) and its makespan.
    pub improvements: Vec<(Instant, i64)>,
}

/// Finds the tightest allocation by tightening the bound below each allocation found, until
/// a search proves none is tighter (or the time limit runs out). See [`TighteningPlan`].
pub fn tightest<M: PlatformModel>(
    model: &M,
    tst: &Node,
    settings: Settings,
) -> Result<Tightest, SearchError> {
    tightest_from(model, tst, settings, None)
}

/// The schedule of bounds a tightest search tries.
///
/// A bounded search is heavy-tailed: just below a loose allocation the bound prunes little
/// and a depth-first search can spend minutes in one bad subtree, while a much tighter
/// bound prunes hard and finds an allocation in a fraction of a second (C4-P4: nothing at
/// 287 in 10 s, 267 at bound 268 in 0.5 s). So the plan probes well below the best
/// allocation, each probe in a short time slice with the lookahead auction (good at
/// finding): an allocation lowers the best, a complete failure raises the floor of what is
/// proven impossible, a timeout moves the next probe closer to the best. Once the probes
/// reach one below the best, complete searches with all the time left and the cheap
/// earliest-finish auction split what is left between the floor and the best a quarter of
/// the way up from the floor ([`next_bound`]): with the chain bound, a search at or below
/// the tightest finds or refutes fast (C4-P4: 225 refuted in 10-14 s, 226 met in 10-12 s),
/// while one above it and below a loose best wanders (227: not in 60 s). The result is
/// proven when the floor reaches one below the best.
#[derive(Debug, Clone, Copy)]
pub struct TighteningPlan {
    /// Strategy of the probes.
    pub probe: AuctionStrategy,
    /// Strategy of the final, unsliced searches between the floor and the best.
    pub proof: AuctionStrategy,
    /// A probe's time slice.
    pub slice: Duration,
    /// Before the first probe, search neighbourhoods of the best allocation ([`Windows`])
    /// for at most this long: a far tighter start for the probes on large TSTs (C4-P4:
    /// from 325 to 233 in a second).
    pub windows: Duration,
    /// The window searches' plan (a work budget there: [`Windows::tries`],
    /// [`Windows::windows`]).
    pub window_search: Windows,
    /// A probe's work budget besides its slice: at most this many tries over its rounds
    /// ([`Search::limit_tries`]). With it, window budgets, and slices and a time limit out
    /// of reach, the tightening finds the same, with the same counts, on any machine.
    pub probe_tries: Option<u64>,
}

impl Default for TighteningPlan {
    fn default() -> Self {
        TighteningPlan {
            probe: AuctionStrategy::Lookahead,
            proof: AuctionStrategy::EarliestFinish,
            slice: Duration::from_millis(250),
            windows: Duration::from_secs(1),
            window_search: Windows::default(),
            probe_tries: None,
        }
    }
}

/// The tightening plan's next bound below the best makespan `hi`, and whether it is searched
/// completely (`true`) rather than probed: `step` below the best, above the `floor` (every
/// bound up to it is refuted) and the highest bound a probe got `stuck` at. Once that is one
/// below the best, complete searches split what is left between the floor and the best, a
/// quarter of the way up: at and below the tightest the chain bound cuts hard, so a complete
/// search there finds or refutes fast, while one above the tightest and below a loose best
/// wanders (C4-P4: bound 226 is met in 12 s, 227 not in 60). Halfway, as first written,
/// landed on such a bound in one run of three.
pub fn next_bound(hi: i64, floor: i64, stuck: i64, step: i64) -> (i64, bool) {
    let bound = (hi - step)
        .max(floor.saturating_add(1))
        .max(stuck.saturating_add(1))
        .min(hi - 1);
    if bound != hi - 1 {
        return (bound, false);
    }
    // A quarter of the way up from the floor, not half: a search above the tightest (and
    // below a looser best) is the one that wanders, so lean towards refutations, which are
    // fast well below the tightest.
    let f = floor.max(0);
    let mid = (f + (hi - f) / 4).max(floor.saturating_add(1)).min(hi - 1);
    (mid, true)
}

/// [`tightest`], starting from a known allocation (say, the [`portfolio`]'s) instead of a
/// first search of its own.
pub fn tightest_from<M: PlatformModel>(
    model: &M,
    tst: &Node,
    settings: Settings,
    initial: Option<(Outcome, Counters)>,
) -> Result<Tightest, SearchError> {
    tightest_with(model, tst, settings, initial, TighteningPlan::default())
}

/// [`tightest_from`] with an explicit plan.
pub fn tightest_with<M: PlatformModel>(
    model: &M,
    tst: &Node,
    settings: Settings,
    initial: Option<(Outcome, Counters)>,
    plan: TighteningPlan,
) -> Result<Tightest, SearchError> {
    let started = Instant::now();
    let mut counters = Counters::default();
    let mut best = match initial {
        Some((o, c)) => {
            counters.add(&c);
            o
        }
        None => {
            let mut s = Search::new(model, tst, settings)?;
            let o = s.run();
            counters.add(&s.counters);
            o
        }
    };
    if !plan.windows.is_zero() && matches!(best, Outcome::Allocated { .. }) {
        best = improve_by_windows(
            model,
            tst,
            settings,
            best,
            plan.windows.min(settings.time_limit / 4),
            plan.window_search,
            &mut counters,
        )?;
    }
    let mut improvements = Vec::new();
    if let Outcome::Allocated { makespan, .. } = best {
        improvements.push((Instant::now(), makespan));
    }
    let mut proven = matches!(best, Outcome::Infeasible);
    // Every bound up to `floor` is proven to admit no allocation.
    let mut floor = match Search::new(
        model,
        tst,
        Settings {
            bound: None,
            ..settings
        },
    ) {
        Ok(s) => s.lower_bound() - 1,
        Err(_) => i64::MIN,
    };
    // The highest bound a probe timed out at: later probes stay above it (hard ground).
    let mut stuck = i64::MIN;
    let mut step: i64 = 0;
    while let Outcome::Allocated { makespan: hi, .. } = best {
        let left = settings.time_limit.saturating_sub(started.elapsed());
        if left.is_zero() {
            break;
        }
        if floor >= hi - 1 {
            proven = true;
            break;
        }
        if step == 0 {
            step = (hi / 16).max(1);
        }
        let (bound, last) = next_bound(hi, floor, stuck, step);
        let tighter = Settings {
            bound: Some(bound),
            time_limit: if last { left } else { plan.slice.min(left) },
            strategy: if last { plan.proof } else { plan.probe },
            ..settings
        };
        let next = if last {
            match Search::new(model, tst, tighter) {
                Ok(mut s) => {
                    let o = s.run();
                    counters.add(&s.counters);
                    o
                }
                Err(SearchError::Structure(_)) => Outcome::Infeasible,
                Err(e) => return Err(e),
            }
        } else {
            probe(model, tst, tighter, plan.probe_tries, &mut counters)?
        };
        tracing::debug!(bound, last, ?next, "tightening");
        match next {
            Outcome::Allocated { makespan, .. } => {
                improvements.push((Instant::now(), makespan));
                best = next;
            }
            Outcome::Infeasible => {
                floor = bound;
                // The optimum is in (bound, hi]: halve the distance.
                step = ((hi - 1 - floor) / 2).max(1);
            }
            Outcome::Stopped if last => break,
            Outcome::Stopped => {
                stuck = stuck.max(bound);
                step = (step / 2).max(1);
            }
        }
    }
    Ok(Tightest {
        best,
        proven,
        counters,
        improvements,
    })
}

/// A probe below the best allocation: limited discrepancy search (the auction's order
/// followed at every node but 0, then 1, 2, ... of them) within the settings' time limit,
/// then, if time is left, the complete search. `Infeasible` only from a complete search.
fn probe<M: PlatformModel + ?Sized>(
    model: &M,
    tst: &Node,
    settings: Settings,
    tries: Option<u64>,
    counters: &mut Counters,
) -> Result<Outcome, SearchError> {
    let started = Instant::now();
    let mut used = 0;
    for k in (0..=3).map(Some).chain([None]) {
        let left = settings.time_limit.saturating_sub(started.elapsed());
        if left.is_zero() || tries.is_some_and(|t| used >= t) {
            return Ok(Outcome::Stopped);
        }
        let run = Settings {
            discrepancies: k,
            time_limit: left,
            ..settings
        };
        let o = match Search::new(model, tst, run) {
            Ok(mut s) => {
                if let Some(t) = tries {
                    s.limit_tries(t - used);
                }
                let o = s.run();
                used += s.counters.tries;
                counters.add(&s.counters);
                o
            }
            Err(SearchError::Structure(_)) => return Ok(Outcome::Infeasible),
            Err(e) => return Err(e),
        };
        match o {
            Outcome::Allocated { .. } | Outcome::Infeasible => return Ok(o),
            Outcome::Stopped => continue,
        }
    }
    Ok(Outcome::Stopped)
}

/// Runs the search once per auction strategy and keeps the allocation with the least
/// makespan (the first strategy wins ties). Without a bound every run allocates, so this
/// costs a few greedy passes; with a bound the first complete answer decides, since every
/// strategy's search is complete and they differ only in the order they try candidates.
pub fn portfolio<M: PlatformModel>(
    model: &M,
    tst: &Node,
    settings: Settings,
) -> Result<(Outcome, Counters, AuctionStrategy), SearchError> {
    let mut best: Option<(Outcome, AuctionStrategy)> = None;
    let mut counters = Counters::default();
    // The time limit is the portfolio's, not each strategy's.
    let started = Instant::now();
    for strategy in AuctionStrategy::ALL {
        let left = settings.time_limit.saturating_sub(started.elapsed());
        let mut s = Search::new(
            model,
            tst,
            Settings {
                strategy,
                time_limit: left,
                ..settings
            },
        )?;
        let o = s.run();
        counters.add(&s.counters);
        if settings.bound.is_some() && !matches!(o, Outcome::Stopped) {
            return Ok((o, counters, strategy));
        }
        let better = match (&o, &best) {
            (
                Outcome::Allocated { makespan, .. },
                Some((Outcome::Allocated { makespan: b, .. }, _)),
            ) => makespan < b,
            (Outcome::Allocated { .. }, _) => true,
            _ => best.is_none(),
        };
        if better {
            best = Some((o, strategy));
        }
    }
    let (o, s) = best.unwrap_or((Outcome::Stopped, AuctionStrategy::Lookahead));
    Ok((o, counters, s))
}
