//! `patchtrace bench`: the render-phase speed, intersection work and memory of every
//! intersection method on one view, for one or more thread counts, optionally against
//! embree-ref tracing the same patches from the same camera (issue 6); `--scaling` measures
//! the same on k×k grids of the tea set.
//!
//! Figures are those of `render --stats`: rays traced (`RayCounts::total`) over the wall time
//! of [`render`], here the best and the median of `--repeat` renders after one build of the
//! acceleration structure per method and thread count. The work counters are the renderer's
//! ([`RenderCounters::work`]), summed per tile and therefore the same for every thread count;
//! they count the intersectors' own boxes, clips, Newton steps and triangles, not the steps of
//! obvhs's BVH traversal (which reports none).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};
use clap::Args;
use glam::{DAffine3, DVec2, DVec3};
use patchtrace_patch::{Aabb, BezierPatch, write_bpt};
use patchtrace_render::{
    Accel, AccelOptions, Camera, IntegratorKind, Method, Object, RenderCounters, RenderOptions,
    Scene, Stats, new_film, render_into,
};
use rayon::ThreadPool;
use serde::Serialize;

use crate::cli::{IntegratorArg, parse_render_tolerance};

/// The default view: the teapot alone, 1024×768, embree-ref's camera.
const BENCH_SCENE: &str = include_str!("../scenes/bench-teapot.toml");
/// The tea set whose copies make the `--scaling` grids.
const TEA_SET_SCENE: &str = include_str!("../scenes/teaset.toml");
/// The models those scenes name (as `../assets/NAME`).
const MODELS: [(&str, &str); 3] = [
    ("teapot.bpt", include_str!("../assets/teapot.bpt")),
    ("teacup.bpt", include_str!("../assets/teacup.bpt")),
    ("teaspoon.bpt", include_str!("../assets/teaspoon.bpt")),
];

/// Grid sizes of `--scaling` (those up to `--max-grid`, then `--max-grid` itself).
const GRID_SIZES: [u32; 5] = [1, 2, 4, 8, 12];

/// The tessellation method is left out of a `--scaling` step above this many triangles: at
/// 96 B of triangle data plus ~40 B of BVH per triangle that is ~4.5 GB.
const MAX_SCALING_TRIANGLES: u64 = 1 << 25;

/// `patchtrace bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Scene file (TOML) [default: the embedded scenes/bench-teapot.toml, the teapot alone at
    /// 1024x768 from embree-ref's camera].
    #[arg(conflicts_with = "scaling")]
    pub scene: Option<PathBuf>,
    /// Methods to measure, comma-separated [default: every method; with --scaling, the
    /// default method].
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = parse_method)]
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
    #[arg(long, value_enum, default_value = "depth")]
    pub integrator: IntegratorArg,
    /// Samples per pixel (not the scene's); 1 = one ray through each pixel centre.
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub spp: u32,
    /// Image width in pixels (overrides the scene; --scaling: default 1024).
    #[arg(long, value_name = "W", value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub width: Option<u32>,
    /// Image height in pixels (overrides the scene; --scaling: default 768).
    #[arg(long, value_name = "H", value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub height: Option<u32>,
    /// Relative accuracy of the exact methods [default: 1e-9].
    #[arg(long, value_parser = parse_render_tolerance)]
    pub tolerance: Option<f64>,
    /// Quads per patch side for the tessellation method and for embree-ref.
    #[arg(long, value_name = "N", default_value_t = 64,
          value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub tess_grid: u32,
    /// Also write the figures as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Run this embree-ref binary on the same patches, camera and resolution
    /// (OMP_NUM_THREADS = each thread count) and give every method's ratio to it.
    #[arg(long, value_name = "PATH", conflicts_with = "scaling")]
    pub embree: Option<PathBuf>,
    /// Measure k×k grids of the tea set (k = 1, 2, 4, 8, 12) seen from the front, 50° above.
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

fn parse_method(text: &str) -> Result<Method, String> {
    Method::ALL
        .into_iter()
        .find(|m| m.name() == text.trim())
        .ok_or_else(|| {
            let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
            format!(
                "unknown method `{text}`, expected one of {}",
                names.join(", ")
            )
        })
}

/// `items` without repeats, in first-seen order.
fn unique<T: PartialEq + Copy>(items: &[T]) -> Vec<T> {
    let mut out: Vec<T> = Vec::new();
    for &x in items {
        if !out.contains(&x) {
            out.push(x);
        }
    }
    out
}

// ---------------------------------------------------------------------------------------
// Reports (printed as tables, serialised with --json)

/// Every figure of `patchtrace bench`.
#[derive(Debug, Serialize)]
pub struct Report {
    pub scene: String,
    pub machine: Machine,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub integrator: String,
    pub repeat: u32,
    pub tolerance: f64,
    pub tess_grid: u32,
    pub patches: usize,
    /// embree-ref on the same view, one entry per thread count (empty without --embree).
    pub embree: Vec<EmbreeRun>,
    /// One entry per method and thread count.
    pub runs: Vec<Run>,
}

/// Where the figures were measured.
#[derive(Debug, Serialize)]
pub struct Machine {
    pub cpu: Option<String>,
    pub logical_cores: usize,
    /// `/proc/loadavg` (1, 5, 15 minutes) when the bench started.
    pub load_average: Option<[f64; 3]>,
}

/// One method at one thread count.
#[derive(Debug, Serialize)]
pub struct Run {
    pub method: String,
    pub threads: u32,
    pub build_seconds: f64,
    /// Every render's wall time, in order.
    pub render_seconds: Vec<f64>,
    pub render_seconds_best: f64,
    pub render_seconds_median: f64,
    pub mrays_per_second_best: f64,
    pub mrays_per_second_median: f64,
    /// Rays of one render (all kinds).
    pub rays: u64,
    /// Pixels whose centre ray hit something (with spp = 1 only).
    pub hits: Option<u64>,
    pub work_per_ray: WorkPerRay,
    /// Intersection calls that gave up at a work cap, in one render.
    pub cap_hits: u64,
    pub primitives: usize,
    pub geometry_bytes: usize,
    pub bvh_bytes: usize,
    /// Best Mrays/s over the same method's at the fewest threads measured.
    pub speedup: Option<f64>,
    /// Best Mrays/s over embree-ref's at the same thread count.
    pub embree_ratio: Option<f64>,
}

/// The renderer's work counters divided by the rays traced.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct WorkPerRay {
    pub nodes_visited: f64,
    pub patches_split: f64,
    pub clip_iterations: f64,
    pub newton_iterations: f64,
    pub triangles_tested: f64,
    /// `Work::total`: every counted unit.
    pub total: f64,
}

/// What embree-ref printed for one thread count.
#[derive(Debug, Serialize)]
pub struct EmbreeRun {
    /// OMP_NUM_THREADS given, and the thread count embree-ref reported.
    pub threads: u32,
    pub reported_threads: Option<u32>,
    pub triangles: Option<u64>,
    /// Tessellation plus BVH build.
    pub build_seconds: Option<f64>,
    /// Vertices and indices (embree-ref does not count its BVH).
    pub geometry_bytes: Option<u64>,
    pub hits: Option<u64>,
    /// Best of `--repeat` passes.
    pub trace_seconds: f64,
    pub mrays_per_second: f64,
    pub speedup: Option<f64>,
}

/// Every figure of `patchtrace bench --scaling`.
#[derive(Debug, Serialize)]
pub struct ScalingReport {
    pub machine: Machine,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub integrator: String,
    pub repeat: u32,
    pub threads: u32,
    pub tolerance: f64,
    pub tess_grid: u32,
    pub patches_per_set: usize,
    pub rows: Vec<ScalingRow>,
    /// Methods left out of a step, and why.
    pub skipped: Vec<String>,
}

/// One method on one k×k grid.
#[derive(Debug, Serialize)]
pub struct ScalingRow {
    pub grid: u32,
    pub copies: u32,
    pub patches: usize,
    pub method: String,
    pub build_seconds: f64,
    pub render_seconds_best: f64,
    pub mrays_per_second_best: f64,
    pub mrays_per_second_median: f64,
    pub rays: u64,
    pub hits: Option<u64>,
    pub work_per_ray: WorkPerRay,
    pub geometry_bytes: usize,
    pub bvh_bytes: usize,
}

fn machine() -> Machine {
    let cpu = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| {
        s.lines()
            .find(|l| l.starts_with("model name"))
            .and_then(|l| l.split_once(':'))
            .map(|(_, v)| v.trim().to_string())
    });
    let load_average = std::fs::read_to_string("/proc/loadavg").ok().and_then(|s| {
        let v: Vec<f64> = s
            .split_whitespace()
            .take(3)
            .filter_map(|x| x.parse().ok())
            .collect();
        <[f64; 3]>::try_from(v).ok()
    });
    Machine {
        cpu,
        logical_cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        load_average,
    }
}

// ---------------------------------------------------------------------------------------
// Measuring

/// One build and `repeat` renders of one method in one pool.
struct Measurement {
    build: Duration,
    renders: Vec<Duration>,
    counters: RenderCounters,
    hits: Option<u64>,
    primitives: usize,
    geometry_bytes: usize,
    bvh_bytes: usize,
}

impl Measurement {
    fn sorted_renders(&self) -> Vec<Duration> {
        let mut t = self.renders.clone();
        t.sort();
        t
    }

    fn best(&self) -> Duration {
        self.sorted_renders()[0]
    }

    fn median(&self) -> Duration {
        let t = self.sorted_renders();
        let n = t.len();
        if n % 2 == 1 {
            t[n / 2]
        } else {
            (t[n / 2 - 1] + t[n / 2]) / 2
        }
    }

    /// Mrays/s as `render --stats` computes it, for a render that took `time`.
    fn mrays_per_second(&self, time: Duration) -> f64 {
        Stats {
            render: time,
            counters: self.counters,
            ..Stats::default()
        }
        .mrays_per_second()
    }

    fn work_per_ray(&self) -> WorkPerRay {
        let rays = self.counters.rays.total();
        if rays == 0 {
            return WorkPerRay::default();
        }
        let w = &self.counters.work;
        let per = |x: u64| x as f64 / rays as f64;
        WorkPerRay {
            nodes_visited: per(w.nodes_visited),
            patches_split: per(w.patches_split),
            clip_iterations: per(w.clip_iterations),
            newton_iterations: per(w.newton_iterations),
            triangles_tested: per(w.triangles_tested),
            total: per(w.total()),
        }
    }
}

/// Builds the acceleration structure and renders `repeat` times, inside `pool`.
fn measure(
    pool: &ThreadPool,
    scene: &Scene,
    accel_options: &AccelOptions,
    render_options: &RenderOptions,
    repeat: u32,
) -> Measurement {
    pool.install(|| {
        let reach = scene.camera.eye.abs().max_element();
        let start = Instant::now();
        let accel = Accel::build(&scene.objects, accel_options, reach);
        let build = start.elapsed();
        let mut renders = Vec::new();
        let mut counters = RenderCounters::default();
        let mut hits = None;
        // Allocated once, as embree-ref allocates its depth buffer once before its loop.
        let mut film = new_film(scene, render_options);
        for _ in 0..repeat.max(1) {
            let start = Instant::now();
            let c = render_into(scene, &accel, render_options, &mut film);
            renders.push(start.elapsed());
            counters = c;
            // With one sample per pixel the AOVs come from the centre ray (+∞ on a miss).
            if render_options.spp == 1 {
                hits = Some(film.aov.iter().filter(|a| a.depth.is_finite()).count() as u64);
            }
        }
        Measurement {
            build,
            renders,
            counters,
            hits,
            primitives: accel.primitive_count(),
            geometry_bytes: accel.geometry_bytes(),
            bvh_bytes: accel.bvh_bytes(),
        }
    })
}

fn threads_text(threads: u32) -> String {
    if threads == 1 {
        "1 thread".into()
    } else {
        format!("{threads} threads")
    }
}

fn pool(threads: u32) -> anyhow::Result<ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads as usize)
        .build()
        .with_context(|| format!("cannot start {threads} worker threads"))
}

/// A directory under the system's temporary directory, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> anyhow::Result<Self> {
        let path =
            std::env::temp_dir().join(format!("patchtrace-bench-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path)
            .with_context(|| format!("cannot create {}", path.display()))?;
        Ok(Self(path))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Loads one of the scene files built into the binary. The scene loader reads models from
/// files, so the tea set is copied into a temporary `assets/` next to a `scenes/` folder,
/// the layout the scene files refer to (`../assets/NAME.bpt`).
fn embedded_scene(text: &str, name: &str) -> anyhow::Result<Scene> {
    let dir = TempDir::new(name)?;
    let scenes = dir.0.join("scenes");
    let assets = dir.0.join("assets");
    for d in [&scenes, &assets] {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    for (file, model) in MODELS {
        let path = assets.join(file);
        std::fs::write(&path, model).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(Scene::from_str_in(
        text,
        &format!("scenes/{name}.toml (embedded)"),
        &scenes,
    )?)
}

pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let mut threads = unique(&args.threads);
    threads.sort_unstable();
    if threads.is_empty() {
        bail!("--threads names no thread count");
    }
    // Found out now rather than after minutes of measuring.
    if let Some(path) = &args.json {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        if !dir.is_dir() {
            bail!(
                "cannot write {}: {} is not a directory",
                path.display(),
                dir.display()
            );
        }
    }
    if args.scaling {
        return run_scaling(args, &threads);
    }
    let (mut scene, scene_name) = match &args.scene {
        Some(path) => (Scene::load(path)?, path.display().to_string()),
        None => (
            embedded_scene(BENCH_SCENE, "bench-teapot")?,
            "scenes/bench-teapot.toml (embedded)".to_string(),
        ),
    };
    let width = args.width.unwrap_or(scene.camera.width);
    let height = args.height.unwrap_or(scene.camera.height);
    patchtrace_render::scene::check_film_limits(width, height, args.spp)
        .map_err(anyhow::Error::msg)?;
    scene.camera.width = width;
    scene.camera.height = height;
    let methods = if args.methods.is_empty() {
        Method::ALL.to_vec()
    } else {
        unique(&args.methods)
    };
    let tolerance = args
        .tolerance
        .unwrap_or(patchtrace_patch::DEFAULT_TOLERANCE);
    let accel_options = |method| AccelOptions {
        method,
        tolerance,
        tess_grid: args.tess_grid,
    };
    let integrator: IntegratorKind = args.integrator.into();
    let render_options = RenderOptions {
        integrator,
        spp: args.spp,
        ..RenderOptions::default()
    };
    let embree = match &args.embree {
        Some(binary) => Some(EmbreeRef::prepare(binary, &scene, args.tess_grid)?),
        None => None,
    };
    let machine = machine();

    let mut embree_runs = Vec::new();
    let mut runs = Vec::new();
    for &t in &threads {
        let pool = pool(t)?;
        if let Some(e) = &embree {
            if !args.quiet {
                eprintln!("patchtrace bench: embree-ref, {}", threads_text(t));
            }
            embree_runs.push(e.run(t, args.repeat)?);
        }
        for &method in &methods {
            let m = measure(
                &pool,
                &scene,
                &accel_options(method),
                &render_options,
                args.repeat,
            );
            if !args.quiet {
                let times: Vec<String> = m
                    .renders
                    .iter()
                    .map(|d| format!("{:.3}", d.as_secs_f64()))
                    .collect();
                eprintln!(
                    "patchtrace bench: {}, {}: build {:.3} s, renders {} s",
                    method.name(),
                    threads_text(t),
                    m.build.as_secs_f64(),
                    times.join(" ")
                );
            }
            runs.push(Run {
                method: method.name().into(),
                threads: t,
                build_seconds: m.build.as_secs_f64(),
                render_seconds: m.renders.iter().map(Duration::as_secs_f64).collect(),
                render_seconds_best: m.best().as_secs_f64(),
                render_seconds_median: m.median().as_secs_f64(),
                mrays_per_second_best: m.mrays_per_second(m.best()),
                mrays_per_second_median: m.mrays_per_second(m.median()),
                rays: m.counters.rays.total(),
                hits: m.hits,
                work_per_ray: m.work_per_ray(),
                cap_hits: m.counters.work.cap_hits,
                primitives: m.primitives,
                geometry_bytes: m.geometry_bytes,
                bvh_bytes: m.bvh_bytes,
                speedup: None,
                embree_ratio: None,
            });
        }
    }
    fill_ratios(&mut runs, &mut embree_runs);

    let report = Report {
        scene: scene_name,
        machine,
        width,
        height,
        spp: args.spp,
        integrator: integrator.name().into(),
        repeat: args.repeat,
        tolerance,
        tess_grid: args.tess_grid,
        patches: scene.objects.iter().map(|o| o.patches.len()).sum(),
        embree: embree_runs,
        runs,
    };
    print!("{}", bench_table(&report));
    if let Some(path) = &args.json {
        write_json(path, &report)?;
    }
    Ok(())
}

/// Speed-ups against the fewest threads, and ratios against embree-ref.
fn fill_ratios(runs: &mut [Run], embree: &mut [EmbreeRun]) {
    let fewest = runs.iter().map(|r| r.threads).min();
    let base: HashMap<String, f64> = runs
        .iter()
        .filter(|r| Some(r.threads) == fewest)
        .map(|r| (r.method.clone(), r.mrays_per_second_best))
        .collect();
    for r in runs.iter_mut() {
        if Some(r.threads) != fewest
            && let Some(&b) = base.get(&r.method)
            && b > 0.0
        {
            r.speedup = Some(r.mrays_per_second_best / b);
        }
        if let Some(e) = embree.iter().find(|e| e.threads == r.threads)
            && e.mrays_per_second > 0.0
        {
            r.embree_ratio = Some(r.mrays_per_second_best / e.mrays_per_second);
        }
    }
    let fewest = embree.iter().map(|e| e.threads).min();
    let base = embree
        .iter()
        .find(|e| Some(e.threads) == fewest)
        .map(|e| e.mrays_per_second);
    for e in embree.iter_mut() {
        if Some(e.threads) != fewest
            && let Some(b) = base
            && b > 0.0
        {
            e.speedup = Some(e.mrays_per_second / b);
        }
    }
}

fn write_json(path: &Path, report: &impl Serialize) -> anyhow::Result<()> {
    let mut text = serde_json::to_string_pretty(report)?;
    text.push('\n');
    patchtrace_render::output::write_file_atomically(path, text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

// ---------------------------------------------------------------------------------------
// embree-ref

/// embree-ref, ready to trace the scene's patches: they are written in world space to one
/// temporary `.bpt` (so object transforms, deformations and several objects all reach it)
/// and the camera is passed as eye, look, up and fov.
struct EmbreeRef {
    binary: PathBuf,
    _dir: TempDir,
    model: PathBuf,
    view: Vec<String>,
    width: u32,
    height: u32,
    tess_grid: u32,
}

/// Eye, a look-at point, the film's up vector and the vertical field of view in degrees
/// that give `camera`'s rays in embree-ref's convention (the one `Camera` implements). The
/// camera keeps only its frame, so they are read back from the rays through the film's
/// centre and top edge: d_top = normalise(f + u·tan(fov/2)).
fn camera_view(camera: &Camera) -> (DVec3, DVec3, DVec3, f64) {
    let forward = camera.forward();
    let top = camera
        .ray(0, 0, DVec2::new(0.5 * f64::from(camera.width), 0.0))
        .dir;
    let up = (top - forward * top.dot(forward)).normalize_or(DVec3::Z);
    // atan2(|a × b|, a · b): accurate for any angle.
    let half = top.cross(forward).length().atan2(top.dot(forward));
    (
        camera.eye,
        camera.eye + forward,
        up,
        2.0 * half.to_degrees(),
    )
}

impl EmbreeRef {
    fn prepare(binary: &Path, scene: &Scene, tess_grid: u32) -> anyhow::Result<Self> {
        let patches: Vec<BezierPatch> = scene
            .objects
            .iter()
            .flat_map(|o| o.patches.iter().cloned())
            .collect();
        let dir = TempDir::new("embree")?;
        let model = dir.0.join("scene.bpt");
        let mut file = std::fs::File::create(&model)
            .with_context(|| format!("cannot write {}", model.display()))?;
        write_bpt(&patches, &mut file)
            .with_context(|| format!("cannot write {}", model.display()))?;
        let (eye, look, up, fov) = camera_view(&scene.camera);
        // `{}` prints the shortest decimal that reads back as the same f64.
        let mut view = Vec::new();
        for (flag, values) in [
            ("--eye", eye.to_array().to_vec()),
            ("--look", look.to_array().to_vec()),
            ("--up", up.to_array().to_vec()),
            ("--fov", vec![fov]),
        ] {
            view.push(flag.to_string());
            view.extend(values.iter().map(|x| format!("{x}")));
        }
        Ok(Self {
            binary: binary.to_path_buf(),
            _dir: dir,
            model,
            view,
            width: scene.camera.width,
            height: scene.camera.height,
            tess_grid,
        })
    }

    /// Runs embree-ref with `OMP_NUM_THREADS = threads` and `--repeat repeat`.
    fn run(&self, threads: u32, repeat: u32) -> anyhow::Result<EmbreeRun> {
        let name = self.binary.display();
        let output = Command::new(&self.binary)
            .arg(&self.model)
            .args(["--tess", &self.tess_grid.to_string()])
            .args(["--width", &self.width.to_string()])
            .args(["--height", &self.height.to_string()])
            .args(&self.view)
            .args(["--repeat", &repeat.to_string()])
            .env("OMP_NUM_THREADS", threads.to_string())
            .output()
            .with_context(|| format!("cannot run embree-ref {name}"))?;
        if !output.status.success() {
            let stderr = String::from_utf8_lossy(&output.stderr);
            bail!(
                "embree-ref {name} failed ({}): {}",
                output.status,
                stderr.lines().next().unwrap_or("no message").trim()
            );
        }
        parse_embree(&String::from_utf8_lossy(&output.stdout), threads)
            .map_err(|e| anyhow::anyhow!("embree-ref {name}: {e}"))
    }
}

/// Reads embree-ref's report: lines of `key value` pairs such as
/// `trace_s 0.03170 mrays_per_s 24.806`.
fn parse_embree(stdout: &str, threads: u32) -> Result<EmbreeRun, String> {
    let mut values: HashMap<&str, &str> = HashMap::new();
    for line in stdout.lines() {
        let tokens: Vec<&str> = line.split_whitespace().collect();
        for pair in tokens.chunks(2) {
            if let [key, value] = pair {
                values.insert(key, value);
            }
        }
    }
    let get = |key: &str| values.get(key).copied();
    let number = |key: &str| get(key).and_then(|v| v.parse::<f64>().ok());
    let count = |key: &str| get(key).and_then(|v| v.parse::<u64>().ok());
    let mrays_per_second = number("mrays_per_s")
        .filter(|x| x.is_finite() && *x > 0.0)
        .ok_or("printed no positive mrays_per_s")?;
    let trace_seconds = number("trace_s").ok_or("printed no trace_s")?;
    let build_seconds = match (number("tessellate_s"), number("build_s")) {
        (Some(a), Some(b)) => Some(a + b),
        _ => None,
    };
    Ok(EmbreeRun {
        threads,
        reported_threads: get("threads").and_then(|v| v.parse().ok()),
        triangles: count("triangles"),
        build_seconds,
        geometry_bytes: count("geometry_bytes"),
        hits: count("hits"),
        trace_seconds,
        mrays_per_second,
        speedup: None,
    })
}

// ---------------------------------------------------------------------------------------
// Scaling

/// The grid sizes of `--scaling` up to `max`, ending at `max`.
fn grid_sizes(max: u32) -> Vec<u32> {
    let mut sizes: Vec<u32> = GRID_SIZES.into_iter().filter(|&k| k < max).collect();
    sizes.push(max);
    sizes
}

/// A camera that sees the whole box `bounds` from the front (−y), 50° above the horizontal,
/// as close as keeps the box's corners within 95 % of the film's half-width and half-height.
///
/// With the eye at distance d from the box centre along the unit vector `back`, a corner at
/// offset r from the centre lies at depth d − r·back and projects to
/// (r·right) / ((d − r·back) · tan(fov/2) · W/H) across and (r·up) / ((d − r·back) · tan(fov/2))
/// up the film (in half-sizes), so it is in view from d ≥ r·back + |r·right| / (fill · tan ·
/// W/H) and d ≥ r·back + |r·up| / (fill · tan) on: the distance is the largest of these.
fn overview_camera(bounds: Aabb, width: u32, height: u32) -> Option<Camera> {
    const FOV: f64 = 35.0;
    const FILL: f64 = 0.95;
    let elevation = 50f64.to_radians();
    let back = DVec3::new(0.0, -elevation.cos(), elevation.sin());
    // The camera's frame, as `Camera::new` builds it from forward = −back and up = z.
    let right = (-back).cross(DVec3::Z).normalize();
    let up = right.cross(-back);
    let tan_half = (0.5 * FOV).to_radians().tan();
    let aspect = f64::from(width) / f64::from(height);
    let centre = bounds.center();
    let mut distance: f64 = 0.0;
    for k in 0..8 {
        let pick = |bit: u32, lo: f64, hi: f64| if k & bit == 0 { lo } else { hi };
        let corner = DVec3::new(
            pick(1, bounds.min.x, bounds.max.x),
            pick(2, bounds.min.y, bounds.max.y),
            pick(4, bounds.min.z, bounds.max.z),
        );
        let r = corner - centre;
        distance = distance
            .max(r.dot(back) + r.dot(right).abs() / (FILL * tan_half * aspect))
            .max(r.dot(back) + r.dot(up).abs() / (FILL * tan_half));
    }
    Camera::new(
        centre + distance.max(f64::MIN_POSITIVE) * back,
        centre,
        DVec3::Z,
        FOV,
        width,
        height,
    )
}

/// `tea_set` copied k×k times on a grid in the xy-plane (cells 1.2× the set's extent, so
/// that copies do not touch), framed by [`overview_camera`].
fn tea_set_grid(
    base: &Scene,
    tea_set: &[Object],
    k: u32,
    width: u32,
    height: u32,
) -> anyhow::Result<Scene> {
    let set_bounds = tea_set
        .iter()
        .flat_map(|o| &o.patches)
        .fold(Aabb::EMPTY, |b, p| b.union(p.bounds()));
    let cell = 1.2 * (set_bounds.max - set_bounds.min);
    let mut objects = Vec::new();
    let mut bounds = Aabb::EMPTY;
    for i in 0..k {
        for j in 0..k {
            let offset = DVec3::new(f64::from(i) * cell.x, f64::from(j) * cell.y, 0.0);
            let shift = DAffine3::from_translation(offset);
            for object in tea_set {
                let patches: Vec<BezierPatch> = object
                    .patches
                    .iter()
                    .map(|p| p.transformed(&shift))
                    .collect();
                for p in &patches {
                    bounds = bounds.union(p.bounds());
                }
                objects.push(Object {
                    patches,
                    ..object.clone()
                });
            }
        }
    }
    let camera = overview_camera(bounds, width, height).context("cannot frame the tea-set grid")?;
    Ok(Scene {
        camera,
        objects,
        bounds,
        ..base.clone()
    })
}

fn run_scaling(args: &BenchArgs, threads: &[u32]) -> anyhow::Result<()> {
    let t = *threads.last().expect("at least one thread count");
    let width = args.width.unwrap_or(1024);
    let height = args.height.unwrap_or(768);
    patchtrace_render::scene::check_film_limits(width, height, args.spp)
        .map_err(anyhow::Error::msg)?;
    let methods = if args.methods.is_empty() {
        vec![Method::default()]
    } else {
        unique(&args.methods)
    };
    let base = embedded_scene(TEA_SET_SCENE, "teaset")?;
    // The scene's objects, then its ground (see `Scene::objects`): the grid has no ground.
    let tea_set: Vec<Object> = base
        .objects
        .iter()
        .filter(|o| o.name != "ground")
        .cloned()
        .collect();
    let patches_per_set: usize = tea_set.iter().map(|o| o.patches.len()).sum();
    let tolerance = args
        .tolerance
        .unwrap_or(patchtrace_patch::DEFAULT_TOLERANCE);
    let integrator: IntegratorKind = args.integrator.into();
    let render_options = RenderOptions {
        integrator,
        spp: args.spp,
        ..RenderOptions::default()
    };
    let machine = machine();
    let pool = pool(t)?;
    let mut rows = Vec::new();
    let mut skipped = Vec::new();
    for k in grid_sizes(args.max_grid) {
        let scene = tea_set_grid(&base, &tea_set, k, width, height)?;
        let patches: usize = scene.objects.iter().map(|o| o.patches.len()).sum();
        for &method in &methods {
            let triangles = patches as u64 * 2 * u64::from(args.tess_grid).pow(2);
            if method == Method::Tessellation && triangles > MAX_SCALING_TRIANGLES {
                skipped.push(format!(
                    "{} on {k}x{k}: {triangles} triangles, more than {MAX_SCALING_TRIANGLES}",
                    method.name()
                ));
                continue;
            }
            let options = AccelOptions {
                method,
                tolerance,
                tess_grid: args.tess_grid,
            };
            let m = measure(&pool, &scene, &options, &render_options, args.repeat);
            if !args.quiet {
                eprintln!(
                    "patchtrace bench: {k}x{k} tea sets ({patches} patches), {}: build {:.3} s, best render {:.3} s",
                    method.name(),
                    m.build.as_secs_f64(),
                    m.best().as_secs_f64()
                );
            }
            rows.push(ScalingRow {
                grid: k,
                copies: k * k,
                patches,
                method: method.name().into(),
                build_seconds: m.build.as_secs_f64(),
                render_seconds_best: m.best().as_secs_f64(),
                mrays_per_second_best: m.mrays_per_second(m.best()),
                mrays_per_second_median: m.mrays_per_second(m.median()),
                rays: m.counters.rays.total(),
                hits: m.hits,
                work_per_ray: m.work_per_ray(),
                geometry_bytes: m.geometry_bytes,
                bvh_bytes: m.bvh_bytes,
            });
        }
    }
    let report = ScalingReport {
        machine,
        width,
        height,
        spp: args.spp,
        integrator: integrator.name().into(),
        repeat: args.repeat,
        threads: t,
        tolerance,
        tess_grid: args.tess_grid,
        patches_per_set,
        rows,
        skipped,
    };
    print!("{}", scaling_table(&report));
    if let Some(path) = &args.json {
        write_json(path, &report)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Tables

/// Rows as columns padded to their widest cell: the first left-aligned, the rest
/// right-aligned. Cells hold no spaces, so every row splits back into its cells.
fn aligned(rows: &[Vec<String>]) -> String {
    let columns = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..columns)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for row in rows {
        let mut line = String::new();
        for (c, cell) in row.iter().enumerate() {
            let pad = " ".repeat(widths[c] - cell.chars().count());
            if c == 0 {
                line += cell;
                line += &pad;
            } else {
                line += "  ";
                line += &pad;
                line += cell;
            }
        }
        out += line.trim_end();
        out.push('\n');
    }
    out
}

fn cells(values: &[&str]) -> Vec<String> {
    values.iter().map(|s| s.to_string()).collect()
}

fn fixed(x: f64, digits: usize) -> String {
    format!("{x:.digits$}")
}

fn optional(x: Option<f64>, digits: usize) -> String {
    x.map_or("-".into(), |x| fixed(x, digits))
}

fn kib(bytes: usize) -> String {
    fixed(bytes as f64 / 1024.0, 1)
}

fn machine_line(m: &Machine) -> String {
    let load = m.load_average.map_or("unknown".into(), |l| {
        format!("{:.2} {:.2} {:.2}", l[0], l[1], l[2])
    });
    format!(
        "machine: {}, {} logical cores; load average {load} at the start\n",
        m.cpu.as_deref().unwrap_or("unknown CPU"),
        m.logical_cores
    )
}

fn work_cells(w: &WorkPerRay) -> Vec<String> {
    [
        w.nodes_visited,
        w.patches_split,
        w.clip_iterations,
        w.newton_iterations,
        w.triangles_tested,
        w.total,
    ]
    .iter()
    .map(|&x| fixed(x, 2))
    .collect()
}

const WORK_HEADERS: [&str; 6] = [
    "nodes/ray",
    "split/ray",
    "clip/ray",
    "newton/ray",
    "triangles/ray",
    "work/ray",
];

fn bench_table(report: &Report) -> String {
    let mut out = format!(
        "patchtrace bench: {} ({} patches) at {}x{}, {} spp, {} integrator; best and median of \
         {} renders per method and thread count; tolerance {:e}, tessellation {}x{} per patch\n",
        report.scene,
        report.patches,
        report.width,
        report.height,
        report.spp,
        report.integrator,
        report.repeat,
        report.tolerance,
        report.tess_grid,
        report.tess_grid,
    );
    out += &machine_line(&report.machine);
    if !report.embree.is_empty() {
        out += &format!(
            "embree-ref: the same {} patches in world space, tessellated {}x{}, same camera; its \
             best of {} passes\n",
            report.patches, report.tess_grid, report.tess_grid, report.repeat
        );
    }
    out.push('\n');

    let fewest = report.runs.iter().map(|r| r.threads).min().unwrap_or(1);
    let mut rows = vec![cells(&[
        "method",
        "threads",
        "build[s]",
        "best[s]",
        "median[s]",
        "Mrays/s",
        "median-Mrays/s",
        "vs-embree",
        "speed-up",
        "hits",
    ])];
    let threads = unique(&report.runs.iter().map(|r| r.threads).collect::<Vec<_>>());
    for t in threads {
        if let Some(e) = report.embree.iter().find(|e| e.threads == t) {
            rows.push(vec![
                "embree-ref".into(),
                match e.reported_threads {
                    Some(r) if r != t => format!("{t}({r})"),
                    _ => t.to_string(),
                },
                optional(e.build_seconds, 3),
                fixed(e.trace_seconds, 4),
                "-".into(),
                fixed(e.mrays_per_second, 2),
                "-".into(),
                "1.00".into(),
                optional(e.speedup, 2),
                e.hits.map_or("-".into(), |h| h.to_string()),
            ]);
        }
        for r in report.runs.iter().filter(|r| r.threads == t) {
            rows.push(vec![
                r.method.clone(),
                t.to_string(),
                fixed(r.build_seconds, 3),
                fixed(r.render_seconds_best, 4),
                fixed(r.render_seconds_median, 4),
                fixed(r.mrays_per_second_best, 2),
                fixed(r.mrays_per_second_median, 2),
                optional(r.embree_ratio, 2),
                optional(r.speedup, 2),
                r.hits.map_or("-".into(), |h| h.to_string()),
            ]);
        }
    }
    out += &aligned(&rows);
    out += &format!(
        "(Mrays/s of the best render; vs-embree: over embree-ref's Mrays/s at the same thread \
         count; speed-up: over the same method's at {fewest} thread{})\n",
        if fewest == 1 { "" } else { "s" }
    );
    if let Some(warning) = view_mismatch(report) {
        out += &warning;
    }
    out.push('\n');

    let mut headers = vec!["method", "rays"];
    headers.extend(WORK_HEADERS);
    headers.extend([
        "cap-hits",
        "primitives",
        "geometry[KiB]",
        "BVH[KiB]",
        "total[KiB]",
    ]);
    let mut rows = vec![cells(&headers)];
    if let Some(e) = report.embree.first() {
        let mut row = vec!["embree-ref".to_string(), "-".into()];
        row.extend(std::iter::repeat_n("-".to_string(), WORK_HEADERS.len() + 1));
        row.push(e.triangles.map_or("-".into(), |t| t.to_string()));
        row.push(e.geometry_bytes.map_or("-".into(), |b| kib(b as usize)));
        row.extend(["-".into(), "-".into()]);
        rows.push(row);
    }
    // Work and memory do not depend on the thread count: one row per method.
    for r in report.runs.iter().filter(|r| r.threads == fewest) {
        let mut row = vec![r.method.clone(), r.rays.to_string()];
        row.extend(work_cells(&r.work_per_ray));
        row.extend([
            r.cap_hits.to_string(),
            r.primitives.to_string(),
            kib(r.geometry_bytes),
            kib(r.bvh_bytes),
            kib(r.geometry_bytes + r.bvh_bytes),
        ]);
        rows.push(row);
    }
    out += &aligned(&rows);
    out += "(work per ray of one render: the intersectors' boxes, sub-patches split, clipping \
            and Newton iterations, triangle tests; BVH traversal steps are not counted; \
            embree-ref counts vertices and indices only)\n";
    out
}

/// A warning when embree-ref's hit count is more than 1 % of the pixels away from every
/// method's (same view, same surface: they differ only along the silhouette).
fn view_mismatch(report: &Report) -> Option<String> {
    let embree = report.embree.iter().find_map(|e| e.hits)?;
    let ours: Vec<u64> = report.runs.iter().filter_map(|r| r.hits).collect();
    let pixels = u64::from(report.width) * u64::from(report.height);
    let close = |h: u64| h.abs_diff(embree) * 100 <= pixels;
    if ours.is_empty() || ours.iter().copied().any(close) {
        return None;
    }
    Some(format!(
        "warning: embree-ref hit {embree} pixels, the methods {}: is it tracing the same view?\n",
        ours.iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    ))
}

fn scaling_table(report: &ScalingReport) -> String {
    let mut out = format!(
        "patchtrace bench --scaling: k x k tea sets ({} patches each) seen from the front, \
         50 degrees above, at {}x{}, {} spp, {} integrator, {}; best of {} renders; \
         tolerance {:e}\n",
        report.patches_per_set,
        report.width,
        report.height,
        report.spp,
        report.integrator,
        threads_text(report.threads),
        report.repeat,
        report.tolerance,
    );
    out += &machine_line(&report.machine);
    out.push('\n');
    let mut headers = vec![
        "method", "grid", "patches", "build[s]", "best[s]", "Mrays/s", "ns/ray", "hits[%]",
    ];
    headers.extend(WORK_HEADERS);
    headers.extend(["geometry[KiB]", "BVH[KiB]"]);
    let mut rows = vec![cells(&headers)];
    for r in &report.rows {
        let mut row = vec![
            r.method.clone(),
            format!("{}x{}", r.grid, r.grid),
            r.patches.to_string(),
            fixed(r.build_seconds, 3),
            fixed(r.render_seconds_best, 4),
            fixed(r.mrays_per_second_best, 2),
            fixed(1e3 / r.mrays_per_second_best.max(f64::MIN_POSITIVE), 1),
            optional(
                r.hits
                    .map(|h| 100.0 * h as f64 / f64::from(report.width * report.height)),
                1,
            ),
        ];
        row.extend(work_cells(&r.work_per_ray));
        row.extend([kib(r.geometry_bytes), kib(r.bvh_bytes)]);
        rows.push(row);
    }
    out += &aligned(&rows);
    out += "(ns/ray at the given thread count; work per ray as in `patchtrace bench`, BVH \
            traversal steps not counted)\n";
    for s in &report.skipped {
        out += &format!("skipped: {s}\n");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embree_report_is_read() {
        let text = "model /tmp/x.bpt patches 32 tess 64 triangles 262144\n\
                    tessellate_s 0.0300 build_s 0.0500\n\
                    geometry_bytes 4718592\n\
                    threads 2 image 1024x768 hits 250000\n\
                    trace_s 0.03170 mrays_per_s 24.806\n";
        let e = parse_embree(text, 2).unwrap();
        assert_eq!(e.mrays_per_second, 24.806);
        assert_eq!(e.trace_seconds, 0.0317);
        assert_eq!(e.triangles, Some(262_144));
        assert_eq!(e.hits, Some(250_000));
        assert_eq!(e.reported_threads, Some(2));
        assert_eq!(e.geometry_bytes, Some(4_718_592));
        assert!((e.build_seconds.unwrap() - 0.08).abs() < 1e-12);
        assert!(parse_embree("usage: embree_ref MODEL.bpt\n", 1).is_err());
        assert!(parse_embree("trace_s 0.1 mrays_per_s 0\n", 1).is_err());
    }

    #[test]
    fn camera_view_gives_back_the_camera() {
        let (w, h) = (1024, 768);
        let camera = Camera::new(
            DVec3::new(0.0, -9.0, 4.0),
            DVec3::new(0.2, 0.0, 1.4),
            DVec3::Z,
            35.0,
            w,
            h,
        )
        .unwrap();
        let (eye, look, up, fov) = camera_view(&camera);
        assert!((fov - 35.0).abs() < 1e-12, "{fov}");
        let again = Camera::new(eye, look, up, fov, w, h).unwrap();
        for (x, y) in [(0, 0), (511, 383), (1023, 767), (17, 700)] {
            let a = camera.ray(x, y, DVec2::splat(0.5)).dir;
            let b = again.ray(x, y, DVec2::splat(0.5)).dir;
            // Rebuilt from a normalised frame: equal to a few ulps.
            assert!((a - b).length() < 1e-14, "{x} {y}: {a} vs {b}");
        }
    }

    #[test]
    fn medians_and_best() {
        let m = |secs: &[u64]| Measurement {
            build: Duration::ZERO,
            renders: secs.iter().map(|&s| Duration::from_secs(s)).collect(),
            counters: RenderCounters::default(),
            hits: None,
            primitives: 0,
            geometry_bytes: 0,
            bvh_bytes: 0,
        };
        assert_eq!(m(&[3, 1, 2]).median(), Duration::from_secs(2));
        assert_eq!(m(&[4, 1, 2, 3]).median(), Duration::from_millis(2500));
        assert_eq!(m(&[4, 1, 2, 3]).best(), Duration::from_secs(1));
    }

    #[test]
    fn a_different_view_is_flagged() {
        let run = |hits| Run {
            method: "subdivision".into(),
            threads: 1,
            build_seconds: 0.0,
            render_seconds: vec![1.0],
            render_seconds_best: 1.0,
            render_seconds_median: 1.0,
            mrays_per_second_best: 1.0,
            mrays_per_second_median: 1.0,
            rays: 10_000,
            hits: Some(hits),
            work_per_ray: WorkPerRay::default(),
            cap_hits: 0,
            primitives: 1,
            geometry_bytes: 1,
            bvh_bytes: 1,
            speedup: None,
            embree_ratio: None,
        };
        let embree = EmbreeRun {
            threads: 1,
            reported_threads: Some(1),
            triangles: None,
            build_seconds: None,
            geometry_bytes: None,
            hits: Some(5000),
            trace_seconds: 1.0,
            mrays_per_second: 1.0,
            speedup: None,
        };
        let report = |hits: u64| Report {
            scene: String::new(),
            machine: machine(),
            width: 100,
            height: 100,
            spp: 1,
            integrator: "depth".into(),
            repeat: 1,
            tolerance: 1e-9,
            tess_grid: 64,
            patches: 1,
            embree: vec![EmbreeRun { ..embree }],
            runs: vec![run(hits)],
        };
        // 1 % of 10 000 pixels is 100.
        assert_eq!(view_mismatch(&report(5100)), None);
        assert_eq!(view_mismatch(&report(4900)), None);
        assert!(view_mismatch(&report(5101)).is_some());
        assert!(view_mismatch(&report(4000)).is_some());
    }

    #[test]
    fn grid_sizes_end_at_the_maximum() {
        assert_eq!(grid_sizes(12), [1, 2, 4, 8, 12]);
        assert_eq!(grid_sizes(3), [1, 2, 3]);
        assert_eq!(grid_sizes(1), [1]);
        assert_eq!(grid_sizes(16), [1, 2, 4, 8, 12, 16]);
    }

    #[test]
    fn aligned_rows_split_back_into_cells() {
        let rows = vec![
            cells(&["method", "Mrays/s"]),
            cells(&["subdivision", "2.62"]),
        ];
        let text = aligned(&rows);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0].len(), lines[1].len());
        assert_eq!(
            lines[1].split_whitespace().collect::<Vec<_>>(),
            ["subdivision", "2.62"]
        );
    }
}
