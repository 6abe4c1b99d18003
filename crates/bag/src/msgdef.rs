//! Building the `ros2msg` schema text rosbag2_storage_mcap stores: the root `.msg`
//! text, then for each dependency a newline, a line of 80 `=`, `MSG: pkg/Type`, and
//! that dependency's `.msg` text (`MessageDefinitionCache::get_full_text`).

/// The separator line between definitions (80 `=`).
pub const DEFINITION_SEPARATOR: &str =
    "================================================================================";

/// Concatenates a root definition and its (transitive, each listed once) dependencies.
///
/// `dependencies` are `(name, text)` with `name` as written in the referencing `.msg`,
/// usually `pkg/Type` (e.g. `geometry_msgs/Vector3`), which is also what rosbag2 writes.
pub fn ros2msg_full_text(root: &str, dependencies: &[(&str, &str)]) -> String {
    let mut out = String::with_capacity(
        root.len()
            + dependencies
                .iter()
                .map(|(n, t)| n.len() + t.len() + 90)
                .sum::<usize>(),
    );
    out.push_str(root);
    for (name, text) in dependencies {
        out.push('\n');
        out.push_str(DEFINITION_SEPARATOR);
        out.push_str("\nMSG: ");
        out.push_str(name);
        out.push('\n');
        out.push_str(text);
    }
    out
}
