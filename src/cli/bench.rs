//! `patchtrace bench`'s arguments.

use std::path::PathBuf;

use clap::Args;
use patchtrace_render::{IntegratorKind, Method};

use super::method::parse_listed_method;
use super::render::integrator_parser;
use super::shared::{AccelArgs, SizeArgs};

/// `patchtrace bench`.
#[derive(Debug, Args)]
#[command(
    mut_arg("width", |a| a.help("Image width in pixels (overrides the scene; --scaling: default 1024)")),
    mut_arg("height", |a| a.help("Image height in pixels (overrides the scene; --scaling: default 768)")),
    mut_arg("tess_grid", |a| a.help(
        "Quads per patch side for the tessellation method and for embree-ref [default: 64]"
    ))
)]
pub struct BenchArgs {
    /// Scene file (TOML) [default: the embedded scenes/bench-teapot.toml, the teapot alone at
    /// 1024x768 from embree-ref's camera].
    #[arg(conflicts_with = "scaling")]
    pub scene: Option<PathBuf>,
    /// Methods to measure, comma-separated [default: every method; with --scaling, the
    /// default method].
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = parse_listed_method)]
    pub methods: Vec<Method>,
    /// Thread counts, comma-separated, one worker pool each (--scaling uses the largest).
    #[arg(
        long,
        value_name = "LIST",
        value_delimiter = ',',
        default_value = "1,2",
        value_parser = clap::value_parser!(u32).range(1..=1024)
    )]
    pub threads: Vec<u32>,
    /// Renders per method and thread count; the best and the median are reported.
    #[arg(long, value_name = "K", default_value_t = 3,
          value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub repeat: u32,
    /// What to compute per pixel.
    #[arg(long, value_name = "NAME", default_value = "depth", value_parser = integrator_parser())]
    pub integrator: IntegratorKind,
    /// Samples per pixel (not the scene's); 1 = one ray through each pixel centre.
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub spp: u32,
    #[command(flatten)]
    pub size: SizeArgs,
    #[command(flatten)]
    pub accel: AccelArgs,
    /// Also write the figures as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Run this embree-ref binary on the same patches, camera and resolution
    /// (OMP_NUM_THREADS = each thread count), with single rays (--packet 1) and with packets
    /// of 8 (--packet 8), and give every method's ratio to each. With --scaling, run it on
    /// every grid, or skip it where its estimated memory is over the --max-memory budget.
    #[arg(long, value_name = "PATH")]
    pub embree: Option<PathBuf>,
    /// Measure k×k grids of the tea set (k = 1, 2, 4, 8, 12) seen from the front, 50° above;
    /// with --embree, embree-ref on each grid too.
    #[arg(long)]
    pub scaling: bool,
    /// Largest grid of --scaling.
    #[arg(long, value_name = "K", default_value_t = 12, requires = "scaling",
          value_parser = clap::value_parser!(u32).range(1..=64))]
    pub max_grid: u32,
    /// No progress lines on stderr.
    #[arg(long)]
    pub quiet: bool,
}
