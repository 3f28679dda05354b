//! Test oracles shared by the allocation tests.

use rade_platforms::carrier::{recompute, Instance};

/// The least makespan over every assignment of platforms to jobs (`None` if no assignment
/// is capable), by enumeration and the independent recomputation.
pub fn brute_force(inst: &Instance) -> Option<i64> {
    let n = inst.jobs().len();
    let p = inst.platforms.len();
    let mut best: Option<i64> = None;
    let mut a = vec![0usize; n];
    loop {
        if let Ok((mk, _)) = recompute(inst, &a) {
            best = Some(best.map_or(mk, |b| b.min(mk)));
        }
        let mut i = 0;
        loop {
            if i == n {
                return best;
            }
            a[i] += 1;
            if a[i] < p {
                break;
            }
            a[i] = 0;
            i += 1;
        }
    }
}
