//! What rade adds to the thesis, as switches (`--profile`, `--prune`, `--publish`), shared by
//! `rade allocate`, `rade execute` and the mission binaries.
//!
//! - `--prune none|bounds|all` ([`rade_allocate::Prune`]): `all` (the default) keeps every
//!   unallocated leaf at its least duration, cuts by the energy and chain bounds and by
//!   dominance of failed states; `bounds` leaves dominance out; `none` is the thesis's search,
//!   with only the TST's constraints and those of the allocations made.
//! - `--publish specification|capabilities`: what each platform's resource agent publishes
//!   in the DF. `specification` (the default) lets delegators model every platform exactly;
//!   `capabilities` keeps each platform's specification and resource constraints on it
//!   (thesis 6.3.2 and 7.7): delegators know its durations only as lower bounds, learn the
//!   rest from its bids, and only its own DisCSP node can say whether its constraints hold.
//! - `--profile thesis`: the thesis's run as chapter 7 describes it: marginal-cost
//!   auctions tried in bid order, no pruning, capabilities only, and the DisCSP check by
//!   AWCS after every allocation step, whose "no" is the step's failure. Backtracking stays
//!   the user's choice (`--backtracking`). The profile fixes those settings, so it refuses
//!   the flags that would change them.

use rade_agents::resource::Publish;
use rade_allocate::{AuctionStrategy, Prune, Settings};
use rade_ontology::DisCspMode;

/// The command-line flags.
#[derive(Debug, Clone, clap::Args)]
pub struct ProfileFlags {
    /// rade (every addition of rade's on) or thesis (marginal-cost auctions in bid order,
    /// --prune none, --publish capabilities, the DisCSP check by AWCS after every step).
    #[arg(long, default_value = "rade", value_parser = ["rade", "thesis"])]
    pub profile: String,
    /// Which of rade's prunings to use: all (least durations of unallocated leaves,
    /// energy and chain bounds, dominance), bounds (no dominance) or none (the thesis's
    /// search: the TST's constraints only).
    #[arg(long, default_value = "all", value_parser = ["none", "bounds", "all"], conflicts_with = "profile")]
    pub prune: String,
    /// What each platform publishes in the DF: specification (everything, so delegators
    /// model it exactly) or capabilities (its constraints stay on it; thesis 6.3.2, 7.7).
    #[arg(long, default_value = "specification", value_parser = ["specification", "capabilities"], conflicts_with = "profile")]
    pub publish: String,
}

impl Default for ProfileFlags {
    fn default() -> Self {
        ProfileFlags {
            profile: "rade".into(),
            prune: "all".into(),
            publish: "specification".into(),
        }
    }
}

/// The flags read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Profile {
    /// `--profile thesis`.
    pub thesis: bool,
    pub prune: Prune,
    pub publish: Publish,
}

impl Default for Profile {
    fn default() -> Self {
        Profile {
            thesis: false,
            prune: Prune::All,
            publish: Publish::Specification,
        }
    }
}

impl Profile {
    /// The thesis's profile.
    pub fn thesis() -> Profile {
        Profile {
            thesis: true,
            prune: Prune::None,
            publish: Publish::Capabilities,
        }
    }

    /// Reads the flags; the error names the wrong one.
    pub fn parse(f: &ProfileFlags) -> Result<Profile, String> {
        if f.profile == "thesis" {
            return Ok(Profile::thesis());
        }
        if f.profile != "rade" {
            return Err(format!(
                "--profile {:?}: expected rade or thesis",
                f.profile
            ));
        }
        Ok(Profile {
            thesis: false,
            prune: Prune::from_name(&f.prune)
                .ok_or_else(|| format!("--prune {:?}: expected none, bounds or all", f.prune))?,
            publish: publish_from_name(&f.publish).ok_or_else(|| {
                format!(
                    "--publish {:?}: expected specification or capabilities",
                    f.publish
                )
            })?,
        })
    }

    /// `settings` as this profile runs them: the thesis's auctions (marginal cost, bid
    /// order) and no pruning, or `settings` with the pruning asked for.
    pub fn settings(&self, settings: Settings) -> Settings {
        if self.thesis {
            Settings {
                strategy: AuctionStrategy::MarginalCost,
                steer: false,
                prune: Prune::None,
                ..settings
            }
        } else {
            Settings {
                prune: self.prune,
                ..settings
            }
        }
    }

    /// When the DisCSP check runs and by which algorithm (AWCS: `true`), given what was
    /// asked otherwise.
    pub fn discsp(&self, asked: DisCspMode, awcs: bool) -> (DisCspMode, bool) {
        if self.thesis {
            (DisCspMode::EachStep, true)
        } else {
            (asked, awcs)
        }
    }

    /// The profile's name, for reports.
    pub fn name(&self) -> &'static str {
        if self.thesis {
            "thesis"
        } else {
            "rade"
        }
    }
}

/// A publication's command-line name (`--publish`).
pub fn publish_name(p: Publish) -> &'static str {
    match p {
        Publish::Specification => "specification",
        Publish::Capabilities => "capabilities",
    }
}

/// Reads `--publish`.
pub fn publish_from_name(s: &str) -> Option<Publish> {
    match s {
        "specification" => Some(Publish::Specification),
        "capabilities" => Some(Publish::Capabilities),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_thesis_profile_turns_every_addition_off() {
        let f = ProfileFlags {
            profile: "thesis".into(),
            ..ProfileFlags::default()
        };
        let p = Profile::parse(&f).expect("reads");
        let s = p.settings(Settings::default());
        assert_eq!(
            (s.strategy, s.steer, s.prune),
            (AuctionStrategy::MarginalCost, false, Prune::None)
        );
        assert_eq!(p.publish, Publish::Capabilities);
        assert_eq!(
            p.discsp(DisCspMode::Final, false),
            (DisCspMode::EachStep, true)
        );
        // The default is rade's, unchanged.
        let d = Profile::parse(&ProfileFlags::default()).expect("reads");
        assert_eq!(d, Profile::default());
        assert_eq!(d.settings(Settings::default()).prune, Prune::All);
        let bad = ProfileFlags {
            prune: "some".into(),
            ..ProfileFlags::default()
        };
        assert!(Profile::parse(&bad).is_err_and(|e| e.contains("--prune")));
    }
}
