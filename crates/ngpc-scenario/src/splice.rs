//! A variant's scenario text: the user's own text with each swept value written where its key
//! is by `toml_edit`, which keeps the user's layout and comments (a key the file lacks goes
//! first in its table: on a line of its own under a header, or after an inline table's `{`; in
//! a table made by dotted keys, first among that table's keys, which toml_edit keeps together),
//! and for every line of the result the user's line it came from (read back from the result's
//! spans), so that a variant's error quotes the user's file and names the `--set` argument
//! behind the line it blames.

use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;

use toml::de::{DeTable, DeValue};
use toml_edit::{DocumentMut, InlineTable, Item, Table, Value};

use crate::ScenarioError;

/// One step from a table to the next.
#[derive(Clone, Debug, PartialEq)]
enum Step {
    /// The table under a key.
    Key(String),
    /// An element of an array of tables (a `[[controller]]`).
    Element(usize),
}

/// What the user's text holds where a setting writes.
#[derive(Clone, Debug, PartialEq)]
enum Held {
    /// The key is there: its value's bytes, replaced.
    Value(Range<usize>),
    /// The key is not: it goes first into its table, whose line is `table_line` (1 for the top
    /// level).
    Missing { inline: bool, table_line: usize },
}

/// Where a setting writes.
#[derive(Clone, Debug, PartialEq)]
struct Site {
    /// The table its key is written in (the top level, a header's, an inline table's; or, for
    /// a key that is there, a table made by dotted keys).
    table: Vec<Step>,
    /// The keys from that table to the value: one, or (a key the file lacks) the dotted path
    /// through tables made by dotted keys or that the file lacks too.
    keys: Vec<String>,
    held: Held,
}

/// The table a key is looked up in: how a key the file lacks is inserted there.
#[derive(Clone, Debug)]
struct Anchor {
    /// The table an inserted key goes into (a table made by dotted keys has no header of its
    /// own: its keys go into the table above, by their dotted path).
    path: Vec<Step>,
    /// Whether it is an inline table (`{ … }`).
    inline: bool,
    /// The table's line.
    line: usize,
    /// The dotted path from the anchor's table to this one.
    prefix: Vec<String>,
}

/// The user's scenario text with every setting's sites resolved once.
pub struct Template {
    text: String,
    /// The text as `toml_edit` holds it, each variant's values written into a copy.
    doc: DocumentMut,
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
    /// What each setting wrote, in the text's order: its bytes in `text` (an inserted key's
    /// whole line where it has one of its own), the setting, and the user's line it stands for;
    /// read from `text` the first time a line's origin is asked (for an error only).
    written: OnceLock<Vec<Written>>,
}

/// The bytes a setting wrote at one site.
#[derive(Clone, Debug)]
struct Written {
    bytes: Range<usize>,
    setting: usize,
    /// The user's line: the key's, or its table's for an inserted key.
    user_line: usize,
    /// The line ends of the user's value it replaced (0 for an inserted key).
    user_newlines: usize,
}

fn line_of(text: &str, byte: usize) -> usize {
    text.as_bytes()[..byte.min(text.len())]
        .iter()
        .filter(|b| **b == b'\n')
        .count()
        + 1
}

fn newlines(text: &str, r: Range<usize>) -> usize {
    text.get(r).map_or(0, |s| s.matches('\n').count())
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
        let not_toml = |e: String| {
            format!(
                "{}: {}",
                path.display(),
                e.lines().next().unwrap_or("not TOML")
            )
        };
        let root = DeTable::parse(&text).map_err(|e| not_toml(e.to_string()))?;
        let doc: DocumentMut = text.parse().map_err(|e| not_toml(format!("{e}")))?;
        let top = Anchor {
            path: Vec::new(),
            inline: false,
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
        // Every site takes a value (one --set going through a key another sets to a value
        // does not), so that no variant's value is left out.
        let mut trial = doc.clone();
        for ((arg, _), sites) in keys.iter().zip(&sites) {
            if sites
                .iter()
                .any(|s| write(&mut trial, s, &Value::from(0)).is_none())
            {
                return Err(format!(
                    "--set {}: it goes through a key another --set sets to a value",
                    super::setting::shown(arg)
                ));
            }
        }
        Ok(Self { text, doc, sites })
    }

    /// The text with `values[i]` (TOML text) written at setting `i`'s sites.
    pub fn splice(&self, values: &[String]) -> Spliced {
        let mut doc = self.doc.clone();
        let mut anchors: Vec<&[Step]> = Vec::new();
        for (sites, v) in self.sites.iter().zip(values) {
            // The program's own TOML text of a value (`input::toml_text`): it parses. Were it
            // not to, the value goes in as a string and the scenario's reader says its type
            // is wrong, naming the `--set`.
            let value: Value = v.parse().unwrap_or_else(|_| Value::from(v.as_str()));
            for s in sites {
                // Every site takes a value: `new` tried them all.
                let _ = write(&mut doc, s, &value);
                if matches!(s.held, Held::Missing { .. }) && !anchors.contains(&&s.table[..]) {
                    anchors.push(&s.table);
                }
            }
        }
        for a in anchors {
            inserted_first(&mut doc, a);
        }
        Spliced {
            text: doc.to_string(),
            written: OnceLock::new(),
        }
    }

    /// Where each setting's value is in a variant's `text` (read back with its spans).
    fn written(&self, text: &str) -> Vec<Written> {
        let Ok(root) = DeTable::parse(text) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (setting, sites) in self.sites.iter().enumerate() {
            for s in sites {
                let path: Vec<Step> = s
                    .table
                    .iter()
                    .cloned()
                    .chain(s.keys.iter().cloned().map(Step::Key))
                    .collect();
                let Some(v) = value_at(root.get_ref(), &path) else {
                    continue;
                };
                let v = v.span();
                let (bytes, user_line, user_newlines) = match &s.held {
                    Held::Value(r) => (
                        v,
                        line_of(&self.text, r.start),
                        newlines(&self.text, r.clone()),
                    ),
                    Held::Missing {
                        inline: true,
                        table_line,
                    } => (v, *table_line, 0),
                    // A line of its own: from its start through its line end.
                    Held::Missing { table_line, .. } => {
                        let start = text[..v.start].rfind('\n').map_or(0, |k| k + 1);
                        let end = text[v.end..]
                            .find('\n')
                            .map_or(text.len(), |k| v.end + k + 1);
                        (start..end, *table_line, 0)
                    }
                };
                out.push(Written {
                    bytes,
                    setting,
                    user_line,
                    user_newlines,
                });
            }
        }
        out.sort_by_key(|w| (w.bytes.start, w.setting));
        out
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
        let written = s.written.get_or_init(|| self.written(&s.text));
        // The setting whose bytes fall on this line, if any.
        let setting = written
            .iter()
            .find(|w| w.bytes.start <= end && w.bytes.end > start)
            .map(|w| w.setting);
        // A line that starts in what a setting wrote stands for that setting's line; any
        // other is the user's, counted past what the settings wrote and replaced before it.
        if let Some(w) = written.iter().find(|w| w.bytes.contains(&start)) {
            return Origin {
                line: w.user_line,
                setting,
            };
        }
        let before = written.iter().filter(|w| w.bytes.end <= start);
        let (ours, theirs) = before.fold((0, 0), |(o, t), w| {
            (o + newlines(&s.text, w.bytes.clone()), t + w.user_newlines)
        });
        Origin {
            line: line_of(&s.text, start) - ours + theirs,
            setting,
        }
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

/// Writes `value` at site `s` of `doc`: in place of the value there (its spacing and comment
/// kept), or under a new key (through tables made by dotted keys).
fn write(doc: &mut DocumentMut, s: &Site, value: &Value) -> Option<()> {
    let (leaf, path) = s.keys.split_last()?;
    match table_at(TableMut::Table(doc.as_table_mut()), &s.table)? {
        TableMut::Table(mut t) => {
            if let Held::Value(_) = s.held {
                let old = t.get_mut(leaf)?.as_value_mut()?;
                *old = with_decor(value, old);
                return Some(());
            }
            for k in path {
                t = t
                    .entry(k)
                    .or_insert_with(|| {
                        let mut d = Table::new();
                        d.set_dotted(true);
                        Item::Table(d)
                    })
                    .as_table_mut()?;
            }
            t.insert(leaf, Item::Value(fresh(value)));
        }
        TableMut::Inline(mut t) => {
            if let Held::Value(_) = s.held {
                let old = t.get_mut(leaf)?;
                *old = with_decor(value, old);
                return Some(());
            }
            for k in path {
                t = t
                    .entry(k.as_str())
                    .or_insert_with(|| {
                        let mut d = InlineTable::new();
                        d.set_dotted(true);
                        Value::InlineTable(d)
                    })
                    .as_inline_table_mut()?;
            }
            t.insert(leaf.as_str(), fresh(value));
        }
    }
    Some(())
}

/// `value` with `old`'s spacing and comment around it.
fn with_decor(value: &Value, old: &Value) -> Value {
    let mut v = value.clone();
    *v.decor_mut() = old.decor().clone();
    v
}

/// `value` spaced as `toml_edit` spaces a new key's.
fn fresh(value: &Value) -> Value {
    let mut v = value.clone();
    v.decor_mut().clear();
    v
}

/// Puts the keys inserted into table `path` first, in the order they were inserted (a key the
/// user wrote has its text; an inserted one has none), as if each were written just under the
/// table's header or after its `{`.
fn inserted_first(doc: &mut DocumentMut, path: &[Step]) {
    let new_first =
        |a: &toml_edit::Key, b: &toml_edit::Key| a.as_repr().is_some().cmp(&b.as_repr().is_some());
    match table_at(TableMut::Table(doc.as_table_mut()), path) {
        Some(TableMut::Table(t)) => t.sort_values_by(|a, _, b, _| new_first(a, b)),
        Some(TableMut::Inline(t)) => t.sort_values_by(|a, _, b, _| new_first(a, b)),
        None => {}
    }
}

/// A table of a `toml_edit` document, with a header or inline.
enum TableMut<'a> {
    Table(&'a mut Table),
    Inline(&'a mut InlineTable),
}

/// The table at `path` under `t`.
fn table_at<'a>(t: TableMut<'a>, path: &[Step]) -> Option<TableMut<'a>> {
    let Some((Step::Key(k), rest)) = path.split_first() else {
        return if path.is_empty() { Some(t) } else { None };
    };
    let element = match rest.first() {
        Some(Step::Element(n)) => Some(*n),
        _ => None,
    };
    let rest = if element.is_some() { &rest[1..] } else { rest };
    let next = match t {
        TableMut::Table(t) => match (t.get_mut(k)?, element) {
            (Item::ArrayOfTables(a), Some(n)) => TableMut::Table(a.get_mut(n)?),
            (Item::Table(t), None) => TableMut::Table(t),
            (Item::Value(v), e) => inline_at(v, e)?,
            _ => return None,
        },
        TableMut::Inline(t) => inline_at(t.get_mut(k)?, element)?,
    };
    table_at(next, rest)
}

/// The inline table `v` is (or its element `element`, of an array of inline tables).
fn inline_at(v: &mut Value, element: Option<usize>) -> Option<TableMut<'_>> {
    match (v, element) {
        (Value::InlineTable(t), None) => Some(TableMut::Inline(t)),
        (Value::Array(a), Some(n)) => match a.get_mut(n)? {
            Value::InlineTable(t) => Some(TableMut::Inline(t)),
            _ => None,
        },
        _ => None,
    }
}

/// The value at `path` in a parsed text, with its span.
fn value_at<'a, 'i>(t: &'a DeTable<'i>, path: &[Step]) -> Option<&'a toml::Spanned<DeValue<'i>>> {
    let (Step::Key(k), rest) = path.split_first()? else {
        return None;
    };
    let v = t.get(k.as_str())?;
    match (rest.first(), v.get_ref()) {
        (None, _) => Some(v),
        (Some(Step::Element(n)), DeValue::Array(a)) => match a.get(*n)?.get_ref() {
            DeValue::Table(inner) => value_at(inner, &rest[1..]),
            _ => None,
        },
        (Some(Step::Key(_)), DeValue::Table(inner)) => value_at(inner, rest),
        _ => None,
    }
}

/// The sites of one `--set` key.
fn resolve_key(text: &str, root: &DeTable, top: &Anchor, key: &str) -> Result<Vec<Site>, String> {
    // A top-level key (`seed`): a site in the top-level table. A label in brackets may hold
    // dots of its own (`controller[a.b].order`): the key's path starts after its `]`.
    let split = match key.strip_prefix("controller[").and_then(|r| r.find("].")) {
        Some(end) => Some(key.split_at("controller[".len() + end + 1)),
        None => key.split_once('.'),
    };
    let Some((head, rest)) = split else {
        return Ok(vec![resolve(text, root, top, &[], &[key])?]);
    };
    let rest = rest.strip_prefix('.').unwrap_or(rest);
    let label = head
        .strip_prefix("controller[")
        .and_then(|h| h.strip_suffix(']'));
    if label.is_none() && head != "controller" {
        let segs: Vec<&str> = key.split('.').collect();
        return Ok(vec![resolve(text, root, top, &[], &segs)?]);
    }
    let list = match root.get("controller").map(|v| v.get_ref()) {
        Some(DeValue::Array(a)) => a,
        _ => return Err("the scenario has no [[controller]]".into()),
    };
    let segs: Vec<&str> = rest.split('.').collect();
    let mut sites = Vec::new();
    let mut names = Vec::new();
    for (n, c) in list.iter().enumerate() {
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
        names.push(format!("`{name}`"));
        if label.is_some_and(|l| l != name) {
            continue;
        }
        let here = [Step::Key("controller".into()), Step::Element(n)];
        let anchor = anchor_of(text, c.span(), top, &here, "controller");
        sites.push(resolve(text, t, &anchor, &here, &segs)?);
    }
    match label {
        Some(l) if sites.is_empty() => Err(format!(
            "no controller labelled `{l}`; the scenario's are {} (a controller's `label`, or \
             its `kind` where it has none)",
            names.join(", ")
        )),
        _ => Ok(sites),
    }
}

/// How keys are inserted into the table at `here`, whose value spans `span` (its `[header]`,
/// its `{ … }`, or — for a table made by dotted keys — the key itself).
fn anchor_of(text: &str, span: Range<usize>, parent: &Anchor, here: &[Step], seg: &str) -> Anchor {
    let head = &text[span.clone()];
    if head.starts_with('[') || head.starts_with('{') {
        Anchor {
            path: here.to_vec(),
            inline: head.starts_with('{'),
            line: line_of(text, span.start),
            prefix: Vec::new(),
        }
    } else {
        let mut a = parent.clone();
        a.prefix.push(seg.to_owned());
        a
    }
}

/// The site of `segs` in table `t` (at `here`, reached through `anchor`).
fn resolve(
    text: &str,
    t: &DeTable,
    anchor: &Anchor,
    here: &[Step],
    segs: &[&str],
) -> Result<Site, String> {
    let (seg, rest) = segs.split_first().ok_or("an empty key")?;
    match t.get(*seg) {
        Some(v) if rest.is_empty() => match v.get_ref() {
            DeValue::Table(_) => Err(format!("`{seg}` is a table: set one of its keys")),
            DeValue::Array(a)
                if text[v.span()].starts_with("[[")
                    && a.iter().any(|e| matches!(e.get_ref(), DeValue::Table(_))) =>
            {
                Err(format!(
                    "`{seg}` is an array of tables (`[[{seg}]]`), not a value: write its tables \
                     in the file"
                ))
            }
            _ => Ok(Site {
                table: here.to_vec(),
                keys: vec![(*seg).to_owned()],
                held: Held::Value(v.span()),
            }),
        },
        Some(v) => match v.get_ref() {
            DeValue::Table(inner) => {
                let mut next = here.to_vec();
                next.push(Step::Key((*seg).to_owned()));
                let a = anchor_of(text, v.span(), anchor, &next, seg);
                resolve(text, inner, &a, &next, rest)
            }
            _ => Err(format!("`{seg}` is not a table")),
        },
        None => Ok(Site {
            table: anchor.path.clone(),
            keys: anchor
                .prefix
                .iter()
                .cloned()
                .chain(segs.iter().map(|s| (*s).to_owned()))
                .collect(),
            held: Held::Missing {
                inline: anchor.inline,
                table_line: anchor.line,
            },
        }),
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

    #[test]
    fn the_users_layout_and_comments_stay_around_a_replaced_value() {
        let text = "# top\nseed = 1   # the seed\n[plant]\nk = [\n  1,\n  2,\n] # after\nq = 3\n";
        let keys = [("plant.k", "plant.k"), ("seed", "seed")];
        let t = Template::new(text, Path::new("s.toml"), &keys).unwrap();
        let s = t.splice(&["[5]".into(), "2".into()]);
        assert_eq!(
            s.text,
            "# top\nseed = 2   # the seed\n[plant]\nk = [5] # after\nq = 3\n"
        );
        // `q` is the user's line 8, three lines down in the variant; `k` its line 4.
        let o = t.origin(&s, 5);
        assert_eq!((o.line, o.setting), (8, None));
        let o = t.origin(&s, 4);
        assert_eq!((o.line, o.setting), (4, Some(0)));
        let o = t.origin(&s, 2);
        assert_eq!((o.line, o.setting), (2, Some(1)));
    }

    #[test]
    fn a_new_key_of_a_dotted_table_goes_beside_its_keys_and_blames_the_header() {
        // toml_edit keeps a dotted table's keys together: `fric.nu` goes first among them,
        // before `fric.mu` (the hand-written splice put it under `[plant]`).
        let (t, s) = spliced(&["plant.fric.nu"], &["8"]);
        assert!(
            s.text
                .contains("coulomb_n = 0.2\nfric.nu = 8\nfric.mu = 1\n"),
            "{}",
            s.text
        );
        let line = s.text.lines().position(|l| l == "fric.nu = 8").unwrap() + 1;
        let o = t.origin(&s, line);
        assert_eq!((o.line, o.setting), (2, Some(0)));
        let o = t.origin(&s, line + 1);
        assert_eq!((o.line, o.setting), (5, None));
    }

    #[test]
    fn two_new_keys_of_an_empty_inline_table_make_toml() {
        let (t, s) = spliced(&["model.e.c", "model.e.d"], &["6", "7"]);
        assert!(s.text.contains("e = { c = 6, d = 7 }\n"), "{}", s.text);
        let doc: toml::Table = toml::from_str(&s.text).unwrap();
        assert_eq!(doc["model"]["e"]["d"].as_integer(), Some(7));
        let line = s.text.lines().position(|l| l.starts_with("e = ")).unwrap() + 1;
        assert_eq!(t.origin(&s, line).setting, Some(0));
    }

    #[test]
    fn an_array_of_tables_or_a_key_through_a_set_value_is_refused() {
        let text = "[[load]]\nkind = \"step\"\n[plant]\nk = 1\n";
        let e = Template::new(text, Path::new("s.toml"), &[("load=3", "load")])
            .err()
            .unwrap();
        assert_eq!(
            e,
            "--set load=3: `load` is an array of tables (`[[load]]`), not a value: write its \
             tables in the file"
        );
        let keys = [("plant.a=1", "plant.a"), ("plant.a.b=2", "plant.a.b")];
        let e = Template::new(text, Path::new("s.toml"), &keys)
            .err()
            .unwrap();
        assert!(e.starts_with("--set plant.a.b=2: it goes through"), "{e}");
    }
}
