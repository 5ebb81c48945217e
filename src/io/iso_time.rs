//! An [`Epoch`] in a document: ISO 8601 UTC with milliseconds when written
//! (`2017-10-02T12:02:27.000Z`), any form [`Epoch::parse_iso8601`] takes when read. For serde's
//! `#[serde(with = "crate::io::iso_time")]`.

use serde::{Deserialize, Deserializer, Serializer};

use crate::time::Epoch;

/// Writes the epoch as ISO 8601 UTC with milliseconds.
pub fn serialize<S: Serializer>(t: &Epoch, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&t.to_iso8601_ms())
}

/// Reads an ISO 8601 UTC time; an unparseable one is an error naming the text.
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Epoch, D::Error> {
    let text = String::deserialize(d)?;
    Epoch::parse_iso8601(&text).map_err(serde::de::Error::custom)
}

/// An optional epoch (`null` when absent), for `#[serde(with = "crate::io::iso_time::option")]`.
pub mod option {
    use serde::{Deserialize, Deserializer, Serializer};

    use crate::time::Epoch;

    /// Writes the epoch as ISO 8601 UTC with milliseconds, or `null`.
    pub fn serialize<S: Serializer>(t: &Option<Epoch>, s: S) -> Result<S::Ok, S::Error> {
        match t {
            Some(t) => s.serialize_str(&t.to_iso8601_ms()),
            None => s.serialize_none(),
        }
    }

    /// Reads an ISO 8601 UTC time or `null`.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Epoch>, D::Error> {
        Option::<String>::deserialize(d)?
            .map(|text| Epoch::parse_iso8601(&text).map_err(serde::de::Error::custom))
            .transpose()
    }
}
