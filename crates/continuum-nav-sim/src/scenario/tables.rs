//! Tables read by name only. serde's derived `Deserialize` of a struct also accepts a sequence
//! and reads it positionally (`robot = [2, 0.5]` would be 2 segments of 0.5 m); these helpers,
//! used as `deserialize_with` on every table-valued key, ask the format for a map, so a sequence
//! is an error that names the key. Key paths keep being tracked (serde_path_to_error wraps the
//! deserializer and the map these see).

use std::fmt;
use std::marker::PhantomData;

use serde::de::{value::MapAccessDeserializer, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer};

struct TableVisitor<T>(PhantomData<T>);

impl<'de, T: Deserialize<'de>> Visitor<'de> for TableVisitor<T> {
    type Value = T;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a table of named keys")
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
        T::deserialize(MapAccessDeserializer::new(map))
    }
}

/// A table (map) read into `T`; a sequence or a scalar is an error.
pub(crate) fn table<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<T, D::Error> {
    d.deserialize_map(TableVisitor(PhantomData))
}

/// `T` read by [`table`], for sequences of tables.
struct Table<T>(T);

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Table<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        table(d).map(Table)
    }
}

/// An optional table.
pub(crate) fn table_opt<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<T>, D::Error> {
    Option::<Table<T>>::deserialize(d).map(|o| o.map(|t| t.0))
}

struct TablesVisitor<T>(PhantomData<T>);

impl<'de, T: Deserialize<'de>> Visitor<'de> for TablesVisitor<T> {
    type Value = Vec<T>;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an array of tables")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
        let mut v = Vec::new();
        while let Some(Table(t)) = seq.next_element::<Table<T>>()? {
            v.push(t);
        }
        Ok(v)
    }
}

/// An array of tables (`[[goals]]`, `[[obstacles]]`, `[[robot.segment]]`).
pub(crate) fn tables<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Vec<T>, D::Error> {
    d.deserialize_seq(TablesVisitor(PhantomData))
}
