//! Fuzzes carrier-benchmark instance files: no file may panic; an accepted instance gives
//! every job a duration within `rade_constraints::limits::MAX_TIME` on every platform from
//! wherever a platform can be, so no schedule rade computes for it can wrap.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rade_constraints::limits::MAX_TIME;
use rade_platforms::carrier::Instance;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(inst) = Instance::from_json(text) else {
        return;
    };
    let jobs = inst.jobs();
    let places: Vec<[f64; 2]> = inst
        .platforms
        .iter()
        .map(|p| p.start)
        .chain(jobs.iter().map(|j| j.to))
        .collect();
    let mut total = 0i64;
    for job in &jobs {
        let mut worst = 0;
        for p in 0..inst.platforms.len() {
            for &at in &places {
                let d = inst.duration(p, at, job);
                assert!((0..=MAX_TIME).contains(&d), "{d}");
                worst = worst.max(d);
            }
        }
        total += worst;
        assert!(total <= MAX_TIME, "{total}");
    }
});
