//! Cross-crate integration and conformance tests for rade (see `tests/`), with the fixture
//! files under `data/`. Nothing may depend on this crate.
