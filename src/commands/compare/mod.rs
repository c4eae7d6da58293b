//! `patchtrace compare`: render one view per intersection method — primary rays through the
//! pixel centres, one per pixel, in the renderer's packets (`trace_pixel_centres`) — and
//! report speed, memory, work per ray and accuracy against a reference, as a table (or JSON)
//! plus heat maps and difference images.
//!
//! The default reference is `patchtrace_patch::testing::Oracle`: an f64 solve that shares
//! no code with the intersectors under test. It evaluates patches in the explicit Bernstein
//! basis (not de Casteljau), tests every cell of a fixed 16 × 16 split of every patch the ray
//! meets with no pruning and no BVH, and runs its own 3-D Newton iteration to ‖F‖ ≤ 1e-12 of
//! the model size from five starts per cell, keeping the closest root. Subdivision at a tight
//! tolerance would share the splitting, bounding and Newton code of the method it judges, so
//! a bug common to both would cancel out; the oracle is slow (no culling) but independent.

mod accuracy;
mod convergence;
mod images;
mod picture;
mod plot;
mod report;
mod table;
mod trace;

use anyhow::{Context as _, bail};
use patchtrace_render::scene::deform::deformation_error;
use patchtrace_render::{Accel, Method, Scene};
use rayon::ThreadPool;

use crate::cli::CompareArgs;
use crate::setup::worker_pool;
use accuracy::accuracy;
use images::{write_cost_maps, write_difference_images};
use report::{DeformationRow, Report, Row};
use trace::{PixelHit, trace_method};

/// One row's method, what it found at every pixel, and its measurements.
struct Traced {
    method: Method,
    pixels: Vec<PixelHit>,
    row: Row,
}

/// Decides the method list: the requested ones in order, plus the reference if missing.
fn rows_to_run(args: &CompareArgs) -> (Vec<Method>, Method) {
    let against = args.against.unwrap_or(Method::Reference);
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
    let camera = &mut scene.camera;
    (camera.width, camera.height) = args.size.size((camera.width, camera.height), args.quick);
    let pool = worker_pool(args.threads)?;
    if args.convergence.convergence {
        return convergence::run(args, &scene, scene_name, &pool);
    }
    let (methods, against) = rows_to_run(args);
    // Refused before anything is traced or written: every method's estimate against the budget.
    let budget = args.accel.budget(scene.max_memory);
    for &method in &methods {
        let options = args.accel.options(method);
        budget.check(method.name(), &Accel::estimate(&scene.objects, &options))?;
    }
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("cannot create {}", args.out_dir.display()))?;

    let mut traced = trace_all(args, &pool, &scene, &methods);
    let (width, height) = (scene.camera.width, scene.camera.height);
    judge(args, &mut traced, against, (width, height))?;
    write_cost_maps(&args.out_dir, width, height, &traced)?;

    let report = Report {
        scene: scene_name,
        width,
        height,
        threads: pool.current_num_threads(),
        tolerance: args.accel.tolerance(),
        tess_grid: args.accel.tess_grid(),
        tess_tolerance: args.accel.tess_tolerance,
        against: against.name().into(),
        rows: traced.into_iter().map(|t| t.row).collect(),
        deformations: deformation_rows(&scene),
    };
    print_report(args, &report)
}

/// Traces the scene with every method of `methods`, in order, inside `pool`.
fn trace_all(
    args: &CompareArgs,
    pool: &ThreadPool,
    scene: &Scene,
    methods: &[Method],
) -> Vec<Traced> {
    let (width, height) = (scene.camera.width, scene.camera.height);
    let mut traced = Vec::new();
    for &method in methods {
        if !args.quiet {
            eprintln!(
                "patchtrace compare: tracing {width}x{height} with {}",
                method.name()
            );
        }
        let options = args.accel.options(method);
        let (pixels, row) = pool.install(|| trace_method(scene, &options));
        traced.push(Traced {
            method,
            pixels,
            row,
        });
    }
    traced
}

/// Fills every row's accuracy against the row of `against`, and writes its difference
/// images of `width × height` pixels.
fn judge(
    args: &CompareArgs,
    traced: &mut [Traced],
    against: Method,
    (width, height): (u32, u32),
) -> anyhow::Result<()> {
    let reference = traced
        .iter()
        .position(|t| t.method == against)
        .expect("rows_to_run always includes the reference");
    let reference_pixels = traced[reference].pixels.clone();
    for t in traced.iter_mut().filter(|t| t.method != against) {
        t.row.accuracy = Some(accuracy(&t.pixels, &reference_pixels));
        write_difference_images(
            &args.out_dir,
            t.method.name(),
            width,
            height,
            &t.pixels,
            &reference_pixels,
        )?;
    }
    Ok(())
}

/// Per deformed object, how far approximate FFD is from exact FFD.
fn deformation_rows(scene: &Scene) -> Vec<DeformationRow> {
    deformation_error(scene)
        .into_iter()
        .map(|d| DeformationRow {
            object: d.object,
            mode: format!("{:?}", d.mode),
            degrees: d.degrees,
            max_deviation: d.max_deviation,
            bound: d.bound,
            diagonal: d.diagonal,
        })
        .collect()
}

/// The report as JSON on stdout, or as a table followed by where the images went.
fn print_report(args: &CompareArgs, report: &Report) -> anyhow::Result<()> {
    if args.json {
        println!("{}", serde_json::to_string_pretty(report)?);
    } else {
        print!("{}", table::table(report));
        if !args.quiet {
            eprintln!(
                "patchtrace compare: images in {} (<method>-cost.png, <method>-depth-diff.png, <method>-normal-diff.png)",
                args.out_dir.display()
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use patchtrace_render::Method;

    use super::*;
    use crate::cli::shared::{AccelArgs, SizeArgs};

    #[test]
    fn reference_is_added_first_once() {
        let [clipping, subdivision] = [Method::Clipping, Method::Subdivision];
        let args = CompareArgs {
            scene: None,
            methods: vec![clipping, subdivision],
            against: Some(subdivision),
            out_dir: PathBuf::new(),
            json: false,
            accel: AccelArgs::default(),
            size: SizeArgs::default(),
            quick: false,
            threads: None,
            quiet: true,
            convergence: Default::default(),
        };
        let (methods, against) = rows_to_run(&args);
        assert_eq!(against, subdivision);
        assert_eq!(methods, [subdivision, clipping]);
    }
}
