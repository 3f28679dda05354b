//! AllocateTST distributed by "in charge" (thesis section 4.5; the activations are rade's
//! subtree activations, not section 5.4.9's failure-point protocol): a composite node
//! allocated to another platform is delegated with its subtree, which that platform's own
//! search allocates, and a failure that depends on decisions inside it activates that
//! search for its next allocation. These tests drive the searches in one thread
//! (`Search::run` with `Search::in_charge`) and hold them to the search that allocates
//! everything itself: the same allocations, the same verdicts with bounds.

use std::collections::BTreeSet;
use std::time::Duration;

use proptest::prelude::*;
use rade_allocate::{Backtracking, Outcome, Search, Settings, Step};
use rade_platforms::carrier::{canonical, Instance, Model};

mod common;

use common::all_coordinate;

fn settings(backtracking: Backtracking, bound: Option<i64>) -> Settings {
    Settings {
        backtracking,
        bound,
        time_limit: Duration::from_secs(120),
        ..Default::default()
    }
}

fn central(inst: &Instance, s: Settings) -> (Outcome, u64) {
    let model = Model::new(inst);
    let tst = inst.tst();
    let mut search = Search::new(&model, &tst, s).expect("searchable");
    let o = search.run();
    (o, search.counters.auctions)
}

/// The distributed run from `delegator` (`None`: an operator) and its work counters.
fn distributed(
    inst: &Instance,
    s: Settings,
    delegator: Option<usize>,
) -> (Outcome, rade_allocate::Counters) {
    let model = Model::new(inst);
    let tst = inst.tst();
    // A bound below what the structure alone needs is refused before any search: that is
    // the verdict "no allocation" (found by proptest, C1-P3 at its tightest less one).
    let mut search = match Search::new(&model, &tst, s) {
        Ok(search) => search,
        Err(rade_allocate::SearchError::Structure(_)) => {
            return (Outcome::Infeasible, rade_allocate::Counters::default())
        }
        Err(e) => panic!("searchable: {e}"),
    };
    search.in_charge(delegator);
    let o = search.run();
    (o, search.total_counters())
}

fn makespan(o: &Outcome) -> Option<i64> {
    match o {
        Outcome::Allocated { makespan, .. } => Some(*makespan),
        _ => None,
    }
}

#[test]
fn an_operator_delegates_the_root_and_gets_the_same_allocation() {
    for (x, y) in [(1, 2), (2, 3), (3, 3)] {
        let inst = canonical(x, y);
        for backtracking in Backtracking::ALL {
            let s = settings(backtracking, None);
            let (want, _) = central(&inst, s);
            let (got, counters) = distributed(&inst, s, None);
            assert_eq!(got, want, "C{x}-P{y} {backtracking:?}");
            // Only P0 coordinates: the operator delegates the root to it, once.
            assert_eq!(counters.subtree_delegations, 1, "C{x}-P{y}");
        }
    }
}

/// With every platform able to coordinate, patterns are delegated to different platforms,
/// and a tight bound makes later patterns fail on decisions inside earlier ones: the
/// searches must activate each other and still reach the verdicts of the search alone.
#[test]
fn subtrees_on_several_platforms_reach_the_same_verdicts_with_bounds() {
    let inst = all_coordinate(canonical(2, 2));
    let tight = rade_allocate::tightest(
        &Model::new(&inst),
        &inst.tst(),
        settings(Backtracking::Backjumping, None),
    )
    .expect("searchable");
    assert!(tight.proven);
    let tight = makespan(&tight.best).expect("allocates");
    let (mut activations, mut delegations) = (0, 0);
    for backtracking in Backtracking::ALL {
        for bound in [None, Some(tight + 10), Some(tight), Some(tight - 1)] {
            let s = settings(backtracking, bound);
            let (want, _) = central(&inst, s);
            let (got, counters) = distributed(&inst, s, None);
            assert_eq!(
                makespan(&got),
                makespan(&want),
                "{backtracking:?}, bound {bound:?}"
            );
            if backtracking == Backtracking::Chronological {
                assert_eq!(got, want, "chronological, bound {bound:?}");
            }
            delegations += counters.subtree_delegations;
            activations += counters.activations;
        }
        assert_eq!(
            central(&inst, settings(backtracking, Some(tight - 1))).0,
            Outcome::Infeasible
        );
    }
    // More subtrees than the root's were delegated: backtracking moved composite nodes to
    // other coordinators.
    assert!(
        delegations > 12,
        "{delegations} subtrees delegated in 12 runs"
    );
    assert!(activations > 0, "no search was ever activated");
}

/// A platform delegating to itself keeps its subtrees: with only P0 coordinating and P0 the
/// delegator, nothing is delegated and the search is the search alone.
#[test]
fn a_delegator_in_charge_of_everything_delegates_nothing() {
    let inst = canonical(2, 3);
    let s = settings(Backtracking::Backjumping, Some(190));
    let (want, _) = central(&inst, s);
    let (got, counters) = distributed(&inst, s, Some(0));
    assert_eq!(got, want);
    assert_eq!(counters.subtree_delegations, 0);
}

/// Driving the steps by hand: the operator's search asks for the root's subtree, a
/// `Search::within` of P0 answers it, and an activation resumes that search for the next
/// allocation, which differs.
#[test]
fn the_steps_of_a_delegation_and_an_activation() {
    let inst = canonical(1, 2);
    let model = Model::new(&inst);
    let tst = inst.tst();
    let s = settings(Backtracking::Chronological, None);
    let mut top = Search::new(&model, &tst, s).expect("searchable");
    top.in_charge(None);
    let Step::NeedAuction {
        node: 0,
        candidates,
    } = top.step()
    else {
        panic!("the root's auction first")
    };
    assert_eq!(candidates, vec![0]);
    top.supply_bids(vec![0]);
    let Step::NeedSubtree {
        node: 0,
        platform: 0,
        activation: None,
    } = top.step()
    else {
        panic!("then the root's delegation to P0")
    };
    let mut p0 = Search::within(&model, &tst, s, &top.given(0), 0).expect("searchable");
    p0.in_charge(Some(0));
    let Outcome::Allocated { nodes: first, .. } = p0.run() else {
        panic!("P0 allocates")
    };
    assert_eq!(first.len(), top.end_of(0));
    let entries = p0.given(top.end_of(0) - 1).split_off(1);
    top.supply_subtree(Ok(entries));
    let Step::Done(Outcome::Allocated { nodes, .. }) = top.step() else {
        panic!("the allocation is complete")
    };
    assert_eq!(nodes, first);
    // The operator wants another: the activation names every decision.
    top.next();
    let Step::NeedSubtree {
        node: 0,
        platform: 0,
        activation: Some(why),
    } = top.step()
    else {
        panic!("an activation of P0's search")
    };
    assert_eq!(why, (0..top.end_of(0)).collect::<BTreeSet<_>>());
    p0.resume(why);
    let Outcome::Allocated { nodes: second, .. } = p0.run() else {
        panic!("P0 has another allocation")
    };
    assert_ne!(second, first);
    top.supply_subtree(Ok(p0.given(top.end_of(0) - 1).split_off(1)));
    let Step::Done(Outcome::Allocated { nodes, .. }) = top.step() else {
        panic!("the next allocation is complete")
    };
    assert_eq!(nodes, second);
}

/// A given allocation that does not fit is an error, not a search.
#[test]
fn a_subtree_search_checks_what_it_is_given() {
    let inst = canonical(1, 2);
    let model = Model::new(&inst);
    let tst = inst.tst();
    let s = settings(Backtracking::Backjumping, None);
    assert!(Search::within(&model, &tst, s, &[(0, None)], 5).is_err());
    assert!(Search::within(&model, &tst, s, &[(7, None)], 0).is_err());
}

fn point() -> impl Strategy<Value = [f64; 2]> {
    (0i32..200, 0i32..200).prop_map(|(x, y)| [x as f64, y as f64])
}

/// One pattern, three platforms with random starts and speeds, random coordinators.
fn instance() -> impl Strategy<Value = Instance> {
    (
        prop::collection::vec((point(), 3u8..15, 2u8..8, 3u8..10, any::<bool>()), 3),
        prop::collection::vec(point(), 10),
    )
        .prop_map(|(specs, places)| {
            let mut inst = canonical(1, 3);
            for (i, (p, (start, ve, vb, vc, coord))) in
                inst.platforms.iter_mut().zip(specs).enumerate()
            {
                p.start = start;
                p.speed_empty = ve as f64;
                p.speed_box = vb as f64;
                p.speed_carrier = vc as f64;
                p.capabilities.retain(|c| c != "coordinate");
                if coord || i == 0 {
                    p.capabilities.push("coordinate".into());
                }
            }
            for (k, pat) in inst.patterns.iter_mut().enumerate() {
                let at = &places[10 * k..10 * k + 10];
                pat.carrier = at[0];
                pat.destination = at[1];
                pat.boxes = at[2..6].to_vec();
                pat.survivors = at[6..10].to_vec();
            }
            inst
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, .. ProptestConfig::default() })]

    /// At the tightest bound and one below, in every backtracking mode, the distributed
    /// search says what the search alone says.
    #[test]
    fn distributed_verdicts_equal_the_search_alone(inst in instance(), mode in 0usize..3) {
        inst.validate().expect("a valid instance");
        let backtracking = Backtracking::ALL[mode];
        let best = rade_allocate::tightest(&Model::new(&inst), &inst.tst(), settings(backtracking, None)).expect("searchable");
        prop_assert!(best.proven);
        let tight = makespan(&best.best).expect("allocates");
        for bound in [tight, tight - 1] {
            let (got, _) = distributed(&inst, settings(backtracking, Some(bound)), None);
            prop_assert_eq!(makespan(&got).is_some(), bound == tight, "bound {}", bound);
            if let Some(m) = makespan(&got) {
                prop_assert!(m <= bound);
            }
        }
    }
}
