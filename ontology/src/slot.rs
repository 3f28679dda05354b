//! Reading a frame's slots strictly: a slot that is present must hold what it should (a
//! word `true` or `false`, a count, a time within `rade_constraints::limits::MAX_TIME`, a
//! word or string), or the reader says which slot is wrong and what it holds. Absent slots
//! are `None`, for the caller's default. A content from a peer is never read into a silently
//! different value.

use rade_acl::expr::Frame;
use rade_constraints::limits::MAX_TIME;

/// A word or string slot.
pub(crate) fn text<'a>(f: &Frame<'a>, slot: &str) -> Result<Option<&'a str>, String> {
    match f.slot(slot) {
        None => Ok(None),
        Some(e) => e
            .as_text()
            .map(Some)
            .ok_or_else(|| format!(":{slot} {e} is not a word or a string")),
    }
}

/// A `true` / `false` slot.
pub(crate) fn flag(f: &Frame<'_>, slot: &str) -> Result<Option<bool>, String> {
    match f.slot(slot) {
        None => Ok(None),
        Some(e) => match e.as_text() {
            Some("true") => Ok(Some(true)),
            Some("false") => Ok(Some(false)),
            _ => Err(format!(":{slot} {e} is not true or false")),
        },
    }
}

/// A whole number (any 64-bit one; its reader bounds it).
pub(crate) fn number(f: &Frame<'_>, slot: &str) -> Result<Option<i64>, String> {
    match f.slot(slot).and_then(rade_acl::Expr::as_text) {
        None => Ok(None),
        Some(t) => t
            .parse()
            .map(Some)
            .map_err(|_| format!(":{slot} {t:?} is not an integer")),
    }
}

/// A whole number from `min` to `max`.
pub(crate) fn integer(
    f: &Frame<'_>,
    slot: &str,
    min: i64,
    max: i64,
) -> Result<Option<i64>, String> {
    match f.slot(slot) {
        None => Ok(None),
        Some(e) => e
            .as_text()
            .and_then(|t| t.parse::<i64>().ok())
            .filter(|v| (min..=max).contains(v))
            .map(Some)
            .ok_or_else(|| format!(":{slot} {e} is not a whole number from {min} to {max}")),
    }
}

/// A time: a whole number of time steps from 0 to `MAX_TIME` (2^40).
pub(crate) fn time(f: &Frame<'_>, slot: &str) -> Result<Option<i64>, String> {
    integer(f, slot, 0, MAX_TIME)
}

/// A count (0 if absent).
pub(crate) fn count(f: &Frame<'_>, slot: &str) -> Result<u64, String> {
    match f.slot(slot) {
        None => Ok(0),
        Some(e) => e
            .as_text()
            .and_then(|t| t.parse::<u64>().ok())
            .ok_or_else(|| format!(":{slot} {e} is not a count")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rade_acl::Expr;

    fn frame_of(text: &str) -> Expr {
        Expr::parse(text).expect("parses")
    }

    #[test]
    fn present_slots_hold_what_they_should_or_say_so() {
        let e = frame_of("(x :a true :b yes :n 12 :m -1 :big 99999999999999999999 :l (1 2) :w w)");
        let f = e.frame().expect("a frame");
        assert_eq!(flag(&f, "a"), Ok(Some(true)));
        assert_eq!(flag(&f, "none"), Ok(None));
        assert!(flag(&f, "b").expect_err("yes").contains(":b yes"));
        assert_eq!(time(&f, "n"), Ok(Some(12)));
        assert!(time(&f, "m").is_err());
        assert!(time(&f, "big").is_err());
        assert_eq!(count(&f, "n"), Ok(12));
        assert_eq!(count(&f, "none"), Ok(0));
        assert!(count(&f, "m").is_err());
        assert_eq!(text(&f, "w"), Ok(Some("w")));
        assert!(text(&f, "l").is_err());
    }
}
