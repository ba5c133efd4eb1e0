//! The words of a refusal of a name nobody knows: the one home of the nearest-name hint that
//! robot files ([`crate::params::schema::unknown_key_hint`]), run options
//! ([`crate::sim::options::unknown_key_hint`]) and the C ABI's specs give.
//!
//! Callers write `` `{name}` {hint} ``: `` `kp2` is not a key of the spec; did you mean
//! `kp`? `` or `` `foo` is not a key of the spec (its keys: law, kp, kd) ``.
//!
//! [`named_enum!`](crate::named_enum) gives an option enum its names: `ALL`, `NAMES`,
//! `name()` and `FromStr`, the one mapping of those strings for every interface.

/// `ALL`, `NAMES`, `name()` and `FromStr` (an `Error::Invalid` with the given key and reason)
/// for an enum of unit variants, each with its name:
/// `named_enum!(Kind, "key", "expected \"a\" or \"b\"", { A => "a", B => "b" });`.
#[macro_export]
macro_rules! named_enum {
    ($ty:ident, $key:literal, $reason:literal, { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every variant, in the order of [`Self::NAMES`].
            pub const ALL: [$ty; [$($name),+].len()] = [$($ty::$variant),+];
            /// The names of [`Self::ALL`], as every interface writes them.
            pub const NAMES: [&'static str; [$($name),+].len()] = [$($name),+];

            /// The variant's name.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        impl ::core::str::FromStr for $ty {
            type Err = $crate::error::Error;
            /// The variant of this name; else `Error::Invalid` naming the option's key.
            fn from_str(s: &str) -> $crate::error::Result<Self> {
                Self::NAMES
                    .iter()
                    .position(|n| *n == s)
                    .map(|i| Self::ALL[i])
                    .ok_or($crate::error::Error::Invalid {
                        key: $key,
                        limb: None,
                        reason: $reason,
                    })
            }
        }
    };
}

/// Edit distance between two names (Levenshtein, on bytes; the names are ASCII).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut row = vec![0; b.len() + 1];
    for (i, &ca) in a.iter().enumerate() {
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            row[j + 1] = sub.min(prev[j + 1] + 1).min(row[j] + 1);
        }
        std::mem::swap(&mut prev, &mut row);
    }
    prev[b.len()]
}

/// How far a name may be from a known one to be called a misspelling of it: a quarter of its
/// length, at least 2 edits.
pub fn close_enough(name: &str, distance: usize) -> bool {
    distance <= (name.len() / 4).max(2)
}

/// The known name nearest to `name`, if it is close enough to be a misspelling of it.
pub fn nearest<'a>(name: &str, known: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    known
        .into_iter()
        .map(|k| (edit_distance(k, name), k))
        .min_by_key(|(d, _)| *d)
        .filter(|(d, _)| close_enough(name, *d))
        .map(|(_, k)| k)
}

/// `is not a {what} of {place}; did you mean `x`?` (the nearest known name), or `(its {what}s:
/// a, b, ...)` when none is close.
pub fn unknown_hint(name: &str, what: &str, place: &str, known: &[&str]) -> String {
    match nearest(name, known.iter().copied()) {
        Some(k) => format!("is not a {what} of {place}; did you mean `{k}`?"),
        None => format!(
            "is not a {what} of {place} (its {what}s: {})",
            known.join(", ")
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_name_or_the_list() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "ab"), 2);
        assert_eq!(nearest("kp2", ["law", "kp", "kd"]), Some("kp"));
        assert_eq!(nearest("frobnicate", ["law", "kp", "kd"]), None);
        assert_eq!(
            unknown_hint("kp2", "key", "the spec", &["law", "kp", "kd"]),
            "is not a key of the spec; did you mean `kp`?"
        );
        assert_eq!(
            unknown_hint("frobnicate", "key", "the spec", &["law", "kp"]),
            "is not a key of the spec (its keys: law, kp)"
        );
    }
}
