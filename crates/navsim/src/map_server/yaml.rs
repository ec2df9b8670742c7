//! The map_server YAML file: its schema ([`MapYaml`]) and reader.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use yaml_rust2::parser::{Event, Parser};
use yaml_rust2::scanner::{ScanError, TScalarStyle};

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

/// A scalar as parsed: its text, quotes removed and escapes resolved. Its style is not kept:
/// YAML would type a quoted `"0.05"` as a string, but yaml-cpp, which ROS uses, converts it
/// anyway, and so do we.
#[derive(Debug, Clone)]
struct Scalar {
    text: String,
}

/// The value of a top-level key.
#[derive(Debug, Clone)]
enum Value {
    Scalar(Scalar),
    List(Vec<Scalar>),
    /// Something the schema has no use for (a mapping, a nested list, a block scalar, an alias,
    /// an empty value); fine under unknown keys, a type error under known ones.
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

/// One top-level `key: value` entry: its key, and its value or why the value did not parse.
#[derive(Debug)]
struct Entry {
    key: String,
    value: std::result::Result<Value, String>,
}

fn indentation(line: &str) -> usize {
    line.chars().take_while(|c| *c == ' ' || *c == '\t').count()
}

/// The key of a top-level line (`key: …`, `'key': …`, `"key": …`), as written, if it is one.
/// Used to name the entry when its value does not parse; yaml-rust2's key wins when it does.
fn line_key(content: &str) -> Option<String> {
    let bytes = content.as_bytes();
    let (key, after) = match bytes.first() {
        Some(&q @ (b'"' | b'\'')) => {
            let close = (1..bytes.len()).find(|&i| bytes[i] == q && bytes[i - 1] != b'\\')?;
            (&content[1..close], &content[close + 1..])
        }
        _ => {
            let pos = (0..bytes.len()).find(|&i| bytes[i] == b':' && bytes.get(i + 1).is_none_or(|b| b.is_ascii_whitespace()))?;
            (content[..pos].trim_end(), &content[pos..])
        }
    };
    let after = after.trim_start().strip_prefix(':')?;
    (!key.is_empty() && (after.is_empty() || after.starts_with(char::is_whitespace))).then(|| key.to_string())
}

/// Splits the text into its top-level entries: a line at the keys' indentation starts one, and
/// the deeper-indented lines after it continue it (YAML requires a value's continuation lines to
/// be indented deeper than its key). Each entry's text is then parsed on its own by yaml-rust2,
/// so that an error is reported under its key, and a value we do not read (under an unknown
/// key) cannot fail the file. Comments, `%` directives, a leading `---` and a closing `...` are
/// handled here; a second document is an error.
fn parse_entries(text: &str, file: &str) -> Result<Vec<Entry>> {
    // yaml-rust2 reads a byte-order mark as content.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let lines: Vec<&str> = text.split('\n').map(|l| l.strip_suffix('\r').unwrap_or(l)).collect();
    let mut entries: Vec<Entry> = Vec::new();
    let mut base: Option<usize> = None;
    let mut seen_document_start = false;
    let mut i = 0;
    while i < lines.len() {
        let (line, line_no) = (lines[i], i + 1);
        i += 1;
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') || (base.is_none() && trimmed.starts_with('%')) {
            continue;
        }
        if trimmed == "---" || trimmed.starts_with("--- ") {
            if entries.is_empty() && !seen_document_start {
                seen_document_start = true;
                continue;
            }
            return Err(yaml_err(file, format!("line {line_no}"), "a second YAML document is not supported"));
        }
        if trimmed == "..." {
            break; // the end of the document: what follows is not read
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
        let Some(key) = line_key(content) else {
            let shown: String = content.chars().take(40).collect();
            return Err(yaml_err(file, format!("line {line_no}"), format!("expected `key: value`, got `{shown}`")));
        };
        let first = i - 1;
        while i < lines.len() {
            let next = lines[i].trim();
            if !(next.is_empty() || next.starts_with('#')) && indentation(lines[i]) <= base_indent {
                break;
            }
            i += 1;
        }
        let entry = parse_entry(&lines[first..i].join("\n"), first, key);
        if entries.iter().any(|e| e.key == entry.key) {
            return Err(yaml_err(file, &entry.key, "duplicate key"));
        }
        entries.push(entry);
    }
    Ok(entries)
}

/// Parses one entry's text (`key: value` plus its continuation lines, which start at line
/// `first + 1` of the file) with yaml-rust2's event parser.
fn parse_entry(text: &str, first: usize, line_key: String) -> Entry {
    let mut parser = Parser::new_from_str(text);
    let mut events = Vec::new();
    let error = loop {
        match parser.next_token() {
            Ok((Event::StreamEnd, _)) => break None,
            Ok((event, _)) => events.push(event),
            Err(e) => break Some(e),
        }
    };
    // StreamStart, DocumentStart, MappingStart, the key, the value…, MappingEnd, DocumentEnd.
    let key = match events.get(3) {
        Some(Event::Scalar(key, ..)) => key.clone(),
        _ => line_key,
    };
    let value = match error {
        Some(e) => Err(explain(&e, &events, text, first)),
        None => match &events[..] {
            [Event::StreamStart, Event::DocumentStart, Event::MappingStart(..), _, value @ .., Event::MappingEnd, Event::DocumentEnd]
                if !value.is_empty() =>
            {
                Ok(value_of(value))
            }
            _ => Err("expected one `key: value` entry".into()),
        },
    };
    Entry { key, value }
}

/// The value of the events after the key (up to the mapping's end).
fn value_of(events: &[Event]) -> Value {
    let scalar = |text: &str, style: TScalarStyle, anchor: usize| match style {
        _ if anchor != 0 => Value::Other("an anchor or alias"),
        TScalarStyle::Literal | TScalarStyle::Folded => Value::Other("a block scalar"),
        TScalarStyle::Plain if text.is_empty() => Value::Other("an empty value"),
        _ => Value::Scalar(Scalar { text: text.to_string() }),
    };
    match events {
        [Event::Scalar(text, style, anchor, _)] => scalar(text, *style, *anchor),
        [Event::Alias(_)] => Value::Other("an anchor or alias"),
        [Event::MappingStart(..), ..] => Value::Other("a mapping"),
        [Event::SequenceStart(anchor, _), items @ .., Event::SequenceEnd] if *anchor == 0 => {
            let mut list = Vec::new();
            for item in items {
                match item {
                    Event::Scalar(text, style, anchor, _) => match scalar(text, *style, *anchor) {
                        Value::Scalar(s) => list.push(s),
                        _ => return Value::Other("a list of collections or aliases"),
                    },
                    Event::SequenceStart(..) => return Value::Other("a nested list"),
                    _ => return Value::Other("a list of collections or aliases"),
                }
            }
            Value::List(list)
        }
        _ => Value::Other("an anchor or alias"),
    }
}

/// Says what a yaml-rust2 error in an entry means in terms of the value (the parser's own
/// words follow, with the position in the file).
fn explain(e: &ScanError, events: &[Event], text: &str, first: usize) -> String {
    let info = e.info();
    let m = e.marker();
    let rest: String = text.get(m.index()..).unwrap_or("").lines().next().unwrap_or("").trim().chars().take(20).collect();
    // Open flow sequences at the error (the key's mapping is the one open mapping of the entry).
    let depth = events.iter().fold(0i64, |d, ev| match ev {
        Event::SequenceStart(..) => d + 1,
        Event::SequenceEnd => d - 1,
        _ => d,
    });
    let what = if info.contains("unknown escape") {
        "unknown escape in a quoted string".to_string()
    } else if info.contains("trailing content after") {
        format!("unexpected `{rest}` after the quoted string")
    } else if info.contains("quoted scalar") {
        "unterminated quoted string".to_string()
    } else if depth > 0 && info.contains("did not find expected node content") {
        "empty list item".to_string()
    } else if depth > 0 {
        "unclosed `[`".to_string()
    } else if matches!(events.last(), Some(Event::SequenceEnd)) && !rest.is_empty() {
        format!("unexpected `{rest}` after the list")
    } else {
        "not valid YAML".to_string()
    };
    format!("{what} (yaml-rust2: {info} at line {}, column {})", first + m.line(), m.col() + 1)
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
    /// The value of `key`, if present; an error if it did not parse (only keys the schema reads
    /// get here, so a broken value under an unknown key is ignored).
    fn get(&self, key: &str) -> Result<Option<&Value>> {
        match self.entries.iter().find(|e| e.key == key).map(|e| &e.value) {
            None => Ok(None),
            Some(Ok(value)) => Ok(Some(value)),
            Some(Err(reason)) => Err(yaml_err(self.file, key, reason.clone())),
        }
    }

    fn required(&self, key: &str) -> Result<&Value> {
        self.get(key)?.ok_or_else(|| yaml_err(self.file, key, "missing (map_server requires it)"))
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
/// Errors are [`Error::MapYaml`](crate::Error::MapYaml) naming `origin` and the key (or `line N` for a line that is not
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
    let mode = match fields.get("mode")? {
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
