//! The FIPA ACL string representation (SC00070), both directions.
//!
//! The parser is hand-written over bytes so that every error carries the byte offset and
//! what was expected, and so that byte-length encoded strings (`#5"hello`) count bytes as
//! the spec says. Keywords (performatives, parameter names, `agent-identifier`, `set`,
//! `sequence`) are case-insensitive; white space may appear between any two tokens.
//! Duplicate parameters are rejected (SC00070: at most one of each).

use crate::aid::{AgentId, UserParam};
use crate::expr::{is_number, write_string, write_word_or_string, Expr};
use crate::message::AclMessage;
use crate::performative::Performative;
use crate::time::AclDateTime;

/// How deeply expressions and agent identifiers may nest (parentheses inside parentheses,
/// resolvers inside resolvers). The parser recurses once per level, so without a limit a
/// peer's `((((...` would overflow the stack and abort the whole process, which no panic
/// containment can catch. FIPA-SL content rarely nests more than a dozen levels; 128 leaves
/// room and keeps the deepest parse far inside the smallest thread stack rade runs on.
pub const MAX_DEPTH: usize = 128;

/// A located parse error: the byte offset in the input, what was expected there and what
/// was found instead.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{offset}: expected {expected}, found {found}")]
pub struct ParseError {
    /// Byte offset in the input.
    pub offset: usize,
    /// What the parser expected there.
    pub expected: String,
    /// What it found instead.
    pub found: String,
}

/// Parses exactly one message (white space around it is allowed).
pub fn parse_message(text: &str) -> Result<AclMessage, ParseError> {
    let mut p = Parser::new(text);
    p.skip_ws();
    let m = p.message()?;
    p.skip_ws();
    if !p.at_end() {
        return Err(p.error("end of input"));
    }
    Ok(m)
}

/// Parses one message at the start of `text` (after optional white space) and returns it
/// with the byte offset just past it, for languages that embed messages (TST conditions).
pub fn parse_message_prefix(text: &str) -> Result<(AclMessage, usize), ParseError> {
    let mut p = Parser::new(text);
    p.skip_ws();
    let m = p.message()?;
    Ok((m, p.pos))
}

/// Parses a sequence of messages separated by white space (a trace file).
pub fn parse_messages(text: &str) -> Result<Vec<AclMessage>, ParseError> {
    let mut p = Parser::new(text);
    let mut out = Vec::new();
    loop {
        p.skip_ws();
        if p.at_end() {
            return Ok(out);
        }
        out.push(p.message()?);
    }
}

/// Parses exactly one expression.
pub fn parse_expr(text: &str) -> Result<Expr, ParseError> {
    let mut p = Parser::new(text);
    p.skip_ws();
    let e = p.expr()?;
    p.skip_ws();
    if !p.at_end() {
        return Err(p.error("end of input"));
    }
    Ok(e)
}

/// Parses a sequence of expressions separated by white space (FIPA-SL content is often
/// `(a) (b)` at top level).
pub fn parse_exprs(text: &str) -> Result<Vec<Expr>, ParseError> {
    let mut p = Parser::new(text);
    let mut out = Vec::new();
    loop {
        p.skip_ws();
        if p.at_end() {
            return Ok(out);
        }
        out.push(p.expr()?);
    }
}

struct Parser<'a> {
    src: &'a [u8],
    text: &'a str,
    pos: usize,
    /// Open expressions and agent identifiers around the current position.
    depth: usize,
}

fn is_delim(b: u8) -> bool {
    b <= 0x20 || b == b'(' || b == b')' || b == b'"'
}

impl<'a> Parser<'a> {
    fn new(text: &'a str) -> Self {
        Parser {
            src: text.as_bytes(),
            text,
            pos: 0,
            depth: 0,
        }
    }

    /// Opens one more level of nesting, or fails at the current position once
    /// [`MAX_DEPTH`] levels are open. Every `enter` is paired with a `leave`.
    fn enter(&mut self) -> Result<(), ParseError> {
        if self.depth >= MAX_DEPTH {
            return Err(self.error_at(
                self.pos,
                &format!("at most {MAX_DEPTH} levels of nesting"),
                "one level more".into(),
            ));
        }
        self.depth += 1;
        Ok(())
    }

    fn leave(&mut self) {
        self.depth -= 1;
    }

    fn at_end(&self) -> bool {
        self.pos >= self.src.len()
    }

    fn peek(&self) -> Option<u8> {
        self.src.get(self.pos).copied()
    }

    fn skip_ws(&mut self) {
        while let Some(b) = self.peek() {
            if b == b' ' || b == b'\t' || b == b'\n' || b == b'\r' || b == 0x0c {
                self.pos += 1;
            } else {
                break;
            }
        }
    }

    fn found(&self) -> String {
        match self.peek() {
            None => "end of input".to_string(),
            Some(_) => {
                let end = (self.pos + 1..=self.src.len())
                    .take(24)
                    .filter(|&e| self.text.is_char_boundary(e))
                    .find(|&e| is_delim(self.src[e - 1]) || e - self.pos >= 20)
                    .unwrap_or(self.src.len());
                let start = if self.text.is_char_boundary(self.pos) {
                    self.pos
                } else {
                    return "a byte inside a UTF-8 character".to_string();
                };
                let snippet = self.text.get(start..end).unwrap_or("?");
                format!("`{}`", snippet.escape_debug())
            }
        }
    }

    fn error(&self, expected: &str) -> ParseError {
        ParseError {
            offset: self.pos,
            expected: expected.to_string(),
            found: self.found(),
        }
    }

    fn error_at(&self, offset: usize, expected: &str, found: String) -> ParseError {
        ParseError {
            offset,
            expected: expected.to_string(),
            found,
        }
    }

    fn expect_byte(&mut self, b: u8, what: &str) -> Result<(), ParseError> {
        if self.peek() == Some(b) {
            self.pos += 1;
            Ok(())
        } else {
            Err(self.error(what))
        }
    }

    /// A token up to the next delimiter (may be empty).
    fn token(&mut self) -> &'a str {
        let start = self.pos;
        while let Some(b) = self.peek() {
            if is_delim(b) {
                break;
            }
            self.pos += 1;
        }
        // Delimiters are ASCII, so both ends are char boundaries.
        self.text.get(start..self.pos).unwrap_or("")
    }

    fn keyword(&mut self, kw: &str, what: &str) -> Result<(), ParseError> {
        let start = self.pos;
        let t = self.token();
        if t.eq_ignore_ascii_case(kw) {
            Ok(())
        } else {
            self.pos = start;
            Err(self.error(what))
        }
    }

    fn message(&mut self) -> Result<AclMessage, ParseError> {
        self.expect_byte(b'(', "`(` opening a message")?;
        self.skip_ws();
        let start = self.pos;
        let name = self.token();
        let performative = Performative::from_name(name).ok_or_else(|| {
            self.error_at(
                start,
                "a performative (inform, request, cfp, ...)",
                if name.is_empty() {
                    self.found()
                } else {
                    format!("`{name}`")
                },
            )
        })?;
        let mut m = AclMessage::new(performative);
        let mut seen: Vec<String> = Vec::new();
        loop {
            self.skip_ws();
            match self.peek() {
                Some(b')') => {
                    self.pos += 1;
                    return Ok(m);
                }
                Some(b':') => {}
                _ => return Err(self.error("a `:parameter` or `)` closing the message")),
            }
            let pstart = self.pos;
            let pname = self.token();
            let key = pname.to_ascii_lowercase();
            if seen.contains(&key) {
                return Err(self.error_at(
                    pstart,
                    "each parameter at most once",
                    format!("a second `{pname}`"),
                ));
            }
            seen.push(key.clone());
            self.skip_ws();
            match key.as_str() {
                ":sender" => m.sender = Some(self.agent_id()?),
                ":receiver" => m.receivers = self.aid_collection("set")?,
                ":reply-to" => m.reply_to = self.aid_collection("set")?,
                ":content" => m.content = Some(self.content()?),
                ":language" => m.language = Some(self.expr_text()?),
                ":encoding" => m.encoding = Some(self.expr_text()?),
                ":ontology" => m.ontology = Some(self.expr_text()?),
                ":protocol" => m.protocol = Some(self.expr_text()?),
                ":conversation-id" => m.conversation_id = Some(self.expr_text()?),
                ":reply-with" => m.reply_with = Some(self.expr_text()?),
                ":in-reply-to" => m.in_reply_to = Some(self.expr_text()?),
                ":reply-by" => m.reply_by = Some(self.datetime()?),
                _ if key.starts_with(":x-") && key.len() > 3 => {
                    let value = self.expr()?;
                    m.user_params.push(UserParam {
                        name: pname[1..].to_string(),
                        value,
                    });
                }
                _ => {
                    return Err(self.error_at(
                        pstart,
                        "a message parameter (:sender, :receiver, :content, ..., or :X-name)",
                        format!("`{pname}`"),
                    ))
                }
            }
        }
    }

    fn datetime(&mut self) -> Result<AclDateTime, ParseError> {
        let start = self.pos;
        let t = self.token();
        AclDateTime::parse(t).ok_or_else(|| {
            self.error_at(
                start,
                "a DateTime (YYYYMMDDTHHMMSSmmm[Z] or +YYYYMMDDTHHMMSSmmm)",
                if t.is_empty() {
                    self.found()
                } else {
                    format!("`{t}`")
                },
            )
        })
    }

    /// `:content` is a String; JADE also accepts a bare word, and so do we.
    fn content(&mut self) -> Result<String, ParseError> {
        match self.peek() {
            Some(b'"') | Some(b'#') => self.string(),
            Some(b'(') => Err(self.error("a string (content must be quoted)")),
            _ => self.expr_text(),
        }
    }

    /// An expression kept as text (for conversation-id and friends).
    fn expr_text(&mut self) -> Result<String, ParseError> {
        let e = self.expr()?;
        Ok(match e {
            Expr::Word(s) | Expr::Str(s) | Expr::Num(s) => s,
            other => other.to_string(),
        })
    }

    fn agent_id(&mut self) -> Result<AgentId, ParseError> {
        self.enter()?;
        let aid = self.agent_id_inner();
        self.leave();
        aid
    }

    fn agent_id_inner(&mut self) -> Result<AgentId, ParseError> {
        self.expect_byte(b'(', "`(agent-identifier`")?;
        self.skip_ws();
        self.keyword("agent-identifier", "`agent-identifier`")?;
        let mut name = None;
        let mut aid = AgentId::new("");
        let mut seen: Vec<String> = Vec::new();
        loop {
            self.skip_ws();
            match self.peek() {
                Some(b')') => {
                    let close = self.pos;
                    self.pos += 1;
                    return match name {
                        Some(n) => {
                            aid.name = n;
                            Ok(aid)
                        }
                        None => {
                            Err(self.error_at(close, "`:name` in agent-identifier", "`)`".into()))
                        }
                    };
                }
                Some(b':') => {}
                _ => return Err(self.error("`:name`, `:addresses`, `:resolvers`, `:X-...` or `)`")),
            }
            let pstart = self.pos;
            let pname = self.token();
            let key = pname.to_ascii_lowercase();
            if seen.contains(&key) {
                return Err(self.error_at(
                    pstart,
                    "each agent-identifier parameter at most once",
                    format!("a second `{pname}`"),
                ));
            }
            seen.push(key.clone());
            self.skip_ws();
            match key.as_str() {
                ":name" => {
                    let s = self.pos;
                    let n = self.expr_text()?;
                    if n.is_empty() {
                        return Err(self.error_at(s, "a non-empty agent name", "`\"\"`".into()));
                    }
                    name = Some(n);
                }
                ":addresses" => {
                    self.expect_byte(b'(', "`(sequence` of URLs")?;
                    self.skip_ws();
                    self.keyword("sequence", "`sequence`")?;
                    loop {
                        self.skip_ws();
                        if self.peek() == Some(b')') {
                            self.pos += 1;
                            break;
                        }
                        match self.peek() {
                            Some(b'"') | Some(b'#') => aid.addresses.push(self.string()?),
                            Some(b) if !is_delim(b) => aid.addresses.push(self.token().to_string()),
                            _ => return Err(self.error("a URL or `)`")),
                        }
                    }
                }
                ":resolvers" => aid.resolvers = self.aid_collection("sequence")?,
                _ if key.starts_with(":x-") && key.len() > 3 => {
                    let value = self.expr()?;
                    aid.user_params.push(UserParam {
                        name: pname[1..].to_string(),
                        value,
                    });
                }
                _ => {
                    return Err(self.error_at(
                        pstart,
                        "`:name`, `:addresses`, `:resolvers` or `:X-...`",
                        format!("`{pname}`"),
                    ))
                }
            }
        }
    }

    fn aid_collection(&mut self, kind: &str) -> Result<Vec<AgentId>, ParseError> {
        let what = format!("`({kind}` of agent-identifiers");
        self.expect_byte(b'(', &what)?;
        self.skip_ws();
        self.keyword(kind, &format!("`{kind}`"))?;
        let mut out = Vec::new();
        loop {
            self.skip_ws();
            match self.peek() {
                Some(b')') => {
                    self.pos += 1;
                    return Ok(out);
                }
                Some(b'(') => out.push(self.agent_id()?),
                _ => return Err(self.error("`(agent-identifier` or `)`")),
            }
        }
    }

    fn string(&mut self) -> Result<String, ParseError> {
        let start = self.pos;
        match self.peek() {
            Some(b'"') => {
                self.pos += 1;
                let mut out: Vec<u8> = Vec::new();
                loop {
                    match self.peek() {
                        None => {
                            return Err(self.error_at(
                                self.pos,
                                &format!("`\"` closing the string opened at offset {start}"),
                                "end of input".into(),
                            ))
                        }
                        Some(b'"') => {
                            self.pos += 1;
                            break;
                        }
                        Some(b'\\') => {
                            self.pos += 1;
                            match self.peek() {
                                Some(b'"') => out.push(b'"'),
                                Some(b'\\') => out.push(b'\\'),
                                Some(b'n') => out.push(b'\n'),
                                Some(b't') => out.push(b'\t'),
                                Some(b'r') => out.push(b'\r'),
                                Some(b'\'') => out.push(b'\''),
                                Some(other) => {
                                    out.push(b'\\');
                                    out.push(other);
                                }
                                None => continue,
                            }
                            self.pos += 1;
                        }
                        Some(b) => {
                            out.push(b);
                            self.pos += 1;
                        }
                    }
                }
                // Escapes only ever drop ASCII bytes, so the result is valid UTF-8.
                String::from_utf8(out).map_err(|_| {
                    self.error_at(start, "a string of valid UTF-8", "invalid UTF-8".into())
                })
            }
            Some(b'#') => {
                self.pos += 1;
                let dstart = self.pos;
                while self.peek().is_some_and(|b| b.is_ascii_digit()) {
                    self.pos += 1;
                }
                let digits = self.text.get(dstart..self.pos).unwrap_or("");
                let n: usize = digits
                    .parse()
                    .map_err(|_| self.error("the byte count of a `#N\"` string"))?;
                self.expect_byte(b'"', "`\"` after the byte count")?;
                let body_start = self.pos;
                let end = body_start.checked_add(n).filter(|&e| e <= self.src.len());
                let Some(end) = end else {
                    return Err(self.error_at(
                        body_start,
                        &format!("{n} bytes of byte-length encoded string"),
                        format!("only {} bytes before the end", self.src.len() - body_start),
                    ));
                };
                self.pos = end;
                std::str::from_utf8(&self.src[body_start..end])
                    .map(str::to_string)
                    .map_err(|_| {
                        self.error_at(
                            body_start,
                            "byte-length encoded string of valid UTF-8",
                            "bytes that are not UTF-8".into(),
                        )
                    })
            }
            _ => Err(self.error("a string")),
        }
    }

    fn expr(&mut self) -> Result<Expr, ParseError> {
        match self.peek() {
            Some(b'(') => {
                self.enter()?;
                let list = self.list();
                self.leave();
                list
            }
            Some(b'"') | Some(b'#') => Ok(Expr::Str(self.string()?)),
            Some(b) if b.is_ascii_digit() || b == b'-' || b == b'+' || b == b'.' => {
                let start = self.pos;
                let t = self.token();
                if let Some(d) = AclDateTime::parse(t) {
                    Ok(Expr::DateTime(d))
                } else if is_number(t) {
                    Ok(Expr::Num(t.to_string()))
                } else if b == b'+' || b == b'.' {
                    // SC00070 does not forbid words that start with these.
                    Ok(Expr::Word(t.to_string()))
                } else {
                    Err(self.error_at(start, "a number or a DateTime", format!("`{t}`")))
                }
            }
            Some(b) if !is_delim(b) && b != b'@' => Ok(Expr::Word(self.token().to_string())),
            _ => Err(self.error("an expression (word, string, number or `(`)")),
        }
    }
}

impl Parser<'_> {
    /// The rest of a list whose `(` is the current byte.
    fn list(&mut self) -> Result<Expr, ParseError> {
        self.pos += 1;
        let mut items = Vec::new();
        loop {
            self.skip_ws();
            match self.peek() {
                Some(b')') => {
                    self.pos += 1;
                    return Ok(Expr::List(items));
                }
                None => return Err(self.error("an expression or `)`")),
                _ => items.push(self.expr()?),
            }
        }
    }
}

fn write_aid(out: &mut String, aid: &AgentId) {
    out.push_str("(agent-identifier :name ");
    write_word_or_string(out, &aid.name);
    if !aid.addresses.is_empty() {
        out.push_str(" :addresses (sequence");
        for a in &aid.addresses {
            out.push(' ');
            write_word_or_string(out, a);
        }
        out.push(')');
    }
    if !aid.resolvers.is_empty() {
        out.push_str(" :resolvers (sequence");
        for r in &aid.resolvers {
            out.push(' ');
            write_aid(out, r);
        }
        out.push(')');
    }
    for p in &aid.user_params {
        out.push_str(" :");
        out.push_str(&p.name);
        out.push(' ');
        p.value.write(out);
    }
    out.push(')');
}

fn write_aid_set(out: &mut String, kind: &str, aids: &[AgentId]) {
    out.push('(');
    out.push_str(kind);
    for a in aids {
        out.push(' ');
        write_aid(out, a);
    }
    out.push(')');
}

/// Writes a message in canonical string form. With `pretty`, each parameter starts a new
/// line indented by two spaces (as in the spec's examples); otherwise it is one line.
pub fn write_message(out: &mut String, m: &AclMessage, pretty: bool) {
    let sep = if pretty { "\n  :" } else { " :" };
    out.push('(');
    out.push_str(m.performative.as_str());
    if let Some(s) = &m.sender {
        out.push_str(sep);
        out.push_str("sender ");
        write_aid(out, s);
    }
    if !m.receivers.is_empty() {
        out.push_str(sep);
        out.push_str("receiver ");
        write_aid_set(out, "set", &m.receivers);
    }
    if !m.reply_to.is_empty() {
        out.push_str(sep);
        out.push_str("reply-to ");
        write_aid_set(out, "set", &m.reply_to);
    }
    if let Some(c) = &m.content {
        out.push_str(sep);
        out.push_str("content ");
        write_string(out, c);
    }
    let exprs = [
        ("language", &m.language),
        ("encoding", &m.encoding),
        ("ontology", &m.ontology),
        ("protocol", &m.protocol),
        ("conversation-id", &m.conversation_id),
        ("reply-with", &m.reply_with),
        ("in-reply-to", &m.in_reply_to),
    ];
    for (name, value) in exprs {
        if let Some(v) = value {
            out.push_str(sep);
            out.push_str(name);
            out.push(' ');
            write_word_or_string(out, v);
        }
    }
    if let Some(d) = &m.reply_by {
        out.push_str(sep);
        out.push_str("reply-by ");
        out.push_str(&d.to_string());
    }
    for p in &m.user_params {
        out.push_str(sep);
        out.push_str(&p.name);
        out.push(' ');
        p.value.write(out);
    }
    out.push(')');
}

impl AclMessage {
    /// The canonical one-line FIPA string form.
    pub fn to_fipa_string(&self) -> String {
        let mut s = String::with_capacity(128);
        write_message(&mut s, self, false);
        s
    }

    /// The canonical FIPA string form, one parameter per line.
    pub fn to_fipa_string_pretty(&self) -> String {
        let mut s = String::with_capacity(160);
        write_message(&mut s, self, true);
        s
    }

    /// Parses the FIPA string form of one message.
    pub fn parse(text: &str) -> Result<AclMessage, ParseError> {
        parse_message(text)
    }
}

impl std::str::FromStr for AclMessage {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_message(s)
    }
}

impl Expr {
    /// Parses one expression from text (the whole text must be one expression).
    pub fn parse(text: &str) -> Result<Expr, ParseError> {
        parse_expr(text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nesting_is_limited_with_a_located_error() {
        // The issue's repro: 50,000 parentheses in an `:X-` parameter used to abort.
        let head = "(inform :sender (agent-identifier :name a) :X-deep ";
        let deep = format!("{head}{}{})", "(".repeat(50_000), ")".repeat(50_000));
        let e = parse_message(&deep).expect_err("too deep");
        assert_eq!(e.offset, head.len() + MAX_DEPTH, "{e}");
        assert!(e.expected.contains("levels of nesting"), "{e}");
        // Exactly the limit parses.
        let ok = format!("{head}{}{})", "(".repeat(MAX_DEPTH), ")".repeat(MAX_DEPTH));
        assert!(parse_message(&ok).is_ok());
        assert!(parse_expr(&"(".repeat(1_000_000)).is_err());
        // Resolvers inside resolvers recurse through agent identifiers.
        let mut aid = "(agent-identifier :name x)".to_string();
        for _ in 0..MAX_DEPTH + 1 {
            aid = format!("(agent-identifier :name x :resolvers (sequence {aid}))");
        }
        let e = parse_message(&format!("(inform :sender {aid})")).expect_err("too deep");
        assert!(e.expected.contains("levels of nesting"), "{e}");
    }

    const SPEC_EXAMPLE: &str = r#"(request
  :sender (agent-identifier :name alice@platA :addresses (sequence http://hostA:7778/acc))
  :receiver (set (agent-identifier :name df@platB :addresses (sequence http://hostB:7778/acc)))
  :content "((action (agent-identifier :name df@platB) (search (df-agent-description :services (set (service-description :type \"book-selling\"))) (search-constraints :max-results -1))))"
  :language fipa-sl0
  :ontology FIPA-Agent-Management
  :protocol fipa-request
  :conversation-id C123_alice_1735732800000_0
  :reply-with R1735732800000_0
  :reply-by 20250101T120000000Z
  :X-trace-id abc-1)"#;

    #[test]
    fn spec_example_parses_field_by_field() {
        let m = parse_message(SPEC_EXAMPLE).expect("parses");
        assert_eq!(m.performative, Performative::Request);
        let s = m.sender.as_ref().expect("sender");
        assert_eq!(s.name, "alice@platA");
        assert_eq!(s.addresses, vec!["http://hostA:7778/acc"]);
        assert_eq!(m.receivers[0].name, "df@platB");
        assert!(m
            .content
            .as_deref()
            .expect("content")
            .contains("\"book-selling\""));
        assert_eq!(m.language.as_deref(), Some("fipa-sl0"));
        assert_eq!(m.protocol.as_deref(), Some("fipa-request"));
        assert_eq!(
            m.conversation_id.as_deref(),
            Some("C123_alice_1735732800000_0")
        );
        assert_eq!(
            m.reply_by.expect("reply-by").to_string(),
            "20250101T120000000Z"
        );
        assert_eq!(m.user_param("trace-id"), Some(&Expr::word("abc-1")));
        assert_eq!(parse_message(&m.to_fipa_string()).expect("reparses"), m);
        assert_eq!(
            parse_message(&m.to_fipa_string_pretty()).expect("reparses"),
            m
        );
    }

    #[test]
    fn keywords_are_case_insensitive_and_whitespace_is_free() {
        let m = parse_message(
            "( INFORM :Sender ( Agent-Identifier :NAME a ) :RECEIVER (SET (agent-identifier :name b))\n\t:content hello )",
        )
        .expect("parses");
        assert_eq!(m.performative, Performative::Inform);
        assert_eq!(m.sender_name(), "a");
        assert_eq!(m.content.as_deref(), Some("hello"));
    }

    #[test]
    fn byte_length_strings_count_bytes() {
        let m = parse_message("(inform :content #11\"hello world)").expect("parses");
        assert_eq!(m.content.as_deref(), Some("hello world"));
        let m = parse_message("(inform :content #7\"a\"b)c\"d)").expect("parses");
        assert_eq!(m.content.as_deref(), Some("a\"b)c\"d"));
        // Two bytes of UTF-8 for one character.
        let m = parse_message("(inform :content #2\"é)").expect("parses");
        assert_eq!(m.content.as_deref(), Some("é"));
        let e = parse_message("(inform :content #50\"short)").expect_err("too short");
        assert_eq!(e.offset, 21);
        assert!(e.expected.contains("50 bytes"), "{e}");
    }

    #[test]
    fn escapes_and_relative_dates() {
        let m = parse_message(r#"(inform :content "a \"q\" b\\c" :reply-by +00000000T000030000)"#)
            .expect("parses");
        assert_eq!(m.content.as_deref(), Some(r#"a "q" b\c"#));
        assert!(matches!(
            m.reply_by,
            Some(AclDateTime::Relative { seconds: 30, .. })
        ));
    }

    #[test]
    fn nested_expressions_in_user_params_and_conversation_ids() {
        let m = parse_message("(inform :conversation-id (a (b c) \"d\") :X-cost (bid 3.5 -1))")
            .expect("parses");
        assert_eq!(m.conversation_id.as_deref(), Some("(a (b c) \"d\")"));
        assert_eq!(
            m.user_param("cost"),
            Some(&Expr::list([
                Expr::word("bid"),
                Expr::Num("3.5".into()),
                Expr::Num("-1".into())
            ]))
        );
        assert_eq!(parse_message(&m.to_fipa_string()).expect("reparses"), m);
    }

    #[test]
    fn errors_carry_offset_and_expectation() {
        let cases: &[(&str, usize, &str)] = &[
            ("", 0, "`(` opening a message"),
            ("(informx)", 1, "a performative"),
            ("(inform :sender)", 15, "`(agent-identifier`"),
            ("(inform :bogus 1)", 8, "a message parameter"),
            (
                "(inform :content \"abc",
                21,
                "closing the string opened at offset 17",
            ),
            ("(inform :reply-by tomorrow)", 18, "a DateTime"),
            (
                "(inform :receiver (set (agent-identifier :addresses (sequence a))))",
                64,
                "`:name`",
            ),
            (
                "(inform :content a :content b)",
                19,
                "each parameter at most once",
            ),
            ("(inform :content x", 18, "a `:parameter` or `)`"),
            ("(inform) junk", 9, "end of input"),
        ];
        for (text, offset, expected) in cases {
            let e = parse_message(text).expect_err(text);
            assert_eq!(e.offset, *offset, "{text}: {e}");
            assert!(e.expected.contains(expected), "{text}: {e}");
        }
    }

    /// Found by the fuzzer: a bare `+` is a word (SL's `(+ 1 2)`) and must print bare.
    #[test]
    fn regression_plus_is_a_word_both_ways() {
        let m = parse_message("(inform :X-sum (+ 1 2) :X-dot .x)").expect("parses");
        assert_eq!(m.to_fipa_string(), "(inform :X-sum (+ 1 2) :X-dot .x)");
        assert_eq!(parse_message(&m.to_fipa_string()).expect("reparses"), m);
    }

    /// Found by the fuzzer: DEL (0x7f) may stand inside a word and must print bare.
    #[test]
    fn regression_del_inside_a_word() {
        let m = parse_message("(inform :ontology on\u{7f}tology :X-w (a\u{7f}b))").expect("parses");
        assert_eq!(m.ontology.as_deref(), Some("on\u{7f}tology"));
        assert_eq!(parse_message(&m.to_fipa_string()).expect("reparses"), m);
    }

    #[test]
    fn many_messages_in_one_text() {
        let ms = parse_messages("(inform)\n(agree :content x)  (cfp)").expect("parses");
        assert_eq!(ms.len(), 3);
        assert_eq!(ms[2].performative, Performative::Cfp);
    }

    #[test]
    fn numbers() {
        for ok in ["1", "-1", "+2.5", "3e10", "1.5E-3", "0x1F", ".5"] {
            assert!(is_number(ok), "{ok}");
        }
        for bad in ["-", "1e", "1.2.3", "0x", "1-2"] {
            assert!(!is_number(bad), "{bad}");
        }
    }
}
