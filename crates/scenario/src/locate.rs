//! Key paths and where they sit in a file's text: the parsing of
//! `a.b[i][j]` paths, and the line of a key (or of a campaign's
//! dispersion entry) for error messages. Depends on nothing else in the
//! crate.

/// A parsed key path: table keys, each with its array indices
/// (`spacecraft.inertia_kg_m2[0][1]` is `[("spacecraft", []),
/// ("inertia_kg_m2", [0, 1])]`).
pub(crate) type KeyPath = Vec<(String, Vec<usize>)>;

/// Parses a dotted key path with array indices; `None` if it is not one.
pub(crate) fn parse_path(path: &str) -> Option<KeyPath> {
    let mut out = Vec::new();
    for segment in path.split('.') {
        let (name, mut rest) = match segment.find('[') {
            Some(i) => (&segment[..i], &segment[i..]),
            None => (segment, ""),
        };
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return None;
        }
        let mut indices = Vec::new();
        while !rest.is_empty() {
            let close = rest.find(']')?;
            indices.push(rest.get(1..close)?.parse().ok()?);
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return None;
            }
        }
        out.push((name.to_string(), indices));
    }
    Some(out)
}

/// The key of `path` without its array indices
/// (`noise.grs.corner_hz[2]` is `noise.grs.corner_hz`).
pub(crate) fn base_key(path: &str) -> &str {
    path.split('[').next().unwrap_or(path)
}

/// 1-based line of byte offset `offset`.
pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The line where the (non-inline) key `key` is set, if it can be found.
pub(crate) fn find_line(text: &str, key: &str) -> Option<usize> {
    let key = base_key(key);
    let (table, leaf) = key.rsplit_once('.').unwrap_or(("", key));
    let mut current = String::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if let Some(header) = line.strip_prefix('[').and_then(|l| l.split(']').next()) {
            current = header.trim().to_string();
        } else if let Some((k, _)) = line.split_once('=') {
            if current == table && k.trim() == leaf {
                return Some(i + 1);
            }
        }
    }
    None
}

/// The line of entry `k`'s key `leaf` (or of the entry's header) among the
/// `[[montecarlo.dispersion]]` entries of `text`.
pub(crate) fn dispersion_line(text: &str, k: usize, leaf: Option<&str>) -> Option<usize> {
    let mut seen = 0usize;
    let mut header = None;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') {
            if header.is_some() {
                break;
            }
            let name: String = t.chars().filter(|c| !c.is_whitespace()).collect();
            if name.starts_with("[[montecarlo.dispersion]]") {
                if seen == k {
                    header = Some(i + 1);
                    if leaf.is_none() {
                        return header;
                    }
                }
                seen += 1;
            }
        } else if let (Some(_), Some(leaf), Some((key, _))) = (header, leaf, t.split_once('=')) {
            if key.trim() == leaf {
                return Some(i + 1);
            }
        }
    }
    header
}
