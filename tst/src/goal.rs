//! Goal nodes and the planners that expand them (thesis sections 3.1 and 6.4: "goal nodes
//! must be expanded by some form of planning"). A [`Planner`] takes goal nodes of one name
//! (`goal relay-chain(Station, SurveyArea, 20)`) and returns the sub-TST that achieves the
//! goal, plus any places it introduces (a relay chain's relay points); [`expand_goals`]
//! puts each expansion in its goal node's place, under the goal's name and interface, so
//! that the constraints naming the goal's start and end still hold.

use crate::{Node, Task};

/// A place a plan introduces: its name and position.
pub type NewPlace = (String, [f64; 2]);

/// What a planner made of one goal node.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The sub-TST that achieves the goal (its root takes the goal node's name and
    /// parameters; its other names should be the goal's name with a suffix, to stay unique).
    pub tst: Node,
    /// Places the sub-TST's actions name that the map did not have.
    pub places: Vec<NewPlace>,
}

/// Why a goal could not be expanded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("goal node {node} ({goal}): {reason}")]
pub struct PlanError {
    pub node: String,
    pub goal: String,
    pub reason: String,
}

/// Expands goal nodes of one name into sub-TSTs.
pub trait Planner {
    /// The goal's name (`relay-chain`).
    fn goal(&self) -> &str;
    /// The plan for goal node `node` (its task is `Task::Goal` with this planner's name).
    fn expand(&self, node: &Node) -> Result<Plan, PlanError>;
}

/// Does `tst` have a goal node?
pub fn has_goals(tst: &Node) -> bool {
    tst.walk()
        .iter()
        .any(|n| matches!(n.task, Task::Goal { .. }))
}

/// Expands every goal node of `tst` with the planner of its name; returns the places the
/// plans introduced. A goal no planner takes is an error naming it.
pub fn expand_goals(tst: &mut Node, planners: &[&dyn Planner]) -> Result<Vec<NewPlace>, PlanError> {
    let mut places = Vec::new();
    expand_in(tst, planners, &mut places)?;
    Ok(places)
}

fn expand_in(
    n: &mut Node,
    planners: &[&dyn Planner],
    places: &mut Vec<NewPlace>,
) -> Result<(), PlanError> {
    if let Task::Goal { name, .. } = &n.task {
        let planner = planners
            .iter()
            .find(|p| p.goal() == name)
            .ok_or_else(|| PlanError {
                node: n.name.clone(),
                goal: name.clone(),
                reason: format!(
                    "no planner expands it (planners: {})",
                    planners
                        .iter()
                        .map(|p| p.goal())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })?;
        let plan = planner.expand(n)?;
        let mut tst = plan.tst;
        // The plan's root speaks of its own start and end: they become the goal's.
        let map: std::collections::HashMap<String, String> = tst
            .params
            .iter()
            .cloned()
            .zip(n.params.iter().cloned())
            .chain([(tst.start(), n.start()), (tst.end(), n.end())])
            .filter(|(a, b)| a != b)
            .collect();
        rename_vars(&mut tst, &map);
        tst.name = n.name.clone();
        tst.params = n.params.clone();
        tst.constraints.extend(n.constraints.iter().cloned());
        tst.platform = tst.platform.or_else(|| n.platform.clone());
        tst.compound = tst.compound.or_else(|| n.compound.clone());
        *n = tst;
        places.extend(plan.places);
        return Ok(());
    }
    for c in n.children_mut() {
        expand_in(c, planners, places)?;
    }
    Ok(())
}

/// Renames variables by `map` in `n` and below: parameters, `with` lists, `where`
/// constraints and action or goal arguments.
fn rename_vars(n: &mut Node, map: &std::collections::HashMap<String, String>) {
    let swap = |v: &mut String| {
        if let Some(y) = map.get(v) {
            *v = y.clone();
        }
    };
    n.params.iter_mut().for_each(swap);
    n.with.iter_mut().for_each(swap);
    let renamed = |x: &str| map.get(x).cloned();
    for r in &mut n.constraints {
        r.lhs.rename(&renamed);
        r.rhs.rename(&renamed);
    }
    if let Task::Action { args, .. } | Task::Goal { args, .. } = &mut n.task {
        for a in args {
            if let crate::Arg::Name(x) = a {
                swap(x);
            }
        }
    }
    for c in n.children_mut() {
        rename_vars(c, map);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{parse, print};

    /// A planner that turns `goal visit(A, B)` into a sequence of two flights.
    struct Visit;

    impl Planner for Visit {
        fn goal(&self) -> &str {
            "visit"
        }
        fn expand(&self, node: &Node) -> Result<Plan, PlanError> {
            let Task::Goal { args, .. } = &node.task else {
                unreachable!("a goal node")
            };
            if args.len() != 2 {
                return Err(PlanError {
                    node: node.name.clone(),
                    goal: "visit".into(),
                    reason: "two places".into(),
                });
            }
            let g = &node.name;
            let text = format!(
                "{g}(A, B) = with S1, E1, S2, E2 sequence {g}_1(S1, E1) = flyto(S1, E1, V1, Here); \
                 {g}_2(S2, E2) = flyto(S2, E2, V2, There) where A <= S1 and E2 <= B"
            );
            Ok(Plan {
                tst: parse(&text).expect("the plan parses"),
                places: vec![("Here".into(), [1.0, 2.0]), ("There".into(), [3.0, 4.0])],
            })
        }
    }

    #[test]
    fn a_goal_is_replaced_by_its_plan_under_its_own_name() {
        let mut t = parse(
            "m(TS0, TE0) = with TS1, TE1 sequence g(TS1, TE1) = goal visit(Here, There) \
             where TS0 <= TS1 and TE1 <= TE0",
        )
        .expect("parses");
        assert!(has_goals(&t));
        let places = expand_goals(&mut t, &[&Visit]).expect("expands");
        assert_eq!(places.len(), 2);
        assert!(!has_goals(&t));
        let g = t.find("g").expect("g");
        assert_eq!(g.params, ["TS1", "TE1"], "the goal's interface");
        assert_eq!(g.children().len(), 2);
        // The plan's A and B are the goal's TS1 and TE1 now: its constraints and the
        // parent's both hold, and the tree prints and parses back.
        assert!(print(g).contains("TS1 <= S1 and E2 <= TE1"), "{}", print(g));
        parse(&print(&t)).expect("a TST again");

        let mut t = parse("g(S, E) = goal survey(X)").expect("parses");
        let e = expand_goals(&mut t, &[&Visit]).expect_err("no planner");
        assert!(
            e.to_string()
                .contains("no planner expands it (planners: visit)"),
            "{e}"
        );
    }
}
