//! Backtracking: the backjump point of a failure (chronological or conflict-directed), the
//! thesis's Search Upwards / Search Downwards (section 4.5.1), and a failure handed up out of
//! a subtree with its conflict.

use super::*;

impl<'a, M: PlatformModel + ?Sized> Search<'a, M> {
    /// Section 4.5.1's backjump point for failed node `f` (every candidate was tried): the
    /// decision to revise, or `None` if no allocation exists.
    ///
    /// A disconnected allocation keeps its node in the network with its least duration, and
    /// the failed node is tested with the least duration any history could give it (its
    /// platform's connected history, or that with any disconnected task last), so a test
    /// that fails proves that no re-allocation of the disconnected nodes helps: jumping over
    /// them keeps the search complete.
    pub(super) fn backjump_point(&mut self, f: usize) -> Option<usize> {
        // If the node fits as things stand, its candidates failed because of the nodes
        // after it, which backtracked to it: go back chronologically.
        if self.fits(f, &[]) {
            return f.checked_sub(1);
        }
        // Search Upwards: the units of allocation left of the failure point, level by level.
        let mut units: Vec<usize> = Vec::new();
        let mut c = f;
        let fits_at = loop {
            let a = self.parent[c]?;
            let left: Vec<usize> = self.children_of(a).into_iter().filter(|&b| b < c).collect();
            if left.is_empty() {
                // Nothing more to disconnect at this level.
                c = a;
                if self.parent[c].is_none() {
                    break false;
                }
                continue;
            }
            units.extend(left.iter().rev());
            let disconnected: Vec<usize> = units.iter().flat_map(|&b| b..self.end_of[b]).collect();
            if self.fits(f, &disconnected) {
                break true;
            }
            c = a;
            if self.parent[c].is_none() {
                break false;
            }
        };
        if !fits_at {
            return None;
        }
        // Search Downwards: disconnect the units one at a time, latest allocated first; the
        // one whose removal lets the failed node fit holds the backjump point.
        let mut kept: Vec<usize> = Vec::new();
        let mut queue = units;
        loop {
            let mut found = None;
            for (i, &b) in queue.iter().enumerate() {
                kept.extend(b..self.end_of[b]);
                if self.fits(f, &kept) {
                    found = Some(i);
                    break;
                }
            }
            let i = found?;
            let b = queue[i];
            if self.order[b].is_leaf() {
                return Some(b);
            }
            // Reconnect the branch and look inside it, latest child first.
            kept.retain(|&d| d < b || d >= self.end_of[b]);
            let mut inner: Vec<usize> = self.children_of(b);
            inner.reverse();
            if inner.is_empty() {
                return Some(b);
            }
            queue = inner;
        }
    }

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
