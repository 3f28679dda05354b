//! Sound pruning: dominance of failed states (the failed-state store, up to swapping
//! interchangeable platforms), the energy bound, the chain bound ([`crate::chains`]), and
//! which candidates are admissible at all.

use super::*;

/// The failed states of one node and platform keys: their times, flat, and each one's sum
/// (a state can only dominate one whose times sum to no less, a cheap first test).
#[derive(Debug, Default)]
pub(super) struct Failed {
    pub(super) sums: Vec<i64>,
    pub(super) times: Vec<i64>,
}

impl Failed {
    /// Is some kept state no later than `t` in every time?
    pub(super) fn dominates(&self, t: &[i64]) -> bool {
        let (w, sum) = (t.len(), t.iter().sum::<i64>());
        self.sums.iter().enumerate().any(|(i, &s)| {
            s <= sum
                && self.times[i * w..(i + 1) * w]
                    .iter()
                    .zip(t)
                    .all(|(a, b)| a <= b)
        })
    }

    /// Keeps `t`, dropping the kept states it dominates.
    pub(super) fn insert(&mut self, t: &[i64]) {
        let (w, sum) = (t.len(), t.iter().sum::<i64>());
        let mut kept = 0;
        for i in 0..self.sums.len() {
            let row = i * w..(i + 1) * w;
            let dominated =
                self.sums[i] >= sum && self.times[row.clone()].iter().zip(t).all(|(a, b)| b <= a);
            if !dominated {
                if kept != i {
                    self.sums[kept] = self.sums[i];
                    self.times.copy_within(row, kept * w);
                }
                kept += 1;
            }
        }
        self.sums.truncate(kept);
        self.times.truncate(kept * w);
        self.sums.push(sum);
        self.times.extend_from_slice(t);
    }
}

/// How many times the failed-state store keeps at most (about 16 MB).
pub(super) const FAILED_CAPACITY: usize = 2_000_000;

/// The decisions below `limit` in `ranges` (inclusive), as a set: sorted and merged first,
/// so that each decision is inserted once, in order.
pub(super) fn merged(mut ranges: Vec<(usize, usize)>, limit: usize) -> BTreeSet<usize> {
    ranges.sort_unstable();
    let mut out: Vec<usize> = Vec::new();
    let mut next = 0usize;
    for (a, b) in ranges {
        let (a, b) = (a.max(next), b.min(limit.saturating_sub(1)));
        if limit == 0 || a > b {
            continue;
        }
        out.extend(a..=b);
        next = b + 1;
    }
    // Sorted and unique: built in bulk.
    out.into_iter().collect()
}

/// A cut made before node `j`'s auction, for [`Search::cut_conflict`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Cut {
    /// The energy bound: the platforms' free times and the least work left.
    Energy,
    /// The chain bound: the free times, and each platform's first leg from its last task.
    Chains,
    /// A failed state dominates this one: the platforms' states and free times, and the
    /// frontier's times.
    Dominance,
}

impl<'a, M: PlatformModel + ?Sized> Search<'a, M> {
    /// The decisions before `j` that a cut at `j` depends on: with them unchanged, the cut
    /// holds whatever the other decisions before `j` are. Conflict-directed backjumping
    /// jumps over the rest.
    ///
    /// Why each is enough (the models' durations and state keys depend on a platform's
    /// history through its last task, as [`Search::support_for`] assumes too):
    /// - A platform `p`'s free time is the end of its last exclusive task `q` before `j`.
    ///   That end is no earlier while the edges of its longest path stay, and they stay
    ///   while the decisions they depend on do ([`Stn::path_to`], each edge's support). A
    ///   decision after `q` that moved to `p` would book after `q` and only make `p` free
    ///   later; one that left another platform is that platform's last task, or on its
    ///   path, or changes nothing it depends on. So the energy bound, which only sums free
    ///   times with the least work left (fixed by the TST), depends on each platform's last
    ///   task and its path.
    /// - The chain bound also takes each platform's first leg from its last task: a decision
    ///   after `q` that `p` could take would change that leg, so those are added.
    /// - Dominance also compares the platforms' state keys (the same decisions as the legs)
    ///   and the frontier's earliest times (their paths); a failed state no better stays
    ///   no better while every time is at least as late.
    pub(super) fn cut_conflict(&self, j: usize, cut: Cut) -> BTreeSet<usize> {
        // Gathered as ranges (they overlap a lot), merged once.
        let mut ranges: Vec<(usize, usize)> = Vec::new();
        let path = |ranges: &mut Vec<(usize, usize)>, pt: Point| {
            for e in self.stn.path_to(pt) {
                if let Some(&r) = self.edge_support.get(&e) {
                    ranges.push(r);
                }
            }
        };
        for p in 0..self.model.platforms() {
            let last = self.previous(p, j);
            if let Some(q) = last {
                ranges.push((q, q));
                path(&mut ranges, self.end[q]);
            }
            if cut != Cut::Energy && j > 0 {
                let from = last.map_or(0, |q| q + 1);
                let mut k = from;
                while k < j {
                    if !self.allowed(p, k) {
                        k += 1;
                        continue;
                    }
                    let start = k;
                    while k < j && self.allowed(p, k) {
                        k += 1;
                    }
                    ranges.push((start, k - 1));
                }
            }
        }
        if cut == Cut::Dominance {
            if let Some(points) = self.frontier.as_ref().and_then(|f| f.get(j)) {
                for &pt in points {
                    path(&mut ranges, pt);
                }
            }
        }
        merged(ranges, j)
    }

    /// The state at node `j` (the decisions before it made), if it can be compared: per
    /// platform its class, state key and free time, and the frontier's earliest times.
    /// Interchangeable platforms are listed sorted by key and time, so two states that differ
    /// by swapping such platforms look alike, and componentwise comparison of the sorted times
    /// of equal keys is exactly "some swap makes every time no earlier".
    pub(super) fn state_at(&self, j: usize) -> Option<State> {
        let frontier = self.frontier.as_ref()?.get(j)?;
        let n = self.model.platforms();
        let mut per: Vec<([u64; 3], i64)> = Vec::with_capacity(n);
        for p in 0..n {
            let [a, b] = self.model.state_key(p, &self.task_nodes[p])?;
            let class = if self.symmetric {
                self.classes[p]
            } else {
                (1 << 63) | p as u64
            };
            let free = self.free_before(p, self.decisions.len());
            per.push(([class, a, b], free));
        }
        if self.symmetric {
            per.sort_unstable();
        }
        let keys = per.iter().map(|x| x.0).collect();
        let mut times: Vec<i64> = per.iter().map(|x| x.1).collect();
        times.extend(frontier.iter().map(|&pt| self.stn.earliest(pt)));
        Some(State { keys, times })
    }

    /// Is `state` at node `j` no better than a state there that failed? Then it fails too:
    /// the same platform states, and every time at least as late, in a network where
    /// later never helps.
    pub(super) fn dominated(&self, j: usize, state: &State) -> bool {
        self.failed
            .get(j)
            .and_then(|m| m.get(&state.keys))
            .is_some_and(|f| f.dominates(&state.times))
    }

    pub(super) fn remember_failure(&mut self, j: usize, state: State) {
        if self.failed_size + state.times.len() > FAILED_CAPACITY {
            return;
        }
        if self.failed.len() <= j {
            self.failed.resize_with(j + 1, HashMap::new);
        }
        self.failed_size += state.times.len();
        self.failed[j]
            .entry(state.keys)
            .or_default()
            .insert(&state.times);
    }

    /// Takes the state of frame `top` (node `j`) on entering it; true if a failed state
    /// dominates it.
    pub(super) fn frame_state(&mut self, top: usize, j: usize) -> bool {
        let Some(state) = self.state_at(j) else {
            return false;
        };
        if self.dominated(j, &state) {
            return true;
        }
        self.stack[top].state = Some(state);
        false
    }

    /// Can `p` take node `j` here: capable, the operator's pre-assigned platform if there is
    /// one, the platform of any earlier node of the same compound task, and the platform
    /// constraints with earlier nodes (`tau2.P != tau3.P`).
    pub(super) fn admissible(&self, p: usize, j: usize) -> bool {
        self.admissible_without(p, j, &[])
    }

    /// [`Search::admissible`] as if the decisions `gone` were not made (Search Upwards and
    /// Downwards disconnects them).
    pub(super) fn admissible_without(&self, p: usize, j: usize, gone: &[usize]) -> bool {
        if !self.allowed(p, j) {
            return false;
        }
        let made = |d: usize| d < self.decisions.len() && !gone.contains(&d);
        self.restrictions(j)
            .filter(|&(d, _)| made(d))
            .all(|(d, equal)| (self.decisions[d].platform == p) == equal)
    }

    /// The earlier nodes whose platforms restrict node `j`'s, each with whether `j` must take
    /// the same one: the first earlier node of its compound task, and the earlier nodes of
    /// its platform constraints. A failure of `j` depends on their decisions.
    pub(super) fn restrictions(&self, j: usize) -> impl Iterator<Item = (usize, bool)> + '_ {
        let group = self.order[j].compound.as_ref().and_then(|g| {
            (0..j)
                .find(|&d| self.order[d].compound.as_ref() == Some(g))
                .map(|d| (d, true))
        });
        group.into_iter().chain(
            self.links
                .iter()
                .filter(move |l| l.later == j && l.earlier < j)
                .map(|l| (l.earlier, l.equal)),
        )
    }

    /// A lower bound on the makespan of any completion of the first `j` decisions: every
    /// platform does its remaining tasks after its current last one (tasks are booked in
    /// depth-first order), so the platforms' free times plus the least remaining work, over
    /// the number of platforms, cannot be beaten.
    pub(super) fn energy_bound(&self, j: usize) -> i64 {
        let n = self.model.platforms() as i64;
        if n == 0 || self.remaining[j] == 0 {
            return 0;
        }
        let free: i64 = (0..self.model.platforms())
            .map(|p| self.free_before(p, j))
            .sum();
        let total = free + self.remaining[j];
        (total + n - 1) / n
    }

    /// Can `p` take node `j` whatever the earlier decisions: capable, and the platform fixed
    /// or pre-assigned, if any.
    pub(super) fn allowed(&self, p: usize, j: usize) -> bool {
        let node = self.order[j];
        self.model.capable(p, node)
            && self.fixed.get(j).copied().flatten().is_none_or(|f| f == p)
            && node
                .platform
                .as_ref()
                .is_none_or(|w| self.model.name(p) == w)
            && self.named[j]
                .iter()
                .all(|(equal, name)| (self.model.name(p) == name) == *equal)
            // `j.P != j.P` leaves it no platform at all.
            && !self
                .links
                .iter()
                .any(|l| l.earlier == j && l.later == j && !l.equal)
    }

    /// The chain bound's data for this search (see [`crate::chains`]).
    pub(super) fn new_chains(&self) -> Chains {
        let leaves: Vec<usize> = (0..self.order.len())
            .filter(|&j| self.order[j].is_leaf() && self.model.exclusive(self.order[j]))
            .collect();
        Chains::new(leaves, self.model.platforms(), |j, p| self.allowed(p, j))
    }

    /// Does the chain bound (see [`crate::chains`]) rule out every completion of the
    /// decisions before `j` (all made) within the bound?
    pub(super) fn chains_exceed(&mut self, j: usize) -> bool {
        let Some(bound) = self.settings.bound else {
            return false;
        };
        let mut chains = match self.chains.take() {
            Some(c) => c,
            None => self.new_chains(),
        };
        let from = chains.leaves.partition_point(|&l| l < j);
        let free: Vec<i64> = (0..self.model.platforms())
            .map(|p| self.free_before(p, self.decisions.len()))
            .collect();
        let (model, order, history) = (self.model, &self.order, &self.task_nodes);
        let out = chains.exceeds(
            from,
            &free,
            bound,
            |p, leaf| model.duration(p, &history[p], order[leaf]),
            |i, j, both| {
                let (prev, node) = (order[i], order[j]);
                both.iter()
                    .map(|&p| {
                        model
                            .duration_after(p, prev, node)
                            .unwrap_or_else(|| model.min_duration(node))
                    })
                    .min()
                    .unwrap_or(0)
            },
        );
        self.suggested = chains.first_platform().map(|p| (j, p));
        self.chains = Some(chains);
        out
    }

    /// When platform `p` is free before node `j`: the earliest end of its exclusive task
    /// before `j` (0 if none).
    pub(super) fn free_before(&self, p: usize, j: usize) -> i64 {
        self.previous(p, j)
            .map(|q| self.stn.earliest(self.end[q]))
            .unwrap_or(0)
    }

    /// The exclusive predecessor of node `j` on platform `p` among decisions `< j`.
    pub(super) fn previous(&self, p: usize, j: usize) -> Option<usize> {
        if j == self.decisions.len() {
            return self.tasks[p].last().copied();
        }
        (0..j).rev().find(|&d| {
            self.decisions[d].platform == p
                && self.order[d].is_leaf()
                && self.model.exclusive(self.order[d])
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two UAVs that scan, uav0 in 20 time steps and uav1 in 5, wherever they are; with
    /// `b_by_uav1_only`, uav0 cannot scan B (tau3).
    struct Team {
        b_by_uav1_only: bool,
    }
    impl PlatformModel for Team {
        fn platforms(&self) -> usize {
            2
        }
        fn name(&self, p: usize) -> &str {
            ["uav0", "uav1"][p]
        }
        fn capabilities(&self, _: usize) -> Vec<String> {
            vec!["scan".into()]
        }
        fn capable(&self, p: usize, node: &Node) -> bool {
            !(self.b_by_uav1_only && p == 0 && node.name == "tau3")
        }
        fn duration(&self, p: usize, _: &[&Node], _: &Node) -> i64 {
            [20, 5][p]
        }
        fn min_duration(&self, _: &Node) -> i64 {
            5
        }
        fn exclusive(&self, node: &Node) -> bool {
            node.is_leaf()
        }
        fn state_key(&self, _: usize, _: &[&Node]) -> Option<[u64; 2]> {
            Some([0, 0])
        }
    }

    /// Two scans at once (A by tau2, B by tau3), then C (tau4), then D (tau5).
    fn tst() -> Node {
        rade_tst::parse(
            "tau0(TS0, TE0) = with TS1, TE1, TS4, TE4, TS5, TE5 sequence \
               tau1(TS1, TE1) = with TS2, TE2, TS3, TE3 concurrent \
                 tau2(TS2, TE2) = scan(TS2, TE2, A); tau3(TS3, TE3) = scan(TS3, TE3, B) \
               where TS1 <= TS2 and TE2 <= TE1 and TS1 <= TS3 and TE3 <= TE1; \
               tau4(TS4, TE4) = scan(TS4, TE4, C); \
               tau5(TS5, TE5) = scan(TS5, TE5, D) \
             where TS0 <= TS1 and TE1 <= TS4 and TE4 <= TS5 and TE5 <= TE0",
        )
        .expect("parses")
    }

    /// The conflict sets of the energy, chain and dominance cuts before tau5's auction, as
    /// node names, after A went to uav0 (0..20), B to uav1 (0..5) and C to uav1 (20..25:
    /// it waits for A); the composite nodes go to the first candidate.
    fn conflicts_at_tau5(team: &Team) -> [BTreeSet<String>; 3] {
        let plan = [("tau2", 0), ("tau3", 1), ("tau4", 1)];
        let tst = tst();
        let mut s = Search::new(team, &tst, Settings::default()).expect("a search");
        let target = s
            .order()
            .iter()
            .position(|n| n.name == "tau5")
            .expect("tau5");
        loop {
            match s.step() {
                Step::NeedAuction { node, candidates } if node != target => {
                    let name = s.order()[node].name.clone();
                    let p = plan
                        .iter()
                        .find(|(n, _)| *n == name)
                        .map_or(candidates[0], |x| x.1);
                    s.supply_bids(vec![p]);
                }
                Step::NeedAuction { .. } => break,
                other => panic!("the search asks for an auction, not {other:?}"),
            }
        }
        let names = |set: BTreeSet<usize>| -> BTreeSet<String> {
            set.into_iter().map(|k| s.order()[k].name.clone()).collect()
        };
        [Cut::Energy, Cut::Chains, Cut::Dominance].map(|c| names(s.cut_conflict(target, c)))
    }

    fn set(names: &[&str]) -> BTreeSet<String> {
        names.iter().map(|n| n.to_string()).collect()
    }

    #[test]
    fn each_cut_blames_only_the_decisions_it_depends_on() {
        let [energy, chains, dominance] = conflicts_at_tau5(&Team {
            b_by_uav1_only: false,
        });
        // The energy bound reads the free times: uav0's is A's end, and A is its first
        // task, whose duration depends on every decision before it (any could have given
        // uav0 an earlier task: tau0, tau1); uav1's is C's end, which waits for A. B is on
        // no such path: it ends at 5, and C's duration is its least on any platform, so
        // C's end does not depend on what uav1 did before it. Chronological backtracking
        // would blame B too.
        assert_eq!(energy, set(&["tau0", "tau1", "tau2", "tau4"]));
        // The chain bound also reads each platform's first leg from its last task: uav0
        // could have taken B after A, and would then be elsewhere.
        assert_eq!(chains, set(&["tau0", "tau1", "tau2", "tau3", "tau4"]));
        // Dominance adds the frontier's times: D waits for C's end (the same path).
        assert_eq!(dominance, chains);
    }

    #[test]
    fn a_decision_the_platform_could_not_have_taken_is_not_blamed() {
        // uav0 cannot scan B: B's decision changes neither uav0's leg nor any free time.
        let [energy, chains, dominance] = conflicts_at_tau5(&Team {
            b_by_uav1_only: true,
        });
        let without_b = set(&["tau0", "tau1", "tau2", "tau4"]);
        assert_eq!(energy, without_b);
        assert_eq!(chains, without_b);
        assert_eq!(dominance, without_b);
    }

    #[test]
    fn merged_ranges_are_cut_at_the_limit_and_counted_once() {
        let got = merged(vec![(4, 6), (0, 1), (1, 2), (5, 9)], 8);
        assert_eq!(
            got.into_iter().collect::<Vec<_>>(),
            vec![0, 1, 2, 4, 5, 6, 7]
        );
        assert!(merged(vec![(0, 3)], 0).is_empty());
        assert!(merged(vec![(3, 2)], 10).is_empty());
    }
}
