//! The `--set` grammar: `KEY=SPEC` (a grid axis: `start:stop:count`, `a,b,c` or one value) and
//! `KEY~normal(m,s)` / `KEY~uniform(a,b)` (a Monte Carlo draw per run).

use crate::ScenarioError;

/// How one key varies.
#[derive(Clone, Debug, PartialEq)]
pub enum Spec {
    /// These values, one variant each (a grid axis).
    Values(Vec<toml::Value>),
    /// A normal distribution (Monte Carlo).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (≥ 0).
        std: f64,
    },
    /// A uniform distribution on `[low, high)` (Monte Carlo).
    Uniform {
        /// Low end.
        low: f64,
        /// High end.
        high: f64,
    },
}

/// `KEY=SPEC` or `KEY~DIST`, parsed.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// The dotted key as written.
    pub key: String,
    /// How it varies.
    pub spec: Spec,
    /// The argument as given (`plant.coulomb_n=0:0.5:11`), for messages.
    pub arg: String,
}

fn bad(arg: &str, why: impl std::fmt::Display) -> ScenarioError {
    ScenarioError::Set(format!("--set {}: {why}", shown(arg)))
}

/// An argument as a message echoes it: on one line (a control character written as its
/// escape, `\n`) and at most a window long ([`ngpc_sim::input::window`]).
pub fn shown(arg: &str) -> String {
    let one_line: String = arg
        .chars()
        .map(|c| {
            if ngpc_sim::input::is_hidden_control(c) {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect();
    ngpc_sim::input::window(&one_line, None)
}

/// A key that is not a dotted path: one of the scenario's top-level values
/// ([`crate::TOP_LEVEL_KEYS`]), or why not.
fn top_level(key: &str) -> Result<(), String> {
    use crate::{TOP_LEVEL_KEYS, TOP_LEVEL_TABLES};
    if TOP_LEVEL_KEYS.contains(&key) {
        return Ok(());
    }
    let listed = TOP_LEVEL_KEYS.join(", ");
    if TOP_LEVEL_TABLES.contains(&key) {
        return Err(format!(
            "`{key}` is a table: set one of its keys (e.g. plant.coulomb_n, \
             controller.horizon_s, timing.duration_s); the top-level values are {listed}"
        ));
    }
    Err(format!(
        "a scenario has no top-level key `{key}`: the keys are {listed} at the top, the \
         others dotted paths such as plant.coulomb_n or controller.horizon_s"
    ))
}

fn value(s: &str) -> toml::Value {
    let s = s.trim();
    // An array or an inline table (a per-joint list, a payload) as TOML writes it.
    if ((s.starts_with('[') && s.ends_with(']')) || (s.starts_with('{') && s.ends_with('}')))
        && let Ok(t) = toml::from_str::<toml::Table>(&format!("v = {s}"))
        && let Some(v) = t.get("v")
    {
        return v.clone();
    }
    if let Ok(i) = s.parse::<i64>() {
        return toml::Value::Integer(i);
    }
    if let Ok(x) = s.parse::<f64>() {
        return toml::Value::Float(x);
    }
    match s {
        "true" => toml::Value::Boolean(true),
        "false" => toml::Value::Boolean(false),
        _ => toml::Value::String(s.trim_matches('"').to_owned()),
    }
}

/// `v` split at its commas outside brackets, braces and quotes: `a,b,c` is three values,
/// `[0.1,0.2],[0.3,0.4]` two arrays.
fn split_top(v: &str) -> Vec<&str> {
    let (mut out, mut depth, mut quote, mut start) = (Vec::new(), 0i32, None::<char>, 0);
    for (i, c) in v.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, ',') if depth == 0 => {
                out.push(&v[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&v[start..]);
    out
}

/// Whether `text` is written as an integer (no point, no exponent).
fn is_integer_text(text: &str) -> bool {
    text.trim().parse::<i64>().is_ok()
}

/// The grid point a share `f` of the way from `start` to `stop`, rounded to 15 significant
/// digits: `0.1:0.5:5` gives 0.3, not the 0.30000000000000004 of the arithmetic (the rounding
/// moves a value by at most 5e-15 of it, and lands on the decimal a user typed the ends in).
pub fn grid_point(start: f64, stop: f64, f: f64) -> f64 {
    let v = start + (stop - start) * f;
    format!("{v:.14e}").parse().unwrap_or(v)
}

/// `start:stop:count`: `count` evenly spaced values, both ends included (integers when the
/// ends are integers a whole step apart).
fn range_spec(arg: &str, parts: &[&str]) -> Result<Spec, ScenarioError> {
    let nums: Vec<f64> = parts
        .iter()
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad(arg, "start:stop:count takes three numbers"))?;
    let n = nums[2];
    if !(nums[0].is_finite() && nums[1].is_finite())
        || n.fract() != 0.0
        || !(1.0..=100_000.0).contains(&n)
    {
        return Err(bad(
            arg,
            "start:stop:count needs finite ends and a count from 1 to 100000 (the count of \
             values, both ends included: 0:0.5:6 is 0, 0.1, …, 0.5; not MATLAB's \
             start:step:stop)",
        ));
    }
    let n = n as usize;
    // Integer ends a whole step apart give integers (`order=1:5:5`: an integer key).
    let step = if n > 1 {
        (nums[1] - nums[0]) / (n - 1) as f64
    } else {
        0.0
    };
    let integers = is_integer_text(parts[0])
        && is_integer_text(parts[1])
        && step.fract() == 0.0
        && nums[0].abs().max(nums[1].abs()) < 9e15;
    Ok(Spec::Values(
        (0..n)
            .map(|i| {
                if integers {
                    return toml::Value::Integer(nums[0] as i64 + i as i64 * step as i64);
                }
                let f = if n == 1 {
                    0.0
                } else {
                    i as f64 / (n - 1) as f64
                };
                toml::Value::Float(grid_point(nums[0], nums[1], f))
            })
            .collect(),
    ))
}

/// Parses `KEY=SPEC` / `KEY~normal(m,s)` / `KEY~uniform(a,b)`.
pub fn parse_setting(arg: &str) -> Result<Setting, ScenarioError> {
    let (key, spec) = if let Some((k, d)) = arg.split_once('~') {
        let d = d.trim();
        let args = |name: &str| -> Result<(f64, f64), ScenarioError> {
            let inner = d
                .strip_prefix(name)
                .and_then(|r| r.strip_prefix('('))
                .and_then(|r| r.strip_suffix(')'))
                .ok_or_else(|| bad(arg, format!("write {name}(a,b)")))?;
            let v: Vec<f64> = inner
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| bad(arg, format!("{name}(a,b) takes two numbers")))?;
            match v.as_slice() {
                [a, b] if a.is_finite() && b.is_finite() => Ok((*a, *b)),
                _ => Err(bad(arg, format!("{name}(a,b) takes two finite numbers"))),
            }
        };
        let spec = if d.starts_with("normal") {
            let (mean, std) = args("normal")?;
            if std < 0.0 {
                return Err(bad(arg, "the standard deviation must be >= 0"));
            }
            Spec::Normal { mean, std }
        } else if d.starts_with("uniform") {
            let (low, high) = args("uniform")?;
            if low >= high {
                return Err(bad(arg, "uniform(low,high) needs low < high"));
            }
            Spec::Uniform { low, high }
        } else {
            return Err(bad(
                arg,
                "the distributions are normal(mean,std) and uniform(low,high)",
            ));
        };
        (k, spec)
    } else if let Some((k, v)) = arg.split_once('=') {
        let parts: Vec<&str> = v.split(':').collect();
        let spec = if parts.len() == 3 {
            range_spec(arg, &parts)?
        } else if parts.len() == 2 && parts.iter().all(|p| p.trim().parse::<f64>().is_ok()) {
            return Err(bad(
                arg,
                format!(
                    "a range is start:stop:count, {} values from {} to {} for instance \
                     ({}:{}:5); start:stop alone has no count",
                    5,
                    parts[0].trim(),
                    parts[1].trim(),
                    parts[0].trim(),
                    parts[1].trim()
                ),
            ));
        } else {
            Spec::Values(split_top(v).into_iter().map(value).collect())
        };
        (k, spec)
    } else {
        return Err(bad(
            arg,
            "write KEY=SPEC (a:b:n, a list a,b,c, or a value) or KEY~normal(m,s) / KEY~uniform(a,b)",
        ));
    };
    let key = key.trim();
    if let Some(c) = key.chars().find(|c| ngpc_sim::input::is_hidden_control(*c)) {
        let what = match c {
            '\n' | '\r' | '\u{2028}' | '\u{2029}' | '\u{85}' => "a line break",
            _ => "a control character",
        };
        return Err(bad(
            arg,
            format!(
                "the key has {what} ({}): a key is one line of names and dots, such as \
                 plant.coulomb_n",
                c.escape_default()
            ),
        ));
    }
    if key.is_empty() {
        return Err(bad(
            arg,
            "no key before the `=`: write KEY=VALUE, the key a dotted path such as \
             plant.coulomb_n or a top-level key (seed, name)",
        ));
    }
    if !key.contains('.') {
        top_level(key).map_err(|why| bad(arg, why))?;
    }
    Ok(Setting {
        key: key.to_owned(),
        spec,
        arg: arg.to_owned(),
    })
}

#[cfg(test)]
mod grid_tests {
    use super::*;

    #[test]
    fn top_level_keys_are_keys_and_tables_and_line_breaks_are_named() {
        for arg in ["seed=3", "name=run-7", "description=a b", " seed = 4"] {
            let s = parse_setting(arg).unwrap();
            assert!(!s.key.contains('.'), "{arg}");
        }
        assert!(matches!(
            parse_setting("seed=1,2,3").unwrap().spec,
            Spec::Values(ref v) if v.len() == 3
        ));
        let e = |arg: &str| parse_setting(arg).err().unwrap().to_string();
        let m = e("plant=3");
        assert!(m.contains("`plant` is a table"), "{m}");
        let m = e("sede=3");
        assert!(
            m.contains("no top-level key `sede`") && m.contains("seed"),
            "{m}"
        );
        let m = e("plant.coulomb\n_n=3");
        assert!(m.contains("a line break") && m.contains("\\n"), "{m}");
        assert!(!m.contains('\n'), "one line: {m}");
        let m = e("plant.\u{202e}x=3");
        assert!(
            m.contains("a control character") && !m.contains('\u{202e}'),
            "{m}"
        );
        let m = e("=3");
        assert!(m.contains("no key before"), "{m}");
        // A long argument is echoed as a window.
        let m = e(&format!("plant.{}~weird(1)", "x".repeat(100_000)));
        assert!(m.len() < 1000, "{}", m.len());
    }

    #[test]
    fn integer_ranges_give_integers_and_lists_keep_arrays_whole() {
        let vals = |arg: &str| match parse_setting(arg).unwrap().spec {
            Spec::Values(v) => v.iter().map(|x| x.to_string()).collect::<Vec<_>>(),
            s => panic!("{s:?}"),
        };
        assert_eq!(vals("controller.order=1:5:5"), ["1", "2", "3", "4", "5"]);
        assert_eq!(vals("seed=0:10:3"), ["0", "5", "10"]);
        // Not a whole step, or written as decimals: numbers as before.
        assert_eq!(vals("controller.order=1:2:3"), ["1.0", "1.5", "2.0"]);
        assert_eq!(vals("plant.coulomb_n=0.0:2.0:3"), ["0.0", "1.0", "2.0"]);
        assert_eq!(vals("plant.start=[0.1, 0.2]"), ["[0.1, 0.2]"]);
        assert_eq!(
            vals("plant.start=[0.1,0.2],[0.3,-0.4]"),
            ["[0.1, 0.2]", "[0.3, -0.4]"]
        );
        assert_eq!(vals("name=\"a,b\",c"), ["\"a,b\"", "\"c\""]);
        assert_eq!(
            vals("plant.payload={ link = \"l\", mass_kg = 1.0 }"),
            ["{ link = \"l\", mass_kg = 1.0 }"]
        );
    }

    #[test]
    fn grid_points_land_on_the_decimals_of_their_ends() {
        let s = parse_setting("plant.coulomb_n=0.1:0.5:5").unwrap();
        let Spec::Values(v) = s.spec else { panic!() };
        let text: Vec<String> = v.iter().map(|x| x.to_string()).collect();
        assert_eq!(text, ["0.1", "0.2", "0.3", "0.4", "0.5"]);
        // Ends exactly; a value the arithmetic gets exactly stays exact.
        assert_eq!(grid_point(0.0, 1e-3, 1.0), 1e-3);
        assert_eq!(grid_point(-2.0, 2.0, 0.25), -1.0);
        // Within 5e-15 relative of the arithmetic everywhere (15 significant digits).
        for i in 0..=100 {
            let f = i as f64 / 100.0;
            let (a, b) = (
                grid_point(1.234e-7, 9.87e5, f),
                1.234e-7 + (9.87e5 - 1.234e-7) * f,
            );
            assert!((a - b).abs() <= 5e-15 * b.abs().max(1e-300), "{a} {b}");
        }
    }
}
