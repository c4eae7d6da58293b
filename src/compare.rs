//! `patchtrace compare`: render one view per intersection method — primary rays through the
//! pixel centres, one per pixel, in the renderer's packets (`trace_pixel_centres`) — and
//! report speed, memory, work per ray and accuracy against a reference, as a table (or JSON)
//! plus heat maps and difference images.
//!
//! The default reference is `patchtrace_patch::test_util::Oracle`: an f64 solve that shares
//! no code with the intersectors under test. It evaluates patches in the explicit Bernstein
//! basis (not de Casteljau), tests every cell of a fixed 16 × 16 split of every patch the ray
//! meets with no pruning and no BVH, and runs its own 3-D Newton iteration to ‖F‖ ≤ 1e-12 of
//! the model size from five starts per cell, keeping the closest root. Subdivision at a tight
//! tolerance would share the splitting, bounding and Newton code of the method it judges, so
//! a bug common to both would cancel out; the oracle is slow (no culling) but independent.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, bail};
use clap::Args;
use glam::{DVec2, DVec3};
use patchtrace_patch::test_util::Oracle;
use patchtrace_patch::{Ray, Work};
use patchtrace_render::integrator::heat_color;
use patchtrace_render::render::PACKET_HEIGHT;
use patchtrace_render::scene::deform::deformation_error;
use patchtrace_render::{Accel, AccelOptions, Method, Scene, trace_pixel_centres};
use rayon::prelude::*;
use serde::Serialize;

use crate::cli::parse_render_tolerance;

/// `patchtrace compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Scene file (TOML). Without one, the embedded default teapot scene.
    pub scene: Option<PathBuf>,
    /// Methods to compare, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "subdivision,clipping,tessellation"
    )]
    pub methods: Vec<CompareMethod>,
    /// What the accuracy columns are measured against [default: reference, the f64 oracle].
    #[arg(long, value_enum, value_name = "METHOD")]
    pub against: Option<CompareMethod>,
    /// Directory for the heat maps and difference images (created if missing).
    #[arg(long, value_name = "DIR", default_value = "compare")]
    pub out_dir: PathBuf,
    /// Print only the table, as one JSON document, on stdout.
    #[arg(long)]
    pub json: bool,
    /// Relative accuracy of the exact methods [default: 1e-9].
    #[arg(long, value_parser = parse_render_tolerance)]
    pub tolerance: Option<f64>,
    /// Quads per patch side for the tessellation method [default: 64].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub tess_grid: Option<u32>,
    /// Image width in pixels (overrides the scene).
    #[arg(long, value_name = "W", value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub width: Option<u32>,
    /// Image height in pixels (overrides the scene).
    #[arg(long, value_name = "H", value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub height: Option<u32>,
    /// A quarter of the resolution per axis.
    #[arg(long)]
    pub quick: bool,
    /// Worker threads [default: all cores].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
    /// No progress lines on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// A row of the comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CompareMethod {
    /// The independent f64 oracle (`test_util::Oracle`).
    Reference,
    Subdivision,
    Clipping,
    Tessellation,
}

impl CompareMethod {
    fn name(self) -> &'static str {
        match self {
            CompareMethod::Reference => "reference",
            CompareMethod::Subdivision => "subdivision",
            CompareMethod::Clipping => "clipping",
            CompareMethod::Tessellation => "tessellation",
        }
    }

    fn accel_method(self) -> Option<Method> {
        match self {
            CompareMethod::Reference => None,
            CompareMethod::Subdivision => Some(Method::Subdivision),
            CompareMethod::Clipping => Some(Method::Clipping),
            CompareMethod::Tessellation => Some(Method::Tessellation),
        }
    }
}

/// What the primary ray through one pixel centre found.
#[derive(Clone, Copy, Debug, Default)]
struct PixelHit {
    /// Distance along the unit ray and the unit shading normal (outward side), if hit.
    hit: Option<(f64, DVec3)>,
    work: Work,
}

/// The whole comparison, as printed (and serialised with `--json`).
#[derive(Debug, Serialize)]
pub struct Report {
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub threads: usize,
    /// Relative tolerance of the exact methods and grid of the tessellation.
    pub tolerance: f64,
    pub tess_grid: u32,
    /// The method the accuracy columns are measured against.
    pub against: String,
    pub rows: Vec<Row>,
    /// Per deformed object, how far approximate (control-point) FFD is from exact FFD.
    pub deformations: Vec<DeformationRow>,
}

/// Approximate against exact free-form deformation for one object, in world units.
#[derive(Debug, Serialize)]
pub struct DeformationRow {
    pub object: String,
    /// The mode the scene renders (`Exact` or `Approximate`).
    pub mode: String,
    pub degrees: [usize; 3],
    /// Largest sampled distance between the two surfaces (a lower bound of the maximum).
    pub max_deviation: f64,
    /// An upper bound of the same.
    pub bound: f64,
    pub diagonal: f64,
}

/// One method's measurements.
#[derive(Debug, Serialize)]
pub struct Row {
    pub method: String,
    /// Wall time of building the acceleration structure (or the oracle's cells), seconds.
    pub build_seconds: f64,
    /// Wall time of tracing every primary ray, seconds.
    pub render_seconds: f64,
    pub mrays_per_second: f64,
    /// Bytes of prepared geometry plus BVH; `None` for the oracle (not an accel).
    pub bytes: Option<usize>,
    /// Intersection work per ray; `None` for the oracle (it does not count).
    pub work: Option<WorkStats>,
    /// `None` for the row that is the reference.
    pub accuracy: Option<Accuracy>,
}

/// Mean and maximum work per primary ray. BVH traversal steps are not counted (obvhs does
/// not report them): `nodes` are the intersectors' own boxes and clipping regions.
#[derive(Debug, Serialize)]
pub struct WorkStats {
    pub mean_nodes: f64,
    pub max_nodes: u64,
    /// Newton plus clipping iterations.
    pub mean_iterations: f64,
    pub max_iterations: u64,
    pub mean_triangles: f64,
    pub max_triangles: u64,
    /// Rays on which an intersector gave up at a work cap.
    pub cap_hits: u64,
}

/// Accuracy against the reference over all pixels.
#[derive(Debug, Serialize)]
pub struct Accuracy {
    /// Pixels hit by one and missed by the other.
    pub hit_miss_disagreements: usize,
    /// Pixels hit by both (the depth and normal figures are over these).
    pub both_hit: usize,
    /// |t − t_ref| / t_ref.
    pub median_rel_depth: f64,
    pub p999_rel_depth: f64,
    pub max_rel_depth: f64,
    /// Largest angle between the shading normals, degrees (pixels where the reference
    /// normal vanishes, at poles exactly, are skipped).
    pub max_normal_degrees: f64,
}

/// Decides the method list: the requested ones in order, plus the reference if missing.
fn rows_to_run(args: &CompareArgs) -> (Vec<CompareMethod>, CompareMethod) {
    let against = args.against.unwrap_or(CompareMethod::Reference);
    let mut methods = Vec::new();
    for &m in std::iter::once(&against).chain(&args.methods) {
        if !methods.contains(&m) {
            methods.push(m);
        }
    }
    (methods, against)
}

pub fn run(args: &CompareArgs) -> anyhow::Result<()> {
    let (mut scene, scene_name) = match &args.scene {
        Some(path) => (Scene::load(path)?, path.display().to_string()),
        None => (Scene::embedded_default()?, "(embedded teapot scene)".into()),
    };
    if args.methods.is_empty() {
        bail!("--methods names no method");
    }
    let mut width = args.width.unwrap_or(scene.camera.width);
    let mut height = args.height.unwrap_or(scene.camera.height);
    if args.quick {
        width = (width / 4).max(1);
        height = (height / 4).max(1);
    }
    scene.camera.width = width;
    scene.camera.height = height;
    let tolerance = args
        .tolerance
        .unwrap_or(patchtrace_patch::DEFAULT_TOLERANCE);
    let tess_grid = args.tess_grid.unwrap_or(64);

    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = args.threads {
        builder = builder.num_threads(n as usize);
    }
    let pool = builder.build().context("cannot start the worker threads")?;
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("cannot create {}", args.out_dir.display()))?;

    let (methods, against) = rows_to_run(args);
    let mut traced: Vec<(CompareMethod, Vec<PixelHit>, Row)> = Vec::new();
    for &m in &methods {
        if !args.quiet {
            eprintln!(
                "patchtrace compare: tracing {width}x{height} with {}",
                m.name()
            );
        }
        let (pixels, row) = pool.install(|| trace_method(&scene, m, tolerance, tess_grid));
        traced.push((m, pixels, row));
    }

    let reference = traced
        .iter()
        .position(|(m, ..)| *m == against)
        .expect("rows_to_run always includes the reference");
    let reference_pixels = traced[reference].1.clone();
    for (m, pixels, row) in &mut traced {
        if *m != against {
            row.accuracy = Some(accuracy(pixels, &reference_pixels));
            write_difference_images(
                &args.out_dir,
                m.name(),
                width,
                height,
                pixels,
                &reference_pixels,
            )?;
        }
    }
    write_cost_maps(&args.out_dir, width, height, &traced)?;

    let report = Report {
        scene: scene_name,
        width,
        height,
        threads: pool.current_num_threads(),
        tolerance,
        tess_grid,
        against: against.name().into(),
        rows: traced.into_iter().map(|(_, _, row)| row).collect(),
        deformations: deformation_error(&scene)
            .into_iter()
            .map(|d| DeformationRow {
                object: d.object,
                mode: format!("{:?}", d.mode),
                degrees: d.degrees,
                max_deviation: d.max_deviation,
                bound: d.bound,
                diagonal: d.diagonal,
            })
            .collect(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", table(&report));
        if !args.quiet {
            eprintln!(
                "patchtrace compare: images in {} (<method>-cost.png, <method>-depth-diff.png, <method>-normal-diff.png)",
                args.out_dir.display()
            );
        }
    }
    Ok(())
}

/// The primary ray through the centre of pixel (x, y): the renderer's `spp = 1` ray.
fn primary_ray(scene: &Scene, x: u32, y: u32) -> Ray {
    scene.camera.ray(x, y, DVec2::splat(0.5))
}

/// Traces every pixel centre with one method (in the current rayon pool).
fn trace_method(
    scene: &Scene,
    method: CompareMethod,
    tolerance: f64,
    tess_grid: u32,
) -> (Vec<PixelHit>, Row) {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let rays = f64::from(w) * f64::from(h);
    let build_start = Instant::now();
    let (pixels, bytes, build_seconds, render_seconds) = match method.accel_method() {
        Some(accel_method) => {
            let options = AccelOptions {
                method: accel_method,
                tolerance,
                tess_grid,
            };
            let reach = scene.camera.eye.abs().max_element();
            let accel = Accel::build(&scene.objects, &options, reach);
            let build = build_start.elapsed().as_secs_f64();
            let start = Instant::now();
            // Bands of the renderer's packet rows, traced in its packets.
            let band = PACKET_HEIGHT as u32;
            let pixels: Vec<PixelHit> = (0..h.div_ceil(band))
                .into_par_iter()
                .flat_map_iter(|b| {
                    let rows = b * band..((b + 1) * band).min(h);
                    let mut pixels = vec![PixelHit::default(); rows.len() * w as usize];
                    let first = rows.start;
                    trace_pixel_centres(&accel, &scene.camera, rows, |x, y, _, hit, work| {
                        pixels[((y - first) * w + x) as usize] = PixelHit {
                            hit: hit.map(|s| (s.t, s.shading_normal)),
                            work: *work,
                        };
                    });
                    pixels
                })
                .collect();
            let render = start.elapsed().as_secs_f64();
            (
                pixels,
                Some(accel.geometry_bytes() + accel.bvh_bytes()),
                build,
                render,
            )
        }
        None => {
            let mut patches = Vec::new();
            let mut flip = Vec::new();
            for object in &scene.objects {
                patches.extend(object.patches.iter().cloned());
                flip.extend(std::iter::repeat_n(
                    object.flip_normals,
                    object.patches.len(),
                ));
            }
            let oracle = Oracle::new(&patches);
            let build = build_start.elapsed().as_secs_f64();
            let start = Instant::now();
            let pixels: Vec<PixelHit> = (0..h)
                .into_par_iter()
                .flat_map_iter(|y| {
                    let (oracle, flip) = (&oracle, &flip);
                    (0..w).map(move |x| {
                        let hit = oracle.intersect(&primary_ray(scene, x, y)).map(|o| {
                            let n = if flip[o.patch] { -o.normal } else { o.normal };
                            (o.t, n)
                        });
                        PixelHit {
                            hit,
                            work: Work::default(),
                        }
                    })
                })
                .collect();
            (pixels, None, build, start.elapsed().as_secs_f64())
        }
    };
    let work = method.accel_method().map(|_| work_stats(&pixels));
    let row = Row {
        method: method.name().into(),
        build_seconds,
        render_seconds,
        mrays_per_second: rays / render_seconds.max(1e-9) / 1e6,
        bytes,
        work,
        accuracy: None,
    };
    (pixels, row)
}

fn work_stats(pixels: &[PixelHit]) -> WorkStats {
    let n = pixels.len().max(1) as f64;
    let iterations = |w: &Work| w.newton_iterations + w.clip_iterations;
    let sum = |f: &dyn Fn(&Work) -> u64| pixels.iter().map(|p| f(&p.work)).sum::<u64>() as f64 / n;
    let max = |f: &dyn Fn(&Work) -> u64| pixels.iter().map(|p| f(&p.work)).max().unwrap_or(0);
    WorkStats {
        mean_nodes: sum(&|w| w.nodes_visited),
        max_nodes: max(&|w| w.nodes_visited),
        mean_iterations: sum(&iterations),
        max_iterations: max(&iterations),
        mean_triangles: sum(&|w| w.triangles_tested),
        max_triangles: max(&|w| w.triangles_tested),
        cap_hits: pixels.iter().map(|p| p.work.cap_hits).sum(),
    }
}

/// The value at quantile q ∈ [0, 1] of sorted data (nearest rank).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn relative_depth(t: f64, t_ref: f64) -> f64 {
    (t - t_ref).abs() / t_ref.abs().max(f64::MIN_POSITIVE)
}

/// Angle between two unit normals in degrees; `None` when either vanishes.
fn normal_degrees(n: DVec3, n_ref: DVec3) -> Option<f64> {
    if n == DVec3::ZERO || n_ref == DVec3::ZERO {
        return None;
    }
    // atan2(|a × b|, a · b) stays accurate for tiny angles, where acos(a · b) loses half the
    // digits.
    Some(n.cross(n_ref).length().atan2(n.dot(n_ref)).to_degrees())
}

fn accuracy(pixels: &[PixelHit], reference: &[PixelHit]) -> Accuracy {
    let mut disagreements = 0;
    let mut depths = Vec::new();
    let mut max_normal: f64 = 0.0;
    for (p, r) in pixels.iter().zip(reference) {
        match (p.hit, r.hit) {
            (Some((t, n)), Some((t_ref, n_ref))) => {
                depths.push(relative_depth(t, t_ref));
                if let Some(a) = normal_degrees(n, n_ref) {
                    max_normal = max_normal.max(a);
                }
            }
            (None, None) => {}
            _ => disagreements += 1,
        }
    }
    depths.sort_by(f64::total_cmp);
    Accuracy {
        hit_miss_disagreements: disagreements,
        both_hit: depths.len(),
        median_rel_depth: quantile(&depths, 0.5),
        p999_rel_depth: quantile(&depths, 0.999),
        max_rel_depth: depths.last().copied().unwrap_or(f64::NAN),
        max_normal_degrees: max_normal,
    }
}

// ---------------------------------------------------------------------------------------
// Images

/// Colour of pixels hit by one side only, in the difference images.
const DISAGREE: [u8; 3] = [255, 0, 255];
/// Colour of pixels missed by both.
const BOTH_MISS: [u8; 3] = [24, 28, 48];
/// Height of the legend strip under every image, in pixels.
const LEGEND_HEIGHT: u32 = 26;

fn heat_rgb(x: f64) -> [u8; 3] {
    let c = heat_color(x);
    let q = |v: f64| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    [q(c.x), q(c.y), q(c.z)]
}

/// A 3 × 5 bitmap glyph (rows top to bottom, bit 2 = left column) for legend labels.
fn glyph(c: char) -> Option<[u8; 5]> {
    Some(match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        '-' => [0, 0, 7, 0, 0],
        '+' => [0, 2, 7, 2, 0],
        'e' => [0, 7, 7, 4, 7],
        _ => return None,
    })
}

/// An RGB image of `width × (height + LEGEND_HEIGHT)`: the picture above, and below it a
/// colour bar of `colour(x)` for x ∈ [0, 1] with `labels` at their positions in [0, 1].
struct Picture {
    width: u32,
    height: u32,
    data: Vec<u8>,
}

impl Picture {
    fn new(width: u32, height: u32, pixels: impl Iterator<Item = [u8; 3]>) -> Self {
        let mut data = Vec::with_capacity((width * (height + LEGEND_HEIGHT) * 3) as usize);
        for p in pixels {
            data.extend_from_slice(&p);
        }
        data.resize((width * (height + LEGEND_HEIGHT) * 3) as usize, 0);
        Self {
            width,
            height,
            data,
        }
    }

    fn put(&mut self, x: u32, y: u32, c: [u8; 3]) {
        if x < self.width && y < self.height + LEGEND_HEIGHT {
            let i = ((y * self.width + x) * 3) as usize;
            self.data[i..i + 3].copy_from_slice(&c);
        }
    }

    fn text(&mut self, x: u32, y: u32, s: &str) {
        // Two screen pixels per glyph pixel, one glyph column of space between characters.
        for (k, c) in s.chars().enumerate() {
            let Some(rows) = glyph(c) else { continue };
            let cx = x + k as u32 * 8;
            for (r, bits) in rows.iter().enumerate() {
                for b in 0..3 {
                    if bits & (4 >> b) != 0 {
                        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                            self.put(cx + b * 2 + dx, y + r as u32 * 2 + dy, [255; 3]);
                        }
                    }
                }
            }
        }
    }

    fn legend(&mut self, colour: impl Fn(f64) -> [u8; 3], labels: &[(f64, String)]) {
        let (bar_top, bar_height) = (self.height + 2, 10);
        let margin = 4;
        let span = self.width.saturating_sub(2 * margin).max(1);
        for x in 0..span {
            let c = colour(f64::from(x) / f64::from(span - 1).max(1.0));
            for y in bar_top..bar_top + bar_height {
                self.put(margin + x, y, c);
            }
        }
        // The last label first, then from the left every label that does not overlap one
        // already drawn: narrow images get fewer labels, never overprinted ones.
        let mut taken: Vec<(u32, u32)> = Vec::new();
        let order = labels
            .len()
            .checked_sub(1)
            .into_iter()
            .chain(0..labels.len().saturating_sub(1));
        for k in order {
            let (at, label) = &labels[k];
            let text_width = label.chars().count() as u32 * 8;
            let centre = margin + (at.clamp(0.0, 1.0) * f64::from(span - 1)) as u32;
            let x = centre
                .saturating_sub(text_width / 2)
                .min(self.width.saturating_sub(text_width));
            let (lo, hi) = (x, x + text_width + 4);
            if taken.iter().any(|&(a, b)| lo < b && a < hi) {
                continue;
            }
            taken.push((lo, hi));
            self.put(centre, bar_top + bar_height, [255; 3]);
            self.text(x, bar_top + bar_height + 2, label);
        }
    }

    fn save(&self, path: &Path) -> anyhow::Result<()> {
        image::save_buffer(
            path,
            &self.data,
            self.width,
            self.height + LEGEND_HEIGHT,
            image::ExtendedColorType::Rgb8,
        )
        .with_context(|| format!("cannot write {}", path.display()))
    }
}

/// x mapped from log₁₀ range [lo, hi] onto [0, 1].
fn log_position(x: f64, lo: f64, hi: f64) -> f64 {
    ((x.max(f64::MIN_POSITIVE).log10() - lo) / (hi - lo)).clamp(0.0, 1.0)
}

fn decade_labels(lo: i32, hi: i32) -> Vec<(f64, String)> {
    let step = if hi - lo > 6 { 2 } else { 1 };
    (lo..=hi)
        .step_by(step)
        .map(|e| (f64::from(e - lo) / f64::from(hi - lo), format!("1e{e}")))
        .collect()
}

/// Relative depth difference on a log scale 1e-12…1e-2 (exactly equal: black), and the angle
/// between normals on a log scale 1e-6…10 degrees; hit/miss disagreements in magenta.
fn write_difference_images(
    dir: &Path,
    name: &str,
    width: u32,
    height: u32,
    pixels: &[PixelHit],
    reference: &[PixelHit],
) -> anyhow::Result<()> {
    let (depth_lo, depth_hi) = (-12, -2);
    let (normal_lo, normal_hi) = (-6, 1);
    let classify = |f: &dyn Fn(f64, DVec3, f64, DVec3) -> [u8; 3]| {
        pixels
            .iter()
            .zip(reference)
            .map(|(p, r)| match (p.hit, r.hit) {
                (Some((t, n)), Some((tr, nr))) => f(t, n, tr, nr),
                (None, None) => BOTH_MISS,
                _ => DISAGREE,
            })
            .collect::<Vec<_>>()
    };
    let depth = classify(&|t, _, tr, _| {
        let d = relative_depth(t, tr);
        if d == 0.0 {
            [0; 3]
        } else {
            heat_rgb(log_position(d, f64::from(depth_lo), f64::from(depth_hi)))
        }
    });
    let normal = classify(&|_, n, _, nr| match normal_degrees(n, nr) {
        Some(a) if a > 0.0 => heat_rgb(log_position(a, f64::from(normal_lo), f64::from(normal_hi))),
        _ => [0; 3],
    });
    let mut picture = Picture::new(width, height, depth.into_iter());
    picture.legend(heat_rgb, &decade_labels(depth_lo, depth_hi));
    picture.save(&dir.join(format!("{name}-depth-diff.png")))?;
    let mut picture = Picture::new(width, height, normal.into_iter());
    picture.legend(heat_rgb, &decade_labels(normal_lo, normal_hi));
    picture.save(&dir.join(format!("{name}-normal-diff.png")))
}

/// Work per ray (`Work::total`) on one log scale shared by every method, so the maps can be
/// compared side by side: black = no work, white ≥ the largest 99.9th percentile.
fn write_cost_maps(
    dir: &Path,
    width: u32,
    height: u32,
    traced: &[(CompareMethod, Vec<PixelHit>, Row)],
) -> anyhow::Result<()> {
    let mut top: f64 = 1.0;
    for (m, pixels, _) in traced {
        if m.accel_method().is_some() {
            let mut costs: Vec<f64> = pixels.iter().map(|p| p.work.total() as f64).collect();
            costs.sort_by(f64::total_cmp);
            top = top.max(quantile(&costs, 0.999));
        }
    }
    let scale = (1.0 + top).ln();
    let position = |c: f64| (1.0 + c).ln() / scale;
    let labels: Vec<(f64, String)> = [0.0, 10.0, 100.0, 1000.0, 10000.0, top.round()]
        .into_iter()
        .filter(|&c| c <= top)
        .map(|c| (position(c), format!("{c}")))
        .collect();
    for (m, pixels, _) in traced {
        if m.accel_method().is_none() {
            continue;
        }
        let colours = pixels
            .iter()
            .map(|p| heat_rgb(position(p.work.total() as f64)));
        let mut picture = Picture::new(width, height, colours);
        picture.legend(heat_rgb, &labels);
        picture.save(&dir.join(format!("{}-cost.png", m.name())))?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Table

fn fmt_bytes(b: Option<usize>) -> String {
    match b {
        Some(b) if b >= 1 << 20 => format!("{:.2} MiB", b as f64 / f64::from(1 << 20)),
        Some(b) => format!("{:.1} KiB", b as f64 / 1024.0),
        None => "—".into(),
    }
}

fn fmt_sci(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else {
        format!("{x:.1e}")
    }
}

/// The report as a Markdown table (readable in a terminal, pasteable into the README).
fn table(report: &Report) -> String {
    let mut out = format!(
        "{} at {}x{}, {} threads, one primary ray per pixel centre; tolerance {:e}, \
         tessellation {}x{} per patch; accuracy against {}\n\n",
        report.scene,
        report.width,
        report.height,
        report.threads,
        report.tolerance,
        report.tess_grid,
        report.tess_grid,
        report.against
    );
    out += "| method | build s | render s | Mrays/s | geometry + BVH | nodes/ray mean (max) \
            | iterations/ray mean (max) | triangles/ray mean (max) | hit/miss differ \
            | depth rel. median | p99.9 | max | normal max ° |\n";
    out += "|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n";
    for row in &report.rows {
        let work = |mean: f64, max: u64| format!("{mean:.1} ({max})");
        let (nodes, iterations, triangles) = match &row.work {
            Some(w) => (
                work(w.mean_nodes, w.max_nodes),
                work(w.mean_iterations, w.max_iterations),
                work(w.mean_triangles, w.max_triangles),
            ),
            None => ("—".into(), "—".into(), "—".into()),
        };
        let accuracy = match &row.accuracy {
            Some(a) => format!(
                "{} | {} | {} | {} | {:.2e}",
                a.hit_miss_disagreements,
                fmt_sci(a.median_rel_depth),
                fmt_sci(a.p999_rel_depth),
                fmt_sci(a.max_rel_depth),
                a.max_normal_degrees
            ),
            None => "(reference) | | | | ".into(),
        };
        out += &format!(
            "| {} | {:.3} | {:.3} | {:.2} | {} | {} | {} | {} | {} |\n",
            row.method,
            row.build_seconds,
            row.render_seconds,
            row.mrays_per_second,
            fmt_bytes(row.bytes),
            nodes,
            iterations,
            triangles,
            accuracy
        );
    }
    if !report.deformations.is_empty() {
        out += "\n| deformed object | renders | volume degrees | approximate vs exact: max sampled | bound | of diagonal |\n";
        out += "|---|---|---|--:|--:|--:|\n";
        for d in &report.deformations {
            out += &format!(
                "| {} | {} | {}×{}×{} | {} | {} | {:.2} % |\n",
                d.object,
                d.mode,
                d.degrees[0],
                d.degrees[1],
                d.degrees[2],
                fmt_sci(d.max_deviation),
                fmt_sci(d.bound),
                100.0 * d.max_deviation / d.diagonal
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_by_nearest_rank() {
        let data: Vec<f64> = (0..=1000).map(f64::from).collect();
        assert_eq!(quantile(&data, 0.5), 500.0);
        assert_eq!(quantile(&data, 0.999), 999.0);
        assert_eq!(quantile(&data, 1.0), 1000.0);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn tiny_normal_angles_survive() {
        let a = 1e-9_f64;
        let n = DVec3::new(a.sin(), 0.0, a.cos());
        let d = normal_degrees(n, DVec3::Z).unwrap();
        assert!((d - a.to_degrees()).abs() < 1e-15, "{d}");
        assert_eq!(normal_degrees(DVec3::ZERO, DVec3::Z), None);
    }

    #[test]
    fn reference_is_added_first_once() {
        let args = CompareArgs {
            scene: None,
            methods: vec![CompareMethod::Clipping, CompareMethod::Subdivision],
            against: Some(CompareMethod::Subdivision),
            out_dir: PathBuf::new(),
            json: false,
            tolerance: None,
            tess_grid: None,
            width: None,
            height: None,
            quick: false,
            threads: None,
            quiet: true,
        };
        let (methods, against) = rows_to_run(&args);
        assert_eq!(against, CompareMethod::Subdivision);
        assert_eq!(
            methods,
            [CompareMethod::Subdivision, CompareMethod::Clipping]
        );
    }
}
