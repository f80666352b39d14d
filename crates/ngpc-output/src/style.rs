//! What the pictures and the recording share, so a run looks the same in both: its colour,
//! and the part of the run the disturbance plot's range is set from.

/// One colour per run (Tableau 10, colour-blind safe in its first eight), RGB.
pub const PALETTE: [[u8; 3]; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

/// The colour of run number `index` (the palette repeats after ten runs).
pub fn run_colour(index: usize) -> [u8; 3] {
    PALETTE[index % PALETTE.len()]
}

/// The disturbance plot's range is set by the data from this fraction of the run on: the
/// start-up transient of b̂ (many times the steady state the plot is there to show) is left
/// above or below it.
pub const DISTURBANCE_RANGE_FROM: f64 = 0.1;
