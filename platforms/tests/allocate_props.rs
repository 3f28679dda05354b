//! Property tests of AllocateTST's completeness on random small instances (random places,
//! speeds and capabilities, two or three platforms): with one pattern the proven tightest
//! makespan equals brute force over every assignment, in every backtracking mode; with two,
//! dominance pruning proves the same tightest as the search without it, also when it compares
//! states up to swapping alike platforms.

use std::time::Duration;

mod common;

use common::brute_force;
use proptest::prelude::*;
use rade_allocate::{
    improve_by_windows, portfolio, tightest, Backtracking, Counters, Outcome, PlatformModel, Prune,
    Settings, Windows,
};
use rade_platforms::carrier::{canonical, recompute, Instance, Model};

fn point() -> impl Strategy<Value = [f64; 2]> {
    (0i32..200, 0i32..200).prop_map(|(x, y)| [x as f64, y as f64])
}

fn instance() -> impl Strategy<Value = Instance> {
    instance_of(1)
}

/// Random instances with `patterns` patterns (each with its own carrier, destination,
/// boxes and survivors) and two or three random platforms.
fn instance_of(patterns: usize) -> impl Strategy<Value = Instance> {
    (
        2usize..4,
        prop::collection::vec(
            (
                point(),
                3u8..15,
                2u8..8,
                3u8..10,
                prop::sample::subsequence(vec!["load-box", "fly-carrier", "unload-box"], 1..=3),
            ),
            3,
        ),
        prop::collection::vec(
            (
                point(),
                point(),
                prop::collection::vec(point(), 4),
                prop::collection::vec(point(), 4),
            ),
            patterns,
        ),
    )
        .prop_map(move |(np, specs, places)| {
            let mut inst = canonical(patterns, np);
            for (i, p) in inst.platforms.iter_mut().enumerate() {
                let (start, ve, vb, vc, caps) = &specs[i];
                p.start = *start;
                p.speed_empty = *ve as f64;
                p.speed_box = *vb as f64;
                p.speed_carrier = *vc as f64;
                p.capabilities = caps.iter().map(|c| c.to_string()).collect();
                if i == 0 {
                    p.capabilities.push("coordinate".into());
                }
            }
            // Every action needs someone: the coordinator can do what no one else can.
            for action in ["load-box", "fly-carrier", "unload-box"] {
                if !inst
                    .platforms
                    .iter()
                    .any(|p| p.capabilities.iter().any(|c| c == action))
                {
                    inst.platforms[0].capabilities.push(action.into());
                }
            }
            for (pat, (carrier, destination, boxes, survivors)) in
                inst.patterns.iter_mut().zip(places)
            {
                pat.carrier = carrier;
                pat.destination = destination;
                pat.boxes = boxes;
                pat.survivors = survivors;
            }
            inst
        })
}

/// The same model with parts of what makes dominance pruning possible withheld: without
/// state keys the search cannot compare states (the oracle for dominance pruning); without
/// interchangeability it compares them platform by platform (the oracle for symmetry).
struct Withhold<'a> {
    model: Model<'a>,
    states: bool,
    symmetry: bool,
    /// Durations after a given task (the chain bound's costs); without them the chain
    /// bound counts each leaf at its least duration after anything.
    after: bool,
}

fn no_states(model: Model<'_>) -> Withhold<'_> {
    Withhold {
        model,
        states: false,
        symmetry: false,
        after: true,
    }
}

fn no_symmetry(model: Model<'_>) -> Withhold<'_> {
    Withhold {
        model,
        states: true,
        symmetry: false,
        after: true,
    }
}

fn no_chain_costs(model: Model<'_>) -> Withhold<'_> {
    Withhold {
        model,
        states: true,
        symmetry: true,
        after: false,
    }
}

impl rade_allocate::PlatformModel for Withhold<'_> {
    fn platforms(&self) -> usize {
        self.model.platforms()
    }
    fn name(&self, p: usize) -> &str {
        self.model.name(p)
    }
    fn capabilities(&self, p: usize) -> Vec<String> {
        self.model.capabilities(p)
    }
    fn capable(&self, p: usize, node: &rade_tst::Node) -> bool {
        self.model.capable(p, node)
    }
    fn duration(&self, p: usize, history: &[&rade_tst::Node], node: &rade_tst::Node) -> i64 {
        self.model.duration(p, history, node)
    }
    fn min_duration(&self, node: &rade_tst::Node) -> i64 {
        self.model.min_duration(node)
    }
    fn exclusive(&self, node: &rade_tst::Node) -> bool {
        self.model.exclusive(node)
    }
    fn state_key(&self, p: usize, history: &[&rade_tst::Node]) -> Option<[u64; 2]> {
        self.states
            .then(|| self.model.state_key(p, history))
            .flatten()
    }
    fn interchangeable(&self, p: usize) -> Option<u64> {
        self.symmetry
            .then(|| self.model.interchangeable(p))
            .flatten()
    }
    fn duration_after(
        &self,
        p: usize,
        prev: &rade_tst::Node,
        node: &rade_tst::Node,
    ) -> Option<i64> {
        self.after
            .then(|| self.model.duration_after(p, prev, node))
            .flatten()
    }
}

/// The tightest makespan `model` proves on `inst` (`None`: no allocation), and the work;
/// panics unless the instance is valid and the search proves its answer.
fn proven_tightest<M: PlatformModel>(model: &M, inst: &Instance) -> (Option<i64>, Counters) {
    inst.validate().expect("a valid instance");
    let settings = Settings {
        time_limit: Duration::from_secs(120),
        ..Default::default()
    };
    let t = tightest(model, &inst.tst(), settings).expect("searchable");
    assert!(t.proven, "not proven");
    let makespan = match t.best {
        Outcome::Allocated { makespan, .. } => Some(makespan),
        _ => None,
    };
    (makespan, t.counters)
}

/// Random instances whose three platforms are alike (the first's random speeds, every
/// capability any had, their own start places), so that states repeat up to swapping platforms.
fn alike_instance(patterns: usize) -> impl Strategy<Value = Instance> {
    (instance_of(patterns), prop::collection::vec(point(), 3)).prop_map(|(mut inst, starts)| {
        while inst.platforms.len() < 3 {
            let mut q = inst.platforms[0].clone();
            q.id = format!("P{}", inst.platforms.len());
            inst.platforms.push(q);
        }
        let first = inst.platforms[0].clone();
        let mut caps: Vec<String> = inst
            .platforms
            .iter()
            .flat_map(|p| p.capabilities.clone())
            .filter(|c| c != "coordinate")
            .collect();
        caps.sort();
        caps.dedup();
        for (p, start) in inst.platforms.iter_mut().zip(starts) {
            p.speed_empty = first.speed_empty;
            p.speed_box = first.speed_box;
            p.speed_carrier = first.speed_carrier;
            p.capabilities = caps.clone();
            p.start = start;
        }
        inst.platforms[0].capabilities.push("coordinate".into());
        inst
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, .. ProptestConfig::default() })]

    #[test]
    fn proven_tightest_equals_brute_force(inst in instance()) {
        inst.validate().expect("a valid instance");
        let want = brute_force(&inst).expect("some assignment is capable");
        for backtracking in Backtracking::ALL {
            for prune in Prune::ALL {
                let model = Model::new(&inst);
                let t = tightest(&model, &inst.tst(), Settings { backtracking, prune, time_limit: Duration::from_secs(120), ..Default::default() }).expect("searchable");
                prop_assert!(t.proven);
                let Outcome::Allocated { makespan, .. } = t.best else { panic!("allocates") };
                prop_assert_eq!(makespan, want, "{:?} {:?}", backtracking, prune);
            }
        }
    }

    /// Conflict-directed backjumping jumps over the decisions a cut does not depend on;
    /// on two patterns (too many for brute force) it must prove what chronological
    /// backtracking proves, with every pruning.
    #[test]
    fn backjumping_keeps_the_tightest(inst in instance_of(2)) {
        inst.validate().expect("a valid instance");
        for prune in Prune::ALL {
            let run = |backtracking| {
                let settings = Settings { backtracking, prune, time_limit: Duration::from_secs(120), ..Default::default() };
                let t = tightest(&Model::new(&inst), &inst.tst(), settings).expect("searchable");
                assert!(t.proven, "not proven");
                match t.best { Outcome::Allocated { makespan, .. } => Some(makespan), _ => None }
            };
            prop_assert_eq!(run(Backtracking::Backjumping), run(Backtracking::Chronological), "{:?}", prune);
        }
    }

    /// Two patterns are too many for brute force: the oracle is the same complete search
    /// without dominance pruning, which must prove the same tightest makespan.
    #[test]
    fn dominance_pruning_keeps_the_tightest(inst in instance_of(2)) {
        let (with, wc) = proven_tightest(&Model::new(&inst), &inst);
        let (without, oc) = proven_tightest(&no_states(Model::new(&inst)), &inst);
        prop_assert_eq!(with, without);
        prop_assert!(wc.dominance_cuts > 0 || wc.auctions <= oc.auctions);
    }

    /// With alike platforms the search compares states up to swapping them; on one pattern
    /// it must still prove the brute-force tightest.
    #[test]
    fn symmetric_dominance_equals_brute_force(inst in alike_instance(1)) {
        inst.validate().expect("a valid instance");
        let want = brute_force(&inst).expect("some assignment is capable");
        let model = Model::new(&inst);
        prop_assert!(model.interchangeable(1).is_some() && model.interchangeable(1) == model.interchangeable(2));
        let settings = Settings { time_limit: Duration::from_secs(120), ..Default::default() };
        let t = tightest(&model, &inst.tst(), settings).expect("searchable");
        prop_assert!(t.proven);
        let Outcome::Allocated { makespan, .. } = t.best else { panic!("allocates") };
        prop_assert_eq!(makespan, want);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4, .. ProptestConfig::default() })]

    /// On two patterns (states repeat up to swaps far more often) it must prove the same
    /// tightest as the search that compares states platform by platform (which
    /// `dominance_pruning_keeps_the_tightest` holds to the search without dominance pruning).
    #[test]
    fn symmetric_dominance_keeps_the_tightest(inst in alike_instance(2)) {
        let (with, _) = proven_tightest(&Model::new(&inst), &inst);
        let (plain, _) = proven_tightest(&no_symmetry(Model::new(&inst)), &inst);
        prop_assert_eq!(with, plain);
    }
}

/// On C2-P4 (four alike platforms but the coordinator's `coordinate`) comparing states up
/// to swaps proves the same tightest with fewer auctions.
#[test]
fn symmetry_cuts_the_proof_of_c2_p4() {
    let inst = canonical(2, 4);
    let settings = Settings {
        time_limit: Duration::from_secs(120),
        ..Default::default()
    };
    let with = tightest(&Model::new(&inst), &inst.tst(), settings).expect("searchable");
    let plain =
        tightest(&no_symmetry(Model::new(&inst)), &inst.tst(), settings).expect("searchable");
    assert!(with.proven && plain.proven);
    let mk = |o: &Outcome| match o {
        Outcome::Allocated { makespan, .. } => Some(*makespan),
        _ => None,
    };
    assert_eq!(mk(&with.best), Some(155));
    assert_eq!(mk(&plain.best), Some(155));
    assert!(
        with.counters.auctions < plain.counters.auctions,
        "{} auctions with symmetry, {} without",
        with.counters.auctions,
        plain.counters.auctions
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, .. ProptestConfig::default() })]

    /// The chain bound with the durations after each task (a cost per predecessor) proves
    /// the same tightest as with each leaf's least duration after anything, on random
    /// platforms with random capabilities (chains only join leaves a platform can take both).
    #[test]
    fn chain_costs_keep_the_tightest(inst in instance_of(2)) {
        let (with, _) = proven_tightest(&Model::new(&inst), &inst);
        let (weak, _) = proven_tightest(&no_chain_costs(Model::new(&inst)), &inst);
        prop_assert_eq!(with, weak);
    }

    /// Steering (the chain bound's candidate first) and strict bid order both meet a bound
    /// exactly when one is met: at the tightest both find an allocation within it, one
    /// below both prove none exists.
    #[test]
    fn steering_keeps_the_search_complete(inst in instance_of(2)) {
        inst.validate().expect("a valid instance");
        let model = Model::new(&inst);
        let tst = inst.tst();
        let base = Settings { time_limit: Duration::from_secs(120), ..Default::default() };
        let t = tightest(&model, &tst, base).expect("searchable");
        prop_assert!(t.proven);
        let Outcome::Allocated { makespan: best, .. } = t.best else { panic!("allocates") };
        for steer in [true, false] {
            for (bound, meets) in [(best, true), (best - 1, false)] {
                let settings = Settings { bound: Some(bound), steer, ..base };
                let o = match rade_allocate::Search::new(&model, &tst, settings) {
                    Ok(mut s) => s.run(),
                    Err(_) => Outcome::Infeasible,
                };
                match o {
                    Outcome::Allocated { makespan, .. } => prop_assert!(meets && makespan <= bound, "{} at {}", makespan, bound),
                    Outcome::Infeasible => prop_assert!(!meets, "none at {}", bound),
                    Outcome::Stopped => prop_assert!(false, "stopped"),
                }
            }
        }
    }

    /// The neighbourhood improvement returns a valid allocation (its makespan is the
    /// independent recomputation's) that is never worse than where it started.
    #[test]
    fn neighbourhoods_improve_validly(inst in instance_of(2)) {
        inst.validate().expect("a valid instance");
        let model = Model::new(&inst);
        let tst = inst.tst();
        let settings = Settings { time_limit: Duration::from_secs(60), ..Default::default() };
        let (start, _, _) = portfolio(&model, &tst, settings).expect("searchable");
        let Outcome::Allocated { makespan: from, .. } = start else { panic!("allocates") };
        let mut counters = Counters::default();
        let plan = Windows { width: 4, ..Windows::default() };
        let got = improve_by_windows(&model, &tst, settings, start, Duration::from_millis(100), plan, &mut counters).expect("searchable");
        let Outcome::Allocated { nodes, makespan } = got else { panic!("still allocated") };
        prop_assert!(makespan <= from);
        let leaves: Vec<usize> = tst.walk().iter().enumerate().filter(|(_, n)| n.is_leaf()).map(|(j, _)| nodes[j].platform).collect();
        let (mk, _) = recompute(&inst, &leaves).expect("capable platforms");
        prop_assert_eq!(mk, makespan);
    }
}

/// The chain bound with real empty legs refutes C2-P4's bound 154 (one below its tightest)
/// with fewer auctions than with each leaf's least duration.
#[test]
fn chain_costs_cut_the_proof_of_c2_p4() {
    let inst = canonical(2, 4);
    let tst = inst.tst();
    let settings = Settings {
        bound: Some(154),
        time_limit: Duration::from_secs(120),
        ..Default::default()
    };
    let run = |model: &dyn PlatformModel| {
        let mut s = rade_allocate::Search::new(model, &tst, settings).expect("searchable");
        let o = s.run();
        (o, s.counters)
    };
    let (with, wc) = run(&Model::new(&inst));
    let (weak, kc) = run(&no_chain_costs(Model::new(&inst)));
    assert!(matches!(with, Outcome::Infeasible) && matches!(weak, Outcome::Infeasible));
    assert!(
        wc.auctions < kc.auctions,
        "{} auctions with chain costs, {} without",
        wc.auctions,
        kc.auctions
    );
}

/// The leaves of one pattern's TST in depth-first order (the jobs' order).
const LEAVES: [&str; 9] = [
    "load0_0",
    "load0_1",
    "load0_2",
    "load0_3",
    "fly0",
    "unload0_0",
    "unload0_1",
    "unload0_2",
    "unload0_3",
];

/// A platform constraint of the TST: leaf `a`'s platform equal to (or not) leaf `b`'s, or
/// (with `b` = `None`) to the platform named `P{named}`.
#[derive(Debug, Clone)]
struct PlatformRule {
    a: usize,
    b: Option<usize>,
    named: usize,
    equal: bool,
}

fn rules() -> impl Strategy<Value = Vec<PlatformRule>> {
    prop::collection::vec(
        (
            0usize..9,
            prop::option::weighted(0.8, 0usize..9),
            0usize..3,
            any::<bool>(),
        )
            .prop_map(|(a, b, named, equal)| PlatformRule { a, b, named, equal }),
        1..4,
    )
}

fn holds(rules: &[PlatformRule], assignment: &[usize]) -> bool {
    rules.iter().all(|r| {
        let other = r.b.map_or(r.named, |b| assignment[b]);
        (assignment[r.a] == other) == r.equal
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    /// Constraints on the leaves' platforms (`a.P != b.P`, `a.P = b.P`, `a.P != P1`, ...):
    /// the proven tightest equals brute force over the assignments that satisfy them, and a
    /// search finds none exactly when none exists, in every backtracking mode.
    #[test]
    fn platform_constraints_keep_the_search_complete(inst in instance(), rules in rules()) {
        use rade_constraints::expr::{Expr, Relation};
        use rade_constraints::Cmp;
        let n = inst.jobs().len();
        let p = inst.platforms.len();
        let mut want: Option<i64> = None;
        let mut a = vec![0usize; n];
        'all: loop {
            if holds(&rules, &a) {
                if let Ok((mk, _)) = recompute(&inst, &a) {
                    want = Some(want.map_or(mk, |w| w.min(mk)));
                }
            }
            let mut i = 0;
            loop {
                if i == n {
                    break 'all;
                }
                a[i] += 1;
                if a[i] < p {
                    break;
                }
                a[i] = 0;
                i += 1;
            }
        }
        let mut tst = inst.tst();
        for r in &rules {
            let rhs = match r.b {
                Some(b) => format!("{}.P", LEAVES[b]),
                None => format!("P{}", r.named),
            };
            tst.constraints.push(Relation {
                lhs: Expr::name(format!("{}.P", LEAVES[r.a])),
                cmp: if r.equal { Cmp::Eq } else { Cmp::Ne },
                rhs: Expr::name(rhs),
            });
        }
        for backtracking in Backtracking::ALL {
            let model = Model::new(&inst);
            let settings = Settings { backtracking, time_limit: Duration::from_secs(120), ..Default::default() };
            let t = tightest(&model, &tst, settings).expect("searchable");
            prop_assert!(t.proven, "{:?}", backtracking);
            let got = match t.best {
                Outcome::Allocated { makespan, nodes } => {
                    let assignment: Vec<usize> = LEAVES
                        .iter()
                        .map(|l| nodes.iter().find(|x| x.node == *l).expect("leaf").platform)
                        .collect();
                    prop_assert!(holds(&rules, &assignment), "{:?}: {:?}", backtracking, assignment);
                    Some(makespan)
                }
                _ => None,
            };
            prop_assert_eq!(got, want, "{:?} {:?}", backtracking, rules);
        }
    }
}
