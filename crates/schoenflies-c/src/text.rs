//! The texts the ABI reads (robot files, controller and plant specs): TOML or JSON into one
//! small value tree, and typed lookups whose errors name the dotted key.
//!
//! A text whose first non-blank character is `{` is JSON, any other text TOML. JSON cannot
//! write infinity, so where a value may be infinite (torque limits) the string `"inf"` is
//! accepted in both formats.

use std::ffi::{c_char, CStr};

use crate::status::{CError, CResult};

/// One value of a parsed text.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Num(f64),
    Bool(bool),
    Str(String),
    Arr(Vec<Value>),
    /// Keys in the order of the text.
    Table(Vec<(String, Value)>),
    /// A JSON `null` or a TOML date/time: accepted by no key.
    Other(&'static str),
}

impl Value {
    pub(crate) fn kind(&self) -> &'static str {
        match self {
            Value::Num(_) => "a number",
            Value::Bool(_) => "a boolean",
            Value::Str(_) => "a string",
            Value::Arr(_) => "an array",
            Value::Table(_) => "a table",
            Value::Other(k) => k,
        }
    }
}

fn from_toml(v: toml::Value) -> Value {
    match v {
        toml::Value::String(s) => Value::Str(s),
        toml::Value::Integer(i) => Value::Num(i as f64),
        toml::Value::Float(x) => Value::Num(x),
        toml::Value::Boolean(b) => Value::Bool(b),
        toml::Value::Datetime(_) => Value::Other("a date/time"),
        toml::Value::Array(a) => Value::Arr(a.into_iter().map(from_toml).collect()),
        toml::Value::Table(t) => {
            Value::Table(t.into_iter().map(|(k, v)| (k, from_toml(v))).collect())
        }
    }
}

/// A JSON text read straight into a [`Value`] (keys in the order of the text), refusing a
/// key given twice in one object: `serde_json::Value` would keep the last silently, where
/// TOML refuses the text.
struct Json(Value);

impl<'de> serde::Deserialize<'de> for Json {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Json, D::Error> {
        d.deserialize_any(JsonVisitor).map(Json)
    }
}

struct JsonVisitor;

impl<'de> serde::de::Visitor<'de> for JsonVisitor {
    type Value = Value;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Other("null"))
    }
    fn visit_bool<E>(self, b: bool) -> Result<Value, E> {
        Ok(Value::Bool(b))
    }
    fn visit_i64<E>(self, i: i64) -> Result<Value, E> {
        Ok(Value::Num(i as f64))
    }
    fn visit_u64<E>(self, u: u64) -> Result<Value, E> {
        Ok(Value::Num(u as f64))
    }
    fn visit_f64<E>(self, x: f64) -> Result<Value, E> {
        Ok(Value::Num(x))
    }
    fn visit_str<E>(self, s: &str) -> Result<Value, E> {
        Ok(Value::Str(s.to_owned()))
    }
    fn visit_string<E>(self, s: String) -> Result<Value, E> {
        Ok(Value::Str(s))
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut out = Vec::new();
        while let Some(Json(v)) = seq.next_element()? {
            out.push(v);
        }
        Ok(Value::Arr(out))
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Value, A::Error> {
        let mut out: Vec<(String, Value)> = Vec::new();
        while let Some(key) = map.next_key::<String>()? {
            if out.iter().any(|(k, _)| *k == key) {
                return Err(serde::de::Error::custom(format_args!(
                    "duplicate key `{key}`"
                )));
            }
            let Json(v) = map.next_value()?;
            out.push((key, v));
        }
        Ok(Value::Table(out))
    }
}

/// Read a C string argument as UTF-8.
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string.
pub unsafe fn c_text<'a>(p: *const c_char, arg: &'static str) -> CResult<&'a str> {
    if p.is_null() {
        return Err(CError::Null { arg });
    }
    // SAFETY: non-NULL and NUL-terminated by the caller's contract.
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str().map_err(|e| CError::Parse {
        what: arg,
        detail: format!("not valid UTF-8 (byte {})", e.valid_up_to()),
    })
}

/// Parse `text` (TOML, or JSON if `allow_json` and it starts with `{`) into its top-level
/// table.
pub fn parse(text: &str, what: &'static str, allow_json: bool) -> CResult<Vec<(String, Value)>> {
    let json = allow_json && text.trim_start().starts_with('{');
    let v = if json {
        let Json(v) = serde_json::from_str(text).map_err(|e| CError::Parse {
            what,
            detail: format!("not valid JSON: {e}"),
        })?;
        v
    } else {
        let t: toml::Table = text.parse().map_err(|e: toml::de::Error| CError::Parse {
            what,
            detail: format!("not valid TOML: {}", e.to_string().trim_end()),
        })?;
        from_toml(toml::Value::Table(t))
    };
    match v {
        Value::Table(t) => Ok(t),
        other => Err(CError::Parse {
            what,
            detail: format!("expected a table of keys, got {}", other.kind()),
        }),
    }
}

/// A table being read; [`Table::only`] rejects the keys it does not know.
pub struct Table<'a> {
    pub what: &'static str,
    /// Dotted prefix of the keys (`""` at the top, `"geometry."`, `"limb[2]."`).
    pub prefix: String,
    entries: &'a [(String, Value)],
}

impl<'a> Table<'a> {
    pub fn new(what: &'static str, prefix: String, entries: &'a [(String, Value)]) -> Self {
        Table {
            what,
            prefix,
            entries,
        }
    }

    pub fn key_error(&self, key: &str, detail: String) -> CError {
        CError::Key {
            what: self.what,
            key: format!("{}{key}", self.prefix),
            detail,
        }
    }

    /// The keys of the table, in the order of the text.
    pub fn keys(&self) -> impl Iterator<Item = &'a str> {
        self.entries.iter().map(|(k, _)| k.as_str())
    }

    /// The value of `key`, if present.
    pub fn get(&self, key: &str) -> Option<&'a Value> {
        self.entries.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }

    pub fn require(&self, key: &str, unit: &str) -> CResult<&'a Value> {
        self.get(key)
            .ok_or_else(|| self.key_error(key, format!("is missing [{unit}]")))
    }

    /// A finite number (integers are accepted).
    pub fn number_of(&self, key: &str, v: &Value) -> CResult<f64> {
        match v {
            Value::Num(x) if x.is_finite() => Ok(*x),
            Value::Num(x) => Err(self.key_error(key, format!("= {x} must be finite"))),
            other => Err(self.key_error(key, format!("must be a number, got {}", other.kind()))),
        }
    }

    pub fn number(&self, key: &str, unit: &str) -> CResult<f64> {
        let v = self.require(key, unit)?;
        self.number_of(key, v)
    }

    pub fn opt_number(&self, key: &str) -> CResult<Option<f64>> {
        match self.get(key) {
            None => Ok(None),
            Some(v) => self.number_of(key, v).map(Some),
        }
    }

    pub fn string(&self, key: &str) -> CResult<Option<&'a str>> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::Str(s)) => Ok(Some(s.as_str())),
            Some(other) => {
                Err(self.key_error(key, format!("must be a string, got {}", other.kind())))
            }
        }
    }

    /// One of `allowed`, or `default` if absent.
    pub fn choice(
        &self,
        key: &str,
        allowed: &[&'static str],
        default: &'static str,
    ) -> CResult<&'static str> {
        match self.string(key)? {
            None => Ok(default),
            Some(s) => allowed.iter().copied().find(|a| *a == s).ok_or_else(|| {
                let list: Vec<String> = allowed.iter().map(|a| format!("\"{a}\"")).collect();
                self.key_error(
                    key,
                    format!("= \"{s}\": expected one of {}", list.join(", ")),
                )
            }),
        }
    }

    pub fn boolean(&self, key: &str) -> CResult<bool> {
        match self.require(key, "-")? {
            Value::Bool(b) => Ok(*b),
            other => {
                Err(self.key_error(key, format!("must be true or false, got {}", other.kind())))
            }
        }
    }

    /// Exactly `N` finite numbers.
    pub fn numbers<const N: usize>(&self, key: &str, unit: &str) -> CResult<[f64; N]> {
        let v = self.require(key, unit)?;
        match v {
            Value::Arr(a) if a.len() == N => {
                let mut out = [0.0; N];
                for (j, x) in a.iter().enumerate() {
                    out[j] = self.number_of(&format!("{key}[{j}]"), x)?;
                }
                Ok(out)
            }
            Value::Arr(a) => Err(self.key_error(
                key,
                format!(
                    "must be a list of {N} numbers [{unit}], got {} values",
                    a.len()
                ),
            )),
            other => Err(self.key_error(
                key,
                format!(
                    "must be a list of {N} numbers [{unit}], got {}",
                    other.kind()
                ),
            )),
        }
    }

    /// Error for the first key of the table that is not in `known`.
    pub fn only(&self, known: &[&str]) -> CResult<()> {
        for (key, _) in self.entries {
            if !known.contains(&key.as_str()) {
                let place = if self.prefix.is_empty() {
                    format!("the {}", self.what)
                } else {
                    format!("[{}]", self.prefix.trim_end_matches('.'))
                };
                // A key the text already has is not what a misspelt one meant.
                let unused: Vec<&str> = known
                    .iter()
                    .copied()
                    .filter(|k| !self.keys().any(|given| given == *k))
                    .collect();
                let hint = match schoenflies::vocabulary::nearest(key, unused) {
                    Some(k) => format!("is not a key of {place}; did you mean `{k}`?"),
                    None => format!("is not a key of {place} (its keys: {})", known.join(", ")),
                };
                return Err(self.key_error(key, hint));
            }
        }
        Ok(())
    }
}
