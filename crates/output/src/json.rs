//! JSON documents laid out for people and diffs: one top-level key per
//! line, compact values, keys in the serialised struct's order.

use crate::error::{OutputError, Result};

/// A JSON object with one top-level key per line and compact values (each
/// row of a nested array of arrays on its own line), keys in struct order.
pub fn json_document<T: serde::Serialize>(doc: &T) -> Result<String> {
    let value = serde_json::to_value(doc)?;
    let serde_json::Value::Object(_) = &value else {
        return Err(OutputError::Invalid(
            "internal: a JSON document must be an object".into(),
        ));
    };
    // serde_json::Value sorts keys; re-serialise the struct to keep its field order.
    let ordered: Vec<(String, serde_json::Value)> = {
        let text = serde_json::to_string(doc)?;
        let mut de = serde_json::Deserializer::from_str(&text);
        ordered_fields(&mut de)?
    };
    let mut out = String::from("{\n");
    for (i, (key, value)) in ordered.iter().enumerate() {
        out.push_str(&format!("  {}: ", serde_json::to_string(key)?));
        match value {
            serde_json::Value::Array(rows)
                if rows.iter().all(|r| r.is_array()) && !rows.is_empty() =>
            {
                out.push_str("[\n");
                for (j, row) in rows.iter().enumerate() {
                    let sep = if j + 1 < rows.len() { "," } else { "" };
                    out.push_str(&format!("    {}{sep}\n", serde_json::to_string(row)?));
                }
                out.push_str("  ]");
            }
            other => out.push_str(&serde_json::to_string(other)?),
        }
        out.push_str(if i + 1 < ordered.len() { ",\n" } else { "\n" });
    }
    out.push_str("}\n");
    Ok(out)
}

/// The top-level fields of a JSON object, in document order.
fn ordered_fields<'de, D: serde::Deserializer<'de>>(
    de: D,
) -> Result<Vec<(String, serde_json::Value)>, D::Error> {
    struct Fields;
    impl<'de> serde::de::Visitor<'de> for Fields {
        type Value = Vec<(String, serde_json::Value)>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a JSON object")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            mut map: A,
        ) -> Result<Self::Value, A::Error> {
            let mut out = Vec::new();
            while let Some(entry) = map.next_entry::<String, serde_json::Value>()? {
                out.push(entry);
            }
            Ok(out)
        }
    }
    de.deserialize_map(Fields)
}
