//! Fleet settings as ROS 2 parameters, with no middleware: every setting of a fleet file
//! (defaults filled in) flattened to a dotted name (`lab.flight_height_m`,
//! `controller.rho`, `robots.cf1.initial_position`) with a typed value, and the overrides a
//! lab gives with `--ros-args -p NAME:=VALUE` or `--params-file` applied to the file before it
//! is validated, so a parameter is the same setting, checked the same way, as the file's.
//!
//! Types follow rcl's YAML rules: `true` is a bool, `3` an integer, `3.0` a double, a list
//! of one scalar kind an array (integers and doubles mixed: doubles); anything else (a list
//! of mappings, an empty list) is the setting's YAML text as a string.

use std::path::Path;

use serde_yaml_ng::{Mapping, Value};

use crate::ConfigError;

/// A parameter value (rcl_interfaces/ParameterValue's kinds this suite uses).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
    BoolArray(Vec<bool>),
    IntegerArray(Vec<i64>),
    DoubleArray(Vec<f64>),
    StringArray(Vec<String>),
}

/// One named parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Dotted name, e.g. `lab.flight_height_m`.
    pub name: String,
    pub value: ParamValue,
}

/// The top-level sections of a fleet file: a parameter under one of these is a fleet setting.
pub const FLEET_SECTIONS: &[&str] = &[
    "fleet",
    "params",
    "controller",
    "lab",
    "mock",
    "crazyflies",
    "fileversion",
    "robots",
    "robot_types",
    "all",
];

/// True if `name` (dotted) names a fleet-file setting, i.e. starts with one of [`FLEET_SECTIONS`].
pub fn is_fleet_setting(name: &str) -> bool {
    let top = name.split('.').next().unwrap_or_default();
    FLEET_SECTIONS.contains(&top)
}

impl ParamValue {
    /// The parameter value of one YAML value (see the module docs for the rules).
    pub fn from_yaml(v: &Value) -> ParamValue {
        match v {
            Value::Bool(b) => ParamValue::Bool(*b),
            Value::Number(n) => match n.as_i64() {
                Some(i) => ParamValue::Integer(i),
                None => ParamValue::Double(n.as_f64().unwrap_or(f64::NAN)),
            },
            Value::String(s) => ParamValue::String(s.clone()),
            Value::Sequence(items) if !items.is_empty() => {
                if let Some(b) = items.iter().map(Value::as_bool).collect::<Option<Vec<_>>>() {
                    ParamValue::BoolArray(b)
                } else if let Some(i) = items.iter().map(Value::as_i64).collect::<Option<Vec<_>>>()
                {
                    ParamValue::IntegerArray(i)
                } else if let Some(d) = items.iter().map(Value::as_f64).collect::<Option<Vec<_>>>()
                {
                    ParamValue::DoubleArray(d)
                } else if let Some(s) = items
                    .iter()
                    .map(|x| x.as_str().map(str::to_owned))
                    .collect::<Option<Vec<_>>>()
                {
                    ParamValue::StringArray(s)
                } else {
                    ParamValue::String(yaml_text(v))
                }
            }
            other => ParamValue::String(yaml_text(other)),
        }
    }

    /// A `-p NAME:=VALUE` value, typed as rcl types it (YAML: `true`, `3`, `3.0`, `[1, 2]`,
    /// anything else a string).
    pub fn parse(text: &str) -> ParamValue {
        match serde_yaml_ng::from_str::<Value>(text) {
            Ok(Value::Null) | Err(_) => ParamValue::String(text.to_owned()),
            Ok(v) => ParamValue::from_yaml(&v),
        }
    }

    /// The YAML value it sets in a fleet file.
    pub fn to_yaml(&self) -> Value {
        match self {
            ParamValue::Bool(b) => Value::Bool(*b),
            ParamValue::Integer(i) => Value::Number((*i).into()),
            ParamValue::Double(d) => Value::Number((*d).into()),
            // a string parameter may hold a structured setting's YAML text (see from_yaml)
            ParamValue::String(s) => match serde_yaml_ng::from_str::<Value>(s) {
                Ok(v @ (Value::Sequence(_) | Value::Mapping(_))) => v,
                _ => Value::String(s.clone()),
            },
            ParamValue::BoolArray(a) => a.iter().map(|b| Value::Bool(*b)).collect(),
            ParamValue::IntegerArray(a) => a.iter().map(|i| Value::Number((*i).into())).collect(),
            ParamValue::DoubleArray(a) => a.iter().map(|d| Value::Number((*d).into())).collect(),
            ParamValue::StringArray(a) => a.iter().map(|s| Value::String(s.clone())).collect(),
        }
    }
}

fn yaml_text(v: &Value) -> String {
    serde_yaml_ng::to_string(v)
        .map(|s| s.trim_end().to_owned())
        .unwrap_or_default()
}

/// Every leaf of `settings` as a parameter, sorted by name; nulls (absent options) are left out.
pub fn flatten(settings: &Value) -> Vec<Parameter> {
    fn rec(prefix: &str, v: &Value, out: &mut Vec<Parameter>) {
        match v {
            Value::Null => {}
            Value::Mapping(m) if !m.is_empty() => {
                for (k, child) in m {
                    let key = match k {
                        Value::String(s) => s.clone(),
                        other => yaml_text(other),
                    };
                    let name = if prefix.is_empty() {
                        key
                    } else {
                        format!("{prefix}.{key}")
                    };
                    rec(&name, child, out);
                }
            }
            Value::Tagged(t) => rec(prefix, &t.value, out),
            leaf => out.push(Parameter {
                name: prefix.to_owned(),
                value: ParamValue::from_yaml(leaf),
            }),
        }
    }
    let mut out = Vec::new();
    rec("", settings, &mut out);
    out.sort_by(|a, b| a.name.cmp(&b.name));
    out
}

/// Sets every parameter of `overrides` in the fleet file's YAML `root` (creating the mappings
/// on its path). A name outside [`FLEET_SECTIONS`], an empty segment, or a path through a
/// setting that is not a mapping is an error naming `file` and the parameter; unknown names
/// inside a section are caught when the file is validated.
pub fn apply_overrides(
    root: &mut Value,
    overrides: &[Parameter],
    file: &Path,
) -> Result<(), ConfigError> {
    for p in overrides {
        let invalid = |reason: String| ConfigError::Invalid {
            file: file.to_path_buf(),
            field: p.name.clone(),
            reason,
        };
        if !is_fleet_setting(&p.name) {
            return Err(invalid(format!(
                "a parameter override that is not a fleet setting (sections: {})",
                FLEET_SECTIONS.join(", ")
            )));
        }
        let parts: Vec<&str> = p.name.split('.').collect();
        if parts.iter().any(|s| s.is_empty()) {
            return Err(invalid("empty name segment".into()));
        }
        let mut cur = &mut *root;
        for (i, seg) in parts.iter().enumerate() {
            if cur.is_null() {
                *cur = Value::Mapping(Mapping::new());
            }
            let Value::Mapping(m) = cur else {
                return Err(invalid(format!(
                    "`{}` is not a section, so it has no `{seg}`",
                    parts[..i].join(".")
                )));
            };
            let key = Value::String((*seg).to_owned());
            if i + 1 == parts.len() {
                m.insert(key, p.value.to_yaml());
                break;
            }
            cur = m.entry(key).or_insert(Value::Null);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn yaml(s: &str) -> Value {
        serde_yaml_ng::from_str(s).expect("test yaml")
    }

    #[test]
    fn settings_flatten_to_typed_dotted_parameters() {
        let p = flatten(&yaml(
            "lab: {flight_height_m: 0.5, frame: moving, arena: {min: [-2, -2, 0]}}\n\
             fleet: {rate_hz: 100, discovery: true}\nrobots: {cf1: {initial_position: [0.0, -1, 0]}}\n\
             mock: {delays: [{a: 1}], none: null}",
        ));
        let get = |n: &str| p.iter().find(|x| x.name == n).map(|x| x.value.clone());
        assert_eq!(get("lab.flight_height_m"), Some(ParamValue::Double(0.5)));
        assert_eq!(get("lab.frame"), Some(ParamValue::String("moving".into())));
        assert_eq!(
            get("lab.arena.min"),
            Some(ParamValue::IntegerArray(vec![-2, -2, 0]))
        );
        assert_eq!(
            get("robots.cf1.initial_position"),
            Some(ParamValue::DoubleArray(vec![0.0, -1.0, 0.0]))
        );
        assert_eq!(get("fleet.rate_hz"), Some(ParamValue::Integer(100)));
        assert_eq!(get("fleet.discovery"), Some(ParamValue::Bool(true)));
        assert_eq!(
            get("mock.delays"),
            Some(ParamValue::String("- a: 1".into()))
        );
        assert_eq!(get("mock.none"), None);
        assert!(p.windows(2).all(|w| w[0].name < w[1].name), "sorted");
    }

    #[test]
    fn command_line_values_are_typed_as_rcl_types_them() {
        assert_eq!(ParamValue::parse("true"), ParamValue::Bool(true));
        assert_eq!(ParamValue::parse("3"), ParamValue::Integer(3));
        assert_eq!(ParamValue::parse("0.7"), ParamValue::Double(0.7));
        assert_eq!(
            ParamValue::parse("[1.0, 2]"),
            ParamValue::DoubleArray(vec![1.0, 2.0])
        );
        assert_eq!(ParamValue::parse("pid"), ParamValue::String("pid".into()));
        assert_eq!(ParamValue::parse(""), ParamValue::String(String::new()));
    }

    #[test]
    fn overrides_set_nested_settings_and_refuse_what_is_not_one() {
        let mut root = yaml("lab: {flight_height_m: 0.5}\nfleet: {rate_hz: 100}");
        let ov = |n: &str, v: ParamValue| Parameter {
            name: n.into(),
            value: v,
        };
        apply_overrides(
            &mut root,
            &[
                ov("lab.flight_height_m", ParamValue::Double(0.8)),
                ov("lab.full_state.max_lead_m", ParamValue::Double(0.05)),
                ov("fleet.rate_hz", ParamValue::Integer(50)),
            ],
            Path::new("f.yaml"),
        )
        .expect("valid overrides");
        assert_eq!(root["lab"]["flight_height_m"].as_f64(), Some(0.8));
        assert_eq!(root["lab"]["full_state"]["max_lead_m"].as_f64(), Some(0.05));
        assert_eq!(root["fleet"]["rate_hz"].as_i64(), Some(50));
        let err = apply_overrides(
            &mut root,
            &[ov("lab.flight_height_m.x", ParamValue::Double(1.0))],
            Path::new("f.yaml"),
        )
        .expect_err("through a leaf");
        assert!(err.to_string().contains("lab.flight_height_m.x"), "{err}");
        let err = apply_overrides(
            &mut root,
            &[ov("use_sim_time", ParamValue::Bool(true))],
            Path::new("f.yaml"),
        )
        .expect_err("not a fleet setting");
        assert!(err.to_string().contains("not a fleet setting"), "{err}");
    }
}
