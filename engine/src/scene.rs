//! Scene files: RON text parsed into typed settings, with errors that name the file, the line,
//! the column and the field, and `--set key=value` overrides applied without editing a file.

use serde::de::DeserializeOwned;
use serde::Serialize;

/// A scene that could not be read, parsed or validated.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{file}:{line}:{col}: {message}{}", field.as_ref().map(|f| format!(" (field `{f}`)")).unwrap_or_default())]
    Parse {
        file: String,
        line: usize,
        col: usize,
        field: Option<String>,
        message: String,
    },
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: --set {key}: {message}")]
    Override {
        file: String,
        key: String,
        message: String,
    },
    #[error("{file}:{}: field `{field}`: {message}", line.map_or("?".to_string(), |l| l.to_string()))]
    Invalid {
        file: String,
        /// Where the field is written (None: not in the file, e.g. a default value).
        line: Option<usize>,
        field: String,
        message: String,
    },
}

/// Parse `text` (read from `file`) as T. Unknown and missing fields are errors when T's serde
/// derive says so (`deny_unknown_fields`, no defaults).
pub fn parse_ron<T: DeserializeOwned>(file: &str, text: &str) -> Result<T, SceneError> {
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES)
        .from_str(text)
        .map_err(|e: ron::error::SpannedError| {
            let field = match &e.code {
                ron::Error::NoSuchStructField { found, .. } => Some(found.clone()),
                ron::Error::MissingStructField { field, .. } => Some(field.to_string()),
                ron::Error::DuplicateStructField { field, .. } => Some(field.to_string()),
                _ => field_before(text, e.span.start.line, e.span.start.col),
            };
            SceneError::Parse {
                file: file.to_string(),
                line: e.span.start.line,
                col: e.span.start.col,
                field,
                message: e.code.to_string(),
            }
        })
}

/// The line (from 1) where a field, given as a dotted path with optional list indices
/// (`geometric.dx`, `blocks[1].max`), is written in `text`: each name is looked for after the
/// previous one, and `name[i]` skips to the (i+1)-th occurrence of the name that follows it.
/// None if the path cannot be followed (a field left at its default, a value set by `--set`
/// on a key the file does not write).
pub fn field_line(text: &str, field: &str) -> Option<usize> {
    // Comments blanked out (same length), so that a word in one is not taken for a field.
    let cleaned: String = text
        .lines()
        .map(|l| match l.find("//") {
            Some(i) => format!("{}{}", &l[..i], " ".repeat(l.len() - i)),
            None => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let find_name = |from: usize, name: &str| -> Option<usize> {
        let bytes = cleaned.as_bytes();
        let mut start = from;
        while let Some(k) = cleaned[start..].find(name) {
            let i = start + k;
            let before_ok =
                i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_');
            let rest = cleaned[i + name.len()..].trim_start_matches([' ', '\t']);
            if before_ok && rest.starts_with(':') {
                return Some(i);
            }
            start = i + name.len();
        }
        None
    };
    let parts: Vec<&str> = field.split('.').collect();
    let mut pos = 0;
    let mut skip = 0usize;
    for part in parts {
        let (name, index) = match part.split_once('[') {
            Some((n, i)) => (n, i.trim_end_matches(']').parse::<usize>().ok()),
            None => (part, None),
        };
        for _ in 0..=skip {
            pos = find_name(pos, name)? + name.len();
        }
        skip = index.unwrap_or(0);
    }
    Some(cleaned[..pos].matches('\n').count() + 1)
}

/// The last `name:` written before (line, col), i.e. the field whose value failed to parse.
fn field_before(text: &str, line: usize, col: usize) -> Option<String> {
    let mut upto = String::new();
    for (i, l) in text.lines().enumerate() {
        if i + 1 < line {
            upto.push_str(l);
            upto.push('\n');
        } else if i + 1 == line {
            upto.extend(l.chars().take(col.saturating_sub(1)));
            break;
        }
    }
    // Drop comments so that a `word:` inside one is not taken for a field.
    let cleaned: String = upto
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n");
    let bytes = cleaned.as_bytes();
    let mut i = bytes.len();
    while i > 0 {
        i -= 1;
        if bytes[i] == b':' {
            let mut j = i;
            while j > 0 && bytes[j - 1] == b' ' {
                j -= 1;
            }
            let end = j;
            while j > 0 && (bytes[j - 1].is_ascii_alphanumeric() || bytes[j - 1] == b'_') {
                j -= 1;
            }
            if j < end {
                return Some(cleaned[j..end].to_string());
            }
        }
    }
    None
}

/// Read and parse a scene file.
pub fn load_ron<T: DeserializeOwned>(path: &std::path::Path) -> Result<(T, String), SceneError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
        file: file.clone(),
        source,
    })?;
    let v = parse_ron(&file, &text)?;
    Ok((v, text))
}

/// Apply `key=value` overrides to `value`, one after the other. A key is a field name that
/// occurs exactly once in the scene (`n_p`), or a dotted path or the unique end of one
/// (`case.dam_break.fluid.nu`, `fluid.nu`); the value is written as the scene file writes it
/// (RON: `70`, `true`, `quintic`, `sound_speed(62.6)`, `dynamic(layers: 1)`, `(0.0, -9.81)`)
/// or as JSON (`{"sound_speed": 62.6}`). A bare name also selects an enum variant that has
/// fields, with their defaults (`boundary=dynamic`). Each override is checked against the
/// scene's types before the next is applied, so an error names its key.
pub fn apply_overrides<T: Serialize + DeserializeOwned>(
    file: &str,
    value: &T,
    sets: &[(String, String)],
) -> Result<T, SceneError> {
    let to_tree = |v: &T| {
        serde_json::to_value(v).map_err(|e| SceneError::Override {
            file: file.into(),
            key: String::new(),
            message: e.to_string(),
        })
    };
    let mut tree = to_tree(value)?;
    let mut typed: Option<T> = None;
    for (key, raw) in sets {
        let err = |message: String| SceneError::Override {
            file: file.into(),
            key: key.clone(),
            message,
        };
        // JSON, else RON, else the text itself (a string field takes any text).
        let (new, not_ron) = match serde_json::from_str(raw) {
            Ok(v) => (v, None),
            Err(_) => match crate::ron_value::ron_to_json(raw) {
                Ok(v) => (v, None),
                Err(m) => (serde_json::Value::String(raw.clone()), Some(m)),
            },
        };
        let parts: Vec<&str> = key.split('.').collect();
        let mut paths = Vec::new();
        find_key(&tree, &parts, &mut Vec::new(), &mut paths);
        match paths.len() {
            0 => {
                let mut all = Vec::new();
                leaf_keys(&tree, &mut all);
                all.sort();
                all.dedup();
                return Err(err(format!(
                    "no such field; fields are: {}",
                    all.join(", ")
                )));
            }
            1 => {}
            _ => {
                let names: Vec<String> = paths.iter().map(|p| p.join(".")).collect();
                return Err(err(format!("ambiguous; use one of {}", names.join(", "))));
            }
        }
        let with = |v: serde_json::Value| -> Result<T, String> {
            let mut t = tree.clone();
            let slot = paths[0]
                .iter()
                .try_fold(&mut t, |node, part| node.get_mut(part.as_str()))
                .ok_or_else(|| "no such field".to_string())?;
            *slot = v;
            serde_json::from_value(t).map_err(|e| e.to_string())
        };
        let result = match with(new.clone()) {
            Ok(t) => Ok(t),
            // A bare name of a variant with fields: the variant with its defaults.
            Err(first) => match &new {
                serde_json::Value::String(name) if is_name(name) => {
                    let mut m = serde_json::Map::new();
                    m.insert(name.clone(), serde_json::Value::Object(Default::default()));
                    with(serde_json::Value::Object(m)).map_err(|_| first)
                }
                _ => Err(first),
            },
        };
        let t = result.map_err(|m| match &not_ron {
            Some(why) => err(format!("`{raw}` is not a value ({why}): {m}")),
            None => err(m),
        })?;
        // The typed value again as a tree: the defaults of what was just set become keys that a
        // later override can name.
        tree = to_tree(&t)?;
        typed = Some(t);
    }
    match typed {
        Some(t) => Ok(t),
        None => serde_json::from_value(tree).map_err(|e| SceneError::Override {
            file: file.into(),
            key: String::new(),
            message: e.to_string(),
        }),
    }
}

/// Whether `s` is a plain name (a unit or struct variant written bare).
fn is_name(s: &str) -> bool {
    s.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Every path in `v` that ends with the parts of a key.
fn find_key(
    v: &serde_json::Value,
    key: &[&str],
    path: &mut Vec<String>,
    out: &mut Vec<Vec<String>>,
) {
    if let serde_json::Value::Object(map) = v {
        for (k, child) in map {
            path.push(k.clone());
            if path.len() >= key.len()
                && path[path.len() - key.len()..]
                    .iter()
                    .zip(key)
                    .all(|(a, b)| a == b)
            {
                out.push(path.clone());
            }
            find_key(child, key, path, out);
            path.pop();
        }
    }
}

fn leaf_keys(v: &serde_json::Value, out: &mut Vec<String>) {
    if let serde_json::Value::Object(map) = v {
        for (k, child) in map {
            out.push(k.clone());
            leaf_keys(child, out);
        }
    }
}

/// Parse `key=value`.
pub fn parse_set(s: &str) -> Result<(String, String), String> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}`: expected key=value"))?;
    if k.trim().is_empty() {
        return Err(format!("`{s}`: empty key"));
    }
    Ok((k.trim().to_string(), v.trim().to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Serialize, Deserialize, Debug, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Inner {
        n_p: u32,
        kernel: String,
    }
    #[derive(Serialize, Deserialize, Debug, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Outer {
        name: String,
        inner: Inner,
        dt: f64,
    }

    #[test]
    fn field_line_follows_dotted_paths_and_list_indices() {
        let text = "Scene(\n    // dx: in a comment\n    a: (\n        dx: 1.0,\n    ),\n    blocks: [\n        (min: (0, 0), max: (1, 1)),\n        (min: (2, 2),\n         max: (3, 3)),\n    ],\n    dx: 2.0,\n)";
        assert_eq!(field_line(text, "a.dx"), Some(4));
        assert_eq!(field_line(text, "blocks[0].min"), Some(7));
        assert_eq!(field_line(text, "blocks[1].min"), Some(8));
        assert_eq!(field_line(text, "blocks[1].max"), Some(9));
        assert_eq!(field_line(text, "blocks"), Some(6));
        // The first `dx:` outside a comment.
        assert_eq!(field_line(text, "dx"), Some(4));
        assert_eq!(field_line(text, "blocks[2].min"), None);
        assert_eq!(field_line(text, "nowhere"), None);
    }

    #[test]
    fn malformed_file_gives_line_and_column() {
        let text = "Outer(\n  name: \"a\",\n  inner: (n_p: 5, kernel: \"c\"),\n  dt: oops,\n)";
        match parse_ron::<Outer>("x.ron", text).unwrap_err() {
            SceneError::Parse {
                line, col, field, ..
            } => {
                assert_eq!(line, 4);
                assert!((5..=7).contains(&col), "col {col}");
                assert_eq!(field.as_deref(), Some("dt"));
            }
            e => panic!("{e}"),
        }
    }

    #[test]
    fn unknown_and_missing_fields_are_named() {
        let unknown = "Outer(name: \"a\", inner: (n_p: 5, kernel: \"c\", speed: 3), dt: 1.0)";
        let e = parse_ron::<Outer>("x.ron", unknown).unwrap_err();
        assert!(
            matches!(&e, SceneError::Parse { field: Some(f), line: 1, .. } if f == "speed"),
            "{e}"
        );
        let missing = "Outer(name: \"a\", inner: (kernel: \"c\"), dt: 1.0)";
        let e = parse_ron::<Outer>("x.ron", missing).unwrap_err();
        assert!(
            matches!(&e, SceneError::Parse { field: Some(f), .. } if f == "n_p"),
            "{e}"
        );
        assert!(e.to_string().starts_with("x.ron:1:"), "{e}");
    }

    #[test]
    fn overrides_by_name_and_path() {
        let o = Outer {
            name: "a".into(),
            inner: Inner {
                n_p: 5,
                kernel: "c".into(),
            },
            dt: 1.0,
        };
        let sets = vec![
            ("n_p".to_string(), "70".to_string()),
            ("inner.kernel".to_string(), "quintic".to_string()),
        ];
        let p = apply_overrides("x.ron", &o, &sets).unwrap();
        assert_eq!(p.inner.n_p, 70);
        assert_eq!(p.inner.kernel, "quintic");
        let bad = apply_overrides("x.ron", &o, &[("speed".into(), "1".into())]).unwrap_err();
        assert!(bad.to_string().contains("no such field"), "{bad}");
        let wrong_type = apply_overrides("x.ron", &o, &[("dt".into(), "fast".into())]).unwrap_err();
        assert!(wrong_type.to_string().contains("dt"), "{wrong_type}");
    }
}
