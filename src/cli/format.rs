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
