//! A sweep's rows and how they are written: CSV cells (the columns of
//! [`csv::sweep_header`]), JSON, and the header line a shard CSV starts with.

use crate::run::Summary;
use ngpc_output::csv;

/// One row of a sweep.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    /// The variant's index in the whole sweep.
    pub variant: usize,
    /// Its swept values, by key.
    pub values: Vec<(String, String)>,
    /// The run's summary (status, metrics).
    pub summary: Summary,
}

impl Row {
    /// The row's CSV cells: `variant`, the swept values, `plant,controller,kind,status`, the
    /// metrics (empty where a run has none), then [`csv::SWEEP_TAIL`]: the scenario, the
    /// output and the units. A swept string is its text.
    pub fn cells(&self) -> Vec<String> {
        let v = serde_json::to_value(&self.summary).expect("a summary serialises");
        let mut cells = vec![self.variant.to_string()];
        cells.extend(self.values.iter().map(|(_, x)| cell_of(x)));
        cells.extend([
            self.summary.plant.to_string(),
            self.summary.controller.clone(),
            self.summary.kind.clone(),
            self.summary.status.name().to_owned(),
        ]);
        for m in Summary::METRICS {
            cells.push(match v.get(*m) {
                Some(serde_json::Value::Number(n)) => n.to_string(),
                _ => String::new(),
            });
        }
        let s = &self.summary;
        cells.extend(
            [
                &s.scenario,
                &s.output,
                &s.output_unit,
                &s.input_unit,
                &s.disturbance_unit,
            ]
            .map(String::clone),
        );
        cells
    }

    /// The row as an element of the JSON array (`serde_json`'s pretty form, indented one level).
    pub fn json_element(&self) -> String {
        let text = serde_json::to_string_pretty(self).expect("a row serialises");
        let mut out = String::with_capacity(text.len() + 64);
        for (k, line) in text.lines().enumerate() {
            if k > 0 {
                out.push('\n');
            }
            out.push_str("  ");
            out.push_str(line);
        }
        out
    }
}

/// Writes rows as the CSV of a whole sweep (the header, then a line per row).
pub fn write_csv(
    rows: &[Row],
    keys: &[String],
    out: &mut dyn std::io::Write,
) -> std::io::Result<()> {
    let mut w = csv::writer(out);
    w.write_record(csv::sweep_header(keys))?;
    for r in rows {
        w.write_record(r.cells())?;
    }
    w.flush()
}

/// A swept value's CSV cell: a string as itself (the writer quotes it where it must), any
/// other value as its TOML text.
fn cell_of(text: &str) -> String {
    if !text.starts_with(['"', '\'']) {
        return text.to_owned();
    }
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|t| t.get("v")?.as_str().map(str::to_owned))
        .unwrap_or_else(|| text.to_owned())
}

/// What a shard CSV's first line says of it: enough for `sweep merge` to prove the shards
/// rebuild one whole sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShardHeader {
    /// This shard `K` of `N` (1-based).
    pub shard: (usize, usize),
    /// The sweep's hash ([`super::plan::Plan::hash`]).
    pub sweep: u64,
    /// Variants in the whole sweep.
    pub variants: usize,
    /// Rows per variant (plants × controllers).
    pub rows_per_variant: usize,
}

/// How a shard's first line starts.
const SHARD_TAG: &str = "# ngpc sweep shard";

impl ShardHeader {
    /// The line (without its end): `# ngpc sweep shard K/N: sweep HASH; V variants; R rows per
    /// variant` (no comma or quote, so that a CSV reader reads it as one cell).
    pub fn line(&self) -> String {
        format!(
            "{SHARD_TAG} {}/{}: sweep {:016x}; {} variants; {} rows per variant",
            self.shard.0, self.shard.1, self.sweep, self.variants, self.rows_per_variant
        )
    }

    /// Reads a shard's first line; `None` if it is not one.
    pub fn parse(line: &str) -> Option<Self> {
        let rest = line.strip_prefix(SHARD_TAG)?.strip_prefix(' ')?;
        let (kn, rest) = rest.split_once(": sweep ")?;
        let (k, n) = kn.split_once('/')?;
        let (hash, rest) = rest.split_once("; ")?;
        let (v, rest) = rest.split_once(" variants; ")?;
        let r = rest.strip_suffix(" rows per variant")?;
        let h = Self {
            shard: (k.parse().ok()?, n.parse().ok()?),
            sweep: u64::from_str_radix(hash, 16)
                .ok()
                .filter(|_| hash.len() == 16)?,
            variants: v.parse().ok()?,
            rows_per_variant: r.parse().ok()?,
        };
        (h.line() == line).then_some(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_swept_string_is_its_text_in_the_csv() {
        let s = |x: &str| toml::Value::String(x.into()).to_string();
        assert_eq!(cell_of(&s("body-locked")), "body-locked");
        assert_eq!(cell_of(&s("a, \"b\"")), "a, \"b\"");
        assert_eq!(cell_of("0.25"), "0.25");
        assert_eq!(cell_of("true"), "true");
    }

    #[test]
    fn a_shard_header_reads_back_and_nothing_else_does() {
        let h = ShardHeader {
            shard: (2, 4),
            sweep: 0x0123_4567_89ab_cdef,
            variants: 40,
            rows_per_variant: 2,
        };
        assert_eq!(ShardHeader::parse(&h.line()), Some(h));
        for bad in [
            "variant,plant.coulomb_n,plant",
            "# ngpc sweep shard 2/4: sweep 123; 40 variants; 2 rows per variant",
            "# ngpc sweep shard 2/x: sweep 0123456789abcdef; 40 variants; 2 rows per variant",
            "# ngpc sweep shard 02/4: sweep 0123456789abcdef; 40 variants; 2 rows per variant",
        ] {
            assert_eq!(ShardHeader::parse(bad), None, "{bad}");
        }
    }
}
