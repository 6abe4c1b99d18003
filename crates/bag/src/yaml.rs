//! A tiny block-style YAML emitter laid out the way yaml-cpp (`YAML::Dump`, used by
//! rosbag2) lays out `metadata.yaml`: two-space indents, block sequences indented under
//! their key, `[]` for an empty sequence, `~` for null, `""` for an empty string.
//! Reading goes through `serde_yaml_ng`; this only writes.

use std::fmt::Write as _;

/// A YAML value to emit.
#[derive(Debug, Clone)]
pub(crate) enum Node {
    /// A scalar already in its final textual form (number, bool, or a safe plain string).
    Raw(String),
    Null,
    Map(Vec<(String, Node)>),
    Seq(Vec<Node>),
}

impl Node {
    pub(crate) fn uint(v: u64) -> Node {
        Node::Raw(v.to_string())
    }

    /// A string scalar, quoted only when a plain scalar would be misread.
    pub(crate) fn string(s: &str) -> Node {
        Node::Raw(quote_if_needed(s))
    }

    /// A known-safe plain token (policy names, `true`/`false`).
    pub(crate) fn plain(s: &str) -> Node {
        Node::Raw(s.to_owned())
    }

    pub(crate) fn map(entries: Vec<(&str, Node)>) -> Node {
        Node::Map(
            entries
                .into_iter()
                .map(|(k, v)| (k.to_owned(), v))
                .collect(),
        )
    }

    /// The document text without a trailing newline (as `YAML::Dump` returns it).
    pub(crate) fn dump_document(&self) -> String {
        let mut out = String::new();
        match self {
            Node::Raw(s) => out.push_str(s),
            Node::Null => out.push('~'),
            Node::Map(m) if m.is_empty() => out.push_str("{}"),
            Node::Seq(s) if s.is_empty() => out.push_str("[]"),
            Node::Map(m) => emit_map(&mut out, m, 0, false),
            Node::Seq(s) => emit_seq(&mut out, s, 0),
        }
        while out.ends_with('\n') {
            out.pop();
        }
        out
    }
}

fn indent(out: &mut String, n: usize) {
    for _ in 0..n {
        out.push(' ');
    }
}

/// Emits `entries` at `level`; when `first_inline`, the first key follows a `- ` already
/// written on the current line.
fn emit_map(out: &mut String, entries: &[(String, Node)], level: usize, first_inline: bool) {
    for (i, (key, value)) in entries.iter().enumerate() {
        if !(i == 0 && first_inline) {
            indent(out, level);
        }
        out.push_str(&quote_if_needed(key));
        out.push(':');
        match value {
            Node::Raw(s) => {
                out.push(' ');
                out.push_str(s);
                out.push('\n');
            }
            Node::Null => out.push_str(" ~\n"),
            Node::Map(m) if m.is_empty() => out.push_str(" {}\n"),
            Node::Seq(s) if s.is_empty() => {
                // yaml-cpp puts an empty flow sequence on its own line under the key.
                out.push('\n');
                indent(out, level + 2);
                out.push_str("[]\n");
            }
            Node::Map(m) => {
                out.push('\n');
                emit_map(out, m, level + 2, false);
            }
            Node::Seq(s) => {
                out.push('\n');
                emit_seq(out, s, level + 2);
            }
        }
    }
}

fn emit_seq(out: &mut String, items: &[Node], level: usize) {
    for item in items {
        indent(out, level);
        out.push_str("- ");
        match item {
            Node::Raw(s) => {
                out.push_str(s);
                out.push('\n');
            }
            Node::Null => out.push_str("~\n"),
            Node::Map(m) if m.is_empty() => out.push_str("{}\n"),
            Node::Seq(s) if s.is_empty() => out.push_str("[]\n"),
            Node::Map(m) => emit_map(out, m, level + 2, true),
            Node::Seq(s) => {
                out.push('\n');
                emit_seq(out, s, level + 2);
            }
        }
    }
}

/// Plain if it cannot be read back as anything but the same string; otherwise a
/// double-quoted scalar with escapes.
fn quote_if_needed(s: &str) -> String {
    if is_safe_plain(s) {
        return s.to_owned();
    }
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if (c as u32) < 0x20 || c as u32 == 0x7f => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn is_safe_plain(s: &str) -> bool {
    let mut chars = s.chars();
    let Some(first) = chars.next() else {
        return false;
    };
    if !(first.is_ascii_alphabetic() || first == '_' || first == '/') {
        return false;
    }
    if !s
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '.' | '-'))
    {
        return false;
    }
    // YAML 1.1 booleans / null that a reader might resolve.
    !matches!(
        s.to_ascii_lowercase().as_str(),
        "true" | "false" | "yes" | "no" | "on" | "off" | "y" | "n" | "null"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_that_would_change_meaning_are_quoted() {
        assert_eq!(quote_if_needed(""), "\"\"");
        assert_eq!(quote_if_needed("true"), "\"true\"");
        assert_eq!(quote_if_needed("123"), "\"123\"");
        assert_eq!(quote_if_needed("a: b"), "\"a: b\"");
        assert_eq!(quote_if_needed("x\"\n"), "\"x\\\"\\n\"");
        assert_eq!(quote_if_needed("/cmd_vel"), "/cmd_vel");
        assert_eq!(quote_if_needed("bag_0.mcap"), "bag_0.mcap");
    }

    #[test]
    fn emitted_yaml_parses_back_to_the_same_strings() {
        let tricky = [
            "", "true", "~", "a: b #c", "- x", "ü", "\u{1}", "'q'", "[x]",
        ];
        let node = Node::Map(
            tricky
                .iter()
                .enumerate()
                .map(|(i, s)| (format!("k{i}"), Node::string(s)))
                .collect(),
        );
        let text = node.dump_document();
        let parsed: serde_yaml_ng::Value = serde_yaml_ng::from_str(&text).expect("valid yaml");
        for (i, s) in tricky.iter().enumerate() {
            assert_eq!(
                parsed[format!("k{i}").as_str()].as_str(),
                Some(*s),
                "{text}"
            );
        }
    }

    #[test]
    fn layout_matches_yaml_cpp_block_style() {
        let node = Node::map(vec![(
            "a",
            Node::map(vec![
                (
                    "list",
                    Node::Seq(vec![Node::map(vec![
                        ("x", Node::uint(1)),
                        ("z", Node::uint(2)),
                    ])]),
                ),
                ("empty", Node::Seq(vec![])),
                ("none", Node::Null),
            ]),
        )]);
        assert_eq!(
            node.dump_document(),
            "a:\n  list:\n    - x: 1\n      z: 2\n  empty:\n    []\n  none: ~"
        );
    }
}
