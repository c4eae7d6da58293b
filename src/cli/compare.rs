//! `patchtrace compare`'s arguments.

use std::path::PathBuf;

use clap::Args;
use patchtrace_render::Method;

use super::method::method_parser;

use super::shared::{AccelArgs, SizeArgs};

/// `patchtrace compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Scene file (TOML). Without one, the embedded default teapot scene.
    pub scene: Option<PathBuf>,
    /// Methods to compare, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "subdivision,clipping,tessellation",
        value_parser = method_parser()
    )]
    pub methods: Vec<Method>,
    /// What the accuracy columns are measured against [default: reference, the f64 oracle].
    #[arg(long, value_name = "METHOD", value_parser = method_parser())]
    pub against: Option<Method>,
    /// Directory for the heat maps and difference images (created if missing).
    #[arg(long, value_name = "DIR", default_value = "compare")]
    pub out_dir: PathBuf,
    /// Print only the table, as one JSON document, on stdout.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub accel: AccelArgs,
    #[command(flatten)]
    pub size: SizeArgs,
    /// A quarter of the resolution per axis.
    #[arg(long)]
    pub quick: bool,
    /// Worker threads [default: all cores].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// No progress lines on stderr.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub convergence: ConvergenceArgs,
}

/// `compare --convergence` and the options that only it takes.
#[derive(Clone, Debug, Default, Args)]
pub struct ConvergenceArgs {
    /// Measure convergence of the path tracer instead: relative MSE against a reference
    /// image, against render time, at a series of samples per pixel, per method (see
    /// docs/benchmarking.md).
    #[arg(long)]
    pub convergence: bool,
    /// Samples per pixel of the reference image [default: 64 × the scene's].
    #[arg(long, value_name = "N", requires = "convergence",
          value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub reference_spp: Option<u32>,
    /// Samples per pixel to measure, comma-separated [default: 1, 2, 4, … up to the
    /// scene's].
    #[arg(long, value_name = "N,...", value_delimiter = ',', requires = "convergence",
          value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub spp: Vec<u32>,
    /// Renders per point; the fastest is reported [default: 3].
    #[arg(long, value_name = "K", requires = "convergence",
          value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub repeat: Option<u32>,
    /// Also write the report as JSON to FILE (what --baseline reads).
    #[arg(long, value_name = "FILE", requires = "convergence")]
    pub json_file: Option<PathBuf>,
    /// Draw relMSE against seconds, log–log, one line per method, into FILE (PNG).
    #[arg(long, value_name = "FILE", requires = "convergence")]
    pub plot: Option<PathBuf>,
    /// Size of the plot [default: 800x600].
    #[arg(long, value_name = "WxH", requires = "plot", value_parser = parse_plot_size)]
    pub plot_size: Option<(u32, u32)>,
    /// Overlay the curves of an earlier --json-file report on the plot, dashed and lighter.
    #[arg(long, value_name = "FILE", requires = "plot")]
    pub baseline: Option<PathBuf>,
}

/// A plot size `WxH`, both sides positive.
fn parse_plot_size(text: &str) -> Result<(u32, u32), String> {
    let parse = |t: &str| t.parse::<u32>().ok().filter(|v| *v > 0);
    match text.split_once('x') {
        Some((w, h)) => match (parse(w), parse(h)) {
            (Some(w), Some(h)) => Ok((w, h)),
            _ => Err(format!(
                "expected WxH in pixels (as 800x600), found `{text}`"
            )),
        },
        None => Err(format!(
            "expected WxH in pixels (as 800x600), found `{text}`"
        )),
    }
}
