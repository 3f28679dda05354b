//! The relay-chain planner of the thesis's section 6.4 (after its reference \[9\]): a goal
//! `goal relay-chain(From, To, Size)` becomes a chain of relay points from the operator's
//! station `From` to the survey area `To`, each within communication range and in line of
//! sight of the next around the buildings of the map, and the sub-TST that flies a
//! platform to each point and holds it there while the surveyor surveys `To` and sends its
//! `Size` of data home. The chain has the fewest relays, and of those the shortest (a
//! breadth-first search over a grid of candidate points, half a range apart, outside every
//! building, over the box around both ends and the buildings in the way, widened by a
//! range or by the box's diagonal if that is shorter); more relays
//! than the platforms allowed is an error that says how many it needs. Each relay (its
//! sequence, the flight and the hold) is one compound task, so the platforms that relay
//! need the capability `coordinate` as well as `flyto` and `relay`: the platform a relay
//! is allocated to is in charge of that subtree, and one already holding another point
//! refuses it (Figure 6.22).
//!
//! Geometry with `nalgebra` points; line of sight is the segment missing every building
//! (a rectangle), by Liang-Barsky clipping.
//!
//! A second planner, [`DeliveryPlanner`], turns `goal deliver(Carrier, Dest, B1.., S1..)`
//! ("deliver these boxes to these survivors") into Figure 6.8's carrier pattern: load every
//! box onto the carrier concurrently, fly the carrier to `Dest`, unload a box to every
//! survivor concurrently.

use std::collections::BTreeMap;

use nalgebra::{Point2, Vector2};
use rade_tst::goal::{Plan, PlanError, Planner};
use rade_tst::{Arg, Node, Task};
use serde::{Deserialize, Serialize};

/// A building: an axis-aligned rectangle that blocks line of sight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Building {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl Building {
    fn contains(&self, p: &Point2<f64>) -> bool {
        p.x > self.min[0] && p.x < self.max[0] && p.y > self.min[1] && p.y < self.max[1]
    }

    /// Does segment `a`-`b` pass through the building's interior (touching an edge or a
    /// corner does not block)?
    fn blocks(&self, a: &Point2<f64>, b: &Point2<f64>) -> bool {
        let d: Vector2<f64> = b - a;
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [
            (-d.x, a.x - self.min[0]),
            (d.x, self.max[0] - a.x),
            (-d.y, a.y - self.min[1]),
            (d.y, self.max[1] - a.y),
        ] {
            if p == 0.0 {
                if q <= 0.0 {
                    return false;
                }
                continue;
            }
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 >= t1 {
                return false;
            }
        }
        // A proper overlap, not a graze.
        t1 - t0 > 1e-9
    }
}

/// The map the relay chain is planned on.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Map {
    #[serde(default)]
    pub buildings: Vec<Building>,
}

impl Map {
    /// Can `a` see `b`?
    pub fn line_of_sight(&self, a: Point2<f64>, b: Point2<f64>) -> bool {
        !self.buildings.iter().any(|w| w.blocks(&a, &b))
    }

    fn free(&self, p: &Point2<f64>) -> bool {
        !self.buildings.iter().any(|w| w.contains(p))
    }
}

/// The relay-chain planner: the map, the named places, the communication range and how
/// many platforms the mission may use (relays and the surveyor).
#[derive(Debug, Clone)]
pub struct RelayPlanner {
    pub map: Map,
    pub places: BTreeMap<String, [f64; 2]>,
    pub range: f64,
    pub max_platforms: usize,
}

/// At most this many candidate points along each axis.
const GRID: usize = 80;

/// At least this many candidate points along the box's wider axis (when a range is long
/// next to the map).
const MIN_GRID: usize = 9;

impl RelayPlanner {
    /// The relay points between `from` and `to`, fewest first; `None` if no chain exists
    /// on the grid.
    pub fn chain(&self, from: Point2<f64>, to: Point2<f64>) -> Option<Vec<Point2<f64>>> {
        let linked = |a: &Point2<f64>, b: &Point2<f64>| {
            (b - a).norm() <= self.range && self.map.line_of_sight(*a, *b)
        };
        if linked(&from, &to) {
            return Some(Vec::new());
        }
        // Candidates: a grid over the box around both ends and the buildings in the way,
        // widened by a margin, half a range apart (coarser if the box needs more than GRID
        // points along an axis, finer if fewer than MIN_GRID), outside every building. The
        // buildings in the way: those within the margin of the box, which then grows to
        // hold them, until no more are; one far from both ends does not coarsen the grid.
        // The margin is a range, or the box's diagonal if that is shorter: a range longer
        // than the map does not spread the candidates (and the relays) over it.
        let mut lo = from.coords.inf(&to.coords);
        let mut hi = from.coords.sup(&to.coords);
        let mut taken = vec![false; self.map.buildings.len()];
        let margin = loop {
            let margin = self.range.min((hi - lo).norm().max(1.0));
            let mut grew = false;
            for (k, b) in self.map.buildings.iter().enumerate() {
                let near = b.max[0] >= lo.x - margin
                    && b.min[0] <= hi.x + margin
                    && b.max[1] >= lo.y - margin
                    && b.min[1] <= hi.y + margin;
                if near && !taken[k] {
                    taken[k] = true;
                    grew = true;
                    lo = lo.inf(&Vector2::new(b.min[0], b.min[1]));
                    hi = hi.sup(&Vector2::new(b.max[0], b.max[1]));
                }
            }
            if !grew {
                break margin;
            }
        };
        lo -= Vector2::repeat(margin);
        hi += Vector2::repeat(margin);
        let span = hi - lo;
        let widest = span.x.max(span.y);
        let step = (self.range / 2.0)
            .max(widest / GRID as f64)
            .min(widest / MIN_GRID as f64);
        if !(step.is_finite() && step > 0.0) {
            return None;
        }
        let (nx, ny) = (
            (span.x / step).ceil() as usize + 1,
            (span.y / step).ceil() as usize + 1,
        );
        let mut points = vec![from];
        for i in 0..nx {
            for j in 0..ny {
                let p = Point2::new(lo.x + i as f64 * step, lo.y + j as f64 * step);
                if self.map.free(&p) {
                    points.push(p);
                }
            }
        }
        points.push(to);
        let goal = points.len() - 1;
        // Breadth first, a layer at a time: the fewest hops, and of the chains with that
        // many the shortest in all (each point's predecessor the one of the layer before
        // that reaches it by the shortest path), so that a long range does not send the
        // relays to a far corner of the grid that happens to come first.
        let mut before = vec![usize::MAX; points.len()];
        let mut length = vec![f64::INFINITY; points.len()];
        before[0] = 0;
        length[0] = 0.0;
        let mut layer = vec![0usize];
        let mut in_next = vec![false; points.len()];
        while !layer.is_empty() && before[goal] == usize::MAX {
            let mut next: Vec<usize> = Vec::new();
            for &k in &layer {
                for n in 1..points.len() {
                    let fresh = before[n] == usize::MAX || in_next[n];
                    if !fresh || !linked(&points[k], &points[n]) {
                        continue;
                    }
                    let via = length[k] + (points[n] - points[k]).norm();
                    if via < length[n] {
                        if before[n] == usize::MAX {
                            next.push(n);
                            in_next[n] = true;
                        }
                        before[n] = k;
                        length[n] = via;
                    }
                }
            }
            for &n in &next {
                in_next[n] = false;
            }
            layer = next;
        }
        if before[goal] == usize::MAX {
            return None;
        }
        let mut chain = Vec::new();
        let mut k = before[goal];
        while k != 0 {
            chain.push(points[k]);
            k = before[k];
        }
        chain.reverse();
        Some(chain)
    }

    fn place(&self, node: &Node, a: &Arg) -> Result<(String, Point2<f64>), PlanError> {
        let err = |reason: String| PlanError {
            node: node.name.clone(),
            goal: "relay-chain".into(),
            reason,
        };
        let Arg::Name(n) = a else {
            return Err(err(format!("{a:?} is not a place name")));
        };
        let at = self
            .places
            .get(n)
            .ok_or_else(|| err(format!("no place {n} on the map")))?;
        Ok((n.clone(), Point2::new(at[0], at[1])))
    }
}

impl Planner for RelayPlanner {
    fn goal(&self) -> &str {
        "relay-chain"
    }

    fn expand(&self, node: &Node) -> Result<Plan, PlanError> {
        let err = |reason: String| PlanError {
            node: node.name.clone(),
            goal: "relay-chain".into(),
            reason,
        };
        let Task::Goal { args, .. } = &node.task else {
            return Err(err("not a goal node".into()));
        };
        let [from, to, size] = args.as_slice() else {
            return Err(err(
                "relay-chain takes (From, To, Size): the station, the area, the data".into(),
            ));
        };
        let (_, a) = self.place(node, from)?;
        let (area, b) = self.place(node, to)?;
        let size = match size {
            Arg::Num(v) if *v >= 0 => *v,
            other => return Err(err(format!("the data size {other:?} is not a number"))),
        };
        let chain = self.chain(a, b).ok_or_else(|| {
            err(format!(
                "no chain of points within {} of each other in line of sight links {:?} to {:?}",
                self.range, from, to
            ))
        })?;
        if chain.len() + 1 > self.max_platforms {
            return Err(err(format!(
                "the chain needs {} relays and a surveyor, {} platforms; at most {} may be used",
                chain.len(),
                chain.len() + 1,
                self.max_platforms
            )));
        }
        let g = &node.name;
        let mut places = Vec::new();
        let mut children = Vec::new();
        let mut with = Vec::new();
        let mut cover = Vec::new();
        for (k, p) in chain.iter().enumerate() {
            let k = k + 1;
            let point = format!("{g}_point{k}");
            places.push((point.clone(), [p.x.round(), p.y.round()]));
            // One platform flies to the point and holds it while the data is sent (the hold
            // covers the send): the relay's sequence, flight and hold are one compound
            // task, so the platform the relay is allocated to is in charge of its subtree
            // (section 6.4: "each sub-tree is grouped together in a compound task").
            children.push(format!(
                "{g}_relay{k}(RS{k}, RE{k}) = sequence {{ \
                   {g}_fly{k}(FS{k}, FE{k}) = flyto(FS{k}, FE{k}, V{k}, {point}); \
                   {g}_hold{k}(HS{k}, HE{k}) = relay(HS{k}, HE{k}, {point}, 0) }}"
            ));
            with.push(format!("RS{k}, RE{k}, FS{k}, FE{k}, HS{k}, HE{k}"));
            cover.push(format!(
                "GS <= RS{k} and RE{k} <= GE and RS{k} <= FS{k} and FE{k} <= HS{k} \
                 and HE{k} <= RE{k} and HS{k} <= YS and YE <= HE{k}"
            ));
        }
        children.push(format!(
            "{g}_survey(SS, SE) = sequence {{ \
               {g}_scan(XS, XE) = survey(XS, XE, {area}); \
               {g}_send(YS, YE) = send-data(YS, YE, {size}) }}"
        ));
        with.push("SS, SE, XS, XE, YS, YE".into());
        cover.push("GS <= SS and SE <= GE and SS <= XS and XE <= YS and YE <= SE".into());
        let text = format!(
            "{g}(GS, GE) = with {} concurrent {{ {} }} where {}",
            with.join(", "),
            children.join("; "),
            cover.join(" and ")
        );
        let mut tst = rade_tst::parse(&text).map_err(|e| err(format!("the plan: {e}")))?;
        for k in 1..=chain.len() {
            // A compound task is named after its first node, the relay's sequence.
            let group = format!("{g}_relay{k}");
            for n in [group.clone(), format!("{g}_fly{k}"), format!("{g}_hold{k}")] {
                if let Some(n) = tst.find_mut(&n) {
                    n.compound = Some(group.clone());
                }
            }
        }
        Ok(Plan { tst, places })
    }
}

/// The delivery planner: `goal deliver(Carrier, Dest, B1, ..., Bn, S1, ..., Sn)` becomes
/// `sequence { concurrent { load-box(Bi, Carrier) }; fly-carrier(Carrier, Dest);
/// concurrent { unload-box(Dest, Si) } }` (thesis Figure 6.8, N1-N12); the actions'
/// durations are the scenario's resource models for `load-box`, `fly-carrier` and
/// `unload-box`.
#[derive(Debug, Clone, Copy, Default)]
pub struct DeliveryPlanner;

impl Planner for DeliveryPlanner {
    fn goal(&self) -> &str {
        "deliver"
    }

    fn expand(&self, node: &Node) -> Result<Plan, PlanError> {
        let err = |reason: String| PlanError {
            node: node.name.clone(),
            goal: "deliver".into(),
            reason,
        };
        let Task::Goal { args, .. } = &node.task else {
            return Err(err("not a goal node".into()));
        };
        let names: Vec<&str> = args
            .iter()
            .map(|a| match a {
                Arg::Name(n) => Ok(n.as_str()),
                other => Err(err(format!("{other:?} is not a place name"))),
            })
            .collect::<Result<_, _>>()?;
        let (carrier, dest, rest) = match names.as_slice() {
            [c, d, rest @ ..] if !rest.is_empty() && rest.len() % 2 == 0 => (*c, *d, rest),
            _ => {
                return Err(err(
                    "deliver takes (Carrier, Dest, B1, ..., Bn, S1, ..., Sn): as many boxes as survivors"
                        .into(),
                ))
            }
        };
        let (boxes, survivors) = rest.split_at(rest.len() / 2);
        let g = &node.name;
        let loads: Vec<String> = boxes
            .iter()
            .enumerate()
            .map(|(i, b)| {
                format!("{g}_load{i}(LS{i}, LE{i}) = load-box(LS{i}, LE{i}, {b}, {carrier})")
            })
            .collect();
        let unloads: Vec<String> = survivors
            .iter()
            .enumerate()
            .map(|(i, v)| {
                format!("{g}_unload{i}(US{i}, UE{i}) = unload-box(US{i}, UE{i}, {dest}, {v})")
            })
            .collect();
        let text = format!(
            "{g}(GS, GE) = sequence {{ \
               {g}_loads = concurrent {{ {} }}; \
               {g}_fly(FS, FE) = fly-carrier(FS, FE, {carrier}, {dest}); \
               {g}_unloads = concurrent {{ {} }} }}",
            loads.join("; "),
            unloads.join("; ")
        );
        let tst = rade_tst::parse(&text).map_err(|e| err(format!("the plan: {e}")))?;
        Ok(Plan {
            tst,
            places: Vec::new(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planner(buildings: Vec<Building>, range: f64, max: usize) -> RelayPlanner {
        RelayPlanner {
            map: Map { buildings },
            places: [
                ("Station".into(), [0.0, 0.0]),
                ("Area".into(), [3000.0, 0.0]),
            ]
            .into(),
            range,
            max_platforms: max,
        }
    }

    #[test]
    fn a_delivery_goal_is_figure_6_8s_carrier_pattern() {
        let goal = rade_tst::parse(
            "g(TS, TE) = goal deliver(Carrier, Dest, B0, B1, B2, B3, S0, S1, S2, S3)",
        )
        .expect("parses");
        let plan = DeliveryPlanner.expand(&goal).expect("a plan");
        let kinds: Vec<&str> = plan.tst.walk().into_iter().map(|n| n.kind()).collect();
        assert_eq!(
            kinds,
            [
                "sequence",
                "concurrent",
                "load-box",
                "load-box",
                "load-box",
                "load-box",
                "fly-carrier",
                "concurrent",
                "unload-box",
                "unload-box",
                "unload-box",
                "unload-box"
            ]
        );
        assert_eq!(plan.tst.walk().len(), 12, "N1-N12");
        let odd = rade_tst::parse("g(TS, TE) = goal deliver(Carrier, Dest, B0)").expect("parses");
        assert!(DeliveryPlanner
            .expand(&odd)
            .is_err_and(|e| e.to_string().contains("as many boxes as survivors")));
    }

    #[test]
    fn line_of_sight_is_blocked_by_a_building_and_not_by_its_edge() {
        let m = Map {
            buildings: vec![Building {
                min: [10.0, -5.0],
                max: [20.0, 5.0],
            }],
        };
        assert!(!m.line_of_sight(Point2::new(0.0, 0.0), Point2::new(30.0, 0.0)));
        assert!(m.line_of_sight(Point2::new(0.0, 10.0), Point2::new(30.0, 10.0)));
        assert!(
            m.line_of_sight(Point2::new(0.0, 5.0), Point2::new(30.0, 5.0)),
            "along an edge"
        );
        assert!(!m.line_of_sight(Point2::new(15.0, -20.0), Point2::new(15.0, 20.0)));
    }

    /// Issue 24: a building far from both ends does not coarsen the grid into a false "no
    /// chain", and a range longer than the map does not send the relay to a far corner
    /// (`comm-relay --range 1e6` completed at 70,795 against 520 at range 5000).
    #[test]
    fn a_far_building_and_a_long_range_do_not_spoil_the_chain() {
        let tower = Building {
            min: [1200.0, -800.0],
            max: [1800.0, 800.0],
        };
        let (from, to) = (Point2::origin(), Point2::new(3000.0, 0.0));
        let near = planner(vec![tower], 1100.0, 5)
            .chain(from, to)
            .expect("a chain");
        let far = Building {
            min: [1e7, 1e7],
            max: [1e7 + 1.0, 1e7 + 1.0],
        };
        let with_far = planner(vec![tower, far], 1100.0, 5)
            .chain(from, to)
            .expect("still a chain with a 1x1 building 10,000 km away");
        assert_eq!(with_far, near);
        let length = |chain: &[Point2<f64>]| {
            let mut hops = vec![from];
            hops.extend(chain.iter().copied());
            hops.push(to);
            hops.windows(2).map(|w| (w[1] - w[0]).norm()).sum::<f64>()
        };
        let mid = planner(vec![tower], 5000.0, 5)
            .chain(from, to)
            .expect("a chain");
        let long = planner(vec![tower], 1e6, 5)
            .chain(from, to)
            .expect("a chain");
        assert_eq!((mid.len(), long.len()), (1, 1), "{mid:?} {long:?}");
        assert!(
            length(&long) <= length(&mid) + 1e-6,
            "range 1e6: {long:?} ({}) is longer than range 5000's {mid:?} ({})",
            length(&long),
            length(&mid)
        );
    }

    #[test]
    fn a_chain_has_the_fewest_relays_in_range_and_sight_around_buildings() {
        let p = planner(Vec::new(), 1100.0, 5);
        let open = p
            .chain(Point2::origin(), Point2::new(3000.0, 0.0))
            .expect("a chain");
        assert_eq!(open.len(), 2, "3000 in hops of 1100: {open:?}");
        let tower = Building {
            min: [1200.0, -800.0],
            max: [1800.0, 800.0],
        };
        let p = planner(vec![tower], 1100.0, 5);
        let around = p
            .chain(Point2::origin(), Point2::new(3000.0, 0.0))
            .expect("a chain");
        assert!(around.len() >= 3, "{around:?}");
        let mut hops = vec![Point2::origin()];
        hops.extend(around.iter().copied());
        hops.push(Point2::new(3000.0, 0.0));
        for w in hops.windows(2) {
            assert!((w[1] - w[0]).norm() <= 1100.0, "{w:?}");
            assert!(p.map.line_of_sight(w[0], w[1]), "{w:?}");
        }
    }

    #[test]
    fn the_plan_is_a_tst_of_relays_holding_while_the_surveyor_sends() {
        let p = planner(Vec::new(), 1100.0, 5);
        let goal =
            rade_tst::parse("g(TS, TE) = goal relay-chain(Station, Area, 20)").expect("parses");
        let plan = p.expand(&goal).expect("a plan");
        assert_eq!(plan.places.len(), 2);
        let names: Vec<&str> = plan
            .tst
            .walk()
            .into_iter()
            .map(|n| n.name.as_str())
            .collect();
        assert_eq!(
            names,
            [
                "g", "g_relay1", "g_fly1", "g_hold1", "g_relay2", "g_fly2", "g_hold2", "g_survey",
                "g_scan", "g_send"
            ]
        );
        let text = rade_tst::print(&plan.tst);
        assert!(
            text.contains("HS1 <= YS and YE <= HE1") && text.contains("YE <= HE2"),
            "{text}"
        );
        // Each relay's sequence, flight and hold are one compound task: the platform that
        // takes the relay is in charge of its subtree and does both itself.
        for n in ["g_relay1", "g_fly1", "g_hold1"] {
            let group = plan.tst.find(n).and_then(|n| n.compound.clone());
            assert_eq!(group.as_deref(), Some("g_relay1"), "{n}");
        }
        // Too few platforms: the error says how many the chain needs.
        let p = planner(Vec::new(), 1100.0, 2);
        let e = p.expand(&goal).expect_err("three needed");
        assert!(
            e.to_string()
                .contains("needs 2 relays and a surveyor, 3 platforms"),
            "{e}"
        );
        let p = planner(Vec::new(), 10.0, 50);
        let far =
            rade_tst::parse("g(TS, TE) = goal relay-chain(Station, Nowhere, 20)").expect("parses");
        assert!(p
            .expand(&far)
            .is_err_and(|e| e.to_string().contains("no place Nowhere")));
    }
}
