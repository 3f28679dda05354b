//! Robotic platform specifications (thesis section 5.2) and the instances built on them.
//!
//! This crate owns what a *platform* (a UAV, an operator station) is and can do: its
//! capabilities and its resource models. Today that is the carrier benchmark of thesis
//! chapter 7 ([`carrier`]): the instance format, the canonical generator, the TST of `Cx`,
//! and the minimum-duration models of `load-box`, `fly-carrier` and `unload-box`. It knows
//! nothing of actix or ACL. Canonical instances ship in `data/carrier/`. [`told`] is what a
//! delegator makes of what platforms publish about themselves: the team models of the
//! carrier benchmark and of scenarios built from DF descriptions, not from the files.

pub mod carrier;
pub mod checks;
pub mod ids;
pub mod legacy;
pub mod relay;
pub mod scenario;
pub mod told;
