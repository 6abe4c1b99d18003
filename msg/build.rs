//! Generates plain serde structs from the `.msg`/`.srv` files under this crate, which are
//! the single source of truth for every ROS interface that anseroids uses.
//!
//! Inputs: `anseroids_msgs/`, `crazyflie_interfaces/`, `motion_capture_tracking_interfaces/`
//! (real ROS interface packages) and
//! `ros_std/<pkg>/` (verbatim copies of the Jazzy standard definitions; not built as ROS
//! packages). Output: `$OUT_DIR/generated.rs`, included by `src/lib.rs`.
//!
//! Grammar handled (the subset of the ROS 2 interface spec we use): comments `#...`,
//! primitive types, `string<=N`, arrays `T[]`, `T[N]`, `T[<=N]`, nested `pkg/Type` and
//! same-package `Type`, constants `TYPE NAME=VALUE`, scalar field defaults `TYPE name VALUE`,
//! and the `---` separator of services. Anything else fails the build with file:line.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

const PACKAGE_ROOTS: &[&str] = &[
    "anseroids_msgs",
    "crazyflie_interfaces",
    "motion_capture_tracking_interfaces",
    "ros_std",
];
const DELIMITER: &str =
    "================================================================================\n";

#[derive(Debug, Clone)]
enum Array {
    None,
    Unbounded,
    Bounded(usize),
    Fixed(usize),
}

#[derive(Debug, Clone)]
struct Field {
    name: String,
    /// Element type: primitive name or fully qualified `pkg/Type`.
    base: String,
    array: Array,
    /// `N` of a bounded string `string<=N` (0: unbounded); part of the type hash only.
    string_capacity: usize,
    default: Option<String>,
}

#[derive(Debug, Clone)]
struct Constant {
    ty: String,
    name: String,
    value: String,
}

#[derive(Debug, Clone)]
struct Spec {
    /// `pkg/Type` (for service parts `pkg/Type_Request`), used for dependency lookup.
    short: String,
    /// ROS 2 name `pkg/msg/Type` or `pkg/srv/Type_Request`.
    full: String,
    package: String,
    /// Rust struct name.
    rust_name: String,
    /// Module inside the package: "msg" or "srv".
    module: &'static str,
    text: String,
    fields: Vec<Field>,
    constants: Vec<Constant>,
}

struct Service {
    package: String,
    name: String,
    request: String,
    response: String,
}

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string",
];

fn rust_primitive(t: &str) -> Option<&'static str> {
    Some(match t {
        "bool" => "bool",
        "byte" | "char" | "uint8" => "u8",
        "int8" => "i8",
        "int16" => "i16",
        "uint16" => "u16",
        "int32" => "i32",
        "uint32" => "u32",
        "int64" => "i64",
        "uint64" => "u64",
        "float32" => "f32",
        "float64" => "f64",
        "string" => "::std::string::String",
        _ => return None,
    })
}

fn fail(file: &Path, line: usize, msg: &str) -> ! {
    panic!("{}:{}: {}", file.display(), line, msg)
}

fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic() || ch == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

/// Parses one `.msg` text (or one half of a `.srv`).
fn parse_body(
    text: &str,
    package: &str,
    file: &Path,
    first_line: usize,
) -> (Vec<Field>, Vec<Constant>) {
    let mut fields = Vec::new();
    let mut constants = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let lineno = first_line + i;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (ty, rest) = match line.split_once(char::is_whitespace) {
            Some((t, r)) => (t, r.trim()),
            None => fail(file, lineno, "expected `TYPE NAME`"),
        };
        // Constant: `TYPE NAME=VALUE` (string constants keep everything after '=').
        let eq = rest.find('=');
        let hash = rest.find('#');
        if let Some(eq) = eq.filter(|e| hash.is_none_or(|h| *e < h)) {
            let name = rest[..eq].trim().to_string();
            let mut value = rest[eq + 1..].trim().to_string();
            if ty != "string" {
                if let Some(h) = value.find('#') {
                    value = value[..h].trim().to_string();
                }
            }
            if !is_ident(&name) || rust_primitive(ty).is_none() {
                fail(file, lineno, "bad constant");
            }
            constants.push(Constant {
                ty: ty.to_string(),
                name,
                value,
            });
            continue;
        }
        let rest = match hash {
            Some(h) => rest[..h].trim(),
            None => rest,
        };
        let (name, default) = match rest.split_once(char::is_whitespace) {
            Some((n, d)) => (n.to_string(), Some(d.trim().to_string())),
            None => (rest.to_string(), None),
        };
        if !is_ident(&name) {
            fail(file, lineno, &format!("bad field name `{name}`"));
        }
        let (base, array) = match ty.split_once('[') {
            None => (ty, Array::None),
            Some((b, a)) => {
                let inner = a
                    .strip_suffix(']')
                    .unwrap_or_else(|| fail(file, lineno, "unterminated array"));
                let arr = if inner.is_empty() {
                    Array::Unbounded
                } else if let Some(n) = inner.strip_prefix("<=") {
                    Array::Bounded(
                        n.parse()
                            .unwrap_or_else(|_| fail(file, lineno, "bad array bound")),
                    )
                } else {
                    Array::Fixed(
                        inner
                            .parse()
                            .unwrap_or_else(|_| fail(file, lineno, "bad array size")),
                    )
                };
                (b, arr)
            }
        };
        // Bounded strings `string<=N` are plain strings on the wire.
        let (base, string_capacity) = match base.strip_prefix("string<=") {
            Some(n) => (
                "string",
                n.parse()
                    .unwrap_or_else(|_| fail(file, lineno, "bad string bound")),
            ),
            None => (base, 0),
        };
        let base = if PRIMITIVES.contains(&base) {
            base.to_string()
        } else if let Some((p, t)) = base.split_once('/') {
            if !is_ident(p) || !is_ident(t) {
                fail(file, lineno, &format!("bad type `{base}`"));
            }
            base.to_string()
        } else if is_ident(base) {
            format!("{package}/{base}")
        } else {
            fail(file, lineno, &format!("unsupported type `{base}`"))
        };
        if default.is_some() && !matches!(array, Array::None) {
            fail(file, lineno, "array defaults are not supported");
        }
        fields.push(Field {
            name,
            base,
            array,
            string_capacity,
            default,
        });
    }
    (fields, constants)
}

fn collect_files(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    let Ok(rd) = fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.extension().is_some_and(|e| e == ext) {
            out.push(p);
        }
    }
}

fn make_spec(
    package: &str,
    module: &'static str,
    ros_name: &str,
    rust_name: &str,
    text: String,
    file: &Path,
    first_line: usize,
) -> Spec {
    let (fields, constants) = parse_body(&text, package, file, first_line);
    Spec {
        short: format!("{package}/{ros_name}"),
        full: format!("{package}/{module}/{ros_name}"),
        package: package.to_string(),
        rust_name: rust_name.to_string(),
        module,
        text,
        fields,
        constants,
    }
}

fn rust_type(f: &Field) -> String {
    let elem = match rust_primitive(&f.base) {
        Some(p) => p.to_string(),
        None => {
            let (p, t) = f.base.split_once('/').unwrap_or(("", &f.base));
            format!("crate::{p}::msg::{t}")
        }
    };
    match f.array {
        Array::None => elem,
        Array::Unbounded | Array::Bounded(_) => format!("::std::vec::Vec<{elem}>"),
        Array::Fixed(n) => format!("[{elem}; {n}]"),
    }
}

fn literal(ty: &str, value: &str) -> String {
    let v = value.trim();
    match ty {
        "bool" => match v {
            "true" | "True" | "1" => "true".into(),
            "false" | "False" | "0" => "false".into(),
            _ => panic!("bad bool literal `{v}`"),
        },
        "float32" | "float64" => {
            let x: f64 = v
                .parse()
                .unwrap_or_else(|_| panic!("bad float literal `{v}`"));
            format!("{x:?}")
        }
        "string" => {
            let unq = v
                .strip_prefix('"')
                .and_then(|s| s.strip_suffix('"'))
                .or_else(|| v.strip_prefix('\'').and_then(|s| s.strip_suffix('\'')))
                .unwrap_or(v);
            format!("{unq:?}")
        }
        _ => {
            let x: i128 = v
                .parse()
                .unwrap_or_else(|_| panic!("bad integer literal `{v}`"));
            x.to_string()
        }
    }
}

const KEYWORDS: &[&str] = &[
    "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn", "for",
    "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return",
    "static", "struct", "super", "trait", "true", "type", "unsafe", "use", "where", "while",
    "async", "await", "dyn", "abstract", "become", "box", "do", "final", "macro", "override",
    "priv", "typeof", "unsized", "virtual", "yield", "try", "gen",
];

fn ident(name: &str) -> String {
    if KEYWORDS.contains(&name) {
        format!("r#{name}")
    } else {
        name.to_string()
    }
}

/// ros2msg "complete definition" exactly as rosbag2's LocalMessageDefinitionSource builds
/// it: own text, then depth-first each not-yet-seen dependency (sorted by name) as
/// delimiter + `MSG: pkg/Type` + its text.
fn full_definition(root: &Spec, specs: &BTreeMap<String, Spec>) -> String {
    fn deps(s: &Spec) -> BTreeSet<String> {
        s.fields
            .iter()
            .filter(|f| !PRIMITIVES.contains(&f.base.as_str()))
            .map(|f| f.base.clone())
            .collect()
    }
    fn rec(
        s: &Spec,
        specs: &BTreeMap<String, Spec>,
        seen: &mut BTreeSet<String>,
        depth: u32,
    ) -> String {
        assert!(depth < 64, "recursive message definition at {}", s.short);
        let mut out = s.text.clone();
        for d in deps(s) {
            if seen.insert(d.clone()) {
                let dep = specs
                    .get(&d)
                    .unwrap_or_else(|| panic!("{}: unknown type `{d}`", s.short));
                out.push('\n');
                out.push_str(DELIMITER);
                let _ = writeln!(out, "MSG: {d}");
                out.push_str(&rec(dep, specs, seen, depth + 1));
            }
        }
        out
    }
    rec(root, specs, &mut BTreeSet::new(), 0)
}

/// `type_id` of a field in `type_description_interfaces/FieldType` (REP-2011): the element's
/// id, plus 48 for a fixed array, 96 for a bounded and 144 for an unbounded sequence. A
/// `.msg` `char` is `uint8` in the IDL rosidl hashes, `byte` is `octet`.
fn field_type_id(f: &Field) -> u32 {
    let elem = match f.base.as_str() {
        "int8" => 2,
        "uint8" | "char" => 3,
        "int16" => 4,
        "uint16" => 5,
        "int32" => 6,
        "uint32" => 7,
        "int64" => 8,
        "uint64" => 9,
        "float32" => 10,
        "float64" => 11,
        "bool" => 15,
        "byte" => 16,
        "string" if f.string_capacity > 0 => 21,
        "string" => 17,
        _ => 1, // nested `pkg/Type`
    };
    elem + match f.array {
        Array::None => 0,
        Array::Fixed(_) => 48,
        Array::Bounded(_) => 96,
        Array::Unbounded => 144,
    }
}

/// One `IndividualTypeDescription` as rosidl_generator_type_description serialises it for
/// hashing (default values removed): `{"type_name": ..., "fields": [...]}`.
fn individual_description(s: &Spec, specs: &BTreeMap<String, Spec>) -> String {
    let mut fields: Vec<String> = s
        .fields
        .iter()
        .map(|f| {
            let capacity = match f.array {
                Array::Fixed(n) | Array::Bounded(n) => n,
                Array::None | Array::Unbounded => 0,
            };
            let nested = if PRIMITIVES.contains(&f.base.as_str()) {
                String::new()
            } else {
                specs
                    .get(&f.base)
                    .unwrap_or_else(|| panic!("{}: unknown type `{}`", s.short, f.base))
                    .full
                    .clone()
            };
            format!(
                "{{\"name\": {}, \"type\": {{\"type_id\": {}, \"capacity\": {capacity}, \
                 \"string_capacity\": {}, \"nested_type_name\": {}}}}}",
                json_str(&f.name),
                field_type_id(f),
                f.string_capacity,
                json_str(&nested)
            )
        })
        .collect();
    if fields.is_empty() {
        // rosidl's IDL gives an empty structure this one uint8 member, and hashes it
        fields.push(
            "{\"name\": \"structure_needs_at_least_one_member\", \"type\": {\"type_id\": 3, \
             \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": \"\"}}"
                .to_string(),
        );
    }
    format!(
        "{{\"type_name\": {}, \"fields\": [{}]}}",
        json_str(&s.full),
        fields.join(", ")
    )
}

/// JSON string literal with Python's `ensure_ascii` escaping (names here are ASCII anyway).
fn json_str(v: &str) -> String {
    let mut out = String::from('"');
    for c in v.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_ascii() && !c.is_ascii_control() => out.push(c),
            c => {
                let mut buf = [0u16; 2];
                for u in c.encode_utf16(&mut buf) {
                    let _ = write!(out, "\\u{u:04x}");
                }
            }
        }
    }
    out.push('"');
    out
}

/// The REP-2011 type hash `RIHS01_<sha256>` exactly as rosidl computes it at build time:
/// SHA-256 of the JSON of `{type_description, referenced_type_descriptions}` (every type it
/// references, transitively, sorted by name; no default values), with `", "` and `": "` as
/// separators. `ros2 topic info -v`, rosbag2 and rmw compare these.
fn type_hash(root: &Spec, specs: &BTreeMap<String, Spec>) -> String {
    use sha2::Digest as _;
    let mut refs: BTreeMap<String, &Spec> = BTreeMap::new();
    let mut queue: Vec<&Spec> = vec![root];
    while let Some(s) = queue.pop() {
        for f in s
            .fields
            .iter()
            .filter(|f| !PRIMITIVES.contains(&f.base.as_str()))
        {
            let dep = specs
                .get(&f.base)
                .unwrap_or_else(|| panic!("{}: unknown type `{}`", s.short, f.base));
            if refs.insert(dep.full.clone(), dep).is_none() {
                queue.push(dep);
            }
        }
    }
    let referenced: Vec<String> = refs
        .values()
        .map(|s| individual_description(s, specs))
        .collect();
    let json = format!(
        "{{\"type_description\": {}, \"referenced_type_descriptions\": [{}]}}",
        individual_description(root, specs),
        referenced.join(", ")
    );
    let digest = sha2::Sha256::digest(json.as_bytes());
    let mut out = String::from("RIHS01_");
    for b in digest {
        let _ = write!(out, "{b:02x}");
    }
    out
}

fn emit_struct(out: &mut String, s: &Spec, specs: &BTreeMap<String, Spec>) {
    let _ = writeln!(
        out,
        "/// ROS 2 `{}`, generated from its `.{}` file.",
        s.full, s.module
    );
    let _ = writeln!(out, "///\n/// ```text");
    for l in s.text.lines() {
        let _ = writeln!(out, "/// {l}");
    }
    let _ = writeln!(out, "/// ```");
    let _ = writeln!(
        out,
        "#[derive(Clone, Debug, PartialEq, ::serde::Serialize, ::serde::Deserialize)]"
    );
    let _ = writeln!(out, "pub struct {} {{", s.rust_name);
    if s.fields.is_empty() {
        // rosidl adds this member to empty structures, and it is on the wire (one byte).
        let _ = writeln!(
            out,
            "    /// Placeholder byte that rosidl puts into empty structures.\n    pub structure_needs_at_least_one_member: u8,"
        );
    }
    for f in &s.fields {
        let _ = writeln!(out, "    #[allow(missing_docs)]");
        let _ = writeln!(out, "    pub {}: {},", ident(&f.name), rust_type(f));
    }
    let _ = writeln!(out, "}}");
    // Default honours the `.msg` default values (e.g. Quaternion w = 1).
    let _ = writeln!(out, "impl ::std::default::Default for {} {{", s.rust_name);
    let _ = writeln!(out, "    fn default() -> Self {{\n        Self {{");
    if s.fields.is_empty() {
        let _ = writeln!(out, "            structure_needs_at_least_one_member: 0,");
    }
    for f in &s.fields {
        let value = match &f.default {
            None => "::std::default::Default::default()".to_string(),
            Some(d) if f.base == "string" => format!("{}.to_string()", literal("string", d)),
            Some(d) => literal(&f.base, d),
        };
        let _ = writeln!(out, "            {}: {},", ident(&f.name), value);
    }
    let _ = writeln!(out, "        }}\n    }}\n}}");
    if !s.constants.is_empty() {
        let _ = writeln!(out, "impl {} {{", s.rust_name);
        for c in &s.constants {
            let ty = if c.ty == "string" {
                "&'static str"
            } else {
                rust_primitive(&c.ty).unwrap_or("u8")
            };
            let _ = writeln!(out, "    #[allow(missing_docs)]");
            let _ = writeln!(
                out,
                "    pub const {}: {} = {};",
                c.name,
                ty,
                literal(&c.ty, &c.value)
            );
        }
        let _ = writeln!(out, "}}");
    }
    let (pkg, name) = (&s.package, s.full.rsplit('/').next().unwrap_or_default());
    let _ = writeln!(out, "impl crate::RosMessage for {} {{", s.rust_name);
    let _ = writeln!(out, "    const TYPE_NAME: &'static str = {:?};", s.full);
    let _ = writeln!(out, "    const PACKAGE: &'static str = {pkg:?};");
    let _ = writeln!(out, "    const INTERFACE: &'static str = {:?};", s.module);
    let _ = writeln!(out, "    const NAME: &'static str = {name:?};");
    let _ = writeln!(
        out,
        "    const TYPE_HASH: &'static str = {:?};",
        type_hash(s, specs)
    );
    let _ = writeln!(out, "    fn definition() -> &'static str {{");
    let _ = writeln!(out, "        {:?}", full_definition(s, specs));
    let _ = writeln!(out, "    }}\n}}");
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets this"));
    println!("cargo:rerun-if-changed=build.rs");
    let mut specs: BTreeMap<String, Spec> = BTreeMap::new();
    let mut services: Vec<Service> = Vec::new();
    let mut sources: Vec<(String, String, PathBuf)> = Vec::new(); // (package, kind, file)

    for pr in PACKAGE_ROOTS {
        let pr_path = root.join(pr);
        println!("cargo:rerun-if-changed={}", pr_path.display());
        // A ROS package folder has package.xml; ros_std holds one folder per package.
        let pkg_dirs: Vec<PathBuf> = if pr_path.join("package.xml").exists() {
            vec![pr_path.clone()]
        } else {
            let mut v: Vec<PathBuf> = fs::read_dir(&pr_path)
                .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
                .unwrap_or_default();
            v.retain(|p| p.is_dir());
            v.sort();
            v
        };
        for pd in pkg_dirs {
            let pkg = pd
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or_default()
                .to_string();
            for kind in ["msg", "srv"] {
                // A path that does not exist would make cargo rerun this script on every build.
                if pd.join(kind).exists() {
                    println!("cargo:rerun-if-changed={}", pd.join(kind).display());
                }
                let mut files = Vec::new();
                collect_files(&pd.join(kind), kind, &mut files);
                for f in files {
                    println!("cargo:rerun-if-changed={}", f.display());
                    sources.push((pkg.clone(), kind.to_string(), f));
                }
            }
        }
    }

    for (pkg, kind, file) in &sources {
        let text = fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let name = file
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default()
            .to_string();
        if kind == "msg" {
            let s = make_spec(pkg, "msg", &name, &name, text, file, 1);
            specs.insert(s.short.clone(), s);
        } else {
            let lines: Vec<&str> = text.lines().collect();
            let sep = lines
                .iter()
                .position(|l| l.trim() == "---")
                .unwrap_or_else(|| fail(file, 1, "service without `---`"));
            let req_text = lines[..sep].join("\n");
            let resp_text = lines[sep + 1..].join("\n");
            let req = make_spec(
                pkg,
                "srv",
                &format!("{name}_Request"),
                &format!("{name}Request"),
                req_text,
                file,
                1,
            );
            let resp = make_spec(
                pkg,
                "srv",
                &format!("{name}_Response"),
                &format!("{name}Response"),
                resp_text,
                file,
                sep + 2,
            );
            services.push(Service {
                package: pkg.clone(),
                name: name.clone(),
                request: req.short.clone(),
                response: resp.short.clone(),
            });
            specs.insert(req.short.clone(), req);
            specs.insert(resp.short.clone(), resp);
        }
    }

    // Group by package and module.
    let mut out = String::new();
    let _ = writeln!(
        out,
        "// @generated by msg/build.rs from the .msg/.srv files. Do not edit.\n"
    );
    let packages: BTreeSet<String> = specs.values().map(|s| s.package.clone()).collect();
    let mut all_list = String::new();
    for pkg in &packages {
        let _ = writeln!(out, "/// ROS 2 interface package `{pkg}`.");
        let _ = writeln!(out, "pub mod {pkg} {{");
        for module in ["msg", "srv"] {
            let in_mod: Vec<&Spec> = specs
                .values()
                .filter(|s| &s.package == pkg && s.module == module)
                .collect();
            if in_mod.is_empty() {
                continue;
            }
            let _ = writeln!(out, "/// `{pkg}/{module}` types.");
            let _ = writeln!(out, "pub mod {module} {{");
            for s in in_mod {
                emit_struct(&mut out, s, &specs);
                let _ = writeln!(
                    all_list,
                    "    $cb!($crate::{}::{}::{}, {:?});",
                    s.package, s.module, s.rust_name, s.full
                );
            }
            if module == "srv" {
                for sv in services.iter().filter(|sv| &sv.package == pkg) {
                    let req = &specs[&sv.request];
                    let resp = &specs[&sv.response];
                    let _ = writeln!(
                        out,
                        "/// ROS 2 service `{pkg}/srv/{}` (marker type).",
                        sv.name
                    );
                    let _ = writeln!(out, "#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]");
                    let _ = writeln!(out, "pub struct {};", sv.name);
                    let _ = writeln!(out, "impl crate::RosService for {} {{", sv.name);
                    let _ = writeln!(out, "    type Request = {};", req.rust_name);
                    let _ = writeln!(out, "    type Response = {};", resp.rust_name);
                    let _ = writeln!(
                        out,
                        "    const TYPE_NAME: &'static str = \"{pkg}/srv/{}\";",
                        sv.name
                    );
                    let _ = writeln!(out, "    const PACKAGE: &'static str = {pkg:?};");
                    let _ = writeln!(out, "    const NAME: &'static str = {:?};", sv.name);
                    let _ = writeln!(out, "}}");
                }
            }
            let _ = writeln!(out, "}}");
        }
        let _ = writeln!(out, "}}");
    }
    let _ = writeln!(
        out,
        "/// Calls `$cb!(path::To::Type, \"pkg/msg/Type\")` for every generated message type\n\
         /// (including service request/response parts); used by tests and tools.\n\
         #[macro_export]\nmacro_rules! for_each_message {{\n    ($cb:ident) => {{\n{all_list}    }};\n}}"
    );

    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets this"));
    fs::write(out_dir.join("generated.rs"), out).expect("write generated.rs");
}
