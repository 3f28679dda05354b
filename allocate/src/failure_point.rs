//! Section 5.4.9's backjumping protocol, the search's side: with
//! [`Backtracking::SearchUpDown`] and distribution by who is in charge, Search Upwards /
//! Search Downwards ([`UpDown`]) for a failure point is run level by level by the platform
//! in charge of each level, and every question ("can the failure point be allocated with
//! these parts of the network disconnected?") goes to the *failure point allocator*, the
//! platform whose search the failure point is in, which answers from its own network.
//!
//! * The failure point allocator runs Search Upwards over the levels of its own part of the
//!   TST, answering itself. If that reaches its part's root without an allocation of the
//!   failure point, it stays paused at the failure point ([`Search::failure_point`]) and
//!   its delegator goes on ([`Search::supply_failure_point`]), one level up, asking it
//!   ([`Step::NeedFits`], answered by [`Search::fits_for`] and [`Search::supply_fits`]).
//! * Search Downwards that locates the point in a branch delegated to another platform asks
//!   that platform to search downwards there ([`Step::NeedDownwards`]; it runs
//!   [`Search::downwards`] and asks the failure point allocator the same way); its answer,
//!   the backjump point, comes back through [`Search::supply_downwards`].
//! * The search that located the point jumps back to it: to one of its own decisions, or,
//!   inside a delegated subtree, by a subtree activation of that subtree's allocator with
//!   the point as its conflict ([`Step::NeedSubtree`]).
//!
//! The questions are the ones a single search asks itself ([`Search::fits`]), except that
//! the delegator's questions leave out those that cannot be answered yes: what a level
//! below disconnected without an allocation stays disconnected ([`FailurePoint::disconnected`]),
//! since disconnecting less can only constrain more. [`Search::run`] answers the questions
//! in one thread; the delegation agents answer them by ACL (`rade_agents::delegation`).

use super::backtrack::{UpDown, UpDownStep};
use super::*;

/// A failure point whose backjump point this search's delegator goes on locating (see the
/// module doc).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FailurePoint {
    /// The node that could not be allocated.
    pub node: usize,
    /// What Search Upwards had disconnected (decisions) when this search's levels ran out:
    /// the delegator's questions disconnect these too.
    pub disconnected: Vec<usize>,
    /// `None`: this search is the failure point allocator ([`Search::fits_for`] answers);
    /// `Some(j)`: the allocator of subtree `j`, which this search delegated, is, or is
    /// reached through it.
    pub via: Option<usize>,
}

/// Search Upwards / Downwards in progress for a failure point.
#[derive(Debug)]
pub(super) struct Backjump {
    m: UpDown,
    /// The delegated subtree (node, platform) the failure point is in; `None`: it is this
    /// search's own.
    from: Option<(usize, usize)>,
    /// The question waiting for an answer.
    waiting: Option<Step>,
}

impl<'a, M: PlatformModel + ?Sized> Search<'a, M> {
    /// The platform in charge of composite node `b`'s subtree, if this search delegated it.
    pub(super) fn remote_of(&self, b: usize) -> Option<usize> {
        self.stack
            .binary_search_by_key(&b, |f| f.j)
            .ok()
            .and_then(|i| self.stack[i].remote)
    }

    /// Node `f` could not be allocated (every candidate was tried): Search Upwards from it.
    pub(super) fn search_up_down(&mut self, f: usize) {
        let mut m = UpDown::new(f);
        let first = m.start();
        self.drive_backjump(
            Backjump {
                m,
                from: None,
                waiting: None,
            },
            first,
        );
    }

    /// The question waiting for an answer, if any.
    pub(super) fn backjump_waiting(&self) -> Option<Step> {
        self.backjump.as_ref().and_then(|b| b.waiting.clone())
    }

    /// Runs the machine until it needs another platform, pauses or is done.
    fn drive_backjump(&mut self, mut bj: Backjump, mut step: UpDownStep) {
        let f = bj.m.failure();
        loop {
            match step {
                UpDownStep::Ask(gone) => match bj.from {
                    None => {
                        let fits = self.fits(f, &gone);
                        step = bj.m.answer(self, fits);
                    }
                    Some((via, _)) => {
                        bj.waiting = Some(Step::NeedFits {
                            failure: f,
                            via,
                            disconnected: gone,
                        });
                        self.backjump = Some(bj);
                        return;
                    }
                },
                UpDownStep::Delegated {
                    branch,
                    platform,
                    kept,
                } => {
                    bj.waiting = Some(Step::NeedDownwards {
                        branch,
                        platform,
                        failure: f,
                        via: bj.from.map(|x| x.0),
                        disconnected: kept,
                    });
                    self.backjump = Some(bj);
                    return;
                }
                UpDownStep::Above(gone) => {
                    self.log(|s| Event::HandedUp {
                        failed: s.order[f].name.clone(),
                    });
                    self.failure_point = Some(FailurePoint {
                        node: f,
                        disconnected: gone,
                        via: bj.from.map(|x| x.0),
                    });
                    self.finished = Some(if self.stopped {
                        Outcome::Stopped
                    } else {
                        Outcome::Infeasible
                    });
                    return;
                }
                UpDownStep::Done(point) => {
                    self.end_backjump(bj, point.into_iter().collect());
                    return;
                }
            }
        }
    }

    /// The backjump point is located (`why` holds it; empty: no allocation exists): jump.
    fn end_backjump(&mut self, bj: Backjump, why: BTreeSet<usize>) {
        let f = bj.m.failure();
        self.log(|s| Event::Backtrack {
            failed: s.order[f].name.clone(),
            to: why.iter().max().map(|&k| s.order[k].name.clone()),
        });
        let Some((r, q)) = bj.from else {
            self.fail_up(why);
            return;
        };
        // The failure point is in subtree `r`, delegated to `q`, whose frame is the top one
        // and whose root's allocation still stands.
        while self.decisions.len() > r {
            self.undo();
        }
        self.released.push((r, q));
        let Some(top) = self.stack.len().checked_sub(1) else {
            return;
        };
        if why.contains(&r) {
            // The root's own platform is suspect: its next candidate.
            self.stack[top]
                .conflict
                .extend(why.into_iter().filter(|&d| d < r));
        } else {
            self.counters.backjumps += 1;
            self.stack.pop();
            self.fail_up(why);
        }
    }

    /// Where this search stands paused at a failure point that its delegator goes on
    /// locating (after [`Step::Done`] with no allocation; see the module doc).
    pub fn failure_point(&self) -> Option<&FailurePoint> {
        self.failure_point.as_ref()
    }

    /// The answer to [`Step::NeedSubtree`] when the subtree's allocator found no
    /// allocation of its `failure` point with its own levels disconnected
    /// (`disconnected`): Search Upwards goes on from the subtree's root here, asking that
    /// allocator ([`Step::NeedFits`]).
    pub fn supply_failure_point(&mut self, failure: usize, disconnected: Vec<usize>) {
        let Some((j, q, activation)) = self.awaiting_subtree.take() else {
            return;
        };
        let on_top = self.stack.last().is_some_and(|f| f.j == j);
        let inside = failure > j && failure < self.end_of[j];
        if !on_top || !inside || disconnected.iter().any(|&d| d >= self.order.len()) {
            // Not an answer this search can use: a failure that depends on everything.
            self.awaiting_subtree = Some((j, q, activation));
            self.supply_subtree(Err(Some((0..j).collect())));
            return;
        }
        self.log(|s| Event::HandedUp {
            failed: s.order[failure].name.clone(),
        });
        let (m, step) = UpDown::above(self, failure, j, disconnected);
        self.drive_backjump(
            Backjump {
                m,
                from: Some((j, q)),
                waiting: None,
            },
            step,
        );
    }

    /// The failure point allocator's answer to [`Step::NeedFits`] (`None`: none came;
    /// the search then backtracks chronologically, which is sound).
    pub fn supply_fits(&mut self, fits: Option<bool>) {
        let Some(mut bj) = self.backjump.take() else {
            return;
        };
        let Some(Step::NeedFits { disconnected, .. }) = bj.waiting.take() else {
            self.backjump = Some(bj);
            return;
        };
        self.counters.failure_point_activations += 1;
        let f = bj.m.failure();
        match fits {
            Some(fits) => {
                self.log(|s| Event::Test {
                    failed: s.order[f].name.clone(),
                    disconnected: disconnected
                        .iter()
                        .filter(|&&d| d < f)
                        .map(|&d| s.order[d].name.clone())
                        .collect(),
                    fits,
                });
                let step = bj.m.answer(self, fits);
                self.drive_backjump(bj, step);
            }
            None => self.end_backjump(bj, (0..f).collect()),
        }
    }

    /// The backjump point that the platform in charge of the branch of
    /// [`Step::NeedDownwards`] located (`None`: it could not say; the search then goes
    /// back to the branch's latest decision, which is sound).
    pub fn supply_downwards(&mut self, point: Option<usize>) {
        let Some(mut bj) = self.backjump.take() else {
            return;
        };
        let Some(Step::NeedDownwards { branch, .. }) = bj.waiting.take() else {
            self.backjump = Some(bj);
            return;
        };
        self.counters.downward_searches += 1;
        let inside = branch..self.end_of[branch];
        let why = match point {
            Some(p) if inside.contains(&p) => BTreeSet::from([p]),
            _ => inside.collect(),
        };
        self.end_backjump(bj, why);
    }

    /// Section 5.4.9's question to the failure point allocator: can failure point
    /// `failure` be allocated with the decisions in `disconnected` taken out of the network?
    /// `None`: this search is not the failure point allocator of that node.
    pub fn fits_for(&mut self, failure: usize, disconnected: &[usize]) -> Option<bool> {
        let here = match (&self.failure_point, &self.backjump) {
            (Some(fp), _) => fp.via.is_none() && fp.node == failure,
            (None, Some(bj)) => bj.from.is_none() && bj.m.failure() == failure,
            (None, None) => false,
        };
        (here && self.decisions.len() == failure).then(|| self.fits(failure, disconnected))
    }

    /// Section 5.4.9's Search Downwards in `branch`, a composite node of this search's part
    /// of an allocation it holds, for failure point `failure` elsewhere, with `kept`
    /// disconnected: the machine and its first step, whose questions the caller asks the
    /// failure point allocator. `None`: the branch is not one this search can search.
    pub fn downwards(
        &self,
        failure: usize,
        branch: usize,
        kept: Vec<usize>,
    ) -> Option<(UpDown, UpDownStep)> {
        let n = self.order.len();
        let ok = matches!(self.finished, Some(Outcome::Allocated { .. }))
            && branch + 1 >= self.floor
            && branch < self.ceiling
            && !self.order[branch].is_leaf()
            && failure < n
            && kept.iter().all(|&d| d < n);
        ok.then(|| UpDown::inside(self, failure, branch, kept))
    }

    /// [`Search::run`]'s answer to [`Step::NeedFits`]: the question, passed down to the
    /// failure point allocator.
    pub(super) fn run_fits(
        &mut self,
        via: Option<usize>,
        f: usize,
        gone: &[usize],
    ) -> Option<bool> {
        match via {
            None => self.fits_for(f, gone),
            Some(r) => {
                let child = self.children.get_mut(&r)?;
                let next = child.failure_point.as_ref().and_then(|fp| fp.via);
                child.run_fits(next, f, gone)
            }
        }
    }

    /// [`Search::run`]'s answer to [`Step::NeedDownwards`]: `child` (the search of the
    /// platform in charge of `branch`) searches downwards, asking this search's failure
    /// point allocator (`via`).
    pub(super) fn run_downwards(
        &mut self,
        child: &mut Search<'a, M>,
        f: usize,
        branch: usize,
        kept: Vec<usize>,
        via: Option<usize>,
    ) -> Option<usize> {
        let (mut m, mut step) = child.downwards(f, branch, kept)?;
        loop {
            match step {
                UpDownStep::Ask(gone) => {
                    child.counters.failure_point_activations += 1;
                    let fits = self.run_fits(via, f, &gone)?;
                    step = m.answer(child, fits);
                }
                UpDownStep::Delegated { branch, kept, .. } => {
                    child.counters.downward_searches += 1;
                    let mut grandchild = child.children.remove(&branch)?;
                    let point = self.run_downwards(&mut grandchild, f, branch, kept, via);
                    child.children.insert(branch, grandchild);
                    return point;
                }
                UpDownStep::Done(point) => return point,
                UpDownStep::Above(_) => return None,
            }
        }
    }
}
