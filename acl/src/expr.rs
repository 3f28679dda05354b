//! S-expressions: the FIPA `Expression` of SC00070 (words, strings, numbers, date-times and
//! nested lists). Used for user-defined parameters and for content such as FIPA-SL terms.

use std::fmt;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::time::AclDateTime;

/// One FIPA expression.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Expr {
    /// A bare word (`fipa-request`, `:name`, `df@platform`, `?x`).
    Word(String),
    /// A string (quoted or byte-length encoded in the text form).
    Str(String),
    /// A number, kept as written (`-1`, `3.5e2`, `0x1F`).
    Num(String),
    /// A date-time.
    DateTime(AclDateTime),
    /// A parenthesised list.
    List(Vec<Expr>),
}

impl Expr {
    /// A word expression.
    pub fn word(s: impl Into<String>) -> Expr {
        Expr::Word(s.into())
    }

    /// A string expression.
    pub fn string(s: impl Into<String>) -> Expr {
        Expr::Str(s.into())
    }

    /// A list expression.
    pub fn list(items: impl IntoIterator<Item = Expr>) -> Expr {
        Expr::List(items.into_iter().collect())
    }

    /// The text of a word, string or number (not of a list or date-time).
    pub fn as_text(&self) -> Option<&str> {
        match self {
            Expr::Word(s) | Expr::Str(s) | Expr::Num(s) => Some(s),
            _ => None,
        }
    }

    /// The items of a list.
    pub fn as_list(&self) -> Option<&[Expr]> {
        match self {
            Expr::List(items) => Some(items),
            _ => None,
        }
    }

    /// True if this is the word `w` (ASCII case-insensitive).
    pub fn is_word(&self, w: &str) -> bool {
        matches!(self, Expr::Word(s) if s.eq_ignore_ascii_case(w))
    }

    /// Reads a "frame" list `(head :key value :key value ...)` into its head and a key lookup.
    pub fn frame(&self) -> Option<Frame<'_>> {
        let items = self.as_list()?;
        let (head, rest) = items.split_first()?;
        let head = match head {
            Expr::Word(w) => w.as_str(),
            _ => return None,
        };
        let mut positional = Vec::new();
        let mut slots = Vec::new();
        let mut i = 0;
        while i < rest.len() {
            match &rest[i] {
                Expr::Word(k) if k.starts_with(':') && i + 1 < rest.len() => {
                    slots.push((&k[1..], &rest[i + 1]));
                    i += 2;
                }
                other => {
                    positional.push(other);
                    i += 1;
                }
            }
        }
        Some(Frame {
            head,
            positional,
            slots,
        })
    }
}

/// A list read as `(head positional... :slot value ...)`.
#[derive(Debug, Clone)]
pub struct Frame<'a> {
    /// The list's head word.
    pub head: &'a str,
    /// Its arguments before the first `:slot`.
    pub positional: Vec<&'a Expr>,
    /// Its `:slot value` pairs.
    pub slots: Vec<(&'a str, &'a Expr)>,
}

impl<'a> Frame<'a> {
    /// The value of slot `:name` (case-insensitive).
    pub fn slot(&self, name: &str) -> Option<&'a Expr> {
        self.slots
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| *v)
    }

    /// True if the head is `name` (case-insensitive).
    pub fn is(&self, name: &str) -> bool {
        self.head.eq_ignore_ascii_case(name)
    }
}

/// True if `s` can be written as a bare FIPA `Word`: non-empty, no white space,
/// parentheses or quotes, and not starting with `#`, a digit, `-`, `@` or `"`. A word may
/// start with `+` or `.` (SL's `(+ 1 2)`) only if it does not read as a number or a
/// date-time, which is how the parser reads such tokens back.
pub fn is_word(s: &str) -> bool {
    let mut bytes = s.bytes();
    // SC00070 excludes only 0x00-0x20 and parentheses; the quote ends a token in our reader.
    let rest_ok = |b: u8| b > 0x20 && !b"()\"".contains(&b);
    match bytes.next() {
        None => false,
        Some(b'+') | Some(b'.') => {
            bytes.all(rest_ok) && !is_number(s) && crate::time::AclDateTime::parse(s).is_none()
        }
        Some(b) if b <= 0x20 || b"()#-@\"".contains(&b) || b.is_ascii_digit() => false,
        Some(_) => bytes.all(rest_ok),
    }
}

/// Writes `s` as a quoted string literal, escaping `"` and `\`, or as a byte-length encoded
/// string when it holds control characters other than tab, CR and LF.
pub fn write_string(out: &mut String, s: &str) {
    if s.bytes()
        .any(|b| (b < 0x20 && b != b'\t' && b != b'\n' && b != b'\r') || b == 0x7f)
    {
        out.push('#');
        out.push_str(&s.len().to_string());
        out.push('"');
        out.push_str(s);
        return;
    }
    out.push('"');
    for c in s.chars() {
        if c == '"' || c == '\\' {
            out.push('\\');
        }
        out.push(c);
    }
    out.push('"');
}

/// Writes `s` bare if it is a word, else as a string.
pub fn write_word_or_string(out: &mut String, s: &str) {
    if is_word(s) {
        out.push_str(s);
    } else {
        write_string(out, s);
    }
}

impl Expr {
    /// Appends the FIPA text form.
    pub fn write(&self, out: &mut String) {
        match self {
            Expr::Word(w) => write_word_or_string(out, w),
            Expr::Str(s) => write_string(out, s),
            Expr::Num(n) => out.push_str(n),
            Expr::DateTime(d) => out.push_str(&d.to_string()),
            Expr::List(items) => {
                out.push('(');
                for (i, e) in items.iter().enumerate() {
                    if i > 0 {
                        out.push(' ');
                    }
                    e.write(out);
                }
                out.push(')');
            }
        }
    }
}

impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut s = String::new();
        self.write(&mut s);
        f.write_str(&s)
    }
}

impl Serialize for Expr {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Expr {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        Expr::parse(&text).map_err(serde::de::Error::custom)
    }
}

/// SC00070 numbers: optional sign, decimal digits with an optional fraction and exponent,
/// or `0x` hexadecimal.
pub(crate) fn is_number(t: &str) -> bool {
    let b = t.as_bytes();
    let b = match b.first() {
        Some(b'+') | Some(b'-') => &b[1..],
        _ => b,
    };
    if b.len() > 2 && (b[..2] == *b"0x" || b[..2] == *b"0X") {
        return b[2..].iter().all(u8::is_ascii_hexdigit);
    }
    let mut i = 0;
    let mut digits = 0;
    while i < b.len() && b[i].is_ascii_digit() {
        i += 1;
        digits += 1;
    }
    if i < b.len() && b[i] == b'.' {
        i += 1;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
            digits += 1;
        }
    }
    if digits == 0 {
        return false;
    }
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        i += 1;
        if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
            i += 1;
        }
        let s = i;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        if i == s {
            return false;
        }
    }
    i == b.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_follow_the_fipa_rule() {
        assert!(is_word("fipa-request"));
        assert!(is_word("ping0@host:1099/JADE"));
        assert!(is_word(":name"));
        assert!(!is_word("-1"));
        assert!(!is_word("1abc"));
        assert!(!is_word("@x"));
        assert!(!is_word("a b"));
        assert!(!is_word("a(b"));
        assert!(!is_word(""));
        assert!(is_word("+"), "SL function symbols");
        assert!(
            is_word("a\u{7f}b"),
            "DEL is allowed in words (found by the fuzzer)"
        );
        assert!(is_word(".x"));
        assert!(!is_word("+5"), "a number");
        assert!(!is_word("+00000000T000030000"), "a relative date-time");
    }

    #[test]
    fn strings_escape_quotes_and_backslashes() {
        let mut out = String::new();
        write_string(&mut out, r#"say "hi" \o/"#);
        assert_eq!(out, r#""say \"hi\" \\o/""#);
        let mut out = String::new();
        write_string(&mut out, "nul\0byte");
        assert_eq!(out, "#8\"nul\0byte");
    }
}
