//! `--set KEY=VALUE` on one scenario (`run`, `compare`, `check --bless`, `model`, `analyze`,
//! `bench`, `scenario`): the sweep's settings, each with one value, spliced into the user's text
//! as a sweep's variant is ([`crate::splice`]: the same keys, the same checks, errors quoting
//! the user's lines and naming the `--set` argument). The scenario keeps its file: its URDF
//! resolves from the original file's folder, as it did without overrides.

use std::path::{Component, Path, PathBuf};

use crate::arm::ArmScenario;
use crate::setting::{Setting, Spec, parse_setting};
use crate::splice::{Spliced, Template};
use crate::{Scenario, ScenarioError};

/// Parses a fixed `--set KEY=VALUE`: the sweep's grammar with exactly one value.
pub fn parse_fixed(arg: &str) -> Result<Setting, ScenarioError> {
    let s = parse_setting(arg)?;
    match &s.spec {
        Spec::Values(v) if v.len() == 1 => Ok(s),
        _ => Err(ScenarioError::Set(format!(
            "--set {arg}: takes one value here (KEY=VALUE, e.g. plant.coulomb_n=0.3); lists, \
             ranges and distributions are for `ngpc sweep`"
        ))),
    }
}

/// A scenario's text with fixed overrides spliced in, and how to tell its errors in the user's
/// terms.
pub struct Overridden {
    /// The scenario file (`None`: the built-in default).
    path: Option<PathBuf>,
    /// The text as read.
    original: String,
    /// The text with the overrides, and where its lines came from (`None` without overrides).
    spliced: Option<(Template, Spliced)>,
    /// The `--set` arguments, for messages.
    args: Vec<String>,
    /// Each override as `key = value`.
    shown: Vec<String>,
}

/// The name messages give the built-in scenario.
const BUILTIN_NAME: &str = "models/scenarios/default.toml (built in)";

impl Overridden {
    /// Reads the scenario at `path` (the built-in default for `None`) and splices `settings`
    /// in (each must be a fixed one: [`parse_fixed`]).
    pub fn read(path: Option<&Path>, settings: &[Setting]) -> Result<Self, ScenarioError> {
        let original = match path {
            Some(p) => crate::read_file(p)?,
            None => Scenario::builtin_text().to_owned(),
        };
        Self::new(original, path, settings)
    }

    /// The scenario written in `original`, named in messages by `path` (its URDF resolves from
    /// `path`'s folder; `None`: the built-in default's text), with `settings` spliced in (each
    /// a fixed one: [`parse_fixed`]). The Python bindings' scenarios from a string or a dict.
    pub fn new(
        original: String,
        path: Option<&Path>,
        settings: &[Setting],
    ) -> Result<Self, ScenarioError> {
        let file = path.unwrap_or(Path::new(BUILTIN_NAME));
        let mut values = Vec::new();
        let mut shown = Vec::new();
        for s in settings {
            let v = match &s.spec {
                Spec::Values(v) if v.len() == 1 => &v[0],
                _ => {
                    return Err(parse_fixed(&s.arg).err().unwrap_or_else(|| {
                        ScenarioError::Set(format!("--set {}: takes one value here", s.arg))
                    }));
                }
            };
            let v = ngpc_sim::input::toml_text(v);
            shown.push(format!("{} = {v}", s.key));
            values.push(v);
        }
        let spliced = if settings.is_empty() {
            None
        } else {
            let keys: Vec<(&str, &str)> = settings
                .iter()
                .map(|s| (s.arg.as_str(), s.key.as_str()))
                .collect();
            let t = Template::new(&original, file, &keys).map_err(ScenarioError::Set)?;
            let s = t.splice(&values);
            Some((t, s))
        };
        Ok(Self {
            path: path.map(Path::to_owned),
            original,
            spliced,
            args: settings.iter().map(|s| s.arg.clone()).collect(),
            shown,
        })
    }

    /// The text the scenario is read from: the file's, the overrides spliced in.
    pub fn text(&self) -> &str {
        self.spliced
            .as_ref()
            .map_or(self.original.as_str(), |(_, s)| s.text.as_str())
    }

    /// The file the scenario is named by in messages and its URDF resolves from.
    pub fn file(&self) -> &Path {
        self.path.as_deref().unwrap_or(Path::new(BUILTIN_NAME))
    }

    /// A scenario error told in the user's terms: the user's line, and the `--set` argument
    /// whose value is on the line it blames.
    pub fn explain(&self, e: ScenarioError) -> ScenarioError {
        match &self.spliced {
            Some((t, s)) => {
                let args: Vec<&str> = self.args.iter().map(String::as_str).collect();
                ScenarioError::Set(t.explain(s, e, &args))
            }
            None => e,
        }
    }

    /// The validated scenario, its overrides listed in [`Scenario::set`].
    pub fn scenario(&self) -> Result<Scenario, ScenarioError> {
        let sc = match &self.path {
            Some(p) => Scenario::parse(self.text(), p),
            None => Scenario::parse_builtin(self.text()),
        };
        let mut sc = sc.map_err(|e| self.explain(e))?;
        sc.set = self.shown.clone();
        Ok(sc)
    }

    /// The validated arm scenario (`[model] kind = "rigid-chain"`), its overrides listed in
    /// [`ArmScenario::set`]. Its errors, as a slider's, quote the user's line and name the
    /// `--set` behind it.
    pub fn arm_scenario(&self) -> Result<ArmScenario, ScenarioError> {
        let mut sc = ArmScenario::parse(self.text(), self.file()).map_err(|e| self.explain(e))?;
        sc.set = self.shown.clone();
        Ok(sc)
    }

    /// Whether the text (with its overrides) is an arm scenario.
    pub fn is_arm(&self) -> bool {
        crate::arm::is_arm(self.text())
    }

    /// A hash of what makes the scenario's runs that does not depend on where the files are
    /// or how they are laid out (FNV-1a): the scenario's keys and values with its overrides
    /// (its TOML parsed and written again, so a comment or a blank line changes nothing), and
    /// its URDF's text (line ends as `\n`).
    pub fn content_hash(&self, sc: &Scenario) -> u64 {
        let urdf = sc.has_carriage().then_some(sc.slider.source.as_path());
        self.hash_with(urdf.as_slice())
    }

    /// [`Self::content_hash`] of an arm scenario: its keys and values, and the text of every
    /// URDF its runs are made from (the plant's, the model's).
    pub fn arm_content_hash(&self, sc: &ArmScenario) -> u64 {
        let urdfs: Vec<&Path> = sc.urdfs.iter().map(PathBuf::as_path).collect();
        self.hash_with(&urdfs)
    }

    fn hash_with(&self, urdfs: &[&Path]) -> u64 {
        let text = self.text();
        let canonical = toml::from_str::<toml::Table>(text)
            .ok()
            .and_then(|t| toml::to_string(&t).ok())
            .unwrap_or_else(|| text.to_owned());
        let mut bytes = canonical.into_bytes();
        for u in urdfs {
            if let Ok(urdf) = std::fs::read_to_string(u) {
                bytes.push(0);
                bytes.extend(urdf.replace("\r\n", "\n").into_bytes());
            }
        }
        crate::fnv1a(&bytes)
    }

    /// The scenario as TOML that loads to the same runs from a file in `dir`: the text with its
    /// overrides, the URDF's path written relative to `dir` (kept as given where it was
    /// absolute), and the keys whose defaults are the program's filled in (`name`, `seed`,
    /// `[plant]` `coulomb_n`, `solver_iterations`, `initial_position_m`, `[timing]
    /// model_loop`); the plant as built in a comment, and where the URDF's path is from
    /// (`dir_said`: "this file's folder", say; never `dir` itself, which may be absolute).
    pub fn resolved_toml(
        &self,
        sc: &Scenario,
        dir: &Path,
        dir_said: &str,
    ) -> Result<String, ScenarioError> {
        let text = self.text();
        let doc: toml::Table = toml::from_str(text)
            .map_err(|e| ScenarioError::Set(format!("{}: {e}", self.file().display())))?;
        let has = |table: &str, key: &str| {
            doc.get(table)
                .and_then(|t| t.as_table())
                .is_some_and(|t| t.contains_key(key))
        };
        let mut keys: Vec<(&str, String)> = Vec::new();
        let family = sc.has_carriage() && sc.nominal.kind() != "formula";
        if family {
            let fill = [
                ("coulomb_n", toml::Value::Float(sc.coulomb_n)),
                (
                    "solver_iterations",
                    toml::Value::Integer(sc.solver_iterations as i64),
                ),
                (
                    "initial_position_m",
                    toml::Value::Float(sc.initial_position_m),
                ),
            ];
            for (k, v) in fill {
                if !has("plant", k) {
                    keys.push((k, ngpc_sim::input::toml_text(&v)));
                }
            }
        }
        let mut sites: Vec<(String, String)> = keys
            .into_iter()
            .map(|(k, v)| (format!("plant.{k}"), v))
            .collect();
        if !has("timing", "model_loop") {
            let mode = match sc.model_loop {
                ngpc_sim::LoopMode::Sampled => "sampled",
                ngpc_sim::LoopMode::Continuous => "continuous",
            };
            sites.push(("timing.model_loop".into(), format!("\"{mode}\"")));
        }
        if let Some(urdf) = doc
            .get("plant")
            .and_then(|p| p.get("urdf"))
            .and_then(|u| u.as_str())
            && self.path.is_some()
        {
            let folder = self.file().parent().unwrap_or(Path::new("."));
            let written = if Path::new(urdf).is_absolute() {
                urdf.to_owned()
            } else {
                relative_path(dir, &folder.join(urdf))
                    .display()
                    .to_string()
                    .replace('\\', "/")
            };
            sites.push((
                "plant.urdf".into(),
                toml::Value::String(written).to_string(),
            ));
        }
        let pairs: Vec<(&str, &str)> = sites
            .iter()
            .map(|(k, _)| (k.as_str(), k.as_str()))
            .collect();
        let t = Template::new(text, self.file(), &pairs).map_err(ScenarioError::Set)?;
        let values: Vec<String> = sites.into_iter().map(|(_, v)| v).collect();
        let body = t.splice(&values).text;
        let mut out = format!(
            "# Resolved by `ngpc scenario` from {}",
            self.file().display()
        );
        for a in &self.args {
            out.push_str(&format!("\n#   --set {}", a.replace(['\n', '\r'], " ")));
        }
        out.push_str(&format!(
            "\n# The program's defaults are filled in; the URDF's path is relative to\n\
             # {dir_said}.\n# The plant as built: {}\n",
            sc.true_model.describe()
        ));
        if !doc.contains_key("name") {
            out.push_str(&format!(
                "name = {}\n",
                toml::Value::String(sc.name.clone())
            ));
        }
        if !doc.contains_key("seed") {
            out.push_str(&format!("seed = {}\n", sc.seed));
        }
        if !(doc.contains_key("name") && doc.contains_key("seed")) && body.starts_with('[') {
            out.push('\n');
        }
        out.push_str(&body);
        Ok(out)
    }
}

/// Reads the scenario at `path` (the built-in default for `None`) with the fixed `settings`
/// spliced in: [`Scenario::load`] when there are none.
pub fn load_with(path: Option<&Path>, settings: &[Setting]) -> Result<Scenario, ScenarioError> {
    Overridden::read(path, settings)?.scenario()
}

/// `p` as an absolute path with no `.` or `..`: its longest existing ancestor canonicalised
/// (symbolic links resolved), the rest appended as written. A folder that does not exist yet
/// is placed where it will be.
pub fn absolute(p: &Path) -> PathBuf {
    let p = if p.is_absolute() {
        p.to_owned()
    } else {
        std::env::current_dir().unwrap_or_default().join(p)
    };
    let mut base = p.as_path();
    let mut rest: Vec<Component> = Vec::new();
    let start = loop {
        if let Ok(c) = std::fs::canonicalize(base) {
            break c;
        }
        match (base.parent(), base.components().next_back()) {
            (Some(parent), Some(last)) => {
                rest.push(last);
                base = parent;
            }
            _ => break base.to_owned(),
        }
    };
    let mut out = start;
    for c in rest.into_iter().rev() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            c => out.push(c),
        }
    }
    out
}

/// The path of `to` relative to folder `dir` (`..` where it must climb), whether or not `dir`
/// exists yet.
pub fn relative_path(dir: &Path, to: &Path) -> PathBuf {
    let (a, b) = (absolute(dir), absolute(to));
    let (ac, bc): (Vec<_>, Vec<_>) = (a.components().collect(), b.components().collect());
    let common = ac.iter().zip(&bc).take_while(|(x, y)| x == y).count();
    let mut p = PathBuf::new();
    for _ in common..ac.len() {
        p.push("..");
    }
    for c in &bc[common..] {
        p.push(c);
    }
    if p.as_os_str().is_empty() {
        p.push(".");
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fixed_setting_takes_one_value() {
        assert!(parse_fixed("plant.coulomb_n=0.3").is_ok());
        for arg in [
            "plant.coulomb_n=0:1:3",
            "plant.coulomb_n=0.1,0.2",
            "plant.coulomb_n~normal(0,1)",
        ] {
            let e = parse_fixed(arg).err().unwrap().to_string();
            assert!(
                e.contains(&format!("--set {arg}")) && e.contains("one value"),
                "{e}"
            );
        }
    }

    #[test]
    fn relative_paths_climb_out_of_folders_that_do_not_exist_yet() {
        let d = tempfile::tempdir().unwrap();
        let (a, f) = (d.path().join("new/deeper"), d.path().join("x/s.toml"));
        assert_eq!(relative_path(&a, &f), Path::new("../../x/s.toml"));
        assert_eq!(relative_path(d.path(), &f), Path::new("x/s.toml"));
        assert_eq!(
            relative_path(&d.path().join("x/../y"), &f),
            Path::new("../x/s.toml")
        );
    }
}
