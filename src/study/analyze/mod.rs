//! Frequency response of the loop: its measured response by stepped-sine injection
//! ([`measure`]).

pub mod measure;
