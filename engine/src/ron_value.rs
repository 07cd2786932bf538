//! A value written as a scene file writes it (RON) read into the JSON tree that `--set`
//! overrides edit, keeping the names of enum variants: `sound_speed(62.6)` becomes
//! `{"sound_speed": 62.6}`, `dynamic(layers: 2)` becomes `{"dynamic": {"layers": 2}}`, a bare
//! `quintic` becomes `"quintic"`, as serde's externally tagged JSON form has them. (RON's own
//! value type drops variant names, so it cannot carry an enum into the tree.)

use serde_json::{Map, Number, Value};

/// The JSON form of one RON value, or why it is not one.
pub fn ron_to_json(text: &str) -> Result<Value, String> {
    let mut p = Parser {
        s: text.as_bytes(),
        i: 0,
    };
    let v = p.value()?;
    p.space();
    if p.i < p.s.len() {
        return Err(format!(
            "unexpected `{}` after the value",
            &text[p.i..].chars().take(10).collect::<String>()
        ));
    }
    Ok(v)
}

struct Parser<'a> {
    s: &'a [u8],
    i: usize,
}

impl Parser<'_> {
    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }

    /// Skip white space and `//` comments.
    fn space(&mut self) {
        while let Some(c) = self.peek() {
            if c.is_ascii_whitespace() {
                self.i += 1;
            } else if self.s[self.i..].starts_with(b"//") {
                while self.peek().is_some_and(|c| c != b'\n') {
                    self.i += 1;
                }
            } else {
                break;
            }
        }
    }

    fn expect(&mut self, c: u8) -> Result<(), String> {
        self.space();
        if self.peek() == Some(c) {
            self.i += 1;
            Ok(())
        } else {
            Err(format!(
                "expected `{}` at character {}",
                c as char,
                self.i + 1
            ))
        }
    }

    fn ident(&mut self) -> Option<String> {
        let start = self.i;
        while self
            .peek()
            .is_some_and(|c| c.is_ascii_alphanumeric() || c == b'_')
        {
            self.i += 1;
        }
        (self.i > start).then(|| String::from_utf8_lossy(&self.s[start..self.i]).into_owned())
    }

    fn value(&mut self) -> Result<Value, String> {
        self.space();
        match self.peek() {
            None => Err("a value is missing".into()),
            Some(b'"') => self.string().map(Value::String),
            Some(b'[') => {
                self.i += 1;
                let items = self.list(b']')?;
                Ok(Value::Array(items))
            }
            Some(b'{') => {
                self.i += 1;
                self.map()
            }
            Some(b'(') => {
                self.i += 1;
                self.group()
            }
            Some(c) if c == b'-' || c == b'+' || c == b'.' || c.is_ascii_digit() => self.number(),
            Some(c) if c.is_ascii_alphabetic() || c == b'_' => {
                let name = self.ident().expect("starts with a letter");
                self.space();
                let called = self.peek() == Some(b'(');
                match name.as_str() {
                    "true" if !called => Ok(Value::Bool(true)),
                    "false" if !called => Ok(Value::Bool(false)),
                    "None" if !called => Ok(Value::Null),
                    // Scene files write a struct or tuple in `Some(...)` without its own
                    // parentheses, as a variant's content.
                    "Some" if called => {
                        self.i += 1;
                        self.group()
                    }
                    _ if called => {
                        // A variant with content: its fields, one value (a newtype) or several.
                        self.i += 1;
                        let inner = self.group()?;
                        let mut m = Map::new();
                        m.insert(name, inner);
                        Ok(Value::Object(m))
                    }
                    _ => Ok(Value::String(name)),
                }
            }
            Some(c) => Err(format!("`{}` cannot start a value", c as char)),
        }
    }

    /// After `(`: `name: value, ...` (a struct: an object), `()` (a struct with no fields
    /// given: an empty object), one value (itself) or several (an array).
    fn group(&mut self) -> Result<Value, String> {
        self.space();
        if self.peek() == Some(b')') {
            self.i += 1;
            return Ok(Value::Object(Map::new()));
        }
        // A field name is an identifier followed by `:`.
        let save = self.i;
        if let Some(name) = self.ident() {
            self.space();
            if self.peek() == Some(b':') {
                self.i = save;
                let _ = name;
                return self.fields();
            }
        }
        self.i = save;
        let mut items = self.list(b')')?;
        Ok(if items.len() == 1 {
            items.pop().expect("one item")
        } else {
            Value::Array(items)
        })
    }

    /// `name: value, ...)` into an object.
    fn fields(&mut self) -> Result<Value, String> {
        let mut m = Map::new();
        loop {
            self.space();
            if self.peek() == Some(b')') {
                self.i += 1;
                return Ok(Value::Object(m));
            }
            let name = self
                .ident()
                .ok_or_else(|| format!("expected a field name at character {}", self.i + 1))?;
            self.expect(b':')?;
            let v = self.value()?;
            m.insert(name, v);
            self.space();
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(b')') => {}
                _ => return Err(format!("expected `,` or `)` at character {}", self.i + 1)),
            }
        }
    }

    /// Values up to `close`, comma-separated (a trailing comma allowed).
    fn list(&mut self, close: u8) -> Result<Vec<Value>, String> {
        let mut items = Vec::new();
        loop {
            self.space();
            if self.peek() == Some(close) {
                self.i += 1;
                return Ok(items);
            }
            items.push(self.value()?);
            self.space();
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(c) if c == close => {}
                _ => {
                    return Err(format!(
                        "expected `,` or `{}` at character {}",
                        close as char,
                        self.i + 1
                    ))
                }
            }
        }
    }

    /// After `{`: `key: value, ...}` with string or name keys.
    fn map(&mut self) -> Result<Value, String> {
        let mut m = Map::new();
        loop {
            self.space();
            if self.peek() == Some(b'}') {
                self.i += 1;
                return Ok(Value::Object(m));
            }
            let key = match self.peek() {
                Some(b'"') => self.string()?,
                _ => self
                    .ident()
                    .ok_or_else(|| format!("expected a key at character {}", self.i + 1))?,
            };
            self.expect(b':')?;
            let v = self.value()?;
            m.insert(key, v);
            self.space();
            match self.peek() {
                Some(b',') => self.i += 1,
                Some(b'}') => {}
                _ => return Err(format!("expected `,` or `}}` at character {}", self.i + 1)),
            }
        }
    }

    fn string(&mut self) -> Result<String, String> {
        self.i += 1; // the opening quote
        let mut out = String::new();
        let mut chars = std::str::from_utf8(&self.s[self.i..])
            .map_err(|e| e.to_string())?
            .char_indices();
        while let Some((k, c)) = chars.next() {
            match c {
                '"' => {
                    self.i += k + 1;
                    return Ok(out);
                }
                '\\' => match chars.next() {
                    Some((_, 'n')) => out.push('\n'),
                    Some((_, 't')) => out.push('\t'),
                    Some((_, c)) => out.push(c),
                    None => break,
                },
                c => out.push(c),
            }
        }
        Err("a string is not closed".into())
    }

    fn number(&mut self) -> Result<Value, String> {
        let start = self.i;
        while self
            .peek()
            .is_some_and(|c| c.is_ascii_alphanumeric() || matches!(c, b'.' | b'-' | b'+' | b'_'))
        {
            self.i += 1;
        }
        let text: String = String::from_utf8_lossy(&self.s[start..self.i]).replace('_', "");
        let text = text.trim_start_matches('+');
        if let Ok(n) = text.parse::<i64>() {
            return Ok(Value::Number(n.into()));
        }
        if let Ok(n) = text.parse::<u64>() {
            return Ok(Value::Number(n.into()));
        }
        let x: f64 = text
            .parse()
            .map_err(|_| format!("`{text}` is not a number"))?;
        Number::from_f64(x)
            .map(Value::Number)
            .ok_or_else(|| format!("`{text}`: a setting must be a finite number"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn variants_keep_their_names() {
        assert_eq!(
            ron_to_json("sound_speed(62.6)").unwrap(),
            json!({"sound_speed": 62.6})
        );
        assert_eq!(
            ron_to_json("dynamic(layers: 2, density: ghost_node)").unwrap(),
            json!({"dynamic": {"layers": 2, "density": "ghost_node"}})
        );
        assert_eq!(ron_to_json("dynamic()").unwrap(), json!({"dynamic": {}}));
        assert_eq!(ron_to_json("quintic").unwrap(), json!("quintic"));
        assert_eq!(
            ron_to_json("ten_times_max_speed").unwrap(),
            json!("ten_times_max_speed")
        );
    }

    #[test]
    fn plain_values_lists_tuples_and_options() {
        assert_eq!(ron_to_json("70").unwrap(), json!(70));
        assert_eq!(ron_to_json("-1e-3").unwrap(), json!(-1e-3));
        assert_eq!(ron_to_json("true").unwrap(), json!(true));
        assert_eq!(ron_to_json("(0.0, -9.81)").unwrap(), json!([0.0, -9.81]));
        assert_eq!(ron_to_json("[0.02, 0.01,]").unwrap(), json!([0.02, 0.01]));
        assert_eq!(
            ron_to_json("Some((x: 0.2, half_width: 0.1))").unwrap(),
            json!({"x": 0.2, "half_width": 0.1})
        );
        assert_eq!(ron_to_json("None").unwrap(), json!(null));
        assert_eq!(ron_to_json("\"a \\\" b\"").unwrap(), json!("a \" b"));
        assert_eq!(
            ron_to_json("[(x: 1.0, half_width: 0.1), (x: 2.0, half_width: 0.1)]").unwrap(),
            json!([{"x": 1.0, "half_width": 0.1}, {"x": 2.0, "half_width": 0.1}])
        );
    }

    #[test]
    fn malformed_values_are_errors() {
        for bad in ["sound_speed(62.6", "(a: 1,, )", "1.2.3", "[1 2]", "", "x y"] {
            assert!(ron_to_json(bad).is_err(), "{bad}");
        }
    }
}
