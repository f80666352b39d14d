//! The crate's two size limits, below every module that sizes a buffer by them: the models
//! (state vectors), the differentiation (jets and gradients), the references (their
//! derivatives) and the controllers (gains).

/// Largest state dimension a [`ControlAffineModel`](crate::model::ControlAffineModel) may have
/// (stack buffers are this size).
pub const MAX_STATE: usize = 8;

/// Largest relative degree a controller can be built for (reference derivatives are carried up
/// to this order).
pub const MAX_RELATIVE_DEGREE: usize = 8;
