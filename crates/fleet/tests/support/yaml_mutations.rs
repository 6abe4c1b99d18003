//! Mutations of a shipped YAML text for the config fuzz tests (fleet files here, scenarios in
//! crates/sim/tests/config_fuzz.rs, which includes this file): each case is a valid file with a
//! few hostile edits, so the loaders' own checks, not just the YAML parser, get exercised.

use proptest::prelude::*;

/// Values a careless or malicious file might hold in place of a scalar.
pub const HOSTILE: &[&str] = &[
    "nan",
    ".nan",
    "-.inf",
    ".inf",
    "-1e308",
    "1e309",
    "1e-320",
    "-0",
    "0",
    "-1",
    "18446744073709551616",
    "-9223372036854775809",
    "",
    "[]",
    "{}",
    "~",
    "null",
    "true",
    "''",
    "\"",
    "'",
    "|",
    "*dangling",
    "!!binary AAAA",
    "../../x",
    "/etc/passwd",
    "cf__1",
    "cf/1",
    "1cf",
    "[0, 0]",
    "[0, 0, 0, 0]",
    "[1e309, 0, 0]",
    "{min: [0, 0, 0], max: [0, 0, 0]}",
];

/// One edit of the text; positions are taken modulo the text's size when applied.
#[derive(Debug, Clone)]
pub enum Mutation {
    /// Replace the `which`-th scalar (a run between YAML delimiters) with a hostile value,
    /// `HOSTILE.len()` standing for a 100 kB string.
    ReplaceScalar {
        which: usize,
        value: usize,
    },
    DeleteLine(usize),
    DuplicateLine(usize),
    /// Cut the text at a byte (moved back to a character boundary).
    Truncate(usize),
    InsertChars {
        at: usize,
        chars: String,
    },
}

pub fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), 0..=HOSTILE.len())
            .prop_map(|(which, value)| Mutation::ReplaceScalar { which, value }),
        1 => any::<usize>().prop_map(Mutation::DeleteLine),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
        1 => any::<usize>().prop_map(Mutation::Truncate),
        1 => (any::<usize>(), proptest::collection::vec(any::<char>(), 1..8))
            .prop_map(|(at, c)| Mutation::InsertChars { at, chars: c.into_iter().collect() }),
    ]
}

/// One to four edits.
pub fn mutations() -> impl Strategy<Value = Vec<Mutation>> {
    proptest::collection::vec(mutation(), 1..=4)
}

fn floor_boundary(s: &str, at: usize) -> usize {
    let mut i = at.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Byte ranges of the scalars: maximal runs between `:,[]{}` and newlines, trimmed.
fn scalars(s: &str) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, c) in s.char_indices().chain(std::iter::once((s.len(), '\n'))) {
        if matches!(c, ':' | ',' | '[' | ']' | '{' | '}' | '\n') {
            let run = &s[start..i];
            let lead = run.len() - run.trim_start().len();
            let trimmed = run.trim();
            if !trimmed.is_empty() {
                out.push((start + lead, start + lead + trimmed.len()));
            }
            start = i + c.len_utf8();
        }
    }
    out
}

pub fn apply(text: &str, edits: &[Mutation]) -> String {
    let mut s = text.to_owned();
    for m in edits {
        match m {
            Mutation::ReplaceScalar { which, value } => {
                let spans = scalars(&s);
                if spans.is_empty() {
                    continue;
                }
                let (a, b) = spans[which % spans.len()];
                let long = "x".repeat(100_000);
                let v = HOSTILE.get(*value).copied().unwrap_or(&long);
                s.replace_range(a..b, v);
            }
            Mutation::DeleteLine(k) | Mutation::DuplicateLine(k) => {
                let mut lines: Vec<&str> = s.lines().collect();
                if lines.is_empty() {
                    continue;
                }
                let k = k % lines.len();
                if matches!(m, Mutation::DeleteLine(_)) {
                    lines.remove(k);
                } else {
                    lines.insert(k, lines[k]);
                }
                s = lines.join("\n");
            }
            Mutation::Truncate(at) => {
                let at = floor_boundary(&s, at % (s.len() + 1));
                s.truncate(at);
            }
            Mutation::InsertChars { at, chars } => {
                let at = floor_boundary(&s, at % (s.len() + 1));
                s.insert_str(at, chars);
            }
        }
    }
    s
}
