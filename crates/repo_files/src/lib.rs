//! The repository's files for tests, examples and benches: one place that knows where the
//! checkout is (this crate sits at `crates/repo_files`), so no test rebuilds the path from its
//! own crate's folder, and the fleet files the tests load.

use std::path::{Path, PathBuf};

/// The repository's root folder (the workspace's `Cargo.toml`).
pub fn root() -> PathBuf {
    // This crate's folder is `<root>/crates/repo_files`.
    let up = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    up.canonicalize().unwrap_or(up)
}

/// `rel` under the repository's root, e.g. `path("config/testbed5.yaml")`.
pub fn path(rel: &str) -> PathBuf {
    root().join(rel)
}

/// The repository's `config/` folder.
pub fn config_dir() -> PathBuf {
    path("config")
}

/// `config/<name>`, e.g. `config("fleet_testbed5.yaml")`.
pub fn config(name: &str) -> PathBuf {
    config_dir().join(name)
}

/// The text of `config/<name>`; panics naming the file when it cannot be read (tests only).
pub fn config_text(name: &str) -> String {
    let p = config(name);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The fleet file `config/<name>`, loaded; panics with the loader's error (file, field, reason)
/// when it does not load (tests only).
pub fn fleet(name: &str) -> fleet::FleetFile {
    let p = config(name);
    fleet::FleetFile::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The testbed's five drones, `config/fleet_testbed5.yaml`.
pub fn testbed5() -> fleet::FleetFile {
    fleet("fleet_testbed5.yaml")
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_root_is_the_workspace_with_its_config_folder() {
        let manifest = std::fs::read_to_string(super::path("Cargo.toml")).expect("Cargo.toml");
        assert!(manifest.contains("[workspace]"), "not the workspace root");
        assert!(super::config_text("testbed5.yaml").contains("name: testbed5"));
        assert_eq!(super::testbed5().drones().len(), 5);
    }
}
