//! ROS `map_server` maps: a YAML file of metadata beside an occupancy image (PGM or PNG), plus a
//! small RON task file, loaded as a validated [`Map`].
//!
//! The YAML file is the one `map_saver` writes (ROS 1 and ROS 2):
//!
//! ```yaml
//! image: office.pgm            # relative to the YAML file's directory, or absolute
//! resolution: 0.05             # metres per pixel
//! origin: [-2.0, -1.0, 0.0]    # map-frame pose (x, y, yaw) of the lower-left pixel's corner
//! negate: 0                    # 0/1 or false/true
//! occupied_thresh: 0.65
//! free_thresh: 0.196
//! mode: trinary                # optional: trinary (default), scale or raw
//! ```
//!
//! Every key but `mode` is required; unknown keys are ignored. The reader is hand-written for this
//! flat schema: comments, plain and quoted scalars, flow lists (`[a, b, c]`, also over several
//! lines), block lists (`- a` lines) and `---`/`...` markers are understood, type tags
//! (`!!float`) are skipped; anchors, aliases and nested collections under known keys are errors
//! (under unknown keys they are skipped). The image is a PGM (`P5` binary or
//! `P2` ASCII, `maxval` up to 65535) or a PNG (gray, gray + alpha, RGB, RGBA, palette; 1 to 16
//! bits), at most [`MAX_SIDE`] pixels a side.
//!
//! # Semantics
//!
//! As ROS's `map_server`: a pixel's value `v` is the mean of its colour channels (alpha
//! excluded) scaled to `[0, 1]`, its occupancy probability is `p = 1 − v` (`p = v` when `negate`),
//! and the cell is [`CellState::Occupied`] if `p > occupied_thresh`, [`CellState::Free`] if
//! `p < free_thresh`, and [`CellState::Unknown`] otherwise. `mode: scale` is the same except that a
//! pixel that is not fully opaque is unknown (ROS 2); the 1–99 costs ROS derives for pixels
//! between the thresholds have no meaning in navsim's binary world, so they stay unknown.
//! `mode: raw` reads the (negated, if asked) 8-bit value as the occupancy in percent: values
//! above 100 (255 is ROS's −1) are unknown, the others are classified as `p = v / 100`.
//!
//! Image row 0 is the *top* row; cell `(x, y)` of an [`OccupancyImage`] has `y = 0` at the bottom
//! (image row `height − 1 − y`), like the planners' grid, and its lower-left corner at
//! `origin + (x, y) · resolution`. A yaw other than 0 is rejected: ROS's own consumers (costmaps,
//! AMCL) ignore it, and a rotated map would make every wall a rotated box.
//!
//! **Unknown cells are obstacles.** The simulator must not let the robot drive into space the map
//! never saw: it may be a wall the SLAM run never scanned, and a policy that learns to cut through
//! unknown space would crash on the real robot.
//!
//! # The Map
//!
//! The boundary is the image's extent; occupied and unknown cells are merged into axis-aligned
//! [`Obstacle::Box`]es, greedily, as large as possible (fewer boxes make a faster laser). The
//! task file ([`MapTask`]) adds the task, moving obstacles, robot and laser overrides, a name and
//! a description. The result goes through [`Map::from_spec`]'s validation; errors about fields
//! the task file holds (`task.*`, `moving_obstacles[…]`, `robot.*`, `laser.*`) name the task
//! file, all others the YAML file, which is also the map's [`Map::origin`]. A fixed task is also
//! checked to be reachable by the robot disc through the image's cells, which RON maps are not
//! (their obstacles are few and drawn by hand; a map_server map's rooms are easily closed off).
//!
//! ```
//! let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/map_server");
//! let map = navsim::map_server::load(dir.join("office.yaml"), dir.join("office.task.ron"))?;
//! assert_eq!(map.name(), "office");
//! assert!(map.origin().ends_with("office.yaml"));
//! let env = navsim::Env::for_map(map)?;
//! assert_eq!(env.scan().len(), 90);
//! # Ok::<(), navsim::Error>(())
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::Vec2;
use crate::map::{LaserOverrides, Map, MapSpec, MovingObstacle, Obstacle, RobotOverrides, TaskSpec};

/// Largest accepted image side, in pixels (ROS's default 4000 × 4000 gmapping map fits).
pub const MAX_SIDE: usize = 4096;

/// Largest number of obstacle boxes a map may merge into. Beyond it the laser (linear in the
/// number of edges) would crawl; such maps are noise, or need downsampling first.
pub const MAX_BOXES: usize = 50_000;

// ---------------------------------------------------------------------------------------------
// Errors

fn yaml_err(file: &str, key: impl Into<String>, reason: impl Into<String>) -> Error {
    Error::MapYaml { file: file.to_string(), key: key.into(), reason: reason.into() }
}

fn image_err(file: &str, field: &'static str, reason: impl Into<String>) -> Error {
    Error::MapImage { file: file.to_string(), field, reason: reason.into() }
}

// ---------------------------------------------------------------------------------------------
// The YAML file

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

// ---------------------------------------------------------------------------------------------
// Images

/// The format an image was decoded from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    /// PGM, `P2` (ASCII samples).
    PgmAscii,
    /// PGM, `P5` (binary samples).
    PgmBinary,
    /// PNG.
    Png,
}

/// A decoded occupancy image: per pixel the sum of its colour channels (alpha excluded) and
/// whether it is fully opaque. Row 0 is the top row.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedImage {
    width: usize,
    height: usize,
    /// Largest sample value (255 or 65535 for PNGs, the header's for PGMs).
    maxval: u32,
    /// Colour channels summed per pixel (1 or 3).
    channels: u32,
    sums: Vec<u32>,
    /// `None` when the image has no alpha channel (everything is opaque).
    opaque: Option<Vec<bool>>,
    format: ImageFormat,
}

impl DecodedImage {
    /// Pixels per row.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }
    /// The format it was decoded from.
    pub fn format(&self) -> ImageFormat {
        self.format
    }
    /// The pixel's mean colour channel in `[0, 1]` (0 black, 1 white); `row` 0 is the top.
    /// Panics outside the image.
    pub fn shade(&self, x: usize, row: usize) -> f64 {
        f64::from(self.sums[row * self.width + x]) / f64::from(self.maxval * self.channels)
    }
    /// Whether the pixel is fully opaque (always, without an alpha channel). Panics outside the image.
    pub fn is_opaque(&self, x: usize, row: usize) -> bool {
        self.opaque.as_ref().is_none_or(|o| o[row * self.width + x])
    }

    /// Occupancy probability as ROS computes it: `(max − mean) / max`, or `mean / max` when
    /// negated, with a single rounding.
    fn occupancy(&self, i: usize, negate: bool) -> f64 {
        let full = self.maxval * self.channels;
        let numerator = if negate { self.sums[i] } else { full - self.sums[i] };
        f64::from(numerator) / f64::from(full)
    }
}

fn check_dimensions(file: &str, width: u64, height: u64) -> Result<()> {
    for (field, v) in [("width", width), ("height", height)] {
        if v == 0 {
            return Err(image_err(file, field, "must be at least 1 pixel"));
        }
        if v > MAX_SIDE as u64 {
            return Err(image_err(file, field, format!("{v} pixels exceeds the limit of {MAX_SIDE}")));
        }
    }
    Ok(())
}

/// Decodes a PGM (`P5`/`P2`) or PNG occupancy image, told apart by their magic bytes; `origin`
/// names it in errors ([`Error::MapImage`]: bad magic, header, dimensions, truncated or corrupt
/// data). Never panics, whatever the bytes; images over [`MAX_SIDE`] pixels a side are refused
/// before anything is allocated for them.
pub fn decode_image(bytes: &[u8], origin: &str) -> Result<DecodedImage> {
    match bytes {
        [b'P', b'5', ..] => decode_pgm(bytes, origin, true),
        [b'P', b'2', ..] => decode_pgm(bytes, origin, false),
        [0x89, b'P', b'N', b'G', ..] => decode_png(bytes, origin),
        [b'P', d @ (b'1' | b'3' | b'4' | b'6' | b'7'), ..] => Err(image_err(
            origin,
            "magic",
            format!("`P{}` is a PBM/PPM/PAM image; map_server maps here must be PGM (P2/P5) or PNG", *d as char),
        )),
        _ => {
            let head: String = bytes.iter().take(8).map(|b| format!("{b:02x}")).collect::<Vec<_>>().join(" ");
            Err(image_err(origin, "magic", format!("not a PGM (P2/P5) or PNG file (starts with [{head}])")))
        }
    }
}

/// A byte cursor over a netpbm header.
struct PgmReader<'a> {
    bytes: &'a [u8],
    pos: usize,
    file: &'a str,
}

impl PgmReader<'_> {
    /// Skips whitespace and `#` comments (which run to the end of the line).
    fn skip_space(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            if b == b'#' {
                while self.bytes.get(self.pos).is_some_and(|&b| b != b'\n' && b != b'\r') {
                    self.pos += 1;
                }
            } else if b.is_ascii_whitespace() || b == 0x0b {
                self.pos += 1;
            } else {
                break;
            }
        }
    }

    /// A decimal number after optional whitespace; `field` names it in errors.
    fn number(&mut self, field: &'static str) -> Result<u32> {
        self.skip_space();
        let start = self.pos;
        let mut v: u64 = 0;
        while let Some(&b) = self.bytes.get(self.pos).filter(|b| b.is_ascii_digit()) {
            v = v * 10 + u64::from(b - b'0');
            if v > u64::from(u32::MAX) {
                return Err(image_err(self.file, field, "number too large"));
            }
            self.pos += 1;
        }
        if self.pos == start {
            return Err(match self.bytes.get(self.pos) {
                None => image_err(self.file, field, "truncated: the file ends before it"),
                Some(&b) => image_err(self.file, field, format!("expected a decimal number, got byte 0x{b:02x} at offset {}", self.pos)),
            });
        }
        Ok(v as u32)
    }
}

fn decode_pgm(bytes: &[u8], file: &str, binary: bool) -> Result<DecodedImage> {
    let mut r = PgmReader { bytes, pos: 2, file };
    if !r.bytes.get(2).is_some_and(|b| b.is_ascii_whitespace() || *b == b'#') {
        return Err(image_err(file, "magic", "expected whitespace after `P5`/`P2`"));
    }
    let width = r.number("width")?;
    let height = r.number("height")?;
    check_dimensions(file, width.into(), height.into())?;
    let maxval = r.number("maxval")?;
    if maxval == 0 || maxval > 65535 {
        return Err(image_err(file, "maxval", format!("must be between 1 and 65535, got {maxval}")));
    }
    let (w, h) = (width as usize, height as usize);
    let n = w * h;
    let mut sums = Vec::with_capacity(n);
    if binary {
        // Exactly one whitespace byte separates the header from the raster.
        if !r.bytes.get(r.pos).is_some_and(|b| b.is_ascii_whitespace()) {
            return Err(match r.bytes.get(r.pos) {
                None => image_err(file, "raster", format!("truncated: no pixel data for {w}×{h} pixels")),
                Some(_) => image_err(file, "maxval", "expected one whitespace byte after maxval"),
            });
        }
        let raster = &bytes[r.pos + 1..];
        let bps = if maxval > 255 { 2 } else { 1 };
        let need = n * bps;
        if raster.len() < need {
            return Err(image_err(file, "raster", format!("truncated: {w}×{h} pixels need {need} bytes, the file has {}", raster.len())));
        }
        for i in 0..n {
            let v = if bps == 2 { u32::from(u16::from_be_bytes([raster[2 * i], raster[2 * i + 1]])) } else { u32::from(raster[i]) };
            if v > maxval {
                return Err(image_err(file, "raster", format!("pixel ({}, {}) is {v}, above maxval {maxval}", i % w, i / w)));
            }
            sums.push(v);
        }
    } else {
        for i in 0..n {
            let v = match r.number("raster") {
                Ok(v) => v,
                Err(_) if r.pos >= r.bytes.len() || r.bytes[r.pos..].iter().all(|b| b.is_ascii_whitespace()) => {
                    return Err(image_err(file, "raster", format!("truncated: {w}×{h} pixels need {n} samples, the file has {i}")));
                }
                Err(e) => return Err(e),
            };
            if v > maxval {
                return Err(image_err(file, "raster", format!("pixel ({}, {}) is {v}, above maxval {maxval}", i % w, i / w)));
            }
            sums.push(v);
        }
    }
    Ok(DecodedImage {
        width: w,
        height: h,
        maxval,
        channels: 1,
        sums,
        opaque: None,
        format: if binary { ImageFormat::PgmBinary } else { ImageFormat::PgmAscii },
    })
}

fn decode_png(bytes: &[u8], file: &str) -> Result<DecodedImage> {
    let png_err = |e: png::DecodingError| image_err(file, "png", e.to_string());
    // The decoder's own allocations stay bounded too (a 4096² RGBA 16-bit frame is 128 MiB).
    let limits = png::Limits { bytes: MAX_SIDE * MAX_SIDE * 8 + (1 << 20) };
    let mut decoder = png::Decoder::new_with_limits(std::io::Cursor::new(bytes), limits);
    // Palette → RGB(A), 1/2/4-bit gray → 8-bit, tRNS → alpha; 16-bit samples are kept.
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(png_err)?;
    let (width, height) = reader.info().size();
    check_dimensions(file, width.into(), height.into())?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut buf).map_err(png_err)?;
    if (frame.width, frame.height) != (width, height) {
        return Err(image_err(file, "png", "the first frame does not cover the image (animated PNG?)"));
    }
    let (color, depth) = (frame.color_type, frame.bit_depth);
    let (channels, alpha) = match color {
        png::ColorType::Grayscale => (1, false),
        png::ColorType::GrayscaleAlpha => (1, true),
        png::ColorType::Rgb => (3, false),
        png::ColorType::Rgba => (3, true),
        png::ColorType::Indexed => return Err(image_err(file, "png", "palette image was not expanded")),
    };
    let (bps, maxval) = match depth {
        png::BitDepth::Eight => (1, 255),
        png::BitDepth::Sixteen => (2, 65535),
        other => return Err(image_err(file, "png", format!("unexpected bit depth {other:?} after expansion"))),
    };
    let (w, h) = (width as usize, height as usize);
    let samples_per_pixel = channels + usize::from(alpha);
    let row_bytes = w * samples_per_pixel * bps;
    if frame.line_size < row_bytes || buf.len() < frame.line_size * (h - 1) + row_bytes {
        return Err(image_err(file, "png", "decoded frame is smaller than the image"));
    }
    let sample = |row: &[u8], k: usize| -> u32 {
        if bps == 2 {
            u32::from(u16::from_be_bytes([row[2 * k], row[2 * k + 1]]))
        } else {
            u32::from(row[k])
        }
    };
    let mut sums = Vec::with_capacity(w * h);
    let mut opaque = alpha.then(|| Vec::with_capacity(w * h));
    for y in 0..h {
        let row = &buf[y * frame.line_size..y * frame.line_size + row_bytes];
        for x in 0..w {
            let k = x * samples_per_pixel;
            sums.push((0..channels).map(|c| sample(row, k + c)).sum());
            if let Some(o) = opaque.as_mut() {
                o.push(sample(row, k + channels) == maxval);
            }
        }
    }
    Ok(DecodedImage { width: w, height: h, maxval, channels: channels as u32, sums, opaque, format: ImageFormat::Png })
}

// ---------------------------------------------------------------------------------------------
// The occupancy grid

/// The state of one cell of an [`OccupancyImage`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CellState {
    /// Known free space.
    Free,
    /// An obstacle.
    Occupied,
    /// Never observed; navsim treats it as an obstacle.
    Unknown,
}

impl CellState {
    /// Occupied or unknown: what becomes an obstacle.
    pub fn is_blocked(self) -> bool {
        self != CellState::Free
    }
}

/// A rectangle of cells: columns `x..x + width`, rows `y..y + height` (row 0 at the bottom).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CellRect {
    /// First column.
    pub x: usize,
    /// First row (from the bottom).
    pub y: usize,
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
}

/// A map_server occupancy grid in the map frame: cell `(x, y)` (row 0 at the bottom, i.e. the
/// image's last row) covers `origin + [x, x + 1) × [y, y + 1) · resolution`.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyImage {
    width: usize,
    height: usize,
    resolution: f32,
    origin: Vec2,
    cells: Vec<CellState>,
}

impl OccupancyImage {
    /// A grid from explicit cells (`cells[y * width + x]`, row 0 at the bottom), e.g. for tests.
    pub fn from_cells(width: usize, height: usize, resolution: f32, origin: Vec2, cells: Vec<CellState>) -> Result<OccupancyImage> {
        let bad = |field, reason: String| Err(Error::InvalidConfig { field, reason });
        if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
            return bad("occupancy.width/height", format!("{width} × {height} must be between 1 and {MAX_SIDE} a side"));
        }
        if cells.len() != width * height {
            return bad("occupancy.cells", format!("expected {} cells ({width} × {height}), got {}", width * height, cells.len()));
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return bad("occupancy.resolution", format!("must be > 0, got {resolution}"));
        }
        if !(origin.x.is_finite() && origin.y.is_finite()) {
            return bad("occupancy.origin", "must be finite".into());
        }
        Ok(OccupancyImage { width, height, resolution, origin, cells })
    }

    /// Classifies a decoded image with a YAML file's thresholds, negation and mode.
    pub fn from_image(image: &DecodedImage, yaml: &MapYaml) -> OccupancyImage {
        let (w, h) = (image.width, image.height);
        let mut cells = Vec::with_capacity(w * h);
        for y in 0..h {
            let row = h - 1 - y; // image row 0 is the top
            for x in 0..w {
                let i = row * w + x;
                let opaque = image.opaque.as_ref().is_none_or(|o| o[i]);
                cells.push(classify(image, i, opaque, yaml));
            }
        }
        OccupancyImage {
            width: w,
            height: h,
            resolution: yaml.resolution as f32,
            origin: Vec2::new(yaml.origin[0] as f32, yaml.origin[1] as f32),
            cells,
        }
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Cell side (m).
    pub fn resolution(&self) -> f32 {
        self.resolution
    }
    /// Map-frame position of cell (0, 0)'s lower-left corner (the YAML's origin).
    pub fn origin(&self) -> Vec2 {
        self.origin
    }
    /// Row-major cells, `[y * width + x]`, row 0 at the bottom.
    pub fn cells(&self) -> &[CellState] {
        &self.cells
    }
    /// The cell at column `x`, row `y` (from the bottom), if it exists.
    pub fn get(&self, x: usize, y: usize) -> Option<CellState> {
        (x < self.width && y < self.height).then(|| self.cells[y * self.width + x])
    }
    /// Whether the cell is occupied or unknown; cells outside the image count as blocked.
    pub fn is_blocked(&self, x: usize, y: usize) -> bool {
        self.get(x, y).is_none_or(CellState::is_blocked)
    }
    /// How many cells are in `state`.
    pub fn count(&self, state: CellState) -> usize {
        self.cells.iter().filter(|&&c| c == state).count()
    }
    /// Map-frame centre of a cell.
    pub fn cell_center(&self, x: usize, y: usize) -> Vec2 {
        let res = f64::from(self.resolution);
        Vec2::new((f64::from(self.origin.x) + (x as f64 + 0.5) * res) as f32, (f64::from(self.origin.y) + (y as f64 + 0.5) * res) as f32)
    }
    /// The cell `(x, y)` containing a map-frame point, if any.
    pub fn world_to_cell(&self, p: Vec2) -> Option<(usize, usize)> {
        let fx = (f64::from(p.x) - f64::from(self.origin.x)) / f64::from(self.resolution);
        let fy = (f64::from(p.y) - f64::from(self.origin.y)) / f64::from(self.resolution);
        if !(fx.is_finite() && fy.is_finite()) || fx < 0.0 || fy < 0.0 {
            return None;
        }
        let (x, y) = (fx as usize, fy as usize);
        (x < self.width && y < self.height).then_some((x, y))
    }
    /// The image's extent `(min, max)` in the map frame: the map's boundary.
    pub fn extent(&self) -> (Vec2, Vec2) {
        let corner = |cx: usize, cy: usize| {
            let res = f64::from(self.resolution);
            Vec2::new((f64::from(self.origin.x) + cx as f64 * res) as f32, (f64::from(self.origin.y) + cy as f64 * res) as f32)
        };
        (corner(0, 0), corner(self.width, self.height))
    }

    /// The blocked (occupied or unknown) cells as disjoint rectangles covering exactly them.
    ///
    /// Greedy: from the lowest, then leftmost uncovered blocked cell, the larger of the
    /// rectangle grown right-then-up and the one grown up-then-right. Not minimal (that is
    /// NP-hard for rectangles with holes, and not needed), but walls become one box per straight
    /// piece.
    pub fn blocked_rects(&self) -> Vec<CellRect> {
        self.merge_rects(usize::MAX).unwrap_or_default()
    }

    /// The greedy merge of [`OccupancyImage::blocked_rects`]; `Err(limit + 1)` as soon as it
    /// needs more than `limit` rectangles (noise images would otherwise allocate millions).
    fn merge_rects(&self, limit: usize) -> std::result::Result<Vec<CellRect>, usize> {
        let (w, h) = (self.width, self.height);
        // Blocked and not yet in a rectangle.
        let mut todo: Vec<bool> = self.cells.iter().map(|c| c.is_blocked()).collect();
        let open = |todo: &[bool], x: usize, y: usize| todo[y * w + x];
        let mut rects = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if !open(&todo, x, y) {
                    continue;
                }
                // Right, then up.
                let mut x1 = x + 1;
                while x1 < w && open(&todo, x1, y) {
                    x1 += 1;
                }
                let mut y1 = y + 1;
                while y1 < h && (x..x1).all(|xx| open(&todo, xx, y1)) {
                    y1 += 1;
                }
                let a = CellRect { x, y, width: x1 - x, height: y1 - y };
                // Up, then right.
                let mut y2 = y + 1;
                while y2 < h && open(&todo, x, y2) {
                    y2 += 1;
                }
                let mut x2 = x + 1;
                while x2 < w && (y..y2).all(|yy| open(&todo, x2, yy)) {
                    x2 += 1;
                }
                let b = CellRect { x, y, width: x2 - x, height: y2 - y };
                let r = if b.width * b.height > a.width * a.height { b } else { a };
                for yy in r.y..r.y + r.height {
                    todo[yy * w + r.x..yy * w + r.x + r.width].fill(false);
                }
                rects.push(r);
                if rects.len() > limit {
                    return Err(rects.len());
                }
            }
        }
        Ok(rects)
    }

    /// [`OccupancyImage::blocked_rects`] as map-frame [`Obstacle::Box`]es.
    pub fn obstacles(&self) -> Vec<Obstacle> {
        self.rects_to_obstacles(&self.blocked_rects())
    }

    fn rects_to_obstacles(&self, rects: &[CellRect]) -> Vec<Obstacle> {
        let (res, ox, oy) = (f64::from(self.resolution), f64::from(self.origin.x), f64::from(self.origin.y));
        rects
            .iter()
            .map(|r| {
                let (hw, hh) = (r.width as f64 * 0.5, r.height as f64 * 0.5);
                Obstacle::Box {
                    center: ((ox + (r.x as f64 + hw) * res) as f32, (oy + (r.y as f64 + hh) * res) as f32),
                    half_extents: ((hw * res) as f32, (hh * res) as f32),
                    rotation_deg: 0.0,
                }
            })
            .collect()
    }

    /// Signed clearance (m) of every cell centre (`[y * width + x]`): the exact distance to the
    /// nearest blocked cell (a square) or the image's edge for free cells, minus the distance to
    /// the nearest free cell or the edge for blocked ones. It equals what
    /// [`StaticGeometry::clearance`](crate::geometry::StaticGeometry::clearance) gives at free cell
    /// centres of the map built from this image, in O(cells) (two distance-transform passes).
    pub fn clearance_field(&self) -> Vec<f32> {
        let (w, h) = (self.width, self.height);
        let res = f64::from(self.resolution);
        let edge = |i: usize| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            (x + 0.5).min(w as f64 - x - 0.5).min(y + 0.5).min(h as f64 - y - 0.5)
        };
        let mut out = vec![0f32; w * h];
        // One transform at a time: each is 8 bytes a cell (128 MiB at 4096²).
        for blocked_side in [false, true] {
            let sites: Vec<bool> = self.cells.iter().map(|c| c.is_blocked() != blocked_side).collect();
            let d2 = square_distance_transform(w, h, &sites);
            for (i, o) in out.iter_mut().enumerate() {
                if self.cells[i].is_blocked() == blocked_side {
                    let d = (d2[i].sqrt().min(edge(i)) * res) as f32;
                    *o = if blocked_side { -d } else { d };
                }
            }
        }
        out
    }
}

fn classify(image: &DecodedImage, i: usize, opaque: bool, yaml: &MapYaml) -> CellState {
    let by_thresholds = |p: f64| {
        if p > yaml.occupied_thresh {
            CellState::Occupied
        } else if p < yaml.free_thresh {
            CellState::Free
        } else {
            CellState::Unknown
        }
    };
    match yaml.mode {
        MapMode::Trinary => by_thresholds(image.occupancy(i, yaml.negate)),
        MapMode::Scale if !opaque => CellState::Unknown,
        MapMode::Scale => by_thresholds(image.occupancy(i, yaml.negate)),
        MapMode::Raw => {
            // The raw 8-bit value (ROS 1 negates it first), rounded from deeper images.
            let shade = f64::from(image.sums[i]) / f64::from(image.maxval * image.channels);
            let shade = if yaml.negate { 1.0 - shade } else { shade };
            let v = (shade * 255.0).round();
            if v > 100.0 {
                CellState::Unknown
            } else {
                by_thresholds(v / 100.0)
            }
        }
    }
}

/// For every cell centre, the squared distance (in cells) to the nearest `site` cell's square
/// (0 on sites, infinity without sites). Separable: per column the nearest site, then per row
/// the lower envelope of parabolas (Felzenszwalb & Huttenlocher 2012). The distance from a
/// centre to a square `k` cells away along an axis is `k − ½` (0 for `k = 0`), so the row pass
/// queries the envelope half a cell to either side.
fn square_distance_transform(w: usize, h: usize, site: &[bool]) -> Vec<f64> {
    let f = |k: f64| if k == 0.0 { 0.0 } else { (k - 0.5).powi(2) };
    // Column pass, swept row by row (cache-friendly): first the distance to the nearest site at
    // or below, then at or above, then g = f(distance).
    let mut g = vec![f64::INFINITY; w * h];
    let mut last = vec![f64::NAN; w];
    for y in 0..h {
        let cells = site[y * w..(y + 1) * w].iter().zip(&mut g[y * w..(y + 1) * w]);
        for ((&is_site, gv), l) in cells.zip(last.iter_mut()) {
            if is_site {
                *l = y as f64;
            }
            if !l.is_nan() {
                *gv = y as f64 - *l;
            }
        }
    }
    last.fill(f64::NAN);
    for y in (0..h).rev() {
        let cells = site[y * w..(y + 1) * w].iter().zip(&mut g[y * w..(y + 1) * w]);
        for ((&is_site, gv), l) in cells.zip(last.iter_mut()) {
            if is_site {
                *l = y as f64;
            }
            let k = if l.is_nan() { *gv } else { gv.min(*l - y as f64) };
            *gv = if k.is_finite() { f(k) } else { f64::INFINITY };
        }
    }
    // Row pass, in place.
    let mut row = vec![0f64; w];
    let mut v = vec![0usize; w];
    let mut z = vec![0f64; w + 1];
    let mut envelope = vec![f64::INFINITY; w + 1];
    for y in 0..h {
        row.copy_from_slice(&g[y * w..(y + 1) * w]);
        // Lower envelope of the parabolas (q − s)² + row[s] over the sites with a finite value.
        let mut k: isize = -1;
        for s in (0..w).filter(|&s| row[s].is_finite()) {
            let sf = s as f64;
            loop {
                if k < 0 {
                    k = 0;
                    v[0] = s;
                    z[0] = f64::NEG_INFINITY;
                    z[1] = f64::INFINITY;
                    break;
                }
                let p = v[k as usize];
                let pf = p as f64;
                let cross = ((row[s] + sf * sf) - (row[p] + pf * pf)) / (2.0 * sf - 2.0 * pf);
                if cross <= z[k as usize] {
                    k -= 1;
                } else {
                    k += 1;
                    v[k as usize] = s;
                    z[k as usize] = cross;
                    z[k as usize + 1] = f64::INFINITY;
                    break;
                }
            }
        }
        // envelope[j] = min over sites of (j − ½ − s)² + row[s], j = 0..=w (ascending queries).
        if k < 0 {
            continue; // no site in reach of this row: g stays infinite
        }
        let mut j = 0usize;
        for (qi, e) in envelope.iter_mut().enumerate() {
            let q = qi as f64 - 0.5;
            while z[j + 1] < q {
                j += 1;
            }
            let d = q - v[j] as f64;
            *e = d * d + row[v[j]];
        }
        for x in 0..w {
            g[y * w + x] = row[x].min(envelope[x]).min(envelope[x + 1]);
        }
    }
    g
}

// ---------------------------------------------------------------------------------------------
// The task file and the Map

/// The task file beside a map_server map (RON, unknown fields rejected): everything a navsim
/// [`MapSpec`] has that the image does not. See `docs/maps.md`.
///
/// ```ron
/// (
///     name: "office",                 // optional: defaults to the YAML file's stem
///     description: "one line",        // optional
///     task: Fixed(start: (x: -0.5, y: 5.3, heading_deg: -90.0), goal: (x: 4.5, y: 5.3)),
///     moving_obstacles: [],           // optional, as in RON maps
///     random_obstacle_phase: false,   // optional
///     robot: (radius: 0.15),          // optional overrides
///     laser: (beams: 90),             // optional overrides
/// )
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapTask {
    /// The map's name; `None` takes the YAML file's stem.
    #[serde(default)]
    pub name: Option<String>,
    /// One line saying what the map is for.
    #[serde(default)]
    pub description: String,
    /// The task, in map-frame coordinates.
    pub task: TaskSpec,
    /// Moving obstacles.
    #[serde(default)]
    pub moving_obstacles: Vec<MovingObstacle>,
    /// As [`MapSpec::random_obstacle_phase`].
    #[serde(default)]
    pub random_obstacle_phase: bool,
    /// Optional robot overrides.
    #[serde(default)]
    pub robot: Option<RobotOverrides>,
    /// Optional laser overrides.
    #[serde(default)]
    pub laser: Option<LaserOverrides>,
}

impl MapTask {
    /// Parses a task file's RON text; `origin` names it in errors ([`Error::Parse`]).
    pub fn from_ron_str(text: &str, origin: &str) -> Result<MapTask> {
        ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME).from_str(text).map_err(|e| {
            Error::Parse { file: origin.to_string(), line: e.position.line, column: e.position.col, message: e.code.to_string() }
        })
    }

    /// Reads and parses a task file.
    pub fn load(path: impl AsRef<Path>) -> Result<MapTask> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io { file: path.to_path_buf(), source })?;
        MapTask::from_ron_str(&text, &path.display().to_string())
    }
}

/// A loaded map_server map: the validated [`Map`] and the grid and metadata it was built from.
#[derive(Debug, Clone)]
pub struct MapServerMap {
    /// The validated map (boundary = image extent, one box per merged rectangle).
    pub map: Map,
    /// The classified cells, for planners that want them at native resolution.
    pub occupancy: OccupancyImage,
    /// The YAML metadata.
    pub yaml: MapYaml,
}

/// Task-file fields keep their names in [`Map::from_spec`]'s errors; these prefixes say which.
fn from_task_file(field: &str) -> bool {
    ["task", "moving_obstacles", "robot", "laser", "name", "random_obstacle_phase"].iter().any(|p| field.starts_with(p))
}

/// Builds and validates the navsim map of `occupancy` with `task`. `yaml_origin` becomes the
/// map's origin and names the YAML file in errors; `task_origin` names the task file in errors
/// about its fields. A fixed task whose goal the robot disc cannot reach through the cells is an
/// [`Error::InvalidMap`] on `task.goal`.
pub fn build_map(occupancy: &OccupancyImage, task: &MapTask, yaml_origin: &str, task_origin: &str) -> Result<Map> {
    let rects = occupancy.merge_rects(MAX_BOXES).map_err(|_| {
        yaml_err(
            yaml_origin,
            "image",
            format!("the blocked cells merge into more than {MAX_BOXES} boxes: clean (e.g. remove speckle) or downsample the map"),
        )
    })?;
    let (lo, hi) = occupancy.extent();
    let name = task.name.clone().unwrap_or_else(|| {
        Path::new(yaml_origin).file_stem().and_then(|s| s.to_str()).filter(|s| !s.is_empty()).unwrap_or("map_server").to_string()
    });
    let spec = MapSpec {
        name,
        description: task.description.clone(),
        boundary: vec![(lo.x, lo.y), (hi.x, lo.y), (hi.x, hi.y), (lo.x, hi.y)],
        obstacles: occupancy.rects_to_obstacles(&rects),
        moving_obstacles: task.moving_obstacles.clone(),
        task: task.task.clone(),
        random_obstacle_phase: task.random_obstacle_phase,
        robot: task.robot.clone(),
        laser: task.laser.clone(),
    };
    let map = Map::from_spec(spec, yaml_origin).map_err(|e| match e {
        Error::InvalidMap { field, reason, .. } if from_task_file(&field) => {
            Error::InvalidMap { file: task_origin.to_string(), field, reason }
        }
        other => other,
    })?;
    if let TaskSpec::Fixed { start, goal, .. } = map.task() {
        let radius = crate::RobotConfig::default().with_overrides(map.spec().robot.as_ref()).radius;
        let (s, g) = (Vec2::new(start.x, start.y), Vec2::new(goal.x, goal.y));
        if !reachable(occupancy, s, g, radius) {
            return Err(Error::InvalidMap {
                file: task_origin.to_string(),
                field: "task.goal".into(),
                reason: format!(
                    "({:.3}, {:.3}) cannot be reached from the start ({:.3}, {:.3}) by a robot of radius {radius} m: \
                     no chain of image cells with that clearance joins them",
                    g.x, g.y, s.x, s.y
                ),
            });
        }
    }
    // A random task no cell can host fails fast here: the env's rejection sampler would spend
    // 100 000 attempts, each over every box of the map (seconds to a minute on a large map).
    if let TaskSpec::Random { min_distance, clearance } = map.task() {
        if let Some((field, reason)) = random_task_impossible(occupancy, *min_distance, *clearance) {
            return Err(Error::InvalidMap { file: task_origin.to_string(), field: field.into(), reason });
        }
    }
    Ok(map)
}

/// Why no start–goal pair of a random task fits the image, if that is certain: no cell centre
/// within `res/√2` of the clearance (clearance is 1-Lipschitz), or those cells spanning less
/// than `min_distance`.
fn random_task_impossible(occupancy: &OccupancyImage, min_distance: f32, clearance: f32) -> Option<(&'static str, String)> {
    let need = clearance - occupancy.resolution * std::f32::consts::FRAC_1_SQRT_2;
    let field = occupancy.clearance_field();
    let (mut lo, mut hi) = (Vec2::new(f32::INFINITY, f32::INFINITY), Vec2::new(f32::NEG_INFINITY, f32::NEG_INFINITY));
    for (i, &c) in field.iter().enumerate() {
        if c >= need && !occupancy.cells[i].is_blocked() {
            let p = occupancy.cell_center(i % occupancy.width, i / occupancy.width);
            (lo, hi) = (Vec2::new(lo.x.min(p.x), lo.y.min(p.y)), Vec2::new(hi.x.max(p.x), hi.y.max(p.y)));
        }
    }
    if lo.x > hi.x {
        return Some(("task.clearance", format!("no free cell of the image has {clearance} m of clearance")));
    }
    let span = lo.distance(hi) + 2.0 * occupancy.resolution;
    (span < min_distance).then(|| {
        (
            "task.min_distance",
            format!("the cells with {clearance} m of clearance span {span:.3} m, less than min_distance {min_distance} m"),
        )
    })
}

/// Whether a disc of `radius` can move from `start` to `goal` through the image. A cell whose
/// centre clearance is below `radius − res/√2` holds no point with clearance `radius` (clearance
/// is 1-Lipschitz), and a continuous path crosses an 8-connected chain of cells, so `false` is a
/// proof that the task is impossible; `true` may still hide a passage a hair too narrow.
fn reachable(occupancy: &OccupancyImage, start: Vec2, goal: Vec2, radius: f32) -> bool {
    let (Some(s), Some(g)) = (occupancy.world_to_cell(start), occupancy.world_to_cell(goal)) else { return false };
    let clearance = occupancy.clearance_field();
    let need = radius - occupancy.resolution * std::f32::consts::FRAC_1_SQRT_2;
    let (w, h) = (occupancy.width, occupancy.height);
    let passable = |i: usize| !occupancy.cells[i].is_blocked() && clearance[i] >= need;
    let mut seen = vec![false; w * h];
    let mut queue = std::collections::VecDeque::from([s]);
    seen[s.1 * w + s.0] = true;
    while let Some((x, y)) = queue.pop_front() {
        if (x, y) == g {
            return true;
        }
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                    continue;
                }
                let i = ny as usize * w + nx as usize;
                if !seen[i] && (passable(i) || (nx as usize, ny as usize) == g) {
                    seen[i] = true;
                    queue.push_back((nx as usize, ny as usize));
                }
            }
        }
    }
    false
}

/// Builds a map_server map from text and bytes already in memory (tests, fuzzing); the origins
/// name the three sources in errors. Never panics.
pub fn from_memory(yaml: &str, yaml_origin: &str, image: &[u8], image_origin: &str, task: &str, task_origin: &str) -> Result<MapServerMap> {
    let meta = parse_yaml(yaml, yaml_origin)?;
    let decoded = decode_image(image, image_origin)?;
    let occupancy = OccupancyImage::from_image(&decoded, &meta);
    let task = MapTask::from_ron_str(task, task_origin)?;
    let map = build_map(&occupancy, &task, yaml_origin, task_origin)?;
    Ok(MapServerMap { map, occupancy, yaml: meta })
}

/// Reads a map_server YAML file and its image, and classifies the cells.
pub fn load_occupancy(yaml: impl AsRef<Path>) -> Result<(MapYaml, OccupancyImage)> {
    let yaml_path = yaml.as_ref();
    let yaml_origin = yaml_path.display().to_string();
    let text = std::fs::read_to_string(yaml_path).map_err(|source| Error::Io { file: yaml_path.to_path_buf(), source })?;
    let meta = parse_yaml(&text, &yaml_origin)?;
    let image_path = meta.image_path(yaml_path);
    let bytes =
        std::fs::read(&image_path).map_err(|e| yaml_err(&yaml_origin, "image", format!("cannot read `{}`: {e}", image_path.display())))?;
    let decoded = decode_image(&bytes, &image_path.display().to_string())?;
    let occupancy = OccupancyImage::from_image(&decoded, &meta);
    Ok((meta, occupancy))
}

/// Loads a map_server map (YAML + image) with its task file, keeping the grid and metadata.
pub fn load_full(yaml: impl AsRef<Path>, task: impl AsRef<Path>) -> Result<MapServerMap> {
    let yaml_path = yaml.as_ref();
    let (meta, occupancy) = load_occupancy(yaml_path)?;
    let task_path = task.as_ref();
    let task = MapTask::load(task_path)?;
    let map = build_map(&occupancy, &task, &yaml_path.display().to_string(), &task_path.display().to_string())?;
    Ok(MapServerMap { map, occupancy, yaml: meta })
}

/// Loads a map_server map (YAML + image) with its task file as a validated [`Map`] whose
/// [`Map::origin`] is the YAML file.
pub fn load(yaml: impl AsRef<Path>, task: impl AsRef<Path>) -> Result<Map> {
    load_full(yaml, task).map(|m| m.map)
}
