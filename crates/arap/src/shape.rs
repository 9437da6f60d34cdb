//! The edit file's JSON shapes, read strictly.
//!
//! - Fixed-length arrays are read with their length checked both ways. serde's
//!   `[T; N]` stops reading after `N` values, so an array with one too many
//!   (`"translate": [0, 1, 0, 0]`) reached serde_json as an unfinished array, reported
//!   as "trailing characters"; one too few was already "invalid length 2, expected an
//!   array of length 3". Here both are the latter, with the length found.
//! - Structs are read from objects only. serde's derived reading also takes an array of
//!   the fields in order, so `"rotate": [[0, 0, 1], 90, null]` was a rotation and
//!   `"box": [[0, 0, 0], [1, 1, 1]]` a box, neither of which the schema has; and an
//!   empty array was "expected struct BoxKeys with 2 elements", naming a type of ours.

use serde::de::value::MapAccessDeserializer;
use serde::de::{Error, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer};
use std::marker::PhantomData;

/// `[T; N]`, read from an array of exactly `N` values.
pub(crate) struct Exact<T, const N: usize>(pub(crate) [T; N]);

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Exact<T, N> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Values<T, const N: usize>(PhantomData<T>);
        impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for Values<T, N> {
            type Value = Exact<T, N>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "an array of length {N}")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Exact<T, N>, A::Error> {
                let mut values = Vec::with_capacity(N);
                while values.len() < N {
                    match seq.next_element()? {
                        Some(v) => values.push(v),
                        None => return Err(A::Error::invalid_length(values.len(), &self)),
                    }
                }
                let mut len = N;
                while seq.next_element::<IgnoredAny>()?.is_some() {
                    len += 1;
                }
                if len > N {
                    return Err(A::Error::invalid_length(len, &self));
                }
                let array = values.try_into().unwrap_or_else(|_| unreachable!("N values were read"));
                Ok(Exact(array))
            }
        }
        deserializer.deserialize_seq(Values(PhantomData))
    }
}

/// A `[T; N]` field (`#[serde(deserialize_with = "shape::array")]`).
pub(crate) fn array<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(d: D) -> Result<[T; N], D::Error> {
    Exact::deserialize(d).map(|e| e.0)
}

/// An `Option<[T; N]>` field (`#[serde(default, deserialize_with = "shape::option")]`).
pub(crate) fn option<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(
    d: D,
) -> Result<Option<[T; N]>, D::Error> {
    Option::<Exact<T, N>>::deserialize(d).map(|o| o.map(|e| e.0))
}

/// An `Option<Vec<[T; N]>>` field (`#[serde(default, deserialize_with = "shape::option_list")]`).
pub(crate) fn option_list<'de, D: Deserializer<'de>, T: Deserialize<'de>, const N: usize>(
    d: D,
) -> Result<Option<Vec<[T; N]>>, D::Error> {
    Option::<Vec<Exact<T, N>>>::deserialize(d).map(|o| o.map(|v| v.into_iter().map(|e| e.0).collect()))
}

/// What an object of the schema holds, for the error where something else stands.
pub(crate) trait Expecting {
    /// E.g. `a box: {"min": [x, y, z], "max": [x, y, z]}`.
    const EXPECTING: &'static str;
}

/// A struct read from a JSON object only, by its derived reading.
pub(crate) struct Object<T>(pub(crate) T);

impl<'de, T: Deserialize<'de> + Expecting> Deserialize<'de> for Object<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Fields<T>(PhantomData<T>);
        impl<'de, T: Deserialize<'de> + Expecting> Visitor<'de> for Fields<T> {
            type Value = Object<T>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(T::EXPECTING)
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Object<T>, A::Error> {
                T::deserialize(MapAccessDeserializer::new(map)).map(Object)
            }
        }
        deserializer.deserialize_map(Fields(PhantomData))
    }
}

/// A struct field (`#[serde(deserialize_with = "shape::object")]`).
pub(crate) fn object<'de, D: Deserializer<'de>, T: Deserialize<'de> + Expecting>(d: D) -> Result<T, D::Error> {
    Object::deserialize(d).map(|o| o.0)
}

/// An `Option` of a struct (`#[serde(default, deserialize_with = "shape::option_object")]`).
pub(crate) fn option_object<'de, D: Deserializer<'de>, T: Deserialize<'de> + Expecting>(
    d: D,
) -> Result<Option<T>, D::Error> {
    Option::<Object<T>>::deserialize(d).map(|o| o.map(|o| o.0))
}

/// A list of structs (`#[serde(deserialize_with = "shape::objects")]`).
pub(crate) fn objects<'de, D: Deserializer<'de>, T: Deserialize<'de> + Expecting>(d: D) -> Result<Vec<T>, D::Error> {
    Vec::<Object<T>>::deserialize(d).map(|v| v.into_iter().map(|o| o.0).collect())
}
