//! Backtracking: the thesis's Search Upwards / Search Downwards (section 4.5.1) as a machine
//! ([`UpDown`]), the failure point's test with parts of the network disconnected
//! ([`Search::fits`]), and a failure handed up out of a subtree with its conflict. Who asks
//! and who answers when the machine's questions cross platforms is section 5.4.9's
//! backjumping protocol, in `failure_point.rs`.

use super::*;

impl<'a, M: PlatformModel + ?Sized> Search<'a, M> {
    pub(super) fn children_of(&self, a: usize) -> Vec<usize> {
        (a + 1..self.end_of[a])
            .filter(|&k| self.parent[k] == Some(a))
            .collect()
    }

    /// Does the failed node `f` fit on some candidate with the allocations of
    /// `disconnected` (decision indices) taken out of the network?
    pub(super) fn fits(&mut self, f: usize, disconnected: &[usize]) -> bool {
        let gone: BTreeSet<usize> = disconnected.iter().copied().filter(|&d| d < f).collect();
        // Take the constraints of the disconnected decisions out.
        for &d in &gone {
            let edges = std::mem::take(&mut self.decisions[d].edges);
            for id in edges.into_iter().rev() {
                self.stn.remove(id);
                self.edge_support.remove(&id);
            }
        }
        let node = self.order[f];
        let mut fits = false;
        let gone_list: Vec<usize> = gone.iter().copied().collect();
        for p in 0..self.model.platforms() {
            // A disconnected node's platform restricts nothing either.
            if !self.admissible_without(p, f, &gone_list) {
                continue;
            }
            let connected: Vec<usize> = (0..f)
                .filter(|&d| {
                    !gone.contains(&d)
                        && self.decisions[d].platform == p
                        && self.order[d].is_leaf()
                        && self.model.exclusive(self.order[d])
                })
                .collect();
            let history: Vec<&Node> = connected.iter().map(|&d| self.order[d]).collect();
            let mut edges = Vec::new();
            if node.is_leaf() {
                let mut d = self.model.duration(p, &history, node);
                for &x in &gone {
                    let xn = self.order[x];
                    if xn.is_leaf() && self.model.exclusive(xn) && self.model.capable(p, xn) {
                        let mut h = history.clone();
                        h.push(xn);
                        d = d.min(self.model.duration(p, &h, node));
                    }
                }
                edges.push((self.start[f], self.end[f], d));
                if self.model.exclusive(node) {
                    if let Some(&q) = connected.last() {
                        edges.push((self.end[q], self.start[f], 0));
                    }
                    let release = self.model.release(p);
                    if release > 0 {
                        edges.push((ORIGIN, self.start[f], release));
                    }
                }
            }
            let mut ids = Vec::new();
            let mut ok = true;
            for (a, b, g) in edges {
                self.counters.checks += 1;
                match self.stn.add(a, b, g) {
                    Ok(id) => ids.push(id),
                    Err(_) => {
                        ok = false;
                        break;
                    }
                }
            }
            for id in ids.into_iter().rev() {
                self.stn.remove(id);
            }
            if ok {
                fits = true;
                break;
            }
        }
        // Reconnect, in allocation order.
        for &d in &gone {
            let triples = self.decisions[d].triples.clone();
            let support = self.decisions[d].support;
            let mut ids = Vec::new();
            for (a, b, g) in triples {
                match self.stn.add(a, b, g) {
                    Ok(id) => {
                        self.edge_support.insert(id, support);
                        ids.push(id);
                    }
                    Err(c) => {
                        // The same constraints were consistent before: this is a bug.
                        tracing::error!("reconnecting a disconnected allocation failed: {c}");
                    }
                }
            }
            self.decisions[d].edges = ids;
        }
        let names: Vec<String> = gone.iter().map(|&d| self.order[d].name.clone()).collect();
        self.log(|s| Event::Test {
            failed: s.order[f].name.clone(),
            disconnected: names,
            fits,
        });
        fits
    }

    pub(super) fn fail_up(&mut self, why: BTreeSet<usize>) {
        if self.stack.is_empty() {
            let floor = self.floor;
            self.conflict_out = Some(why.into_iter().filter(|&d| d < floor).collect());
            self.finished = Some(if self.stopped || self.limited {
                Outcome::Stopped
            } else {
                Outcome::Infeasible
            });
        } else {
            self.pending = Some(why);
        }
    }
}

/// Section 4.5.1's Search Upwards / Search Downwards for a failed node, as a machine that
/// asks whether the failure point fits with some decisions disconnected and is told the
/// answer. The failure point allocator answers from its own network (`Search::fits`);
/// a search that runs the machine for a failure point elsewhere asks it by section 5.4.9's
/// protocol (`failure_point.rs`), which is why the procedure is a machine and not a loop.
///
/// The machine runs the levels its search is in charge of: Search Upwards stops at the
/// search's own root ([`UpDownStep::Above`]: the delegator above goes on from there, with
/// what is disconnected so far), and Search Downwards into a branch delegated to another
/// platform stops there ([`UpDownStep::Delegated`]: that platform searches downwards in
/// it).
#[derive(Debug, Clone)]
pub struct UpDown {
    f: usize,
    /// Disconnected in every question: what the levels below disconnected (Search Upwards
    /// found no allocation with them out, so the point is not among them).
    base: Vec<usize>,
    state: UpDownState,
}

#[derive(Debug, Clone)]
enum UpDownState {
    /// Asked whether the node fits as things stand.
    Start,
    /// Search Upwards: the units of allocation left of the failure point gathered so far,
    /// level by level; `a` is the composite node of the level asked about.
    Up {
        a: usize,
        units: Vec<usize>,
    },
    /// Search Downwards: the units tried one at a time, latest allocated first, in the
    /// branch `owner` (`None`: the levels Search Upwards went through).
    Down {
        owner: Option<usize>,
        queue: Vec<usize>,
        kept: Vec<usize>,
        i: usize,
    },
    Done,
}

/// What [`UpDown`] needs next.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum UpDownStep {
    /// Does the failure point fit with these decisions disconnected?
    Ask(Vec<usize>),
    /// The backjump point (`None`: no allocation exists).
    Done(Option<usize>),
    /// Search Upwards reached this search's root without an allocation of the failure
    /// point: the levels above are its delegator's, which goes on with these decisions
    /// disconnected.
    Above(Vec<usize>),
    /// The backjump point is in `branch`'s subtree, which `platform` is in charge of:
    /// it searches downwards there, with `kept` disconnected, and its answer is the point.
    Delegated {
        branch: usize,
        platform: usize,
        kept: Vec<usize>,
    },
}

impl UpDown {
    pub fn new(f: usize) -> UpDown {
        UpDown {
            f,
            base: Vec::new(),
            state: UpDownState::Start,
        }
    }

    /// The first question: does the failure point fit as things stand?
    pub fn start(&mut self) -> UpDownStep {
        self.state = UpDownState::Start;
        UpDownStep::Ask(self.base.clone())
    }

    /// Search Upwards from `root`, a delegated subtree's root, for failure point `f` inside
    /// it, whose allocator found no allocation with `base` disconnected
    /// ([`UpDownStep::Above`]).
    pub fn above<M: PlatformModel + ?Sized>(
        s: &Search<'_, M>,
        f: usize,
        root: usize,
        base: Vec<usize>,
    ) -> (UpDown, UpDownStep) {
        let mut m = UpDown {
            f,
            base,
            state: UpDownState::Done,
        };
        let step = m.climb(s, root, Vec::new());
        (m, step)
    }

    /// Search Downwards in `branch`, a composite node this search is in charge of, for
    /// failure point `f`, with `kept` disconnected ([`UpDownStep::Delegated`]).
    pub fn inside<M: PlatformModel + ?Sized>(
        s: &Search<'_, M>,
        f: usize,
        branch: usize,
        kept: Vec<usize>,
    ) -> (UpDown, UpDownStep) {
        let mut m = UpDown {
            f,
            base: Vec::new(),
            state: UpDownState::Done,
        };
        let step = m.descend(s, branch, kept);
        (m, step)
    }

    /// The failure point.
    pub fn failure(&self) -> usize {
        self.f
    }

    /// The answer to the last question; the next one, or the backjump point.
    pub fn answer<M: PlatformModel + ?Sized>(
        &mut self,
        s: &Search<'_, M>,
        fits: bool,
    ) -> UpDownStep {
        match std::mem::replace(&mut self.state, UpDownState::Done) {
            UpDownState::Start if fits => {
                // Its candidates failed because of the nodes after it, which backtracked to
                // it: go back chronologically.
                UpDownStep::Done(self.f.checked_sub(1))
            }
            UpDownState::Start => self.climb(s, self.f, Vec::new()),
            UpDownState::Up { units, .. } if fits => {
                let base = self.base.clone();
                self.down(s, None, units, base, 0)
            }
            UpDownState::Up { a, units, .. } => {
                if s.parent[a].is_none() {
                    UpDownStep::Done(None)
                } else {
                    self.climb(s, a, units)
                }
            }
            UpDownState::Down { queue, kept, i, .. } if fits => {
                let b = queue[i];
                if s.order[b].is_leaf() {
                    return UpDownStep::Done(Some(b));
                }
                // Reconnect the branch and look inside it, latest child first.
                let mut kept = kept;
                kept.retain(|&d| d < b || d >= s.end_of[b]);
                match s.remote_of(b) {
                    Some(platform) => UpDownStep::Delegated {
                        branch: b,
                        platform,
                        kept,
                    },
                    None => self.descend(s, b, kept),
                }
            }
            UpDownState::Down {
                owner,
                queue,
                kept,
                i,
            } => self.down(s, owner, queue, kept, i + 1),
            UpDownState::Done => UpDownStep::Done(None),
        }
    }

    /// Search Upwards from `c`: the next level with units left of it, asked about.
    fn climb<M: PlatformModel + ?Sized>(
        &mut self,
        s: &Search<'_, M>,
        mut c: usize,
        mut units: Vec<usize>,
    ) -> UpDownStep {
        loop {
            if s.floor > 0 && c + 1 == s.floor {
                // `c` is this search's root: the level above is the delegator's.
                let mut gone = self.base.clone();
                gone.extend(units.iter().flat_map(|&b| b..s.end_of[b]));
                return UpDownStep::Above(gone);
            }
            let Some(a) = s.parent[c] else {
                return UpDownStep::Done(None);
            };
            let left: Vec<usize> = s.children_of(a).into_iter().filter(|&b| b < c).collect();
            if left.is_empty() {
                // Nothing more to disconnect at this level.
                c = a;
                if s.parent[c].is_none() {
                    return UpDownStep::Done(None);
                }
                continue;
            }
            units.extend(left.iter().rev());
            let mut disconnected = self.base.clone();
            disconnected.extend(units.iter().flat_map(|&b| b..s.end_of[b]));
            self.state = UpDownState::Up { a, units };
            return UpDownStep::Ask(disconnected);
        }
    }

    /// Search Downwards inside composite `b`, latest child first.
    fn descend<M: PlatformModel + ?Sized>(
        &mut self,
        s: &Search<'_, M>,
        b: usize,
        kept: Vec<usize>,
    ) -> UpDownStep {
        let mut inner = s.children_of(b);
        inner.reverse();
        if inner.is_empty() {
            return UpDownStep::Done(Some(b));
        }
        self.down(s, Some(b), inner, kept, 0)
    }

    /// Search Downwards: disconnect unit `queue[i]` too and ask (the first whose removal
    /// lets the failure point fit holds the backjump point). If none does, the point is
    /// the branch's own node: what makes the failure point fit is taking it out with its
    /// whole subtree.
    fn down<M: PlatformModel + ?Sized>(
        &mut self,
        s: &Search<'_, M>,
        owner: Option<usize>,
        queue: Vec<usize>,
        mut kept: Vec<usize>,
        i: usize,
    ) -> UpDownStep {
        let Some(&b) = queue.get(i) else {
            return UpDownStep::Done(owner);
        };
        kept.extend(b..s.end_of[b]);
        let ask = kept.clone();
        self.state = UpDownState::Down {
            owner,
            queue,
            kept,
            i,
        };
        UpDownStep::Ask(ask)
    }
}
