//! What the search knows of the platforms: [`PlatformModel`], defined in `rade-tst` (so that
//! platform crates implement it without depending on the agents) and re-exported here.

pub use rade_tst::platform::{PlatformModel, COORDINATE};
