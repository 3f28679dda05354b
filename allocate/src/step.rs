//! The search loop: [`Search::step`] (what the search needs next: an auction, a subtree, or
//! the outcome), [`Search::next`] (the next allocation), and [`Search::run`], which drives a
//! search and the subtree searches nested in it in one thread.

use super::*;

impl<'a, M: PlatformModel + ?Sized> Search<'a, M> {
    /// Advances the search until it needs an auction or is done. A delegation agent calls
    /// this, runs the auction among the candidates it names (real ACL conversations), and
    /// hands the result to [`Search::supply_bids`]; [`Search::run`] does the same with the
    /// bids of [`Settings::strategy`] computed here.
    pub fn step(&mut self) -> Step {
        loop {
            if let Some(o) = &self.finished {
                return Step::Done(o.clone());
            }
            if let Some(w) = self.backjump_waiting() {
                return w;
            }
            if let Some(c) = &self.awaiting {
                let node = self.stack.last().map(|f| f.j).unwrap_or(0);
                return Step::NeedAuction {
                    node,
                    candidates: c.clone(),
                };
            }
            if let Some((node, platform, activation)) = &self.awaiting_subtree {
                return Step::NeedSubtree {
                    node: *node,
                    platform: *platform,
                    activation: activation.clone(),
                };
            }
            let Some(top) = self.stack.len().checked_sub(1) else {
                self.finished = Some(Outcome::Infeasible);
                continue;
            };
            let j = self.stack[top].j;
            if let Some(why) = self.pending.take() {
                // The subtree below the top frame's latest decision failed.
                while self.decisions.len() > j {
                    self.undo();
                }
                if let Some(q) = self.stack[top].remote.take() {
                    let inside = why.range(j + 1..self.end_of[j]).next().is_some();
                    if inside && !self.stopped {
                        // The failure depends on the delegated subtree: activate its
                        // allocator for its next allocation.
                        if let Ok(d) = self.try_add(q, j) {
                            self.push_decision(d);
                            self.counters.activations += 1;
                            self.awaiting_subtree = Some((j, q, Some(why)));
                            continue;
                        }
                    }
                    self.released.push((j, q));
                }
                let jump =
                    self.settings.backtracking != Backtracking::Chronological && !why.contains(&j);
                if self.stopped || jump {
                    if !self.stopped {
                        self.counters.backjumps += 1;
                    }
                    self.stack.pop();
                    self.fail_up(why);
                    continue;
                }
                let mut why = why;
                why.remove(&j);
                // A linear merge, not one insertion per element.
                self.stack[top].conflict.append(&mut why);
            }
            if self.stack[top].candidates.is_none() {
                if j == self.ceiling {
                    self.succeed();
                    continue;
                }
                if Instant::now() > self.deadline
                    || self.max_tries.is_some_and(|m| self.counters.tries >= m)
                {
                    self.stopped = true;
                    self.stack.pop();
                    self.fail_up(BTreeSet::new());
                    continue;
                }
                self.suggested = None;
                let prune = self.settings.prune;
                if let Some(b) = self.settings.bound.filter(|_| prune >= Prune::Bounds) {
                    let cut = if self.energy_bound(j) > b {
                        Some(self.cut_conflict(j, Cut::Energy))
                    } else if j == self.decisions.len() && self.chains_exceed(j) {
                        Some(self.cut_conflict(j, Cut::Chains))
                    } else {
                        None
                    };
                    if let Some(why) = cut {
                        self.counters.energy_cuts += 1;
                        self.stack.pop();
                        self.fail_up(why);
                        continue;
                    }
                }
                if self.settings.bound.is_some() && prune >= Prune::All && self.frame_state(top, j)
                {
                    self.counters.dominance_cuts += 1;
                    let why = self.cut_conflict(j, Cut::Dominance);
                    self.stack.pop();
                    self.fail_up(why);
                    continue;
                }
                let candidates: Vec<usize> = (0..self.model.platforms())
                    .filter(|&p| self.admissible(p, j))
                    .collect();
                // Candidates left out because of an earlier node's platform (a compound
                // task, a platform constraint): the node's failure depends on that decision.
                let restricting: Vec<usize> = self.restrictions(j).map(|(d, _)| d).collect();
                self.stack[top].conflict.extend(restricting);
                self.counters.auctions += 1;
                self.awaiting = Some(candidates.clone());
                return Step::NeedAuction {
                    node: j,
                    candidates,
                };
            }
            // Try the top frame's next candidate.
            let mut descended = false;
            while let Some(p) = self.stack[top]
                .candidates
                .as_ref()
                .and_then(|c| c.get(self.stack[top].next).copied())
            {
                if let Some(limit) = self.settings.discrepancies {
                    // Frames below that took other than their first candidate.
                    let used = self.stack[..top].iter().filter(|f| f.next > 1).count() as u32;
                    if self.stack[top].next > 0 && used + 1 > limit {
                        self.limited = true;
                        break;
                    }
                }
                self.stack[top].next += 1;
                self.counters.tries += 1;
                match self.try_add(p, j) {
                    Err(why) => {
                        self.log(|s| {
                            let (node, platform) = s.names(j, p);
                            Event::Rejected { node, platform }
                        });
                        let mut why = why;
                        self.stack[top].conflict.append(&mut why)
                    }
                    Ok(d) => {
                        self.log(|s| {
                            let (node, platform) = s.names(j, p);
                            Event::Allocated { node, platform }
                        });
                        self.push_decision(d);
                        if self.delegating && !self.order[j].is_leaf() && self.me != Some(p) {
                            // The platform is in charge of the subtree: delegate it.
                            self.counters.subtree_delegations += 1;
                            self.awaiting_subtree = Some((j, p, None));
                        } else {
                            self.stack.push(Frame::new(j + 1));
                        }
                        descended = true;
                        break;
                    }
                }
            }
            if descended {
                continue;
            }
            let mut frame = self.stack.pop();
            if !self.stopped && self.settings.discrepancies.is_none() {
                if let Some(f) = frame.as_mut().filter(|f| f.every_candidate) {
                    if let Some(state) = f.state.take() {
                        self.remember_failure(j, state);
                    }
                }
            }
            let why: BTreeSet<usize> = match self.settings.backtracking {
                // Without conflict sets every earlier decision is suspect.
                Backtracking::Chronological => (0..j).collect(),
                Backtracking::Backjumping => frame.map(|f| f.conflict).unwrap_or_default(),
                Backtracking::SearchUpDown => {
                    self.search_up_down(j);
                    continue;
                }
            };
            self.log(|s| Event::Backtrack {
                failed: s.order[j].name.clone(),
                to: why.iter().max().map(|&k| s.order[k].name.clone()),
            });
            self.fail_up(why);
        }
    }

    /// After [`Step::Done`] with an allocation: search on for the next consistent allocation
    /// (the one found is treated as rejected), which is how a delegator that does not
    /// approve an allocation, or whose delegation of it failed, asks for another. Calling it
    /// in any other state does nothing.
    pub fn next(&mut self) {
        // Every decision is suspect: resume chronologically at the last node.
        self.resume((0..self.ceiling).collect());
    }

    /// While [`Step::NeedAuction`] waits for node `j`'s auction: the allocation of the nodes
    /// before `j` breaks constraints the search cannot see (a platform's own, which a
    /// DisCSP check found), and the inconsistency depends on the decisions in `conflict`
    /// (node indices before `j`; every one of them when the checker cannot say). The
    /// search takes it as the failure of node `j`'s prefix: it backtracks as after a node
    /// no candidate fits, chronologically or to the latest decision in `conflict`. Returns
    /// false, and does nothing, in any other state.
    pub fn reject_prefix(&mut self, conflict: BTreeSet<usize>) -> bool {
        let Some(top) = self.stack.len().checked_sub(1) else {
            return false;
        };
        let j = self.stack[top].j;
        if self.awaiting.is_none()
            || self.finished.is_some()
            || self.stack[top].candidates.is_some()
            || j != self.decisions.len()
            || j == 0
        {
            return false;
        }
        self.awaiting = None;
        // The auction asked for is not run.
        self.counters.auctions = self.counters.auctions.saturating_sub(1);
        self.stack.pop();
        let why: BTreeSet<usize> = match self.settings.backtracking {
            Backtracking::Chronological => (0..j).collect(),
            _ => conflict.into_iter().filter(|&d| d < j).collect(),
        };
        self.log(|s| Event::Backtrack {
            failed: s.order[j].name.clone(),
            to: why.iter().max().map(|&k| s.order[k].name.clone()),
        });
        self.fail_up(why);
        true
    }

    pub(super) fn succeed(&mut self) {
        // The stack stays: [`Search::next`] resumes from it.
        let nodes = self
            .order
            .iter()
            .take(self.decisions.len())
            .enumerate()
            .map(|(i, n)| Allocated {
                node: n.name.clone(),
                platform: self.decisions[i].platform,
                start: self.stn.earliest(self.start[i]),
                end: self.stn.earliest(self.end[i]),
            })
            .collect();
        self.finished = Some(Outcome::Allocated {
            nodes,
            makespan: self.stn.earliest(self.root_end),
        });
    }

    /// Runs the search to the end with its own auctions. With [`Search::in_charge`], each
    /// subtree it delegates is allocated by a search of the platform in charge of it (its
    /// own [`Search::within`], itself in charge for that platform), which activation
    /// messages resume: the distributed algorithm in one thread, as the delegation agents
    /// run it over ACL ([`Search::total_counters`] adds their work).
    pub fn run(&mut self) -> Outcome {
        loop {
            for (j, _) in self.take_released() {
                if let Some(c) = self.children.remove(&j) {
                    self.released_work.add(&c.total_counters());
                }
            }
            match self.step() {
                Step::NeedAuction { node, candidates } => {
                    let ordered = self.own_bids(node, &candidates);
                    self.supply_bids(ordered);
                }
                Step::NeedSubtree {
                    node,
                    platform,
                    activation,
                } => {
                    let answer = self.run_subtree(node, platform, activation);
                    let point = self.children.get(&node).and_then(|c| c.failure_point());
                    match point.cloned() {
                        Some(fp) if answer.is_err() => {
                            self.supply_failure_point(fp.node, fp.disconnected)
                        }
                        _ => self.supply_subtree(answer),
                    }
                }
                Step::NeedFits {
                    failure,
                    via,
                    disconnected,
                } => {
                    let fits = self.run_fits(Some(via), failure, &disconnected);
                    self.supply_fits(fits);
                }
                Step::NeedDownwards {
                    branch,
                    failure,
                    via,
                    disconnected,
                    ..
                } => {
                    let point = match self.children.remove(&branch) {
                        Some(mut child) => {
                            let p =
                                self.run_downwards(&mut child, failure, branch, disconnected, via);
                            self.children.insert(branch, child);
                            p
                        }
                        None => None,
                    };
                    self.supply_downwards(point);
                }
                Step::Done(o) => return o,
            }
        }
    }
}
