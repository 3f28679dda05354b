//! The yellow pages as a plain data structure: registrations with owners and leases, and
//! subscriptions. The DF agent is a thin adapter over it.

use std::collections::BTreeMap;

use rade_acl::Timestamp;

use crate::model::DfAgentDescription;

/// Why a DF operation failed; the agent maps each to FIPA's refuse/failure reasons.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DfError {
    /// The agent has an entry already.
    #[error("already-registered: {0}")]
    AlreadyRegistered(String),
    /// The agent has no entry.
    #[error("not-registered: {0}")]
    NotRegistered(String),
    /// Only the agent that registered an entry may change or remove it.
    #[error("unauthorised: {requester} does not own the entry of {entry}")]
    Unauthorised {
        /// Who asked.
        requester: String,
        /// Whose entry it is.
        entry: String,
    },
    /// A registration needs the agent's name.
    #[error("missing-argument: the description has no :name")]
    MissingName,
}

/// A change that subscribers hear about.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Change {
    /// A new or modified entry.
    Registered(DfAgentDescription),
    /// An entry removed (deregistered or its lease expired).
    Removed(DfAgentDescription),
}

#[derive(Debug, Clone)]
struct Registration {
    owner: String,
    description: DfAgentDescription,
    expires: Option<Timestamp>,
    /// When it was registered (a modification keeps it): searches answer in this order.
    seq: u64,
}

/// A standing search.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Subscription {
    /// The subscribe conversation its notifications belong to.
    pub conversation_id: String,
    /// Who is told.
    pub subscriber: String,
    /// What entries it is about (a search template).
    pub template: DfAgentDescription,
}

/// Registrations by agent name, and subscriptions.
#[derive(Debug, Default)]
pub struct Directory {
    entries: BTreeMap<String, Registration>,
    subscriptions: Vec<Subscription>,
    /// The next registration's number.
    next_seq: u64,
}

impl Directory {
    /// Registers `d` for `owner` (the requesting agent).
    pub fn register(
        &mut self,
        owner: &str,
        d: DfAgentDescription,
        now: Timestamp,
    ) -> Result<Vec<(Subscription, Change)>, DfError> {
        let name = d.name.as_ref().ok_or(DfError::MissingName)?.name.clone();
        if self.entries.contains_key(&name) {
            return Err(DfError::AlreadyRegistered(name));
        }
        let expires = d.lease_time.map(|l| l.resolve(now));
        self.next_seq += 1;
        self.entries.insert(
            name,
            Registration {
                owner: owner.to_string(),
                description: d.clone(),
                expires,
                seq: self.next_seq,
            },
        );
        Ok(self.notify(Change::Registered(d)))
    }

    /// Replaces the entry of `d.name`; only its owner may.
    pub fn modify(
        &mut self,
        requester: &str,
        d: DfAgentDescription,
        now: Timestamp,
    ) -> Result<Vec<(Subscription, Change)>, DfError> {
        let name = d.name.as_ref().ok_or(DfError::MissingName)?.name.clone();
        let r = self
            .entries
            .get_mut(&name)
            .ok_or_else(|| DfError::NotRegistered(name.clone()))?;
        if r.owner != requester {
            return Err(DfError::Unauthorised {
                requester: requester.into(),
                entry: name,
            });
        }
        r.expires = d.lease_time.map(|l| l.resolve(now));
        r.description = d.clone();
        Ok(self.notify(Change::Registered(d)))
    }

    /// Removes the entry of `name`; only its owner may.
    pub fn deregister(
        &mut self,
        requester: &str,
        name: &str,
    ) -> Result<Vec<(Subscription, Change)>, DfError> {
        let r = self
            .entries
            .get(name)
            .ok_or_else(|| DfError::NotRegistered(name.into()))?;
        if r.owner != requester {
            return Err(DfError::Unauthorised {
                requester: requester.into(),
                entry: name.into(),
            });
        }
        let r = self
            .entries
            .remove(name)
            .ok_or_else(|| DfError::NotRegistered(name.into()))?;
        Ok(self.notify(Change::Removed(r.description)))
    }

    /// Removes every entry whose owner `gone` says is gone (its node was found lost), and
    /// says who must hear about it: as JADE's DF drops the entries of an agent that died.
    pub fn drop_owners(&mut self, gone: impl Fn(&str) -> bool) -> Vec<(Subscription, Change)> {
        let names: Vec<String> = self
            .entries
            .iter()
            .filter(|(_, r)| gone(&r.owner))
            .map(|(k, _)| k.clone())
            .collect();
        let mut out = Vec::new();
        for k in names {
            if let Some(r) = self.entries.remove(&k) {
                out.extend(self.notify(Change::Removed(r.description)));
            }
        }
        out
    }

    /// The live entries matching `template`, at most `max` (all if `None`), in the order
    /// they were registered (a modification keeps an entry's place): the order agents
    /// came, which in one process is the order they were started.
    pub fn search(
        &self,
        template: &DfAgentDescription,
        max: Option<usize>,
        now: Timestamp,
    ) -> Vec<DfAgentDescription> {
        let mut found: Vec<&Registration> = self
            .entries
            .values()
            .filter(|r| r.expires.is_none_or(|e| e > now))
            .filter(|r| r.description.matches(template))
            .collect();
        found.sort_by_key(|r| r.seq);
        found
            .into_iter()
            .take(max.unwrap_or(usize::MAX))
            .map(|r| r.description.clone())
            .collect()
    }

    /// Drops entries whose lease ran out, and says who must hear about it.
    pub fn expire(&mut self, now: Timestamp) -> Vec<(Subscription, Change)> {
        let gone: Vec<String> = self
            .entries
            .iter()
            .filter(|(_, r)| r.expires.is_some_and(|e| e <= now))
            .map(|(k, _)| k.clone())
            .collect();
        let mut out = Vec::new();
        for k in gone {
            if let Some(r) = self.entries.remove(&k) {
                out.extend(self.notify(Change::Removed(r.description)));
            }
        }
        out
    }

    /// The earliest lease expiry.
    pub fn next_expiry(&self) -> Option<Timestamp> {
        self.entries.values().filter_map(|r| r.expires).min()
    }

    /// Adds a subscription; returns the entries that match now.
    pub fn subscribe(&mut self, s: Subscription, now: Timestamp) -> Vec<DfAgentDescription> {
        let current = self.search(&s.template, None, now);
        self.subscriptions.push(s);
        current
    }

    /// Removes a subscription.
    pub fn unsubscribe(&mut self, conversation_id: &str, subscriber: &str) -> bool {
        let before = self.subscriptions.len();
        self.subscriptions
            .retain(|s| !(s.conversation_id == conversation_id && s.subscriber == subscriber));
        before != self.subscriptions.len()
    }

    /// How many entries are registered (including expired ones not yet swept).
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True if there are no entries.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    fn notify(&self, c: Change) -> Vec<(Subscription, Change)> {
        let d = match &c {
            Change::Registered(d) | Change::Removed(d) => d,
        };
        self.subscriptions
            .iter()
            .filter(|s| d.matches(&s.template))
            .map(|s| (s.clone(), c.clone()))
            .collect()
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn searches_answer_in_registration_order() {
        let mut d = Directory::default();
        let now = Timestamp::now();
        for name in ["zeta", "alpha", "mid"] {
            let desc = DfAgentDescription::new(AgentId::new(name), Vec::new());
            d.register(name, desc, now).expect("registered");
        }
        let names = |d: &Directory| -> Vec<String> {
            d.search(&DfAgentDescription::default(), None, now)
                .into_iter()
                .filter_map(|x| x.name.map(|a| a.name))
                .collect()
        };
        assert_eq!(names(&d), ["zeta", "alpha", "mid"]);
        // A modification keeps an entry's place; registering again puts it last.
        let desc = DfAgentDescription::new(AgentId::new("zeta"), Vec::new());
        d.modify("zeta", desc.clone(), now).expect("modified");
        assert_eq!(names(&d), ["zeta", "alpha", "mid"]);
        d.deregister("zeta", "zeta").expect("gone");
        d.register("zeta", desc, now).expect("again");
        assert_eq!(names(&d), ["alpha", "mid", "zeta"]);
    }

    use super::*;
    use crate::model::ServiceDescription;
    use rade_acl::{AclDateTime, AgentId};

    fn entry(name: &str, ty: &str) -> DfAgentDescription {
        DfAgentDescription::new(AgentId::new(name), vec![ServiceDescription::new(ty, ty)])
    }

    #[test]
    fn ownership_leases_and_subscriptions() {
        let mut d = Directory::default();
        let now = Timestamp(1000);
        let sub = Subscription {
            conversation_id: "s".into(),
            subscriber: "watcher".into(),
            template: entry("x", "scan").with_no_name(),
        };
        assert!(d.subscribe(sub, now).is_empty());
        let n = d
            .register("uav1", entry("uav1", "scan"), now)
            .expect("register");
        assert_eq!(n.len(), 1, "the scan subscriber hears of it");
        assert!(d.register("uav1", entry("uav1", "scan"), now).is_err());
        assert_eq!(
            d.deregister("mallory", "uav1").err(),
            Some(DfError::Unauthorised {
                requester: "mallory".into(),
                entry: "uav1".into()
            })
        );
        assert!(d.modify("mallory", entry("uav1", "flyto"), now).is_err());
        let mut leased = entry("uav2", "flyto");
        leased.lease_time = AclDateTime::parse("+00000000T000001000");
        assert!(
            d.register("uav2", leased, now)
                .expect("register")
                .is_empty(),
            "not a scan entry"
        );
        assert_eq!(d.search(&DfAgentDescription::default(), None, now).len(), 2);
        assert_eq!(
            d.search(&DfAgentDescription::default(), Some(1), now).len(),
            1
        );
        assert_eq!(
            d.search(&DfAgentDescription::default(), None, Timestamp(2000))
                .len(),
            1,
            "the lease ran out"
        );
        assert_eq!(d.next_expiry(), Some(Timestamp(2000)));
        assert!(
            d.expire(Timestamp(2000)).is_empty(),
            "no one subscribed to flyto"
        );
        assert_eq!(d.len(), 1);
        let n = d.deregister("uav1", "uav1").expect("owner deregisters");
        assert!(matches!(n[0].1, Change::Removed(_)));
        assert!(d.unsubscribe("s", "watcher"));
    }

    impl DfAgentDescription {
        fn with_no_name(mut self) -> Self {
            self.name = None;
            self
        }
    }
}
