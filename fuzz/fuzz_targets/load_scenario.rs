//! Fuzzes scenario files: no file may panic or overflow the stack (their TSTs and duration
//! expressions go through the bounded parsers, their numbers through the limits).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = rade_platforms::scenario::Scenario::load(text);
});
