//! Config fuzzing: a shipped fleet file with hostile edits is either loaded or refused with a
//! `ConfigError`, never a panic (proptest fails the case on a panic and shrinks it).

mod support;

use fleet::FleetFile;
use proptest::prelude::*;
use support::yaml_mutations::{apply, mutations};

use repo_files::path as repo;

proptest! {
    // 256 cases run in a few seconds in a debug build.
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn mutated_fleet_files_never_panic(edits in mutations()) {
        let path = repo("config/fleet_testbed5.yaml");
        let text = std::fs::read_to_string(&path).expect("shipped fleet file");
        let _ = FleetFile::from_yaml(&apply(&text, &edits), &path);
    }
}
