//! The exact linearisation's types under the path they had before they moved to where they
//! belong: the dual numbers and the model's [`Quantities`] with the differentiation
//! ([`crate::ad`]), the law's [`TangentInput`] and [`Tangent`] with the laws
//! ([`crate::control`]).

pub use crate::ad::{Dual, FieldsOut, Quantities, dual, fields};
pub use crate::control::{Tangent, TangentInput};
