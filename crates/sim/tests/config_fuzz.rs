//! Config fuzzing: a shipped scenario with hostile edits is either loaded or refused with a
//! `ConfigError`, never a panic (proptest fails the case on a panic and shrinks it).

// The same mutations as the fleet files' fuzz test.
#[path = "../../fleet/tests/support/yaml_mutations.rs"]
mod yaml_mutations;

use proptest::prelude::*;
use sim::Scenario;
use std::path::Path;
use yaml_mutations::{apply, mutations};

proptest! {
    // 256 cases run in a few seconds in a debug build.
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn mutated_scenario_files_never_panic(edits in mutations()) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/testbed5.yaml");
        let text = std::fs::read_to_string(&path).expect("shipped scenario");
        let _ = Scenario::from_yaml(&apply(&text, &edits), &path);
    }
}
