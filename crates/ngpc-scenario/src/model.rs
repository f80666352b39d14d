//! `[model]`: the nominal model the controllers know — a family and every one of its
//! parameters.

use toml::Spanned;

use super::error::ScenarioError;
use super::read::{Ctx, Entries, RawTable, quoted};
use ngpc_core::model::ModelSpec;

/// `[model]`: the family (`kind`, default `duffing`) and every one of its parameters; absent,
/// the paper's Duffing slider.
pub(super) fn model(
    cx: &Ctx<'_>,
    table: Option<Spanned<RawTable>>,
    formula: Option<&super::FormulaSetup>,
) -> Result<ModelSpec, ScenarioError> {
    // A model written as formulas was read whole by `formula::read_formula`.
    if let Some(f) = formula {
        return Ok(ModelSpec::Formula(std::sync::Arc::new(f.nominal.clone())));
    }
    let Some(table) = table else {
        return Ok(ModelSpec::default());
    };
    let mut e = Entries::new(cx, "model", table);
    // The names a `kind` may have: the families', and `formula` (read before this table).
    let mut kinds = ModelSpec::KINDS.to_vec();
    kinds.push("formula");
    let kind = e.choice(
        "kind",
        |s| ModelSpec::KINDS.iter().find(|k| **k == s).copied(),
        &kinds,
    )?;
    let kind = kind.map(Spanned::into_inner).unwrap_or("duffing");
    let params = ModelSpec::params_of(kind).expect("a registered kind");
    let mut values = Vec::with_capacity(params.len());
    for p in params {
        let key = e.key(p.key);
        let v = e.f64(p.key)?.ok_or_else(|| {
            cx.err(
                e.line,
                &key,
                "missing",
                format!(
                    "the nominal model of kind \"{kind}\" needs every one of {} ({})",
                    quoted(&params.iter().map(|p| p.key).collect::<Vec<_>>()),
                    p.what
                ),
            )
        })?;
        values.push(cx.num(&key, &v, p.check, p.allowed)?);
    }
    let mut allowed = vec!["kind"];
    allowed.extend(params.iter().map(|p| p.key));
    let line = e.line;
    e.finish(&allowed, &format!("the parameters of kind \"{kind}\""))?;
    ModelSpec::from_values(kind, &values)
        .expect("a registered kind")
        .map_err(|err| cx.err(line, "model", kind, err.to_string()))
}
