//! `roadmu score EST TRUTH`: estimates against a simulation's truth ([`crate::shell::sim::score`]
//! is the pipeline).

use std::path::PathBuf;

/// Arguments of `roadmu score`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Estimates written by `roadmu replay` (est.csv layout).
    pub estimates: PathBuf,
    /// Truth written by `roadmu simulate` (truth.csv).
    pub truth: PathBuf,
    /// Draw estimate against truth (ζ, Fx, Fn, μ) of the first scored corner into a PNG.
    #[arg(long, value_name = "PNG")]
    pub plot: Option<PathBuf>,
    /// Static load M·g per corner, N. Default: the mean of the true Fn (which equals M·g
    /// because the road and the suspension deflections average out).
    #[arg(long, value_name = "N")]
    pub static_load_n: Option<f64>,
    /// Score only samples at or after this time, s.
    #[arg(long, default_value_t = f64::NEG_INFINITY, value_name = "S", allow_hyphen_values = true)]
    pub from_s: f64,
    /// Road segments written by `roadmu replay --roughness`: compare their IRI and class with
    /// the truth's over the same windows.
    #[arg(long, value_name = "CSV")]
    pub roughness: Option<PathBuf>,
    /// With --roughness: the configuration the segments were made with (its [roughness] grid
    /// and fit band; default: the built-in config).
    #[arg(long, requires = "roughness")]
    pub config: Option<PathBuf>,
}

/// Run it.
pub fn run(args: Args) -> anyhow::Result<()> {
    crate::shell::sim::score::score(crate::shell::sim::score::Request {
        estimates: args.estimates,
        truth: args.truth,
        plot: args.plot,
        static_load_n: args.static_load_n,
        from_s: args.from_s,
        roughness: args.roughness,
        config: args.config,
    })
}
