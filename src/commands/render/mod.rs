//! `patchtrace render`: load a scene, build the acceleration structure, render, write; with
//! `--frames` and `--pieces`, once per frame and piece ([`jobs`](mod@jobs)). Every image records where
//! it belongs, which frame it is and a fingerprint of what decided its pixels ([`tag`]).

mod jobs;
mod progress;
mod tag;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context as _, bail};
use patchtrace_render::scene::animation::Animation;
use patchtrace_render::{
    Accel, AccelOptions, Film, Format, IntegratorKind, PhaseTimes, Progress, RenderCounters,
    RenderOptions, Scene, Stats, TILE, crop_window, render, render_timed,
};

use crate::cli::RenderArgs;
use crate::interrupt::{exit_cleanly_on_interrupt, temporary_files};
use crate::paths::same_file;
use crate::setup::worker_pool;
use jobs::{Job, Selection};
use progress::TileProgressBar;

pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    exit_cleanly_on_interrupt();
    for job in jobs(args)? {
        render_frame(args, &job)?;
    }
    Ok(())
}

/// The images to render: every frame of `--frames` (or the one image at `--time`), whole or
/// in the pieces of `--pieces`; `--job` keeps one of them.
fn jobs(args: &RenderArgs) -> anyhow::Result<Vec<Job>> {
    let stem = match &args.scene {
        Some(path) => path
            .file_stem()
            .map_or("render".into(), |s| s.to_string_lossy().into_owned()),
        None => "teapot".to_string(),
    };
    let animation = match (&args.scene, args.frames) {
        (Some(path), Some(_)) => Scene::load(path)?.animation,
        _ => Animation::default(),
    };
    let frame = if args.frames.is_some() { "_####" } else { "" };
    let piece = if args.pieces.is_some() { "_%" } else { "" };
    let pattern = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{stem}{frame}{piece}.png")));
    let selection = Selection {
        frames: args.frames,
        time: args.time.unwrap_or(0.0),
        pieces: args.pieces,
        piece: args.piece,
        job: args.job,
    };
    jobs::jobs(selection, &animation, &pattern)
}

/// What [`build_and_render`] made, and how long each step took.
struct Rendered {
    accel: Accel,
    film: Film,
    counters: RenderCounters,
    /// With `--stats`: where the render's time went.
    phases: Option<PhaseTimes>,
    build: Duration,
    render: Duration,
}

/// Renders one image: `args` applied to the scene at `job.time`, written to `job.output`.
fn render_frame(args: &RenderArgs, job: &Job) -> anyhow::Result<()> {
    let start = Instant::now();
    let mut scene = match &args.scene {
        Some(path) => Scene::load_at(path, job.time)?,
        None => Scene::embedded_default()?,
    };
    let format = Format::from_path(&job.output)?;
    refuse_to_overwrite_inputs(&scene, &job.output)?;
    let options = render_options(args, &mut scene, format, job)?;
    let accel_options = args.accel.options(args.method.unwrap_or_default());
    let tag = tag::frame_tag(args.scene.is_some(), &scene, &accel_options, &options, job)?;
    let pool = worker_pool(args.threads)?;
    let estimate = Accel::estimate(&scene.objects, &accel_options);
    args.accel
        .budget(scene.max_memory)
        .check(accel_options.method.name(), &estimate)?;
    let load = start.elapsed();

    let rendered = pool.install(|| build_and_render(&scene, &accel_options, &options, args.stats));

    let t = Instant::now();
    temporary_files().write_image(&rendered.film, tag, &job.output)?;
    let write = t.elapsed();

    if !args.quiet {
        eprintln!(
            "patchtrace: wrote {} ({}x{}, {} spp, {}, {}) in {:.2} s",
            job.output.display(),
            rendered.film.width,
            rendered.film.height,
            options.spp,
            rendered.accel.method().name(),
            options.integrator.name(),
            start.elapsed().as_secs_f64()
        );
    }
    if args.stats {
        let threads = pool.current_num_threads();
        print!(
            "{}",
            Stats {
                estimated_bytes: Some(estimate.total()),
                ..stats(&scene, &options, &rendered, threads, load, write)
            }
        );
        print!(
            "{}",
            patchtrace_render::scene::deform::deformation_report(&scene)
        );
    }
    Ok(())
}

/// An error if `output` names one of the scene's input files.
fn refuse_to_overwrite_inputs(scene: &Scene, output: &Path) -> anyhow::Result<()> {
    if let Some(input) = scene.inputs.iter().find(|i| same_file(i, output)) {
        bail!(
            "{}: the output would overwrite the input {}; choose another -o",
            output.display(),
            input.display()
        );
    }
    Ok(())
}

/// The command line's overrides of the scene's film (size, `--quick`, samples) applied to
/// `scene`'s camera, and the options of the render of `job`.
fn render_options(
    args: &RenderArgs,
    scene: &mut Scene,
    format: Format,
    job: &Job,
) -> anyhow::Result<RenderOptions> {
    let (width, height) = args
        .size
        .size((scene.camera.width, scene.camera.height), args.quick);
    let spp = if args.quick {
        1
    } else {
        args.spp.unwrap_or(scene.spp)
    };
    patchtrace_render::scene::check_film_limits(width, height, spp).map_err(anyhow::Error::msg)?;
    scene.camera.width = width;
    scene.camera.height = height;
    let integrator = args.integrator.unwrap_or_default();
    let window = window(args, job, (width, height), integrator)?;
    let drawn = !args.quiet && std::io::stderr().is_terminal();
    Ok(RenderOptions {
        integrator,
        spp,
        seed: args.seed.unwrap_or(0),
        window,
        aovs: format == Format::Exr,
        progress: drawn.then(|| Arc::new(TileProgressBar::default()) as Arc<dyn Progress>),
    })
}

/// The pixels `job` renders of a `width` × `height` image: its piece of `--pieces`, the
/// window of `--crop`, or (`None`) the whole image.
fn window(
    args: &RenderArgs,
    job: &Job,
    (width, height): (u32, u32),
    integrator: IntegratorKind,
) -> anyhow::Result<Option<[u32; 4]>> {
    if let (Some(grid), Some(piece)) = (args.pieces, job.piece) {
        if integrator == IntegratorKind::Cost {
            bail!(
                "--pieces with --integrator cost: the cost view colours an image by its own 99th-percentile cost, so its pieces would not match the whole frame (the EXR `cost` channel of another integrator's pieces does)"
            );
        }
        let Some(window) = grid.window(piece, width, height) else {
            let tiles = (width.div_ceil(TILE), height.div_ceil(TILE));
            bail!(
                "--pieces {grid} cuts the {width}x{height} image finer than its {}x{} tiles of {TILE} pixels; use at most {}x{} pieces",
                tiles.0,
                tiles.1,
                tiles.0,
                tiles.1
            );
        };
        return Ok(Some(window.0));
    }
    match args.crop {
        Some(c) => Ok(Some(crop_window(width, height, c).with_context(|| {
            format!("--crop {c:?} selects no pixel of a {width}x{height} image")
        })?)),
        None => Ok(None),
    }
}

/// Builds the acceleration structure and renders (in the calling rayon pool), timing the
/// render's phases if `timed` (the same image either way).
fn build_and_render(
    scene: &Scene,
    accel_options: &AccelOptions,
    options: &RenderOptions,
    timed: bool,
) -> Rendered {
    let t = Instant::now();
    let accel = Accel::for_scene(scene, accel_options);
    let build = t.elapsed();
    let t = Instant::now();
    let (film, counters, phases) = if timed {
        let (film, counters, phases) = render_timed(scene, &accel, options);
        (film, counters, Some(phases))
    } else {
        let (film, counters) = render(scene, &accel, options);
        (film, counters, None)
    };
    Rendered {
        accel,
        film,
        counters,
        phases,
        build,
        render: t.elapsed(),
    }
}

/// The statistics of a render that took `load` to prepare and `write` to write.
fn stats(
    scene: &Scene,
    options: &RenderOptions,
    rendered: &Rendered,
    threads: usize,
    load: Duration,
    write: Duration,
) -> Stats {
    let Rendered { accel, film, .. } = rendered;
    Stats {
        method: accel.method().name().into(),
        integrator: options.integrator.name().into(),
        threads,
        width: film.width,
        height: film.height,
        spp: options.spp,
        patches: scene.objects.iter().map(|o| o.patches.len()).sum(),
        primitives: accel.primitive_count(),
        load,
        build: rendered.build,
        render: rendered.render,
        write,
        counters: rendered.counters,
        phases: rendered.phases,
        geometry_bytes: accel.geometry_bytes(),
        bvh_bytes: accel.bvh_bytes(),
        estimated_bytes: None,
    }
}
