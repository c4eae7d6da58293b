//! `patchtrace bench`: the render-phase speed, intersection work and memory of every
//! intersection method on one view, for one or more thread counts, optionally against
//! embree-ref tracing the same patches from the same camera, with single rays and with
//! packets of 8; `--scaling` measures the same on k×k grids of the tea set.
//!
//! Figures are those of `render --stats`: rays traced (`RayCounts::total`) over the wall time
//! of `patchtrace_render::render`, here the best and the median of `--repeat` renders after
//! one build of the acceleration structure per method and thread count. The work counters are
//! the renderer's (`RenderCounters::work`), summed per tile and therefore the same for every
//! thread count; they count the intersectors' own boxes, clips, Newton steps and triangles,
//! not the steps of obvhs's BVH traversal (which reports none).

mod embree;
mod measure;
mod report;
mod scaling;
mod scenes;
mod table;

use std::path::Path;
use std::time::Duration;

use anyhow::{Context as _, bail};
use patchtrace_render::{Accel, Method, RenderOptions, Scene};
use rayon::ThreadPool;
use serde::Serialize;

use crate::cli::BenchArgs;
use crate::interrupt::temporary_files;
use embree::{EmbreeEstimate, EmbreeRef, PACKETS};
use measure::{Measurement, measure};
use report::{Report, Run, fill_ratios, machine};
use scenes::{BENCH_SCENE, embedded_scene};

pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let mut threads = unique(&args.threads);
    threads.sort_unstable();
    if threads.is_empty() {
        bail!("--threads names no thread count");
    }
    if let Some(path) = &args.json {
        crate::paths::check_writable(path)?;
    }
    if let Some(binary) = &args.embree {
        if args.accel.tess_tolerance.is_some() {
            bail!(
                "embree-ref tessellates on a grid: --embree takes --tess-grid, not --tess-tolerance"
            );
        }
        // A path (not a bare name, which is looked up in PATH when run) must name a file:
        // found out now rather than after minutes of measuring.
        if binary.components().count() > 1 && !binary.is_file() {
            bail!("cannot run embree-ref {}: no such file", binary.display());
        }
    }
    if args.scaling {
        return scaling::run(args, &threads);
    }
    let (scene, scene_name) = bench_scene(args)?;
    let methods = if args.methods.is_empty() {
        Method::ALL.to_vec()
    } else {
        unique(&args.methods)
    };
    // Refused before anything is built or run: every method's estimate against the budget.
    let budget = args.accel.budget(scene.max_memory);
    for &method in &methods {
        let options = args.accel.options(method);
        budget.check(method.name(), &Accel::estimate(&scene.objects, &options))?;
    }
    if args.embree.is_some() {
        let patches = scene.objects.iter().map(|o| o.patches.len()).sum();
        let estimate = EmbreeEstimate::new(patches, args.accel.tess_grid());
        if let Some(refusal) = estimate.refusal(&budget) {
            bail!("embree-ref {refusal}: use a smaller --tess-grid");
        }
    }
    let render_options = render_options(args);
    let embree = match &args.embree {
        Some(binary) => Some(EmbreeRef::prepare(binary, &scene, args.accel.tess_grid())?),
        None => None,
    };
    let machine = machine();

    let mut embree_runs = Vec::new();
    let mut runs = Vec::new();
    for &t in &threads {
        let pool = pool(t)?;
        // Both of embree-ref's modes right before the methods at the same thread count, so
        // that a drift in load reaches the peer and the methods alike.
        if let Some(e) = &embree {
            for packet in PACKETS {
                if !args.quiet {
                    eprintln!(
                        "patchtrace bench: embree-ref --packet {packet}, {}",
                        threads_text(t)
                    );
                }
                embree_runs.push(e.run(t, args.repeat, packet)?);
            }
        }
        for &method in &methods {
            let options = args.accel.options(method);
            let m = measure(&pool, &scene, &options, &render_options, args.repeat);
            if !args.quiet {
                print_renders(method, t, &m);
            }
            runs.push(method_run(method, t, &m));
        }
    }
    fill_ratios(&mut runs, &mut embree_runs);

    let report = Report {
        scene: scene_name,
        machine,
        width: scene.camera.width,
        height: scene.camera.height,
        spp: args.spp,
        integrator: render_options.integrator.name().into(),
        repeat: args.repeat,
        tolerance: args.accel.tolerance(),
        tess_grid: args.accel.tess_grid(),
        tess_tolerance: args.accel.tess_tolerance,
        patches: scene.objects.iter().map(|o| o.patches.len()).sum(),
        embree: embree_runs,
        runs,
    };
    print!("{}", table::bench_table(&report));
    if let Some(path) = &args.json {
        write_json(path, &report)?;
    }
    Ok(())
}

/// The scene to measure (given or embedded) at the size asked for, and its name.
fn bench_scene(args: &BenchArgs) -> anyhow::Result<(Scene, String)> {
    let (mut scene, scene_name) = match &args.scene {
        Some(path) => (Scene::load(path)?, path.display().to_string()),
        None => (
            embedded_scene(BENCH_SCENE, "bench-teapot")?,
            "scenes/bench-teapot.toml (embedded)".to_string(),
        ),
    };
    let (width, height) = args
        .size
        .size((scene.camera.width, scene.camera.height), false);
    patchtrace_render::scene::check_film_limits(width, height, args.spp)
        .map_err(anyhow::Error::msg)?;
    scene.camera.width = width;
    scene.camera.height = height;
    Ok((scene, scene_name))
}

/// What every render of the bench computes: `--integrator` at `--spp`.
fn render_options(args: &BenchArgs) -> RenderOptions {
    RenderOptions {
        integrator: args.integrator,
        spp: args.spp,
        ..RenderOptions::default()
    }
}

/// The progress line of one method at one thread count: its build and render times.
fn print_renders(method: Method, threads: u32, m: &Measurement) {
    let times: Vec<String> = m
        .renders
        .iter()
        .map(|d| format!("{:.3}", d.as_secs_f64()))
        .collect();
    eprintln!(
        "patchtrace bench: {}, {}: build {:.3} s, renders {} s",
        method.name(),
        threads_text(threads),
        m.build.as_secs_f64(),
        times.join(" ")
    );
}

/// The report's entry for one method measured at `threads` threads (ratios not yet filled).
fn method_run(method: Method, threads: u32, m: &Measurement) -> Run {
    Run {
        method: method.name().into(),
        threads,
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
        ratio_to_embree_packet1: None,
        ratio_to_embree_packet8: None,
    }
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

/// `report` as pretty JSON in `path`, written atomically.
fn write_json(path: &Path, report: &impl Serialize) -> anyhow::Result<()> {
    let mut text = serde_json::to_string_pretty(report)?;
    text.push('\n');
    temporary_files()
        .write_file(path, text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}
