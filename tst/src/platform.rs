//! What a platform can do with the nodes of a TST: [`PlatformModel`], the resource models
//! of a team as the allocation search (`rade_allocate`) sees them: capabilities,
//! durations after a history, exclusivity, state keys for dominance, interchangeable
//! platforms. It lives here, beside the TST model, so that the crates that describe
//! platforms (`rade-platforms`) implement it without depending on the agents, and the
//! agents (the search, the resource and execution agents) use it without depending on any
//! one kind of platform.

use crate::model::Node;

/// How long platform `p` takes for a compound task's leaves `work` after `history` (its
/// exclusive tasks before them, in order): the exclusive leaves one after another, each
/// after the ones before it; a non-exclusive one alongside. What a bid for a compound
/// task's head prices (`rade_ontology::resource::compound_bid_act`, and the search's own
/// auction alike). `None` if the sum does not fit in 64 bits.
pub fn compound_work<M: PlatformModel + ?Sized>(
    model: &M,
    p: usize,
    history: &[&Node],
    work: &[&Node],
) -> Option<i64> {
    let mut history = history.to_vec();
    let (mut total, mut alongside) = (0i64, 0i64);
    for &leaf in work {
        let d = model.duration(p, &history, leaf);
        if model.exclusive(leaf) {
            total = total.checked_add(d)?;
            history.push(leaf);
        } else {
            alongside = alongside.max(d);
        }
    }
    Some(total.max(alongside))
}

/// What AllocateTST needs to know about the platforms.
pub trait PlatformModel: Send + Sync {
    /// How many platforms.
    fn platforms(&self) -> usize;
    /// A platform's name.
    fn name(&self, p: usize) -> &str;
    /// The capability names platform `p` registers in the DF.
    fn capabilities(&self, p: usize) -> Vec<String>;
    /// Can platform `p` take `node` (composite nodes included)?
    fn capable(&self, p: usize, node: &Node) -> bool;
    /// The minimum duration of leaf `node` on `p`, after `history`: the exclusive tasks `p`
    /// does before it, in order (empty: it starts from its start state).
    fn duration(&self, p: usize, history: &[&Node], node: &Node) -> i64;
    /// A lower bound of the duration of `node` on any capable platform.
    fn min_duration(&self, node: &Node) -> i64;
    /// Does `node` occupy its platform exclusively?
    fn exclusive(&self, node: &Node) -> bool;
    /// A lower bound on leaf `node`'s duration on `p` when `prev` is the exclusive task `p`
    /// does just before it, whatever `p` did before that. `None` (the default): the model
    /// cannot say, and the search assumes [`PlatformModel::min_duration`]. The search's
    /// chain bound (see `rade_allocate::chains`) is as strong as these are tight.
    fn duration_after(&self, _p: usize, _prev: &Node, _node: &Node) -> Option<i64> {
        None
    }
    /// Leaf `node`'s duration on `p` exactly, when `prev` is the last task `p` did before
    /// it (of any kind), whatever it did before that: what [`PlatformModel::duration`]
    /// gives after any history ending in `prev`. `None` (the default): the model needs the
    /// whole history. Lets a checker walk a platform's record in time linear in its length.
    fn exact_duration_after(&self, _p: usize, _prev: &Node, _node: &Node) -> Option<i64> {
        None
    }
    /// A key of platform `p`'s state after `history` such that equal keys give every later
    /// task the same duration on `p` (its position, for a UAV). `None` (the default): the
    /// model cannot say, and the search does not compare states (no dominance pruning).
    fn state_key(&self, _p: usize, _history: &[&Node]) -> Option<[u64; 2]> {
        None
    }
    /// Platforms with the same `Some` class are interchangeable: capable of the same leaves,
    /// equally exclusive, and with equal [`PlatformModel::state_key`]s they give every leaf
    /// the same duration (they may differ in composite nodes, which take no time and never
    /// enter a history). The search then compares states up to swapping such platforms:
    /// P1 at the carrier free at 40 and P2 at a box free at 30 is the same state as the other
    /// way round. `None` (the default): the platform is like no other.
    fn interchangeable(&self, _p: usize) -> Option<u64> {
        None
    }
    /// Are the durations this model gives for platform `p` exact (`true`, the default), or
    /// only lower bounds (a delegator's model of a platform that published less than its
    /// whole specification)? With `false` the delegator auctions even a node `p` is the
    /// only candidate for, so that the duration it plans with is the platform's own.
    fn exact(&self, _p: usize) -> bool {
        true
    }
    /// Values for leaf `node`'s free parameters when `p` does it after `history` in
    /// `interval` time steps (its allocated interval, at least its minimum duration): pairs
    /// of the node's variable (an action argument such as `Speed2`) and its value, as the
    /// platform chooses them within its own ranges (thesis section 4.2, step 1: the
    /// parameters are given values). Empty (the default): the node has none.
    fn parameters(
        &self,
        _p: usize,
        _history: &[&Node],
        _node: &Node,
        _interval: i64,
    ) -> Vec<(String, String)> {
        Vec::new()
    }
    /// How many of `p`'s latest exclusive tasks its durations depend on (`Some(1)`: only
    /// the last, as for a UAV whose state is where its last task left it). A delegator tells
    /// a bidder only that many of its tentative tasks, which keeps bids small on long
    /// missions. `None` (the default): the whole history.
    fn history_depth(&self, _p: usize) -> Option<usize> {
        None
    }
    /// What platform `p` publishes about itself beside its capabilities, as DF service
    /// properties (name, value): the specification a delegator's [`TeamKnowledge`] turns
    /// into its model of the platform. Empty (the default): nothing.
    fn published(&self, _p: usize) -> Vec<(String, String)> {
        Vec::new()
    }
    /// What platform `p` publishes once it has done `history` (its booked tasks, in
    /// order): its specification with its state then (where it is, for a UAV). The
    /// default: [`PlatformModel::published`], a state that tasks do not change.
    fn published_after(&self, p: usize, _history: &[&Node]) -> Vec<(String, String)> {
        self.published(p)
    }
    /// The time from which platform `p` is free (the end of its bookings in other
    /// missions, as it published it): none of its tasks starts before. 0 (the default):
    /// free from the start.
    fn release(&self, _p: usize) -> i64 {
        0
    }
    /// Bookings platform `p` holds before any mission (start, end), which it honours but
    /// does not publish: its own agents read them, a delegator's model of it never has
    /// them. Empty (the default): none.
    fn private_bookings(&self, _p: usize) -> Vec<(i64, i64)> {
        Vec::new()
    }
    /// The capability (the DF service type) a platform needs to take `node`: the action's
    /// name for a leaf, [`COORDINATE`] for a composite node.
    fn capability(&self, node: &Node) -> String {
        if node.is_leaf() {
            node.kind().to_string()
        } else {
            COORDINATE.to_string()
        }
    }
}

/// The capability of coordinating a composite node's children.
pub const COORDINATE: &str = "coordinate";

/// What one platform published about itself in the DF, as a delegator reads it: its name
/// (the services' `platform` property), its capabilities (the service types) and the other
/// service properties (its specification, as much as it chose to share).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Published {
    pub platform: String,
    pub capabilities: Vec<String>,
    pub properties: Vec<(String, String)>,
}

impl Published {
    /// The value of property `name`, if published.
    pub fn property(&self, name: &str) -> Option<&str> {
        self.properties
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

/// How a delegator turns what platforms published into the model its search uses: the
/// only knowledge of other platforms a delegation agent has (thesis section 4.2: the
/// delegator keeps no knowledge base of the others; it looks capabilities up and asks for
/// bids). The model's platform `p` is `published[p]`. A platform that published less is
/// modelled by lower bounds ([`PlatformModel::exact`] false), so that the search's bounds
/// are weaker, never wrong; the bids and the platforms' own constraints in the DisCSP
/// check then say what it really takes.
pub trait TeamKnowledge: Send + Sync {
    /// The team model for these platforms, in this order.
    fn team(&self, published: &[Published]) -> std::sync::Arc<dyn PlatformModel>;
}
