//! Command-line interface (clap derive).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

/// A CPU ray tracer for Bézier patches.
#[derive(Debug, Parser)]
#[command(name = "patchtrace", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render a scene (the default; with no scene, the embedded teapot scene).
    Render(RenderArgs),
    /// Describe a .bpt model: patches, degrees, bounds, degenerate patches, edges, orientation.
    Info(InfoArgs),
    /// Render one view per intersection method and compare speed, memory and accuracy.
    Compare(crate::compare::CompareArgs),
    /// Measure Mrays/s, work per ray and bytes of every method for 1 and 2 threads.
    Bench(crate::bench::BenchArgs),
}

impl Default for Command {
    fn default() -> Self {
        Command::Render(RenderArgs::default())
    }
}

#[derive(Clone, Debug, Default, Args)]
pub struct RenderArgs {
    /// Scene file (TOML). Without one, the embedded default teapot scene is rendered.
    pub scene: Option<PathBuf>,
    /// Output image: .png (8-bit sRGB) or .exr (linear float RGBA + AOVs Z, N.X N.Y N.Z, u,
    /// v, id, cost). Default: the scene's name with .png, in the current directory.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Ray–patch intersection method.
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// Relative accuracy of the exact methods (hit within T × patch diagonal) [default: 1e-9].
    #[arg(long, value_parser = parse_render_tolerance)]
    pub tolerance: Option<f64>,
    /// Quads per patch side for the tessellation method [default: 64].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub tess_grid: Option<u32>,
    /// What to compute per pixel [default: shaded].
    #[arg(long, value_enum)]
    pub integrator: Option<IntegratorArg>,
    /// Image width in pixels (overrides the scene).
    #[arg(long, value_name = "W", value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub width: Option<u32>,
    /// Image height in pixels (overrides the scene).
    #[arg(long, value_name = "H", value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub height: Option<u32>,
    /// Samples per pixel (overrides the scene); 1 = one ray through each pixel centre.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub spp: Option<u32>,
    /// Worker threads [default: all cores]. The image is identical for any count.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// Seed of the per-pixel random sequences [default: 0].
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// A quarter of the resolution per axis and one sample per pixel, as in pbrt.
    #[arg(long)]
    pub quick: bool,
    /// Render only the window x0,x1,y0,y1 given as fractions of the image in [0, 1].
    #[arg(long, value_name = "x0,x1,y0,y1", value_parser = parse_crop)]
    pub crop: Option<[f64; 4]>,
    /// Print a statistics block (times, rays, Mrays/s, intersection work, bytes) to stderr.
    #[arg(long)]
    pub stats: bool,
    /// Print nothing on stderr (no progress bar, no statistics); errors still exit non-zero.
    #[arg(long)]
    pub quiet: bool,
    /// Render frames A..B (inclusive) or frame N, at time frame / fps; with several frames,
    /// the last run of `#` in -o's file name becomes the zero-padded frame number.
    #[arg(long, value_name = "A..B", value_parser = crate::frames::parse_frames)]
    pub frames: Option<crate::frames::FrameRange>,
    /// Render the scene at this animation time in seconds [default: 0].
    #[arg(long, value_name = "SECONDS", conflicts_with = "frames", value_parser = parse_time)]
    pub time: Option<f64>,
}

/// `--method`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    Tessellation,
    Subdivision,
    Clipping,
}

/// `--integrator`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum IntegratorArg {
    Shaded,
    Ao,
    Depth,
    Normals,
    Uv,
    Id,
    Cost,
}

pub(crate) fn parse_render_tolerance(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(t) if t.is_finite() && t > 0.0 && t < 1.0 => Ok(t),
        _ => Err(format!("expected a number in (0, 1), found `{text}`")),
    }
}

fn parse_crop(text: &str) -> Result<[f64; 4], String> {
    let parts: Vec<&str> = text.split(',').collect();
    let err =
        || format!("expected x0,x1,y0,y1 with 0 ≤ x0 < x1 ≤ 1 and 0 ≤ y0 < y1 ≤ 1, found `{text}`");
    if parts.len() != 4 {
        return Err(err());
    }
    let mut c = [0.0; 4];
    for (v, p) in c.iter_mut().zip(parts) {
        *v = p.trim().parse().map_err(|_| err())?;
    }
    if c.iter().all(|v| (0.0..=1.0).contains(v)) && c[0] < c[1] && c[2] < c[3] {
        Ok(c)
    } else {
        Err(err())
    }
}

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The model files to describe.
    #[arg(required = true)]
    pub models: Vec<PathBuf>,
    /// Control points closer than this (model units) count as one when welding patch edges.
    #[arg(long, default_value_t = patchtrace_patch::DEFAULT_WELD_TOLERANCE, value_parser = parse_tolerance)]
    pub tolerance: f64,
}

fn parse_tolerance(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(t) if t.is_finite() && t >= 0.0 => Ok(t),
        _ => Err(format!("expected a finite number ≥ 0, found {text:?}")),
    }
}

fn parse_time(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(t) if t.is_finite() => Ok(t),
        _ => Err(format!(
            "expected a finite number of seconds, found `{text}`"
        )),
    }
}
