//! The float functions the laws and the models need. With `std` they are std's (so the
//! testbed's results stay bit for bit what they were); without it, `libm`'s.

macro_rules! float_fns {
    ($($name:ident => $libm:ident),* $(,)?) => {
        $(
            #[cfg(feature = "std")]
            #[inline]
            pub(crate) fn $name(x: f64) -> f64 {
                x.$name()
            }

            #[cfg(not(feature = "std"))]
            #[inline]
            pub(crate) fn $name(x: f64) -> f64 {
                libm::$libm(x)
            }
        )*
    };
}

float_fns! {
    sin => sin,
    cos => cos,
    tan => tan,
    tanh => tanh,
    atan => atan,
    exp => exp,
    exp_m1 => expm1,
    ln => log,
    sqrt => sqrt,
}

/// `x^y`.
#[cfg(feature = "std")]
#[inline]
pub(crate) fn powf(x: f64, y: f64) -> f64 {
    x.powf(y)
}

/// `x^y`.
#[cfg(not(feature = "std"))]
#[inline]
pub(crate) fn powf(x: f64, y: f64) -> f64 {
    libm::pow(x, y)
}

/// `x^n`.
#[cfg(feature = "std")]
#[inline]
pub(crate) fn powi(x: f64, n: i32) -> f64 {
    x.powi(n)
}

/// `x^n`.
#[cfg(not(feature = "std"))]
#[inline]
pub(crate) fn powi(x: f64, n: i32) -> f64 {
    libm::pow(x, n as f64)
}
