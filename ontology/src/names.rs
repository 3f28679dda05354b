//! How the agents of a platform are named: `{platform}-{role}`. Messages are attributed to
//! platforms by these names (counting, the operator's view), so every agent and tool names
//! agents through them.

/// The roles of a platform's agents.
pub const ROLES: [&str; 4] = ["interface", "resource", "delegation", "execution"];

/// The agent of `platform`'s DisCSP node in check number `k`.
pub fn discsp(platform: &str, k: u64) -> String {
    format!("{platform}-discsp{k}")
}

/// `platform`'s DisCSP host: the agent that starts the platform's node of each check in
/// the platform's own process.
pub fn discsp_host(platform: &str) -> String {
    format!("{platform}-discsp")
}

pub fn interface(platform: &str) -> String {
    format!("{platform}-interface")
}
pub fn resource(platform: &str) -> String {
    format!("{platform}-resource")
}
pub fn delegation(platform: &str) -> String {
    format!("{platform}-delegation")
}
pub fn execution(platform: &str) -> String {
    format!("{platform}-execution")
}

/// Is `agent` a DisCSP node agent of a check ([`discsp`]; not a host)?
pub fn is_discsp_node(agent: &str) -> bool {
    let local = agent.split('@').next().unwrap_or(agent);
    local.rsplit_once('-').is_some_and(|(_, role)| {
        role.strip_prefix("discsp")
            .is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// The platform an agent belongs to, from its name (`None` for the agent platform's own
/// agents, the DF, the AMS and gateways).
pub fn platform_of(agent: &str) -> Option<&str> {
    let local = agent.split('@').next().unwrap_or(agent);
    let (platform, role) = local.rsplit_once('-')?;
    let discsp = role
        .strip_prefix("discsp")
        .is_some_and(|k| k.bytes().all(|b| b.is_ascii_digit()));
    (ROLES.contains(&role) || discsp).then_some(platform)
}
