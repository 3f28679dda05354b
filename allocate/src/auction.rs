//! Auctions: each strategy's bid (marginal cost, earliest finish, makespan, lookahead
//! rollouts) and the bidders' order and stated durations the driver supplies.

use super::*;

impl<'a, M: PlatformModel + ?Sized> Search<'a, M> {
    /// Greedily allocates up to `horizon` leaves after `j` (earliest finish), reads the
    /// TST's earliest end, and undoes them.
    pub(super) fn rollout(&mut self, j: usize, horizon: usize) -> i64 {
        let marginal = self.settings.strategy == AuctionStrategy::LookaheadMarginal;
        let mut pushed = 0;
        let mut leaves = 0;
        let mut k = j + 1;
        while k < self.order.len() && leaves < horizon {
            let node = self.order[k];
            let cands: Vec<usize> = (0..self.model.platforms())
                .filter(|&p| self.admissible(p, k))
                .collect();
            let best = if node.is_leaf() {
                cands.iter().copied().min_by_key(|&p| {
                    let edges = self.edges_for(p, k);
                    let prev_end = self.free_before(p, k);
                    let d = edges.first().map(|e| e.2).unwrap_or(0);
                    let end = self.stn.earliest(self.start[k]).max(prev_end) + d;
                    if marginal {
                        (end - prev_end, p)
                    } else {
                        (end, p)
                    }
                })
            } else {
                cands.first().copied()
            };
            let Some(best) = best else { break };
            match self.try_add(best, k) {
                Ok(d) => {
                    self.push_decision(d);
                    pushed += 1;
                }
                Err(_) => break,
            }
            if node.is_leaf() {
                leaves += 1;
            }
            k += 1;
        }
        let mk = self.stn.earliest(self.root_end);
        for _ in 0..pushed {
            self.drop_last();
        }
        mk
    }

    /// What a composite node at the head of a compound task costs platform `p` in its own
    /// auction: the compound's leaves after `p`'s tasks so far ([`rade_tst::compound_work`],
    /// as a resource agent prices `compound_bid_act`); 0 for another composite.
    fn compound_work(&self, p: usize, j: usize) -> i64 {
        let work = self.order[j].compound_leaves();
        rade_tst::compound_work(self.model, p, &self.task_nodes[p], &work).unwrap_or(i64::MAX / 4)
    }

    pub(super) fn bid(&mut self, p: usize, j: usize) -> (i64, i64) {
        let node = self.order[j];
        let edges = self.edges_for(p, j);
        let est = |s: &Self| s.stn.earliest(s.start[j]);
        let task_end = || -> i64 {
            let prev_end = self.free_before(p, j);
            let d = edges
                .first()
                .map(|e| e.2)
                .unwrap_or_else(|| self.compound_work(p, j));
            est(self).max(prev_end) + d
        };
        match self.settings.strategy {
            AuctionStrategy::MarginalCost => {
                let prev_end = self.free_before(p, j);
                (task_end() - prev_end, p as i64)
            }
            AuctionStrategy::EarliestFinish => (task_end(), p as i64),
            AuctionStrategy::Lookahead | AuctionStrategy::LookaheadMarginal => {
                let own = task_end();
                if !node.is_leaf() {
                    return (0, p as i64);
                }
                match self.try_add(p, j) {
                    Err(_) => (i64::MAX / 2, own),
                    Ok(d) => {
                        self.push_decision(d);
                        let mk = self.rollout(j, self.settings.lookahead);
                        self.drop_last();
                        (mk, own)
                    }
                }
            }
            AuctionStrategy::Makespan => {
                let own = task_end();
                if !node.is_leaf() {
                    return (0, p as i64);
                }
                let mut ids = Vec::new();
                let mut ok = true;
                for (a, b, g) in edges {
                    match self.stn.add(a, b, g) {
                        Ok(id) => ids.push(id),
                        Err(_) => {
                            ok = false;
                            break;
                        }
                    }
                }
                let mk = if ok {
                    self.stn.earliest(self.root_end)
                } else {
                    i64::MAX / 2
                };
                for id in ids.into_iter().rev() {
                    self.stn.remove(id);
                }
                (mk, own)
            }
        }
    }

    /// The auction's result for the node [`Step::NeedAuction`] named: the candidates to try,
    /// best first. Candidates the search did not offer are ignored; offered ones left out
    /// (a refused bid) are not tried, so the search is complete over the bidders.
    pub fn supply_bids(&mut self, ordered: Vec<usize>) {
        let Some(offered) = self.awaiting.take() else {
            return;
        };
        let mut seen = BTreeSet::new();
        let mut ordered: Vec<usize> = ordered
            .into_iter()
            .filter(|p| offered.contains(p) && seen.insert(*p))
            .collect();
        // With a bound, the platform whose chain the node heads in the chain bound's
        // least-work assignment goes first (a team-wide view no single bid has); the rest
        // keep their bid order.
        let top = self.stack.last().map(|f| f.j);
        if let Some((j, p)) = self.suggested.take() {
            if Some(j) == top && self.settings.steer {
                if let Some(i) = ordered.iter().position(|&q| q == p) {
                    ordered[..=i].rotate_right(1);
                }
            }
        }
        let every = ordered.len() == offered.len();
        if let Some(f) = self.stack.last_mut() {
            f.every_candidate = every;
        }
        if !every && self.symmetric {
            // A refusal tells interchangeable platforms apart: what failed up to a swap may
            // not fail now. Compare states platform by platform from here on.
            self.symmetric = false;
            self.failed.clear();
            self.failed_size = 0;
            for f in &mut self.stack {
                f.state = None;
            }
        }
        if self.events.is_some() {
            if let Some(j) = self.stack.last().map(|f| f.j) {
                let order = ordered
                    .iter()
                    .map(|&p| self.model.name(p).to_string())
                    .collect();
                let node = self.order[j].name.clone();
                self.log(|_| Event::Auction { node, order });
            }
        }
        if let Some(f) = self.stack.last_mut() {
            f.candidates = Some(ordered);
        }
    }

    /// [`Search::supply_bids`] with the durations the bidders stated: `(platform, duration)`
    /// best first. A stated duration replaces the search's own model of that platform for
    /// this node (the bidder's resource model is the authority on its platform).
    pub fn supply_auction(&mut self, ordered: Vec<(usize, Option<i64>)>) {
        let durations: HashMap<usize, i64> = ordered
            .iter()
            .filter_map(|&(p, d)| d.map(|d| (p, d)))
            .collect();
        self.supply_bids(ordered.into_iter().map(|(p, _)| p).collect());
        if let Some(f) = self.stack.last_mut() {
            f.durations = durations;
        }
    }

    /// What a bidder needs to know to bid for node `j` on platform `p` in the allocation so
    /// far: when the node can start at the earliest, when `p` is free (the end of its last
    /// exclusive task here), and those tasks' names in order (the platform's tentative
    /// history, which sets its state).
    pub fn bid_context(&self, p: usize, j: usize) -> BidContext {
        let free = self.free_before(p, j);
        BidContext {
            earliest: self.stn.earliest(self.start[j]),
            free,
            history: self.task_nodes[p].iter().map(|n| n.name.clone()).collect(),
            tasks: self.tasks[p].clone(),
        }
    }

    /// The search's own auction: `candidates` ordered by [`Settings::strategy`].
    pub fn own_bids(&mut self, node: usize, candidates: &[usize]) -> Vec<usize> {
        let mut bids: Vec<((i64, i64), usize)> =
            candidates.iter().map(|&p| (self.bid(p, node), p)).collect();
        bids.sort();
        bids.into_iter().map(|(_, p)| p).collect()
    }
}
