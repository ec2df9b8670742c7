//! The map_server YAML file: its schema ([`MapYaml`]) and reader.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{yaml_err, MAX_SIDE};
use crate::error::Result;

/// How pixel values become occupancy (the YAML's `mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum MapMode {
    /// Occupied, free or unknown by the two thresholds (ROS's default).
    #[default]
    Trinary,
    /// As trinary, and pixels that are not fully opaque are unknown.
    Scale,
    /// The 8-bit value is the occupancy in percent (> 100: unknown).
    Raw,
}

/// The metadata of a map_server YAML file, checked: `resolution` in [1e-4, 1000] m/px,
/// thresholds in [0, 1] with `free_thresh ≤ occupied_thresh`, finite origin, yaw 0.
#[derive(Debug, Clone, PartialEq)]
pub struct MapYaml {
    /// The image file as written (relative paths are relative to the YAML's directory).
    pub image: String,
    /// Metres per pixel.
    pub resolution: f64,
    /// Pose `[x, y, yaw]` of the lower-left pixel's lower-left corner in the map frame.
    pub origin: [f64; 3],
    /// Occupancy probability above which a pixel is occupied.
    pub occupied_thresh: f64,
    /// Occupancy probability below which a pixel is free.
    pub free_thresh: f64,
    /// Whether white means occupied.
    pub negate: bool,
    /// Interpretation of pixel values.
    pub mode: MapMode,
}

impl MapYaml {
    /// The image's path: `image` if absolute, else relative to the directory of `yaml_path`.
    pub fn image_path(&self, yaml_path: &Path) -> PathBuf {
        let image = Path::new(&self.image);
        if image.is_absolute() {
            image.to_path_buf()
        } else {
            yaml_path.parent().unwrap_or_else(|| Path::new("")).join(image)
        }
    }
}

/// A scalar as written: its text, quotes removed and escapes resolved (YAML would type a quoted
/// `"0.05"` as a string; yaml-cpp, which ROS uses, converts it anyway, and so does this reader).
#[derive(Debug, Clone)]
struct Scalar {
    text: String,
}

/// The value of a top-level key.
#[derive(Debug, Clone)]
enum Value {
    Scalar(Scalar),
    List(Vec<Scalar>),
    /// Something this reader does not interpret (a mapping, a nested list, a block scalar, …);
    /// fine for unknown keys, a type error for known ones.
    Other(&'static str),
}

impl Value {
    fn kind(&self) -> &'static str {
        match self {
            Value::Scalar(_) => "a scalar",
            Value::List(_) => "a list",
            Value::Other(kind) => kind,
        }
    }
}

#[derive(Debug)]
struct Entry {
    key: String,
    value: Value,
}

/// Scanner state carried across the lines of one entry.
#[derive(Debug, Clone, Copy, Default)]
struct ScanState {
    quote: Option<char>,
    /// `[` / `{` nesting depth outside quotes.
    depth: usize,
}

/// Removes a trailing comment (a `#` outside quotes at the start or after whitespace) and tracks
/// quotes and brackets. `state` carries over to the next line of the same entry.
fn strip_comment(line: &str, state: &mut ScanState) -> String {
    let mut out = String::with_capacity(line.len());
    let mut prev_space = true;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match state.quote {
            Some('"') => {
                out.push(c);
                if c == '\\' {
                    if let Some(n) = chars.next() {
                        out.push(n);
                    }
                } else if c == '"' {
                    state.quote = None;
                }
            }
            Some(_) => {
                out.push(c);
                if c == '\'' {
                    if chars.peek() == Some(&'\'') {
                        out.push(chars.next().unwrap_or('\''));
                    } else {
                        state.quote = None;
                    }
                }
            }
            None => {
                if c == '#' && prev_space {
                    break;
                }
                match c {
                    '"' | '\'' if prev_space || matches!(out.chars().last(), Some('[' | '{' | ',' | ':')) => state.quote = Some(c),
                    // Brackets open a flow collection only at the start of a value (or inside
                    // one): `map[1].pgm` is a plain scalar.
                    '[' | '{' if state.depth > 0 || out.trim().is_empty() => state.depth += 1,
                    ']' | '}' => state.depth = state.depth.saturating_sub(1),
                    _ => {}
                }
                out.push(c);
            }
        }
        prev_space = c.is_whitespace();
    }
    out
}

fn indentation(line: &str) -> usize {
    line.chars().take_while(|c| *c == ' ' || *c == '\t').count()
}

/// Parses a quoted scalar at the start of `s`; returns its text and the rest after the closing
/// quote.
fn parse_quoted(s: &str) -> std::result::Result<(String, &str), String> {
    let mut chars = s.char_indices();
    let Some((_, q)) = chars.next() else { return Err("empty value".into()) };
    let mut out = String::new();
    while let Some((i, c)) = chars.next() {
        if c == q {
            if q == '\'' && s[i + 1..].starts_with('\'') {
                chars.next();
                out.push('\'');
                continue;
            }
            return Ok((out, &s[i + 1..]));
        }
        if q == '"' && c == '\\' {
            let Some((_, e)) = chars.next() else { break };
            let hex = |chars: &mut std::str::CharIndices, n: usize| -> std::result::Result<char, String> {
                let digits: String = (0..n).filter_map(|_| chars.next().map(|(_, c)| c)).collect();
                u32::from_str_radix(&digits, 16)
                    .ok()
                    .filter(|_| digits.len() == n)
                    .and_then(char::from_u32)
                    .ok_or_else(|| format!("bad escape `\\{e}{digits}` in a quoted string"))
            };
            out.push(match e {
                'n' => '\n',
                't' => '\t',
                'r' => '\r',
                '0' => '\0',
                ' ' => ' ',
                '"' => '"',
                '\\' => '\\',
                '/' => '/',
                'x' => hex(&mut chars, 2)?,
                'u' => hex(&mut chars, 4)?,
                'U' => hex(&mut chars, 8)?,
                other => return Err(format!("unknown escape `\\{other}` in a quoted string")),
            });
            continue;
        }
        out.push(c);
    }
    Err("unterminated quoted string".into())
}

/// Parses one scalar (plain or quoted) that must make up all of `s`.
fn parse_scalar(s: &str) -> std::result::Result<Value, String> {
    let s = s.trim();
    let s = strip_tag(s);
    if s.starts_with('"') || s.starts_with('\'') {
        let (text, rest) = parse_quoted(s)?;
        if !rest.trim().is_empty() {
            return Err(format!("unexpected `{}` after the quoted string", rest.trim()));
        }
        return Ok(Value::Scalar(Scalar { text }));
    }
    Ok(match s.chars().next() {
        Some('[') => match parse_flow_list(s)? {
            Some(items) => Value::List(items),
            None => Value::Other("a nested list"),
        },
        Some('{') => Value::Other("a mapping"),
        Some('|' | '>') => Value::Other("a block scalar"),
        Some('&' | '*') => Value::Other("an anchor or alias"),
        Some('-') if s == "-" || s.starts_with("- ") => Value::Other("a list item"),
        _ if s.contains(": ") || s.ends_with(':') => Value::Other("a mapping"),
        _ => Value::Scalar(Scalar { text: s.to_string() }),
    })
}

/// Drops a leading type tag (`!!float 0.05`, `!!str a.pgm`): tags only name the type we infer.
fn strip_tag(s: &str) -> &str {
    if s.starts_with('!') {
        s.split_once(char::is_whitespace).map(|(_, rest)| rest.trim_start()).unwrap_or("")
    } else {
        s
    }
}

/// Parses a flow list `[a, "b", c]` of scalars; `Ok(None)` for a list that nests collections.
fn parse_flow_list(s: &str) -> std::result::Result<Option<Vec<Scalar>>, String> {
    let mut rest = s.strip_prefix('[').ok_or("expected `[`")?;
    let mut items = Vec::new();
    loop {
        rest = rest.trim_start();
        if let Some(after) = rest.strip_prefix(']') {
            if !after.trim().is_empty() {
                return Err(format!("unexpected `{}` after the list", after.trim()));
            }
            return Ok(Some(items));
        }
        let item;
        if rest.starts_with('"') || rest.starts_with('\'') {
            let (text, after) = parse_quoted(rest)?;
            item = text;
            rest = after.trim_start();
        } else if rest.starts_with('[') || rest.starts_with('{') {
            return Ok(None);
        } else {
            let end = rest.find([',', ']', '[', '{', '}']).ok_or("unclosed `[`")?;
            let text = strip_tag(rest[..end].trim());
            if text.is_empty() {
                return Err("empty list item".into());
            }
            item = text.to_string();
            rest = &rest[end..];
        }
        items.push(Scalar { text: item });
        if let Some(after) = rest.strip_prefix(',') {
            rest = after;
        } else if !rest.starts_with(']') {
            return Err(match rest.chars().next() {
                Some(c) => format!("expected `,` or `]` in the list, got `{c}`"),
                None => "unclosed `[`".into(),
            });
        }
    }
}

/// Splits `key: value` at the first `:` followed by whitespace or the end of the line.
fn split_key(content: &str) -> Option<(String, &str)> {
    if content.starts_with('"') || content.starts_with('\'') {
        let (key, rest) = parse_quoted(content).ok()?;
        let rest = rest.trim_start().strip_prefix(':')?;
        if !(rest.is_empty() || rest.starts_with(char::is_whitespace)) {
            return None;
        }
        return Some((key, rest));
    }
    let bytes = content.as_bytes();
    let pos = (0..bytes.len()).find(|&i| bytes[i] == b':' && bytes.get(i + 1).is_none_or(|b| b.is_ascii_whitespace()))?;
    let key = content[..pos].trim_end();
    if key.is_empty() {
        return None;
    }
    Some((key.to_string(), &content[pos + 1..]))
}

/// Reads the top-level `key: value` entries of a flat YAML mapping.
fn parse_entries(text: &str, file: &str) -> Result<Vec<Entry>> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines: Vec<&str> = text.split('\n').map(|l| l.strip_suffix('\r').unwrap_or(l)).collect();
    let mut entries: Vec<Entry> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let mut base: Option<usize> = None;
    let mut seen_document_start = false;
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        let line_no = i + 1;
        i += 1;
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        if base.is_none() && trimmed.starts_with('%') {
            continue; // a directive such as `%YAML 1.2`
        }
        if trimmed == "---" || trimmed.starts_with("--- ") {
            if entries.is_empty() && !seen_document_start {
                seen_document_start = true;
                continue;
            }
            return Err(yaml_err(file, format!("line {line_no}"), "a second YAML document is not supported"));
        }
        if trimmed == "..." {
            break; // end of the document
        }
        let indent = indentation(line);
        let base_indent = *base.get_or_insert(indent);
        if indent != base_indent {
            return Err(yaml_err(
                file,
                format!("line {line_no}"),
                format!("indented by {indent}, but the keys above are indented by {base_indent}"),
            ));
        }
        let content = &line[indent..];
        if content == "-" || content.starts_with("- ") {
            return Err(yaml_err(file, format!("line {line_no}"), "expected a mapping of `key: value` lines, got a list item"));
        }
        let Some((key, rest)) = split_key(content) else {
            let shown: String = content.chars().take(40).collect();
            return Err(yaml_err(file, format!("line {line_no}"), format!("expected `key: value`, got `{shown}`")));
        };
        // The value: the rest of this line plus every following line that is indented deeper,
        // or that continues an open quote or bracket.
        let mut state = ScanState::default();
        let inline = strip_comment(rest, &mut state).trim().to_string();
        let mut continuation: Vec<String> = Vec::new();
        while i < lines.len() {
            let next = lines[i];
            let open = state.quote.is_some() || state.depth > 0;
            if !open {
                let t = next.trim();
                if t.is_empty() || t.starts_with('#') {
                    i += 1;
                    continue;
                }
                if indentation(next) <= base_indent {
                    break;
                }
            }
            let piece = strip_comment(next, &mut state);
            let piece = piece.trim();
            if !piece.is_empty() {
                continuation.push(piece.to_string());
            }
            i += 1;
        }
        if state.quote.is_some() {
            return Err(yaml_err(file, &key, "unterminated quoted string"));
        }
        if state.depth > 0 {
            return Err(yaml_err(file, &key, "unclosed `[` or `{`"));
        }
        let value = if inline.is_empty() && !continuation.is_empty() && continuation.iter().all(|p| p == "-" || p.starts_with("- ")) {
            // A block list: one `- item` per line.
            let mut items = Vec::new();
            let mut nested = false;
            for p in &continuation {
                match parse_scalar(p[1..].trim()).map_err(|r| yaml_err(file, &key, r))? {
                    Value::Scalar(s) => items.push(s),
                    _ => nested = true,
                }
            }
            if nested {
                Value::Other("a list of collections")
            } else {
                Value::List(items)
            }
        } else {
            let mut joined = inline;
            for p in &continuation {
                if !joined.is_empty() {
                    joined.push(' ');
                }
                joined.push_str(p);
            }
            if joined.is_empty() {
                Value::Other("an empty value")
            } else {
                parse_scalar(&joined).map_err(|r| yaml_err(file, &key, r))?
            }
        };
        if !seen.insert(key.clone()) {
            return Err(yaml_err(file, &key, "duplicate key"));
        }
        entries.push(Entry { key, value });
    }
    Ok(entries)
}

fn parse_number(text: &str) -> Option<f64> {
    let t = text.trim();
    // YAML numbers only: Rust alone would also take `inf`, `nan` and `infinity`.
    let valid = !t.is_empty()
        && t.chars().all(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | 'E' | '+' | '-'))
        && t.chars().any(|c| c.is_ascii_digit());
    if !valid {
        return None;
    }
    t.parse::<f64>().ok()
}

fn show(text: &str) -> String {
    let shown: String = text.chars().take(40).collect();
    if shown.len() < text.len() {
        format!("`{shown}…`")
    } else {
        format!("`{shown}`")
    }
}

/// Typed access to the parsed entries, with errors naming the file and the key.
struct Fields<'a> {
    file: &'a str,
    entries: Vec<Entry>,
}

impl Fields<'_> {
    fn get(&self, key: &str) -> Option<&Value> {
        self.entries.iter().find(|e| e.key == key).map(|e| &e.value)
    }

    fn required(&self, key: &str) -> Result<&Value> {
        self.get(key).ok_or_else(|| yaml_err(self.file, key, "missing (map_server requires it)"))
    }

    fn scalar<'v>(&self, key: &str, value: &'v Value, what: &str) -> Result<&'v Scalar> {
        match value {
            Value::Scalar(s) => Ok(s),
            other => Err(yaml_err(self.file, key, format!("expected {what}, got {}", other.kind()))),
        }
    }

    fn number(&self, key: &str) -> Result<f64> {
        let s = self.scalar(key, self.required(key)?, "a number")?;
        let v = parse_number(&s.text).ok_or_else(|| yaml_err(self.file, key, format!("expected a number, got {}", show(&s.text))))?;
        if !v.is_finite() {
            return Err(yaml_err(self.file, key, format!("must be finite, got {}", show(&s.text))));
        }
        Ok(v)
    }

    fn string(&self, key: &str) -> Result<String> {
        let s = self.scalar(key, self.required(key)?, "a file name")?;
        if s.text.trim().is_empty() {
            return Err(yaml_err(self.file, key, "must not be empty"));
        }
        Ok(s.text.clone())
    }

    fn bool(&self, key: &str) -> Result<bool> {
        let s = self.scalar(key, self.required(key)?, "0, 1, true or false")?;
        match s.text.as_str() {
            "0" | "false" | "False" | "FALSE" | "no" | "No" | "NO" | "off" | "Off" | "OFF" => Ok(false),
            "1" | "true" | "True" | "TRUE" | "yes" | "Yes" | "YES" | "on" | "On" | "ON" => Ok(true),
            other => Err(yaml_err(self.file, key, format!("expected 0, 1, true or false, got {}", show(other)))),
        }
    }

    fn numbers(&self, key: &str, expected: &str) -> Result<Vec<f64>> {
        let items = match self.required(key)? {
            Value::List(items) => items,
            other => return Err(yaml_err(self.file, key, format!("expected a list {expected}, got {}", other.kind()))),
        };
        items
            .iter()
            .enumerate()
            .map(|(i, s)| match parse_number(&s.text) {
                Some(v) if v.is_finite() => Ok(v),
                _ => Err(yaml_err(self.file, format!("{key}[{i}]"), format!("expected a finite number, got {}", show(&s.text)))),
            })
            .collect()
    }
}

/// Parses and checks a map_server YAML file's text; `origin` names it in errors.
///
/// Errors are [`Error::MapYaml`] naming `origin` and the key (or `line N` for a line that is not
/// `key: value`): missing required keys, values of the wrong type, numbers out of range.
pub fn parse_yaml(text: &str, origin: &str) -> Result<MapYaml> {
    let fields = Fields { file: origin, entries: parse_entries(text, origin)? };
    let file = origin;
    let image = fields.string("image")?;
    let resolution = fields.number("resolution")?;
    if !(1e-4..=1e3).contains(&resolution) {
        return Err(yaml_err(file, "resolution", format!("must be between 0.0001 and 1000 m/pixel, got {resolution}")));
    }
    let o = fields.numbers("origin", "[x, y, yaw]")?;
    let [x, y, yaw] = o[..] else {
        return Err(yaml_err(file, "origin", format!("expected a list [x, y, yaw] of 3 numbers, got {} numbers", o.len())));
    };
    if yaw.abs() > 1e-6 {
        return Err(yaml_err(
            file,
            "origin",
            format!("yaw {yaw} rad is not supported (navsim maps are axis-aligned; ROS costmaps ignore it too): save the map with yaw 0"),
        ));
    }
    // navsim works in f32: far from (0, 0) its coordinates get coarser than a fraction of a
    // pixel and walls would move.
    let reach = x.abs().max(y.abs()) + MAX_SIDE as f64 * resolution;
    if reach * f64::from(f32::EPSILON) * 100.0 > resolution {
        return Err(yaml_err(
            file,
            "origin",
            format!("({x}, {y}) is too far from (0, 0) for navsim's f32 coordinates at {resolution} m/pixel: shift the map frame"),
        ));
    }
    let occupied_thresh = fields.number("occupied_thresh")?;
    let free_thresh = fields.number("free_thresh")?;
    for (key, v) in [("occupied_thresh", occupied_thresh), ("free_thresh", free_thresh)] {
        if !(0.0..=1.0).contains(&v) {
            return Err(yaml_err(file, key, format!("must be between 0 and 1, got {v}")));
        }
    }
    if free_thresh > occupied_thresh {
        return Err(yaml_err(file, "free_thresh", format!("{free_thresh} is above occupied_thresh {occupied_thresh}")));
    }
    let negate = fields.bool("negate")?;
    let mode = match fields.get("mode") {
        None => MapMode::Trinary,
        Some(v) => {
            let s = fields.scalar("mode", v, "trinary, scale or raw")?;
            match s.text.to_ascii_lowercase().as_str() {
                "trinary" => MapMode::Trinary,
                "scale" => MapMode::Scale,
                "raw" => MapMode::Raw,
                _ => return Err(yaml_err(file, "mode", format!("expected trinary, scale or raw, got {}", show(&s.text)))),
            }
        }
    };
    Ok(MapYaml { image, resolution, origin: [x, y, yaw], occupied_thresh, free_thresh, negate, mode })
}
