//! The registry of model families that scenarios name with `[model] kind = "..."` (needs
//! `alloc`): the macro that declares [`ModelSpec`] and its dispatch, and what every
//! [`ModelSpec`] can do; the invocation, one line per family, is in `model/mod.rs`.

use super::{DuffingModel, DuffingParams, ModelError, ModelFamily, ModelSpec, ParamDef};

/// Something done with a model of whatever family a [`ModelSpec`] holds, statically typed.
pub trait ModelVisitor {
    /// What it returns.
    type Output;
    /// Does it with the model.
    fn visit<M: ModelFamily>(self, model: M) -> Self::Output;
    /// Does it with a model written as formulas (not a family: its parameters are its own).
    fn visit_formula(
        self,
        model: alloc::sync::Arc<crate::model::formula::FormulaModel>,
    ) -> Self::Output;
}

/// Declares the registry: the enum of families and its dispatch.
macro_rules! model_registry {
    ($($variant:ident => $ty:ty),* $(,)?) => {
        /// A model of one registered family with its parameters: the nominal model the
        /// controllers know, or the true model a plant simulates.
        #[derive(Clone, Debug, PartialEq)]
        #[non_exhaustive]
        pub enum ModelSpec {
            $(
                #[doc = concat!("`kind = \"", stringify!($variant), "\"`: [`", stringify!($ty), "`].")]
                $variant($ty),
            )*
            /// `kind = "formula"`: a model written as formulas in the scenario.
            Formula(alloc::sync::Arc<$crate::model::formula::FormulaModel>),
        }

        impl ModelSpec {
            /// The names of every registered family.
            pub const KINDS: &'static [&'static str] = &[$(<$ty as ModelFamily>::KIND),*];

            /// The family's name.
            pub fn kind(&self) -> &'static str {
                match self {
                    $(ModelSpec::$variant(_) => <$ty as ModelFamily>::KIND,)*
                    ModelSpec::Formula(_) => "formula",
                }
            }

            /// The parameter table of the family named `kind`.
            pub fn params_of(kind: &str) -> Option<&'static [ParamDef]> {
                $(if kind == <$ty as ModelFamily>::KIND { return Some(<$ty as ModelFamily>::PARAMS); })*
                None
            }

            /// Builds a model of the family named `kind` from values in its table's order.
            pub fn from_values(kind: &str, values: &[f64]) -> Option<Result<Self, ModelError>> {
                $(if kind == <$ty as ModelFamily>::KIND {
                    return Some(<$ty as ModelFamily>::from_values(values).map(ModelSpec::$variant));
                })*
                None
            }

            /// Its parameter values, in its table's order.
            pub fn values(&self) -> alloc::vec::Vec<f64> {
                match self {
                    $(ModelSpec::$variant(m) => $crate::model::registry::family_values(m),)*
                    ModelSpec::Formula(m) => m.params().map(|(_, v)| v).collect(),
                }
            }

            /// Runs `v` with the model, statically typed.
            pub fn visit<V: ModelVisitor>(&self, v: V) -> V::Output {
                match self {
                    $(ModelSpec::$variant(m) => v.visit(m.clone()),)*
                    ModelSpec::Formula(m) => v.visit_formula(m.clone()),
                }
            }

            /// The model behind a pointer, for code that needs no static type.
            pub fn slider(&self) -> alloc::boxed::Box<dyn SliderDynamics> {
                match self {
                    $(ModelSpec::$variant(m) => alloc::boxed::Box::new(m.clone()),)*
                    ModelSpec::Formula(m) => alloc::boxed::Box::new((**m).clone()),
                }
            }
        }
    };
}

impl ModelSpec {
    /// The family's parameter table (none for a formula model: its parameters are its own).
    pub fn params(&self) -> &'static [ParamDef] {
        Self::params_of(self.kind()).unwrap_or(&[])
    }

    /// The same family with every parameter marked `scales` multiplied by `factor` (a formula
    /// model is returned as it is: it says which of its parameters are the mechanics').
    pub fn scaled(&self, factor: f64) -> Result<ModelSpec, ModelError> {
        if let ModelSpec::Formula(_) = self {
            return Ok(self.clone());
        }
        let v: alloc::vec::Vec<f64> = self
            .values()
            .iter()
            .zip(self.params())
            .map(|(v, p)| if p.scales { v * factor } else { *v })
            .collect();
        Self::from_values(self.kind(), &v).expect("a registered family")
    }

    /// The value of parameter `key`, if the family has it.
    pub fn get(&self, key: &str) -> Option<f64> {
        if let ModelSpec::Formula(m) = self {
            return m.param(key);
        }
        self.params()
            .iter()
            .position(|p| p.key == key)
            .map(|i| self.values()[i])
    }

    /// `key = value, …` for reports.
    pub fn describe(&self) -> alloc::string::String {
        if let ModelSpec::Formula(m) = self {
            let body: alloc::vec::Vec<alloc::string::String> = m
                .params()
                .map(|(k, v)| alloc::format!("{k} = {}", crate::echo::Num(v)))
                .collect();
            return alloc::format!("formula ({})", body.join(", "));
        }
        let body: alloc::vec::Vec<alloc::string::String> = self
            .params()
            .iter()
            .zip(self.values())
            .map(|(p, v)| alloc::format!("{} = {}", p.key, crate::echo::Num(v)))
            .collect();
        alloc::format!("{} ({})", self.kind(), body.join(", "))
    }
}

impl Default for ModelSpec {
    /// The paper's example (eq. 42 with section 7's values).
    fn default() -> Self {
        ModelSpec::Duffing(DuffingModel::new(DuffingParams::PAPER).expect("valid"))
    }
}

pub(crate) fn family_values<M: ModelFamily>(m: &M) -> alloc::vec::Vec<f64> {
    let mut v = alloc::vec![0.0; M::PARAMS.len()];
    m.write_values(&mut v);
    v
}
