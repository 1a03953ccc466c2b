//! Output formats shared by the subcommands.

use clap::ValueEnum;

/// How a matrix or table is printed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Aligned, human-readable, with the paper's symbols.
    Table,
    /// One JSON document.
    Json,
    /// Comma-separated values with a header row.
    Csv,
}

/// A JSON object with one top-level key per line and compact values (each
/// row of a nested array of arrays on its own line), keys in struct order.
pub fn json_document<T: serde::Serialize>(doc: &T) -> anyhow::Result<String> {
    let value = serde_json::to_value(doc)?;
    let serde_json::Value::Object(_) = &value else {
        anyhow::bail!("internal: a JSON document must be an object");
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

/// A compact number for tables: `-` for zero, 4 significant digits otherwise.
pub fn number(v: f64) -> String {
    if v == 0.0 {
        return "-".to_string();
    }
    let magnitude = v.abs();
    if (1e-3..1e4).contains(&magnitude) {
        let decimals = (3 - magnitude.log10().floor() as i32).clamp(0, 6) as usize;
        let s = format!("{v:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        if s == "-0" || s == "0" {
            format!("{v:.3e}")
        } else {
            s
        }
    } else {
        format!("{v:.3e}")
    }
}

/// Renders rows of cells as right-aligned columns (first column left-aligned).
pub fn aligned(rows: &[Vec<String>]) -> String {
    let width = rows.iter().map(Vec::len).max().unwrap_or(0);
    let col_width: Vec<usize> = (0..width)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for row in rows {
        let mut line = String::new();
        for (c, cell) in row.iter().enumerate() {
            let pad = col_width[c] - cell.chars().count();
            if c == 0 {
                line.push_str(cell);
                line.push_str(&" ".repeat(pad));
            } else {
                line.push_str("  ");
                line.push_str(&" ".repeat(pad));
                line.push_str(cell);
            }
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_compact() {
        assert_eq!(number(0.0), "-");
        assert_eq!(number(1.0), "1");
        assert_eq!(number(-0.5773502691896257), "-0.5774");
        assert_eq!(number(1.1547005383792517), "1.155");
        assert_eq!(number(0.008), "0.008");
        assert_eq!(number(2.5e-7), "2.500e-7");
    }

    #[test]
    fn columns_align() {
        let t = aligned(&[
            vec!["a".into(), "1".into()],
            vec!["long".into(), "-0.25".into()],
        ]);
        assert_eq!(t, "a         1\nlong  -0.25\n");
    }
}
