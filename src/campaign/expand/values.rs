//! The values a campaign file gives a simulation parameter ([`Scalar`]) and the kind
//! of value each `Params` field takes ([`Kind`]), found by asking serde.

use super::display_f64;
use sim_core::Params;
use std::fmt::Display;

/// A value as written: integers stay integers (for integer parameters such as
/// `n`); booleans for boolean parameters (`pore_pressure`, coordinates 0 and 1 on an
/// axis); text only for parameters that take text (`boundary`, `neighbours`), and only as
/// an override, never as an axis.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Scalar {
    Int(i64),
    Float(f64),
    Bool(bool),
    Text(String),
}

impl Scalar {
    pub(super) fn json(&self) -> serde_json::Value {
        match self {
            Scalar::Int(i) => serde_json::Value::from(*i),
            Scalar::Float(x) => serde_json::Value::from(*x),
            Scalar::Bool(b) => serde_json::Value::from(*b),
            Scalar::Text(t) => serde_json::Value::from(t.as_str()),
        }
    }
    pub(super) fn as_f64(&self) -> f64 {
        match self {
            Scalar::Int(i) => *i as f64,
            Scalar::Float(x) => *x,
            Scalar::Bool(b) => *b as u8 as f64,
            Scalar::Text(_) => f64::NAN,
        }
    }
}

impl Display for Scalar {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Scalar::Int(i) => write!(f, "{i}"),
            Scalar::Float(x) => f.write_str(&display_f64(*x)),
            Scalar::Bool(b) => write!(f, "{b}"),
            Scalar::Text(t) => write!(f, "{t:?}"),
        }
    }
}

/// The kind of value a `Params` field takes, found by asking serde.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Kind {
    Float,
    Unsigned,
    Integer,
    Bool,
    Other,
}

impl Kind {
    pub(super) fn describe(self) -> &'static str {
        match self {
            Kind::Float => "a number",
            Kind::Unsigned => "a non-negative integer",
            Kind::Integer => "an integer",
            Kind::Bool => "true or false",
            Kind::Other => "a value of another type",
        }
    }
}

/// Names of every `Params` field (including those that default to `None`).
pub(super) fn param_keys() -> Vec<String> {
    match serde_json::to_value(Params::default()) {
        Ok(serde_json::Value::Object(m)) => m.keys().cloned().collect(),
        _ => Vec::new(),
    }
}

/// The parameter names a file may set, for messages (`seed` is derived).
pub(super) fn settable(params: &[String]) -> String {
    params.iter().filter(|p| *p != "seed").cloned().collect::<Vec<_>>().join(", ")
}

/// Whether `{key: value}` alone deserializes into `Params`.
pub(super) fn accepts(key: &str, value: serde_json::Value) -> bool {
    let mut m = serde_json::Map::new();
    m.insert(key.to_owned(), value);
    serde_json::from_value::<Params>(serde_json::Value::Object(m)).is_ok()
}

/// A text value for a text parameter, or the allowed values (serde's message).
pub(super) fn text_value(key: &str, text: &str) -> Result<Scalar, String> {
    let mut m = serde_json::Map::new();
    m.insert(key.to_owned(), serde_json::Value::from(text));
    match serde_json::from_value::<Params>(serde_json::Value::Object(m)) {
        Ok(_) => Ok(Scalar::Text(text.to_owned())),
        Err(e) => Err(e.to_string()),
    }
}

pub(super) fn kind(key: &str) -> Kind {
    if accepts(key, serde_json::json!(0.5)) {
        Kind::Float
    } else if accepts(key, serde_json::json!(-1)) {
        Kind::Integer
    } else if accepts(key, serde_json::json!(1)) {
        Kind::Unsigned
    } else if accepts(key, serde_json::json!(true)) {
        Kind::Bool
    } else {
        Kind::Other
    }
}
