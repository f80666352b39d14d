//! Why a scenario was refused, and toml's own messages cut to a readable width.

use std::path::PathBuf;

use ngpc_sim::plant::urdf::UrdfError;

/// Why a scenario was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{file}: cannot read the scenario: {reason}")]
    Io {
        /// File.
        file: PathBuf,
        /// OS error.
        reason: String,
    },
    /// Not TOML, an unknown key, or a wrong type (toml's message has the line and the key).
    #[error("{file}: {message}")]
    Syntax {
        /// File.
        file: PathBuf,
        /// toml/serde's message.
        message: String,
    },
    /// A value outside what is allowed (a value longer than a window is echoed as its start:
    /// [`echoed`]).
    #[error("{file}:{line}: `{key}` = {}: {allowed}", echoed(.value))]
    Value {
        /// File.
        file: PathBuf,
        /// Line of the key (1-based; the table's line when the key is absent).
        line: usize,
        /// Dotted key, e.g. `timing.step_s`.
        key: String,
        /// The value as written.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The URDF the scenario names is invalid, or does not have what `[plant] joint`, `lock`
    /// or `support` asks for.
    #[error("{file}:{line}: plant.{key}: {source}")]
    Urdf {
        /// Scenario file.
        file: PathBuf,
        /// The line of the key (`urdf`, or the `joint`, `lock` or `support` that asked).
        line: usize,
        /// The key: `urdf`, `joint`, `lock` or `support`.
        key: &'static str,
        /// The URDF's own error.
        source: Box<UrdfError>,
    },
    /// A `--set KEY=VALUE` that is malformed or cannot apply here, or a scenario's refusal told
    /// in the user's own lines behind a `--set` (the message names the argument).
    #[error("{0}")]
    Set(String),
}

use ngpc_sim::input::MAX_ECHO_CHARS;

/// A value as an error echoes it: whole where it is short (as a window of a long formula
/// already is), else its first [`MAX_ECHO_CHARS`] characters.
fn echoed(value: &str) -> std::borrow::Cow<'_, str> {
    if value.chars().count() <= 2 * MAX_ECHO_CHARS {
        value.into()
    } else {
        ngpc_sim::input::window(value, None).into()
    }
}

/// toml's message with every echoed line cut to a window around the error's column (its `^`
/// marker on the next line), so that a 1 MB line gives a short message.
pub(super) fn shorten_snippet(message: &str) -> String {
    let lines: Vec<&str> = message.lines().collect();
    let mut out: Vec<String> = Vec::with_capacity(lines.len());
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        let chars: Vec<char> = line.chars().collect();
        if chars.len() <= MAX_ECHO_CHARS {
            out.push(line.to_owned());
            i += 1;
            continue;
        }
        let next: Option<Vec<char>> = lines.get(i + 1).map(|l| l.chars().collect());
        let caret = next.as_ref().and_then(|n| n.iter().position(|c| *c == '^'));
        // Keep a "  N | " gutter, then a window around the caret.
        let gutter = chars
            .iter()
            .position(|c| *c == '|')
            .filter(|p| *p < 12)
            .map_or(0, |p| p + 2);
        let col = caret.unwrap_or(gutter).max(gutter);
        let half = MAX_ECHO_CHARS / 2;
        let from = col.saturating_sub(half).max(gutter);
        let to = (from + MAX_ECHO_CHARS).min(chars.len());
        let mut cut: String = chars[..gutter].iter().collect();
        if from > gutter {
            cut.push('…');
        }
        cut.extend(&chars[from..to]);
        if to < chars.len() {
            cut.push('…');
        }
        out.push(cut);
        if let (Some(n), Some(c)) = (next, caret) {
            let shift = from - gutter - usize::from(from > gutter);
            let mut m: String = n[..gutter.min(n.len())].iter().collect();
            m.extend(std::iter::repeat_n(' ', c.saturating_sub(gutter + shift)));
            let marks: String = n[c..]
                .iter()
                .take_while(|ch| **ch == '^')
                .take(MAX_ECHO_CHARS)
                .collect();
            m.push_str(&marks);
            out.push(m);
            i += 2;
        } else {
            i += 1;
        }
    }
    out.join("\n")
}

/// toml's error as the scenario's other errors read: `line N, column C, in [table]: what` on one
/// line (the table whose header is the last before the error), then toml's quote of the line
/// with its marker, cut to a window ([`shorten_snippet`]).
pub(super) fn toml_error(text: &str, e: &toml::de::Error) -> String {
    let whole = shorten_snippet(e.to_string().trim_end());
    let Some(span) = e.span() else {
        return whole;
    };
    let msg = e.message().trim_end();
    let start = span.start.min(text.len());
    let before = &text[..start];
    let line = before.matches('\n').count() + 1;
    let col = before[before.rfind('\n').map_or(0, |i| i + 1)..]
        .chars()
        .count()
        + 1;
    let table = before.lines().rev().find_map(|l| {
        let t = l.split('#').next().unwrap_or("").trim();
        (t.starts_with('[') && t.ends_with(']')).then(|| t.to_owned())
    });
    let place = match table {
        Some(t) => format!("line {line}, column {col}, in {t}"),
        None => format!("line {line}, column {col}, at the top level"),
    };
    // toml's quote: the lines between its header line and its message.
    let lines: Vec<&str> = whole.lines().collect();
    let msg_lines = msg.lines().count().max(1);
    let quote = lines
        .get(1..lines.len().saturating_sub(msg_lines))
        .unwrap_or(&[])
        .join("\n");
    if quote.is_empty() {
        format!("{place}: {msg}")
    } else {
        format!("{place}: {msg}\n{quote}")
    }
}
