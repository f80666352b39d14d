//! Models written as formulas (needs `alloc`): [`expr`] parses one formula into a program over
//! the states and parameters, evaluated on any [`crate::ad::Scalar`]; [`FormulaModel`] is a
//! model of them whose every derivative comes from automatic differentiation, its relative
//! degrees found at sampled states ([`crate::ad::relative_degree`]).

pub mod expr;
mod model;

pub use expr::{ParseError, Program};
pub use model::{FormulaError, FormulaModel, FormulaText, SliderText, Where};
