//! A TOML document as a tree that remembers where every key was written.
//!
//! `toml` 0.8 reports the byte span of a key when it is deserialized as
//! [`toml::Spanned`]; value spans are not available for implicit tables, so the
//! tree keeps the span of each *key* and locates a value by the key that holds it.
//! Tables keep their entries in file order (the grid product order depends on it).

use std::fmt;
use std::ops::Range;

use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use toml::Spanned;

/// Byte range in the campaign text.
pub(crate) type Span = Range<usize>;

/// A key as written, with its span.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Key {
    pub name: String,
    pub span: Span,
}

/// One TOML value.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Raw {
    Int(i64),
    Float(f64),
    Bool(bool),
    Str(String),
    Array(Vec<Raw>),
    /// Entries in file order.
    Table(Vec<(Key, Raw)>),
}

impl Raw {
    /// The TOML type name, for "wrong type" messages.
    pub fn type_name(&self) -> &'static str {
        match self {
            Raw::Int(_) => "an integer",
            Raw::Float(_) => "a float",
            Raw::Bool(_) => "a boolean",
            Raw::Str(_) => "a string",
            Raw::Array(_) => "an array",
            Raw::Table(_) => "a table",
        }
    }
}

/// Short TOML-like text of a value, for error messages.
impl fmt::Display for Raw {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Raw::Int(i) => write!(f, "{i}"),
            Raw::Float(x) => write!(f, "{}", crate::campaign::key::display_f64(*x)),
            Raw::Bool(b) => write!(f, "{b}"),
            Raw::Str(s) => write!(f, "{s:?}"),
            Raw::Array(items) => {
                write!(f, "[")?;
                for (i, v) in items.iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    if i == 6 {
                        write!(f, "…")?;
                        break;
                    }
                    write!(f, "{v}")?;
                }
                write!(f, "]")
            }
            Raw::Table(entries) => {
                write!(f, "{{")?;
                for (i, (k, v)) in entries.iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    if i == 6 {
                        write!(f, "…")?;
                        break;
                    }
                    write!(f, "{} = {v}", k.name)?;
                }
                write!(f, "}}")
            }
        }
    }
}

impl<'de> Deserialize<'de> for Raw {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(RawVisitor)
    }
}

struct RawVisitor;

impl<'de> Visitor<'de> for RawVisitor {
    type Value = Raw;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a TOML value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<Raw, E> {
        Ok(Raw::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Raw, E> {
        Ok(Raw::Int(v))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Raw, E> {
        i64::try_from(v).map(Raw::Int).map_err(|_| E::custom("integer too large"))
    }
    fn visit_f64<E>(self, v: f64) -> Result<Raw, E> {
        Ok(Raw::Float(v))
    }
    fn visit_str<E>(self, v: &str) -> Result<Raw, E> {
        Ok(Raw::Str(v.to_owned()))
    }
    fn visit_string<E>(self, v: String) -> Result<Raw, E> {
        Ok(Raw::Str(v))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Raw, A::Error> {
        let mut items = Vec::new();
        while let Some(v) = seq.next_element::<Raw>()? {
            items.push(v);
        }
        Ok(Raw::Array(items))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Raw, A::Error> {
        let mut entries = Vec::new();
        while let Some(k) = map.next_key::<Spanned<String>>()? {
            let span = k.span();
            let name = k.into_inner();
            let v = map.next_value::<Raw>()?;
            entries.push((Key { name, span }, v));
        }
        Ok(Raw::Table(entries))
    }
}

/// Parses TOML text into a span-preserving tree. The error is toml's own
/// (message and byte span), for syntax errors.
pub(crate) fn parse(text: &str) -> Result<Vec<(Key, Raw)>, toml::de::Error> {
    match toml::from_str::<Raw>(text)? {
        Raw::Table(entries) => Ok(entries),
        // A TOML document is always a table.
        _ => Ok(Vec::new()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_keep_their_spans_and_file_order() {
        let text = "b = 1\na = 2.5\n[t]\nz = [1, 2]\ny.x = \"s\"\n[[arr]]\nq = true\n";
        let top = parse(text).unwrap();
        let names: Vec<_> = top.iter().map(|(k, _)| k.name.as_str()).collect();
        assert_eq!(names, ["b", "a", "t", "arr"]);
        assert_eq!(&text[top[1].0.span.clone()], "a");
        let Raw::Table(t) = &top[2].1 else { panic!() };
        assert_eq!(t[0].0.name, "z");
        assert_eq!(&text[t[0].0.span.clone()], "z");
        assert_eq!(t[0].1, Raw::Array(vec![Raw::Int(1), Raw::Int(2)]));
        let Raw::Table(y) = &t[1].1 else { panic!() };
        assert_eq!(&text[y[0].0.span.clone()], "x");
        let Raw::Array(arr) = &top[3].1 else { panic!() };
        let Raw::Table(q) = &arr[0] else { panic!() };
        assert_eq!(&text[q[0].0.span.clone()], "q");
    }

    #[test]
    fn syntax_errors_have_a_span() {
        let e = parse("a = \n").unwrap_err();
        assert!(e.span().is_some());
    }
}
