//! A variant's scenario text: the user's own text with each swept value spliced in where its key
//! is (a key the file lacks goes on a line of its own under its table's header), and for every
//! line of the result the user's line it came from, so that a variant's error quotes the user's
//! file and names the `--set` argument behind the line it blames.

use std::ops::Range;
use std::path::Path;

use toml::de::{DeTable, DeValue};

use crate::ScenarioError;

/// Where a setting writes in the user's text.
#[derive(Clone, Debug, PartialEq)]
enum Site {
    /// The key is there: its value's bytes are replaced.
    Replace(Range<usize>),
    /// The key is not: `key = value` is inserted at byte `at` (after a table's header line, at
    /// the start of the file, or inside an inline table's braces).
    Insert {
        at: usize,
        key: String,
        inline: Inline,
        /// The line of the table it goes into (1 for the top level).
        table_line: usize,
    },
}

/// How an inserted key is written.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Inline {
    /// On a line of its own.
    No,
    /// Inside `{ … }` that already holds keys (a comma follows).
    BeforeOthers,
    /// Inside `{}`.
    Alone,
}

/// The table a key is looked up in: how a key the file lacks is inserted there.
#[derive(Clone, Debug)]
struct Anchor {
    /// Byte where an inserted key goes.
    at: usize,
    inline: Inline,
    /// The table's line.
    line: usize,
    /// The dotted path from the anchor's table to this one (a table made by dotted keys has no
    /// header of its own).
    prefix: Vec<String>,
}

/// The user's scenario text with every setting's sites resolved once.
pub struct Template {
    text: String,
    /// For each setting, where it writes (several sites for `controller.KEY`).
    sites: Vec<Vec<Site>>,
}

/// Which line of the user's file a line of a variant's text stands for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Origin {
    /// The user's line (the table's line for an inserted key).
    pub line: usize,
    /// The setting whose value is on this line, if one is.
    pub setting: Option<usize>,
}

/// A variant's text and where its pieces came from.
pub struct Spliced {
    pub text: String,
    /// Each piece's first byte in `text` and where it came from, in order.
    pieces: Vec<(usize, Source)>,
}

/// Where a piece of a variant's text came from.
#[derive(Clone, Copy, Debug)]
enum Source {
    /// The user's text from this byte on.
    User(usize),
    /// Setting `setting`'s value, written at the user's byte `at`.
    Set { setting: usize, at: usize },
}

fn line_of(text: &str, byte: usize) -> usize {
    text.as_bytes()[..byte.min(text.len())]
        .iter()
        .filter(|b| **b == b'\n')
        .count()
        + 1
}

/// A key segment as TOML writes it: bare where it can be, quoted otherwise.
fn key_text(seg: &str) -> String {
    if !seg.is_empty()
        && seg
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        seg.to_owned()
    } else {
        toml::Value::String(seg.to_owned()).to_string()
    }
}

impl Template {
    /// Resolves every setting's key (`controller.KEY`: every `[[controller]]`;
    /// `controller[LABEL].KEY`: those with that label, or that kind where they have none).
    /// Two settings on one key are refused.
    pub fn new(text: &str, path: &Path, keys: &[(&str, &str)]) -> Result<Self, String> {
        let mut text = text.to_owned();
        if !text.ends_with('\n') {
            text.push('\n');
        }
        let root = DeTable::parse(&text).map_err(|e| {
            format!(
                "{}: {}",
                path.display(),
                e.to_string().lines().next().unwrap_or("not TOML")
            )
        })?;
        let top = Anchor {
            at: 0,
            inline: Inline::No,
            line: 1,
            prefix: Vec::new(),
        };
        let mut sites: Vec<Vec<Site>> = Vec::new();
        for (arg, key) in keys {
            let shown = super::setting::shown;
            let s = resolve_key(&text, root.get_ref(), &top, key)
                .map_err(|e| format!("--set {}: {e}", shown(arg)))?;
            for (other, earlier) in keys.iter().zip(&sites) {
                if s.iter().any(|x| earlier.contains(x)) {
                    return Err(format!(
                        "--set {} and --set {}: both set one key; give each key once",
                        shown(arg),
                        shown(other.0)
                    ));
                }
            }
            sites.push(s);
        }
        Ok(Self { text, sites })
    }

    /// The text with `values[i]` (TOML text) written at setting `i`'s sites.
    pub fn splice(&self, values: &[String]) -> Spliced {
        let mut edits: Vec<(usize, usize, String, usize)> = Vec::new();
        for (i, (sites, v)) in self.sites.iter().zip(values).enumerate() {
            for s in sites {
                edits.push(match s {
                    Site::Replace(r) => (r.start, r.end, v.clone(), i),
                    Site::Insert {
                        at, key, inline, ..
                    } => {
                        let t = match inline {
                            Inline::No => format!("{key} = {v}\n"),
                            Inline::BeforeOthers => format!(" {key} = {v},"),
                            Inline::Alone => format!(" {key} = {v} "),
                        };
                        (*at, *at, t, i)
                    }
                });
            }
        }
        edits.sort_by_key(|e| (e.0, e.3));
        let mut out = String::with_capacity(self.text.len() + 64);
        let mut pieces = Vec::new();
        let mut cursor = 0;
        for (start, end, t, setting) in edits {
            pieces.push((out.len(), Source::User(cursor)));
            out.push_str(&self.text[cursor..start]);
            pieces.push((out.len(), Source::Set { setting, at: start }));
            out.push_str(&t);
            cursor = end;
        }
        pieces.push((out.len(), Source::User(cursor)));
        out.push_str(&self.text[cursor..]);
        Spliced { text: out, pieces }
    }

    /// Where setting `i`'s first site is in the user's file (the key's line, or its table's).
    fn site_line(&self, i: usize, at_user_byte: usize) -> usize {
        match self.sites[i].iter().find(|s| match s {
            Site::Replace(r) => r.start == at_user_byte,
            Site::Insert { at, .. } => *at == at_user_byte,
        }) {
            Some(Site::Insert { table_line, .. }) => *table_line,
            _ => line_of(&self.text, at_user_byte),
        }
    }

    /// The origin of line `line` (1-based) of a variant's text.
    pub fn origin(&self, s: &Spliced, line: usize) -> Origin {
        let start = if line <= 1 {
            0
        } else {
            s.text
                .match_indices('\n')
                .nth(line - 2)
                .map_or(s.text.len(), |(k, _)| k + 1)
        };
        let end = s.text[start..]
            .find('\n')
            .map_or(s.text.len(), |k| start + k);
        // The setting whose bytes fall on this line, if any.
        let setting = s.pieces.iter().enumerate().find_map(|(k, (p0, src))| {
            let p_end = s.pieces.get(k + 1).map_or(s.text.len(), |q| q.0);
            match src {
                Source::Set { setting, .. } if *p0 <= end && p_end > start => Some(*setting),
                _ => None,
            }
        });
        // The piece the line starts in.
        let k = s.pieces.partition_point(|p| p.0 <= start).saturating_sub(1);
        let line = match s.pieces[k] {
            (p0, Source::User(from)) => line_of(&self.text, from + (start - p0)),
            (_, Source::Set { setting, at }) => self.site_line(setting, at),
        };
        Origin { line, setting }
    }

    /// A variant's error told in the user's terms: its lines the user's, and the `--set`
    /// argument named where a setting's value is on the line it blames.
    pub fn explain(&self, s: &Spliced, e: ScenarioError, args: &[&str]) -> String {
        let named = |o: Origin| {
            o.setting
                .map(|i| format!("--set {}: ", super::setting::shown(args[i])))
        };
        match e {
            ScenarioError::Value {
                file,
                line,
                key,
                value,
                allowed,
            } => {
                let o = self.origin(s, line);
                let e = ScenarioError::Value {
                    file,
                    line: o.line,
                    key,
                    value,
                    allowed,
                };
                format!("{}{e}", named(o).unwrap_or_default())
            }
            ScenarioError::Syntax { file, message } => {
                let (o, message) = relined(&message, |n| self.origin(s, n));
                let e = ScenarioError::Syntax { file, message };
                format!("{}{e}", o.and_then(named).unwrap_or_default())
            }
            ScenarioError::Urdf {
                file,
                line,
                key,
                source,
            } => {
                let o = self.origin(s, line);
                let e = ScenarioError::Urdf {
                    file,
                    line: o.line,
                    key,
                    source,
                };
                format!("{}{e}", named(o).unwrap_or_default())
            }
            other => other.to_string(),
        }
    }
}

/// `message` with its first "line N" (the scenario reader's `line N:`, toml's `at line N,`) told
/// as the user's line.
fn relined(message: &str, origin: impl Fn(usize) -> Origin) -> (Option<Origin>, String) {
    let Some(k) = message.find("line ") else {
        return (None, message.to_owned());
    };
    let digits: String = message[k + 5..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    let Ok(n) = digits.parse::<usize>() else {
        return (None, message.to_owned());
    };
    let o = origin(n);
    let rest = &message[k + 5 + digits.len()..];
    (Some(o), format!("{}line {}{rest}", &message[..k], o.line))
}

/// The sites of one `--set` key.
fn resolve_key(text: &str, root: &DeTable, top: &Anchor, key: &str) -> Result<Vec<Site>, String> {
    // A top-level key (`seed`): a site in the top-level table.
    let Some((head, rest)) = key.split_once('.') else {
        return Ok(vec![resolve(text, root, top, &[key])?]);
    };
    let label = head
        .strip_prefix("controller[")
        .and_then(|h| h.strip_suffix(']'));
    if label.is_none() && head != "controller" {
        let segs: Vec<&str> = key.split('.').collect();
        return Ok(vec![resolve(text, root, top, &segs)?]);
    }
    let list = match root.get("controller").map(|v| v.get_ref()) {
        Some(DeValue::Array(a)) => a,
        _ => return Err("the scenario has no [[controller]]".into()),
    };
    let segs: Vec<&str> = rest.split('.').collect();
    let mut sites = Vec::new();
    for c in list.iter() {
        let DeValue::Table(t) = c.get_ref() else {
            continue;
        };
        let name = ["label", "kind"]
            .iter()
            .find_map(|k| match t.get(*k).map(|v| v.get_ref()) {
                Some(DeValue::String(s)) => Some(s.to_string()),
                _ => None,
            })
            .unwrap_or_default();
        if label.is_some_and(|l| l != name) {
            continue;
        }
        let anchor = anchor_of(text, c.span(), t, top, "controller");
        sites.push(resolve(text, t, &anchor, &segs)?);
    }
    match label {
        Some(l) if sites.is_empty() => Err(format!("no controller labelled `{l}`")),
        _ => Ok(sites),
    }
}

/// How keys are inserted into table `t`, whose value spans `span` (its `[header]`, its
/// `{ … }`, or — for a table made by dotted keys — the key itself).
fn anchor_of(text: &str, span: Range<usize>, t: &DeTable, parent: &Anchor, seg: &str) -> Anchor {
    let head = &text[span.clone()];
    if head.starts_with('[') {
        let at = text[span.end..]
            .find('\n')
            .map_or(text.len(), |k| span.end + k + 1);
        Anchor {
            at,
            inline: Inline::No,
            line: line_of(text, span.start),
            prefix: Vec::new(),
        }
    } else if head.starts_with('{') {
        Anchor {
            at: span.start + 1,
            inline: if t.is_empty() {
                Inline::Alone
            } else {
                Inline::BeforeOthers
            },
            line: line_of(text, span.start),
            prefix: Vec::new(),
        }
    } else {
        let mut a = parent.clone();
        a.prefix.push(seg.to_owned());
        a
    }
}

/// The site of `segs` in table `t` (reached through `anchor`).
fn resolve(text: &str, t: &DeTable, anchor: &Anchor, segs: &[&str]) -> Result<Site, String> {
    let (seg, rest) = segs.split_first().ok_or("an empty key")?;
    match t.get(*seg) {
        Some(v) if rest.is_empty() => match v.get_ref() {
            DeValue::Table(_) => Err(format!("`{seg}` is a table: set one of its keys")),
            _ => Ok(Site::Replace(v.span())),
        },
        Some(v) => match v.get_ref() {
            DeValue::Table(inner) => {
                let a = anchor_of(text, v.span(), inner, anchor, seg);
                resolve(text, inner, &a, rest)
            }
            _ => Err(format!("`{seg}` is not a table")),
        },
        None => {
            let key: Vec<String> = anchor
                .prefix
                .iter()
                .map(String::as_str)
                .chain(segs.iter().copied())
                .map(key_text)
                .collect();
            Ok(Site::Insert {
                at: anchor.at,
                key: key.join("."),
                inline: anchor.inline,
                table_line: anchor.line,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "seed = 1\n[plant]\n# c\ncoulomb_n = 0.2\nfric.mu = 1\n[model]\nx = { a = 1 }\ne = {}\n[[controller]]\nkind = \"ngpc\"\n[[controller]]\nkind = \"pi\"\nlabel = \"b\"\n";

    fn spliced(keys: &[&str], values: &[&str]) -> (Template, Spliced) {
        let keys: Vec<(&str, &str)> = keys.iter().map(|k| (*k, *k)).collect();
        let t = Template::new(TEXT, Path::new("s.toml"), &keys).unwrap();
        let v: Vec<String> = values.iter().map(|s| s.to_string()).collect();
        let s = t.splice(&v);
        (t, s)
    }

    #[test]
    fn values_go_where_their_keys_are_and_new_keys_under_their_table() {
        let (t, s) = spliced(
            &[
                "plant.coulomb_n",
                "plant.nope",
                "fric.no",
                "model.x.b",
                "model.e.c",
                "plant.fric.nu",
            ],
            &["0.5", "3", "4", "5", "6", "8"],
        );
        let doc: toml::Table = toml::from_str(&s.text).unwrap();
        assert_eq!(doc["plant"]["coulomb_n"].as_float(), Some(0.5));
        assert_eq!(doc["plant"]["nope"].as_integer(), Some(3));
        assert_eq!(doc["fric"]["no"].as_integer(), Some(4));
        assert_eq!(doc["model"]["x"]["b"].as_integer(), Some(5));
        assert_eq!(doc["model"]["e"]["c"].as_integer(), Some(6));
        assert_eq!(doc["plant"]["fric"]["nu"].as_integer(), Some(8));
        assert_eq!(doc["plant"]["fric"]["mu"].as_integer(), Some(1));
        // Every line of the user's file keeps its origin; inserted ones blame their table.
        let line = |needle: &str| s.text.lines().position(|l| l.contains(needle)).unwrap() + 1;
        let o = t.origin(&s, line("kind = \"pi\""));
        assert_eq!((o.line, o.setting), (12, None));
        let o = t.origin(&s, line("nope = 3"));
        assert_eq!((o.line, o.setting), (2, Some(1)));
        let o = t.origin(&s, line("coulomb_n = 0.5"));
        assert_eq!((o.line, o.setting), (4, Some(0)));
        let o = t.origin(&s, line("fric.no"));
        assert_eq!((o.line, o.setting), (1, Some(2)));
    }

    #[test]
    fn top_level_keys_are_replaced_or_inserted_before_the_first_table() {
        let (t, s) = spliced(&["seed", "name"], &["3", "\"run 7\""]);
        let doc: toml::Table = toml::from_str(&s.text).unwrap();
        assert_eq!(doc["seed"].as_integer(), Some(3));
        assert_eq!(doc["name"].as_str(), Some("run 7"));
        assert_eq!(doc["plant"]["coulomb_n"].as_float(), Some(0.2));
        let line = |needle: &str| s.text.lines().position(|l| l.contains(needle)).unwrap() + 1;
        let o = t.origin(&s, line("seed = 3"));
        assert_eq!((o.line, o.setting), (1, Some(0)));
        let o = t.origin(&s, line("name = "));
        assert_eq!((o.line, o.setting), (1, Some(1)));
    }

    #[test]
    fn controller_keys_reach_every_controller_or_the_labelled_one() {
        let (_, s) = spliced(&["controller.horizon_s", "controller[b].p0"], &["2.0", "7"]);
        let doc: toml::Table = toml::from_str(&s.text).unwrap();
        let c = doc["controller"].as_array().unwrap();
        assert!(c.iter().all(|c| c["horizon_s"].as_float() == Some(2.0)));
        assert_eq!(c[1]["p0"].as_integer(), Some(7));
        assert!(c[0].get("p0").is_none());
        let keys = [("a", "controller.kind"), ("b", "controller[ngpc].kind")];
        let e = Template::new(TEXT, Path::new("s.toml"), &keys)
            .err()
            .unwrap();
        assert!(e.contains("both set one key"), "{e}");
        let e = Template::new(TEXT, Path::new("s.toml"), &[("c", "controller[zz].x")])
            .err()
            .unwrap();
        assert!(e.contains("no controller labelled `zz`"), "{e}");
    }
}
