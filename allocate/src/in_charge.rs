//! Distribution by who is in charge (thesis section 4.5): a composite node allocated to
//! another platform delegates its subtree, which that platform allocates with its own
//! [`Search::within`]; subtree answers, activations ([`Search::resume`]) and releases.

use super::*;

impl<'a, M: PlatformModel + ?Sized> Search<'a, M> {
    /// After [`Step::Done`] with an allocation: search on for the next allocation as if
    /// the decisions in `conflict` (node indices) together could not stand, which is what
    /// an activation message says ([`Step::NeedSubtree`]): the search backtracks to the
    /// latest of them inside its part of the TST (chronologically, if so set), or fails
    /// at once, with [`Search::conflict`], if none is. Calling it in any other state does
    /// nothing.
    pub fn resume(&mut self, conflict: BTreeSet<usize>) {
        if !matches!(self.finished, Some(Outcome::Allocated { .. })) {
            return;
        }
        self.finished = None;
        let n = self.ceiling;
        if self.stack.last().is_some_and(|f| f.j == n) {
            self.stack.pop();
        }
        self.fail_up(conflict);
    }

    /// Delegate composite nodes allocated to a platform other than `me` (the platform
    /// running this search; `None`: an operator, which delegates every one) with their
    /// subtrees: the search then asks for them with [`Step::NeedSubtree`] instead of
    /// descending into them itself. This is how AllocateTST is distributed: "a platform is
    /// in charge of all nodes below a node it has been allocated" (section 4.5.1).
    pub fn in_charge(&mut self, me: Option<usize>) {
        self.delegating = true;
        self.me = me;
    }

    /// The search of the subtree of node `root` by the platform in charge of it: every node
    /// up to and including `root` is allocated as `given` says (platform, and the duration
    /// its bidder stated for a leaf), the nodes after the subtree stay at their least
    /// durations, and the search allocates the subtree's nodes only; its allocation lists
    /// the nodes up to the subtree's last. A failure names the given decisions it depends
    /// on ([`Search::conflict`]).
    pub fn within(
        model: &'a M,
        tst: &'a Node,
        settings: Settings,
        given: &[Given],
        root: usize,
    ) -> Result<Self, SearchError> {
        let mut s = Search::new(model, tst, settings)?;
        if root >= s.order.len() || given.len() != root + 1 {
            return Err(SearchError::Structure(format!(
                "a subtree search needs the allocation of every node up to its root: {} given for root {root} of {}",
                given.len(),
                s.order.len()
            )));
        }
        s.stack.clear();
        for (k, &(p, d)) in given.iter().enumerate() {
            if p >= model.platforms() {
                return Err(SearchError::Structure(format!(
                    "node {}: no platform {p}",
                    s.order[k].name
                )));
            }
            match s.try_add_with(p, k, d) {
                Ok(dec) => s.push_decision(dec),
                Err(_) => {
                    return Err(SearchError::Structure(format!(
                        "the allocation given up to {} is inconsistent",
                        s.order[k].name
                    )))
                }
            }
        }
        s.floor = root + 1;
        s.ceiling = s.end_of[root];
        s.stack.push(Frame::new(root + 1));
        Ok(s)
    }

    /// The allocation of nodes `0..=j` as [`Search::within`] takes it: per node its platform
    /// and, for a leaf, the duration its constraints hold.
    pub fn given(&self, j: usize) -> Vec<Given> {
        self.decisions
            .iter()
            .take(j + 1)
            .enumerate()
            .map(|(k, d)| {
                let dur = self.order[k]
                    .is_leaf()
                    .then(|| d.triples.first().map(|t| t.2))
                    .flatten();
                (d.platform, dur)
            })
            .collect()
    }

    /// The answer to [`Step::NeedSubtree`]: the subtree's allocation (per node after the
    /// subtree's root, in depth-first order, its platform and a leaf's duration), or the
    /// failure's conflict (the decisions it depends on, none inside the subtree; `None`: the
    /// allocator stopped, out of time, and so does this search). A proposal that does not
    /// fit this search's network counts as a failure that depends on every earlier
    /// decision.
    pub fn supply_subtree(&mut self, answer: SubtreeAnswer) {
        let Some((j, q, _)) = self.awaiting_subtree.take() else {
            return;
        };
        let Some(top) = self
            .stack
            .len()
            .checked_sub(1)
            .filter(|&t| self.stack[t].j == j)
        else {
            return;
        };
        let end = self.end_of[j];
        let why = match answer {
            Ok(entries) if entries.len() == end - j - 1 => {
                let mut failed = None;
                for (k, (p, d)) in (j + 1..end).zip(entries) {
                    let fit = p < self.model.platforms() && self.admissible(p, k);
                    match fit.then(|| self.try_add_with(p, k, d)) {
                        Some(Ok(dec)) => self.push_decision(dec),
                        _ => {
                            failed = Some((0..j).collect());
                            break;
                        }
                    }
                }
                match failed {
                    None => {
                        self.stack[top].remote = Some(q);
                        self.stack.push(Frame::new(end));
                        return;
                    }
                    Some(why) => why,
                }
            }
            Ok(_) => (0..j).collect(),
            Err(Some(why)) => why,
            Err(None) => {
                // The allocator ran out of time (or cannot say why): so does this search.
                self.stopped = true;
                (0..j).collect()
            }
        };
        while self.decisions.len() > j {
            self.undo();
        }
        self.released.push((j, q));
        self.stack[top]
            .conflict
            .extend(why.into_iter().filter(|&d| d < j));
    }

    /// Delegated subtrees (node, platform) this search no longer uses since the last call:
    /// their allocators can forget them.
    pub fn take_released(&mut self) -> Vec<(usize, usize)> {
        std::mem::take(&mut self.released)
    }

    /// [`Search::run`]'s delegation: the search of platform `q`, in charge of node `j`'s
    /// subtree, started or activated, run to its answer.
    pub(super) fn run_subtree(
        &mut self,
        j: usize,
        q: usize,
        activation: Option<BTreeSet<usize>>,
    ) -> SubtreeAnswer {
        let end = self.end_of[j];
        let mut child = match (activation, self.children.remove(&j)) {
            (Some(why), Some(mut c)) => {
                c.resume(why);
                c
            }
            // Nothing to resume: say nothing rather than something unsound.
            (Some(_), None) => return Err(None),
            (None, stale) => {
                if let Some(c) = stale {
                    self.released_work.add(&c.total_counters());
                }
                let mut settings = self.settings;
                settings.time_limit = self.deadline.saturating_duration_since(Instant::now());
                let given = self.given(j);
                let mut c = Search::within(self.model, self.order[0], settings, &given, j)
                    .map_err(|_| Some((0..j).collect::<BTreeSet<usize>>()))?;
                c.in_charge(Some(q));
                c
            }
        };
        let answer = match child.run() {
            Outcome::Allocated { .. } => Ok(child.given(end - 1).split_off(j + 1)),
            Outcome::Infeasible => Err(Some(child.conflict().cloned().unwrap_or_default())),
            Outcome::Stopped => Err(None),
        };
        self.children.insert(j, child);
        answer
    }
}
