//! Fuzzes the FIPA string parser: no input may panic, every error offset lies inside the
//! input, and whatever parses prints to a form that parses back to the same messages.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rade_acl::codec::parse_messages;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match parse_messages(text) {
        Ok(ms) => {
            let printed: String = ms.iter().map(|m| m.to_fipa_string() + "\n").collect();
            let again = parse_messages(&printed).expect("canonical output parses");
            assert_eq!(again, ms);
        }
        Err(e) => assert!(e.offset <= text.len()),
    }
});
