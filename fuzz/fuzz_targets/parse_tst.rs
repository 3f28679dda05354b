//! Fuzzes the TST parser and what follows it: no text may panic or overflow the stack;
//! whatever parses prints to a text that parses back to the same tree, and its constraint
//! network derives and instantiates (exact arithmetic: an overflow is an error).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = rade_tst::parse_expr(text);
    let Ok(t) = rade_tst::parse(text) else {
        return;
    };
    let printed = rade_tst::print(&t);
    assert_eq!(rade_tst::parse(&printed).as_ref(), Ok(&t), "{printed}");
    let net = rade_tst::derive(&t);
    let _ = net.to_stn(&|_| None);
});
