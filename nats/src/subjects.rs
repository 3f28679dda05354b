//! Subjects, and which process an agent belongs to: plain functions, tested alone.
//!
//! A message to agent `local@ap` hosted by process `K`, sent by process `F`, goes on
//! `rade.<ap>.<K>.<local>.<F>`; heartbeats on `rade.<ap>.beat.<F>`; the notice that a
//! process was found lost (it is fenced) on `rade.<ap>.fence.<K>`. Each token is escaped
//! ([`token`]) so that no name can add a token or a wildcard. NATS subject permissions let
//! process `F` publish messages only on subjects ending in its own key, so the last token
//! is its authenticated identity; the receiver checks that the message's `:sender` is an
//! agent of `F` ([`owner`]).
//!
//! Which agents a process speaks for: a platform process `P` hosts the agents named `P`
//! or `P-...` (rade names a platform's agents `P-interface`, `P-resource`, ...); the main
//! process ([`crate::MAIN`]) hosts every other agent (the DF, the operator station, gateways).

/// `s` as one subject token: letters, digits, `_` and `-` as they are, every other byte as
/// `%XX`.
pub fn token(s: &str) -> String {
    let mut t = String::with_capacity(s.len());
    for b in s.bytes() {
        if b.is_ascii_alphanumeric() || b == b'_' || b == b'-' {
            t.push(b as char);
        } else {
            t.push_str(&format!("%{b:02X}"));
        }
    }
    t
}

/// The name a [`token`] stands for; `None` if it is not one.
pub fn untoken(t: &str) -> Option<String> {
    let bytes = t.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = t.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// The process that hosts agent `local` among the known process keys `known`: the longest
/// key `k` with `local == k` or `local` starting with `k-`, else the main process.
pub fn owner<'a>(local: &str, known: impl IntoIterator<Item = &'a str>) -> String {
    known
        .into_iter()
        .filter(|k| *k != crate::MAIN)
        .filter(|k| {
            local == *k
                || (local.len() > k.len()
                    && local.starts_with(*k)
                    && local.as_bytes()[k.len()] == b'-')
        })
        .max_by_key(|k| k.len())
        .unwrap_or(crate::MAIN)
        .to_string()
}

/// The inbox process `key` hears acknowledgements on (with a per-connection `uuid`):
/// `_INBOX.{key}.{uuid}`.
pub fn inbox(key: &str, uuid: &str) -> String {
    format!("_INBOX.{}.{}", token(key), token(uuid))
}

/// Every acknowledgement to process `key`: `_INBOX.{key}.*.*.*`.
pub fn acks_of(key: &str) -> String {
    format!("_INBOX.{}.*.*.*", token(key))
}

/// The subject on which the receiver `to` acknowledges message `id` to `inbox`: the last
/// token is the receiver's key, which the server's permissions let only `to` publish.
pub fn ack(inbox: &str, id: u64, to: &str) -> String {
    format!("{inbox}.{id}.{}", token(to))
}

/// Message id and acknowledging process of an [`ack`] subject.
pub fn parse_ack(subject: &str) -> Option<(u64, String)> {
    let mut t = subject.rsplit('.');
    let from = untoken(t.next()?)?;
    let id = t.next()?.parse().ok()?;
    Some((id, from))
}

/// The subjects of one agent platform `ap`.
#[derive(Debug, Clone)]
pub struct Subjects {
    root: String,
}

impl Subjects {
    /// For agent platform `ap`.
    pub fn new(ap: &str) -> Self {
        Subjects {
            root: format!("rade.{}", token(ap)),
        }
    }
    /// A message to `local`, hosted by `to`, sent by process `from`.
    pub fn message(&self, to: &str, local: &str, from: &str) -> String {
        format!(
            "{}.{}.{}.{}",
            self.root,
            token(to),
            token(local),
            token(from)
        )
    }
    /// Every message to process `to`.
    pub fn inbox_of(&self, to: &str) -> String {
        format!("{}.{}.*.*", self.root, token(to))
    }
    /// Heartbeats of process `from`.
    pub fn beat(&self, from: &str) -> String {
        format!("{}.beat.{}", self.root, token(from))
    }
    /// Every process's heartbeats.
    pub fn beats(&self) -> String {
        format!("{}.beat.*", self.root)
    }
    /// The notice that process `of` was found lost (only the main process sends it).
    pub fn fence(&self, of: &str) -> String {
        format!("{}.fence.{}", self.root, token(of))
    }
    /// What the server lets process `key` publish and subscribe to (its `permissions`
    /// block in nats-server's configuration, as JSON-like text).
    ///
    /// A process publishes messages and beats only under its own key, acknowledgements
    /// only on subjects ending in its own key ([`ack`]: the sender checks that the ack
    /// comes from the receiver it published to, so nobody acknowledges for another and
    /// makes a message look delivered), and fence notices only if it is the main process
    /// (which hears every beat), so that no platform can stop another. It subscribes to
    /// its own inbox, everybody's beats, its own fence notice and its own acks only.
    pub fn permissions(&self, key: &str) -> String {
        let k = token(key);
        let r = &self.root;
        let fence = if key == crate::MAIN {
            format!(", \"{r}.fence.*\"")
        } else {
            String::new()
        };
        format!(
            "{{ publish: {{ allow: [\"{r}.*.*.{k}\", \"{r}.beat.{k}\"{fence}, \"_INBOX.*.*.*.{k}\"] }}, \
             subscribe: {{ allow: [\"{r}.{k}.*.*\", \"{r}.beat.*\", \"{r}.fence.{k}\", \"{}\"] }} }}",
            acks_of(key)
        )
    }
    /// The receiver's local name and the sending process of a message subject; `None` if
    /// it is not one of this platform's.
    pub fn parse_message(&self, subject: &str) -> Option<(String, String)> {
        let rest = subject.strip_prefix(&self.root)?.strip_prefix('.')?;
        let parts: Vec<&str> = rest.split('.').collect();
        let [_, local, from] = parts[..] else {
            return None;
        };
        Some((untoken(local)?, untoken(from)?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_round_trip_and_never_add_a_token_or_wildcard() {
        for s in ["P0-interface", "a.b", "x*", "y>", "%41", "ünï", "", "a b"] {
            let t = token(s);
            assert!(!t.contains(['.', '*', '>', ' ']), "{t}");
            assert_eq!(untoken(&t).as_deref(), Some(s));
        }
        assert_eq!(untoken("%4"), None);
        assert_eq!(untoken("%ZZ"), None);
    }

    #[test]
    fn an_agent_belongs_to_the_longest_matching_platform_else_main() {
        let known = ["P1", "P10", "main"];
        assert_eq!(owner("P1-interface", known), "P1");
        assert_eq!(owner("P10-resource", known), "P10");
        assert_eq!(owner("P1", known), "P1");
        assert_eq!(owner("P100-x", known), "main");
        assert_eq!(owner("P1x-delegation", known), "main");
        assert_eq!(owner("df", known), "main");
        assert_eq!(owner("operator-delegation", known), "main");
    }

    #[test]
    fn message_subjects_parse_back() {
        let s = Subjects::new("rade");
        let m = s.message("P0", "P0-interface", "main");
        assert_eq!(m, "rade.rade.P0.P0-interface.main");
        assert_eq!(
            s.parse_message(&m),
            Some(("P0-interface".into(), "main".into()))
        );
        assert_eq!(s.parse_message("rade.other.P0.x.y"), None);
        assert_eq!(s.parse_message("rade.rade.P0.x"), None);
    }
}
