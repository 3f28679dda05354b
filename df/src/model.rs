//! DF descriptions (SC00023K `df-agent-description`, `service-description`) and their
//! FIPA-SL form.

use rade_acl::content::{aid_expr, aid_from_expr, ContentError};
use rade_acl::{AclDateTime, AgentId, Expr};

/// One service an agent offers.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ServiceDescription {
    /// The service's name.
    pub name: Option<String>,
    /// Its type (`:type`), what searches by capability match: `scan`, `coordinate`, ...
    pub service_type: Option<String>,
    /// Interaction protocols it takes part in.
    pub protocols: Vec<String>,
    /// Ontologies it understands.
    pub ontologies: Vec<String>,
    /// Content languages it understands.
    pub languages: Vec<String>,
    /// Who owns the service.
    pub ownership: Option<String>,
    /// Further properties, name and value (rade's resource agents publish `platform`).
    pub properties: Vec<(String, String)>,
}

/// An agent's yellow-pages entry. As a search template every absent field matches
/// anything, and a set matches when the template's set is contained in the entry's.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct DfAgentDescription {
    /// The agent the entry describes.
    pub name: Option<AgentId>,
    /// The services it offers.
    pub services: Vec<ServiceDescription>,
    /// Interaction protocols it takes part in.
    pub protocols: Vec<String>,
    /// Ontologies it understands.
    pub ontologies: Vec<String>,
    /// Content languages it understands.
    pub languages: Vec<String>,
    /// When the registration expires (absolute, or relative to the registration).
    pub lease_time: Option<AclDateTime>,
}

impl ServiceDescription {
    /// A service with a name and a type.
    pub fn new(name: &str, service_type: &str) -> Self {
        ServiceDescription {
            name: Some(name.into()),
            service_type: Some(service_type.into()),
            ..Default::default()
        }
    }

    /// Does this entry match `template`?
    pub fn matches(&self, t: &ServiceDescription) -> bool {
        opt(&t.name, &self.name)
            && opt(&t.service_type, &self.service_type)
            && opt(&t.ownership, &self.ownership)
            && subset(&t.protocols, &self.protocols)
            && subset(&t.ontologies, &self.ontologies)
            && subset(&t.languages, &self.languages)
            && t.properties.iter().all(|p| self.properties.contains(p))
    }

    fn to_expr(&self) -> Expr {
        let mut v = vec![Expr::word("service-description")];
        text_slot(&mut v, "name", &self.name);
        text_slot(&mut v, "type", &self.service_type);
        set_slot(&mut v, "protocols", &self.protocols);
        set_slot(&mut v, "ontologies", &self.ontologies);
        set_slot(&mut v, "languages", &self.languages);
        text_slot(&mut v, "ownership", &self.ownership);
        if !self.properties.is_empty() {
            v.push(Expr::word(":properties"));
            let mut set = vec![Expr::word("set")];
            for (k, val) in &self.properties {
                set.push(Expr::list([
                    Expr::word("property"),
                    Expr::word(":name"),
                    Expr::string(k.clone()),
                    Expr::word(":value"),
                    Expr::string(val.clone()),
                ]));
            }
            v.push(Expr::List(set));
        }
        Expr::List(v)
    }

    fn from_expr(e: &Expr) -> Result<Self, ContentError> {
        let f = frame(e, "service-description")?;
        let mut s = ServiceDescription {
            name: text(f.slot("name")),
            service_type: text(f.slot("type")),
            protocols: set(f.slot("protocols")),
            ontologies: set(f.slot("ontologies")),
            languages: set(f.slot("languages")),
            ownership: text(f.slot("ownership")),
            properties: Vec::new(),
        };
        if let Some(items) = f.slot("properties").and_then(Expr::as_list) {
            for p in items.iter().skip(1) {
                let pf = frame(p, "property")?;
                let k = text(pf.slot("name")).ok_or(ContentError::Missing(":name in property"))?;
                let v = pf.slot("value").map(|v| {
                    v.as_text()
                        .map(str::to_string)
                        .unwrap_or_else(|| v.to_string())
                });
                s.properties.push((k, v.unwrap_or_default()));
            }
        }
        Ok(s)
    }
}

impl DfAgentDescription {
    /// An entry for `name` offering `services`.
    pub fn new(name: AgentId, services: Vec<ServiceDescription>) -> Self {
        DfAgentDescription {
            name: Some(name),
            services,
            ..Default::default()
        }
    }

    /// Does this entry match `template`? Each template service must match some service.
    pub fn matches(&self, t: &DfAgentDescription) -> bool {
        t.name
            .as_ref()
            .is_none_or(|n| self.name.as_ref().is_some_and(|m| m.name == n.name))
            && subset(&t.protocols, &self.protocols)
            && subset(&t.ontologies, &self.ontologies)
            && subset(&t.languages, &self.languages)
            && t.services
                .iter()
                .all(|ts| self.services.iter().any(|s| s.matches(ts)))
    }

    /// The FIPA-SL form.
    pub fn to_expr(&self) -> Expr {
        let mut v = vec![Expr::word("df-agent-description")];
        if let Some(n) = &self.name {
            v.push(Expr::word(":name"));
            v.push(aid_expr(n));
        }
        if !self.services.is_empty() {
            v.push(Expr::word(":services"));
            let mut set = vec![Expr::word("set")];
            set.extend(self.services.iter().map(ServiceDescription::to_expr));
            v.push(Expr::List(set));
        }
        set_slot(&mut v, "protocols", &self.protocols);
        set_slot(&mut v, "ontologies", &self.ontologies);
        set_slot(&mut v, "languages", &self.languages);
        if let Some(l) = &self.lease_time {
            v.push(Expr::word(":lease-time"));
            v.push(Expr::DateTime(*l));
        }
        Expr::List(v)
    }

    /// Reads the FIPA-SL form.
    pub fn from_expr(e: &Expr) -> Result<Self, ContentError> {
        let f = frame(e, "df-agent-description")?;
        let mut d = DfAgentDescription {
            name: f.slot("name").map(aid_from_expr).transpose()?,
            protocols: set(f.slot("protocols")),
            ontologies: set(f.slot("ontologies")),
            languages: set(f.slot("languages")),
            ..Default::default()
        };
        if let Some(items) = f.slot("services").and_then(Expr::as_list) {
            for s in items.iter().skip(1) {
                d.services.push(ServiceDescription::from_expr(s)?);
            }
        }
        d.lease_time = match f.slot("lease-time") {
            None => None,
            Some(Expr::DateTime(t)) => Some(*t),
            Some(other) => {
                return Err(ContentError::Unexpected {
                    expected: "a DateTime for :lease-time".into(),
                    found: other.to_string(),
                })
            }
        };
        Ok(d)
    }
}

fn frame<'a>(e: &'a Expr, head: &str) -> Result<rade_acl::expr::Frame<'a>, ContentError> {
    let f = e.frame().ok_or_else(|| ContentError::Unexpected {
        expected: format!("({head} ...)"),
        found: e.to_string(),
    })?;
    if !f.is(head) {
        return Err(ContentError::Unexpected {
            expected: format!("({head} ...)"),
            found: e.to_string(),
        });
    }
    Ok(f)
}

fn opt(t: &Option<String>, v: &Option<String>) -> bool {
    t.as_ref().is_none_or(|t| v.as_deref() == Some(t.as_str()))
}

fn subset(t: &[String], v: &[String]) -> bool {
    t.iter().all(|x| v.contains(x))
}

fn text(e: Option<&Expr>) -> Option<String> {
    e.and_then(Expr::as_text).map(str::to_string)
}

fn set(e: Option<&Expr>) -> Vec<String> {
    e.and_then(Expr::as_list)
        .map(|items| {
            items
                .iter()
                .skip(1)
                .filter_map(Expr::as_text)
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default()
}

fn text_slot(v: &mut Vec<Expr>, name: &str, value: &Option<String>) {
    if let Some(x) = value {
        v.push(Expr::word(format!(":{name}")));
        v.push(Expr::string(x.clone()));
    }
}

fn set_slot(v: &mut Vec<Expr>, name: &str, values: &[String]) {
    if !values.is_empty() {
        v.push(Expr::word(format!(":{name}")));
        let mut s = vec![Expr::word("set")];
        s.extend(values.iter().map(|x| Expr::string(x.clone())));
        v.push(Expr::List(s));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sl_form_round_trips_and_templates_match() {
        let mut s = ServiceDescription::new("scan-1", "scan");
        s.protocols = vec!["fipa-request".into()];
        s.properties = vec![("speed".into(), "12".into())];
        let mut d = DfAgentDescription::new(AgentId::new("uav1@p"), vec![s]);
        d.lease_time = AclDateTime::parse("+00000000T000010000");
        let e = d.to_expr();
        assert_eq!(DfAgentDescription::from_expr(&e).expect("reads"), d);
        let t = DfAgentDescription {
            services: vec![ServiceDescription {
                service_type: Some("scan".into()),
                ..Default::default()
            }],
            ..Default::default()
        };
        assert!(d.matches(&t));
        let t2 = DfAgentDescription {
            services: vec![ServiceDescription {
                service_type: Some("flyto".into()),
                ..Default::default()
            }],
            ..Default::default()
        };
        assert!(!d.matches(&t2));
        assert!(d.matches(&DfAgentDescription::default()));
    }
}
