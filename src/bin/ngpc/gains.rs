//! `ngpc gains`: the exact NGPC gains for (rho, r, T), their error polynomial's poles and
//! whether it is Hurwitz.

use std::fmt::Write as _;

use ngpc_testbed::control::Gains;
use ngpc_testbed::input::{Num, Sig};

use crate::cli::{self, Failure};

pub const EXAMPLES: &str = "Examples:\n  ngpc gains --rho 2 --order 3 --horizon 1\n  ngpc gains --rho 5 --order 0 --horizon 1 --json";

#[derive(clap::Args, Debug)]
pub struct GainsArgs {
    /// Relative degree rho (1..=8).
    #[arg(long)]
    rho: usize,
    /// Control order r (0..=16).
    #[arg(long)]
    order: usize,
    /// Predictive time T in seconds (> 0).
    #[arg(long)]
    horizon: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn exec(args: GainsArgs) -> Result<(), Failure> {
    let g = Gains::new(args.rho, args.order, args.horizon).map_err(cli::bad_input)?;
    let mut o = String::new();
    if args.json {
        o = serde_json::to_string(&g).map_err(cli::failed)? + "\n";
    } else {
        let _ = writeln!(
            o,
            "NGPC gains for rho = {}, r = {}, T = {} s (ERRATA E1: first row of M1^-1 M2)",
            g.rho,
            g.order,
            Num(g.horizon_s)
        );
        // The gain to the tables' digits, and the f64 the laws use, in the shortest text that
        // reads back as it (to paste into code; --json has the same).
        let _ = writeln!(
            o,
            "{:>4}  {:>10}  {:>24}",
            "i", "k_i", "as f64 (every digit)"
        );
        for (i, k) in g.k.iter().enumerate() {
            let _ = writeln!(o, "{:>4}  {:>10}  {:>24}", i, Sig::digits(*k, 6), Num(*k));
        }
        let _ = writeln!(o, "{:>4}  {:>10}  {:>24}", g.rho, "1", "1 (k_rho)");
        let _ = writeln!(o, "error polynomial poles: {}", g.poles_string());
        let _ = writeln!(
            o,
            "Hurwitz: {}",
            if g.hurwitz {
                "yes"
            } else {
                "NO: the error dynamics are unstable"
            }
        );
    }
    cli::emit(&o)
}
