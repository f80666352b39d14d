//! `ngpc bench`: closed-loop steps per second (placeholder filled in by the benchmarks issue).

/// Arguments of `ngpc bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Closed-loop steps per measurement.
    #[arg(long, default_value_t = 100_000)]
    pub steps: u64,
}

pub fn bench(_args: &BenchArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
